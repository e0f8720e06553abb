"""ROS ``sensor_msgs/CameraInfo`` calibration YAML, as camera_calibration writes ``ost.yaml``.

Layout (camera_calibration_parsers)::

    image_width: 640
    image_height: 480
    camera_name: narrow_stereo
    camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}
    distortion_model: plumb_bob          # or rational_polynomial, equidistant
    distortion_coefficients: {rows: 1, cols: 5, data: [k1, k2, p1, p2, k3]}
    rectification_matrix: {rows: 3, cols: 3, data: [...]}
    projection_matrix: {rows: 3, cols: 4, data: [...]}

Read as ROS reads it (camera_calibration_parsers' parse_yml.cpp, with yaml-cpp): numbers
are plain decimal (:func:`camcal.formats._io.parse_number`), never YAML 1.1's octal ``0311``,
``1_000`` or sexagesimal ``10:40``; integers with a leading zero, aliases and anchors are
refused. The record keeps K (``camera_matrix``) and the distortion;
``rectification_matrix`` and ``projection_matrix`` (the rectified camera) are checked for
shape and not kept. On writing, R = I and P = [K | 0] (a monocular camera). Pixel convention:
OpenCV's (ROS image_geometry projects with OpenCV). CameraInfo has no pose: a record's pose
is not written.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..intrinsics import Intrinsics
from ._io import Source, check_document, excerpt, format_float, only_camera
from ._record import Camera, Distortion

NAME = "ros"
SUFFIXES = (".yaml", ".yml")
ROS_MODELS = ("plumb_bob", "rational_polynomial", "equidistant")


def sniff(path: Path, text: str) -> bool:
    """True for YAML (not cv::FileStorage YAML) with CameraInfo keys."""
    head = text.lstrip()[:200]
    if head.startswith("%YAML") or "!!opencv-matrix" in text or head.startswith(("{", "<")):
        return False
    return "camera_matrix" in text and (
        "distortion_model" in text or "projection_matrix" in text or "image_width" in text
    )


_NULLS = ("", "~", "null", "Null", "NULL")
_PLAIN_TAGS = {f"tag:yaml.org,2002:{kind}" for kind in ("str", "int", "float", "seq", "map", "null")}


def _strict_loader() -> type:
    """A PyYAML loader for calibration YAML: every scalar stays text (numbers are parsed by
    :func:`camcal.formats._io.parse_number`, not by YAML 1.1's implicit rules), and
    anchors, aliases, merge keys, duplicate keys and non-standard tags are refused as
    they are met, before any expansion (a nested-alias "billion laughs" file costs nothing)."""
    import yaml

    class Refused(yaml.YAMLError):
        def __init__(self, problem: str, mark: Any) -> None:
            super().__init__(problem)
            self.problem, self.problem_mark = problem, mark

    class StrictLoader(yaml.BaseLoader):
        def compose_node(self, parent: Any, index: Any) -> Any:
            event = self.peek_event()
            if isinstance(event, yaml.AliasEvent):
                raise Refused("aliases (*name) are not allowed in a calibration file", event.start_mark)
            anchor = getattr(event, "anchor", None)
            if anchor is not None:
                raise Refused(f"anchors (&{excerpt(anchor)}) are not allowed in a calibration file", event.start_mark)
            tag = getattr(event, "tag", None)
            if tag not in (None, "!") and tag not in _PLAIN_TAGS:
                raise Refused(f"the tag {excerpt(tag)} is not allowed in a calibration file", event.start_mark)
            return super().compose_node(parent, index)

        def construct_mapping(self, node: Any, deep: bool = False) -> dict[Any, Any]:
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=deep)
                if not isinstance(key, str):
                    raise Refused("a mapping key must be text", key_node.start_mark)
                if key == "<<":
                    raise Refused("merge keys (<<) are not allowed in a calibration file", key_node.start_mark)
                if key in seen:
                    raise Refused(
                        f"the key {excerpt(key)} appears twice (first on line {seen[key]})", key_node.start_mark
                    )
                seen[key] = key_node.start_mark.line + 1
            return super().construct_mapping(node, deep=deep)

    return StrictLoader


def load_yaml(text: str, source: Source) -> Any:
    """The document of calibration YAML text, every scalar as a string (see :func:`_strict_loader`)."""
    import yaml

    try:
        return yaml.load(text, Loader=_strict_loader())  # a BaseLoader subclass: builds no objects
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        source.fail(where, f"not valid YAML: {problem if len(problem) <= 200 else problem[:200] + '…'}")
    except RecursionError:
        source.fail(None, "not valid YAML: nested too deeply")
    except ValueError as error:  # PyYAML's scanner int()s a %YAML directive's version
        source.fail(None, f"not valid YAML: {excerpt(str(error), 120)}")


def _value(document: dict[str, Any], key: str) -> Any:
    """The value of ``key``, None when the key is absent, and ``_EMPTY`` when it is present
    with no value (``distortion_model:`` at the end of a truncated file)."""
    if key not in document:
        return None
    value = document[key]
    return _EMPTY if isinstance(value, str) and value.strip() in _NULLS else value


_EMPTY = object()


def _number(value: Any, where: str, source: Source) -> float:
    return source.number(value, where, leading_zeros=False)


def _matrix(
    document: dict[str, Any], key: str, source: Source, shapes: Sequence[tuple[int, int]] | None, required: bool
) -> np.ndarray | None:
    """A {rows, cols, data} node (or a bare list) as a 2-D array of one of ``shapes``."""
    where = f"key {key!r}"
    node = _value(document, key)
    if node is None:
        if required:
            source.fail(where, "missing")
        return None
    if node is _EMPTY:
        source.fail(where, "present but empty (a truncated file?)")
    if isinstance(node, dict):
        for part in ("rows", "cols", "data"):
            if _value(node, part) in (None, _EMPTY):
                source.fail(where, f"has no {part!r}")
        rows = source.pixels(node["rows"], f"key '{key}.rows'", leading_zeros=False) if node["rows"] != "0" else 0
        cols = source.pixels(node["cols"], f"key '{key}.cols'", leading_zeros=False) if node["cols"] != "0" else 0
        data = source.numbers(node["data"], f"key '{key}.data'", leading_zeros=False)
        if rows * cols != len(data):
            source.fail(f"key '{key}.data'", f"expected rows x cols = {rows} x {cols} numbers, got {len(data)}")
        matrix = np.array(data, dtype=np.float64).reshape(rows, cols)
    else:
        data = source.numbers(node, where, leading_zeros=False)
        matrix = np.array(data, dtype=np.float64).reshape(1, len(data))
    if shapes is not None and matrix.shape not in shapes:
        if matrix.size in [r * c for r, c in shapes] and matrix.shape[0] == 1:
            matrix = matrix.reshape(next((r, c) for r, c in shapes if r * c == matrix.size))
        else:
            wanted = " or ".join(f"{r} x {c}" for r, c in shapes)
            source.fail(where, f"expected a {wanted} matrix, got {matrix.shape[0]} x {matrix.shape[1]}")
    return matrix


def _size(document: dict[str, Any], key: str, source: Source, fallback: int | None) -> int:
    value = _value(document, key)
    if value is _EMPTY:
        source.fail(f"key {key!r}", "present but empty (a truncated file?)")
    if value is not None:
        if not isinstance(value, str):
            source.fail(f"key {key!r}", f"expected a whole number of pixels, got {excerpt(value)}")
        return source.pixels(value, f"key {key!r}", leading_zeros=False)
    if fallback is not None:
        return fallback
    source.fail(f"key {key!r}", "missing", remedy=("image_size", "(width, height)"))


def _distortion(document: dict[str, Any], source: Source) -> Distortion | None:
    """The distortion: None only when the file has no coefficients (no key, or ``data: []``).

    ``distortion_model`` present but empty, or naming a model with no coefficients key,
    is an error (a truncated file), never "no distortion"."""
    model = _value(document, "distortion_model")
    if model is _EMPTY:
        source.fail("key 'distortion_model'", "present but empty (a truncated file?)")
    if model is not None and not isinstance(model, str):
        source.fail("key 'distortion_model'", f"expected a model name, got {excerpt(model)}")
    if model is not None and "distortion_coefficients" not in document:
        source.fail("key 'distortion_coefficients'", f"missing, though distortion_model is {excerpt(model)}")
    coefficients = _matrix(document, "distortion_coefficients", source, None, required=False)
    if coefficients is None or not coefficients.size:
        return None
    values = tuple(coefficients.ravel().tolist())
    if model is None:
        # camera_calibration_parsers assumes plumb_bob when the key is missing (parse_yml.cpp)
        model = {4: "plumb_bob", 5: "plumb_bob", 8: "rational_polynomial"}.get(len(values))
        if model is None:
            source.fail("key 'distortion_model'", f"missing, and {len(values)} coefficients name no model")
    if model not in ROS_MODELS:
        listed = ", ".join(repr(m) for m in ROS_MODELS)
        source.fail("key 'distortion_model'", f"must be one of {listed}; got {excerpt(model)}")
    return source.guard("key 'distortion_coefficients'", lambda: Distortion(model, values))


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """The one camera of a CameraInfo YAML file."""
    document = check_document(load_yaml(text, source), dict, "a YAML mapping of CameraInfo keys", source)
    width = _size(document, "image_width", source, image_size[0] if image_size else None)
    height = _size(document, "image_height", source, image_size[1] if image_size else None)
    K = _matrix(document, "camera_matrix", source, [(3, 3)], required=True)
    assert K is not None
    K = np.array(source.camera_matrix(K.tolist(), "key 'camera_matrix'"))
    intrinsics = source.guard("key 'camera_matrix'", lambda: Intrinsics.from_matrix(K, width, height))
    _matrix(document, "rectification_matrix", source, [(3, 3)], required=False)
    _matrix(document, "projection_matrix", source, [(3, 4)], required=False)
    distortion = _distortion(document, source)
    value = _value(document, "camera_name")
    if value is not None and value is not _EMPTY and not isinstance(value, str):
        source.fail("key 'camera_name'", f"expected text, got {excerpt(value)}")
    name = value if isinstance(value, str) else None
    return [
        source.guard(
            "key 'camera_name'" if name else None, Camera, intrinsics, distortion, name=name, source_format=NAME
        )
    ]


def _yaml_float(value: float) -> str:
    """A float PyYAML reads back exactly (it wants a '.' in a float with an exponent)."""
    text = format_float(value)
    if "e" in text and "." not in text.split("e")[0]:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def _node(key: str, matrix: np.ndarray) -> str:
    data = ", ".join(_yaml_float(v) for v in np.asarray(matrix, dtype=np.float64).ravel())
    return f"{key}:\n  rows: {matrix.shape[0]}\n  cols: {matrix.shape[1]}\n  data: [{data}]\n"


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """An ``ost.yaml``-style CameraInfo document for one camera."""
    source, camera = only_camera(cameras, path, "a ROS CameraInfo file")
    K = np.asarray(camera.intrinsics.matrix(), dtype=np.float64)
    lines = [f"image_width: {int(camera.intrinsics.width)}\n", f"image_height: {int(camera.intrinsics.height)}\n"]
    if camera.name is not None:
        lines.append(f"camera_name: {json.dumps(camera.name, ensure_ascii=False)}\n")
    lines.append(_node("camera_matrix", K))
    distortion = camera.distortion or Distortion("plumb_bob", (0.0,) * 5)
    if distortion.model not in ROS_MODELS:
        listed = ", ".join(repr(m) for m in ROS_MODELS)
        source.fail(None, f"ROS distortion_model must be one of {listed}; got {distortion.model!r}")
    lines.append(f"distortion_model: {distortion.model}\n")
    lines.append(_node("distortion_coefficients", np.array([distortion.coefficients])))
    lines.append(_node("rectification_matrix", np.eye(3)))
    lines.append(_node("projection_matrix", np.concatenate([K, np.zeros((3, 1))], axis=1)))
    return "".join(lines)
