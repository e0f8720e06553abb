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

Read with PyYAML's ``safe_load``. The record keeps K (``camera_matrix``) and the distortion;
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
from ._io import Source, format_float
from ._record import Camera, Distortion

NAME = "ros"
SUFFIXES = (".yaml", ".yml")
ROS_MODELS = ("plumb_bob", "rational_polynomial", "equidistant")


def sniff(path: Path, text: str) -> bool:
    """True for YAML (not cv::FileStorage YAML) with CameraInfo keys."""
    head = text.lstrip()[:200]
    if head.startswith("%YAML") or "!!opencv-matrix" in text or head.startswith(("{", "<")):
        return False
    return "camera_matrix" in text and ("distortion_model" in text or "projection_matrix" in text
                                        or "image_width" in text)


def _load_yaml(text: str, source: Source) -> dict[str, Any]:
    import yaml

    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        source.fail(where, f"not valid YAML: {problem}")
    except RecursionError:
        source.fail(None, "not valid YAML: nested too deeply")
    if not isinstance(document, dict):
        source.fail(None, f"expected a YAML mapping of CameraInfo keys, got {type(document).__name__}")
    return document


def _matrix(document: dict[str, Any], key: str, source: Source, shapes: Sequence[tuple[int, int]] | None,
            required: bool) -> np.ndarray | None:
    """A {rows, cols, data} node (or a bare list) as a 2-D array of one of ``shapes``."""
    where = f"key {key!r}"
    if key not in document or document[key] is None:
        if required:
            source.fail(where, "missing")
        return None
    node = document[key]
    if isinstance(node, dict):
        for part in ("rows", "cols", "data"):
            if part not in node:
                source.fail(where, f"has no {part!r}")
        rows = int(source.number(node["rows"], f"key '{key}.rows'"))
        cols = int(source.number(node["cols"], f"key '{key}.cols'"))
        data = source.numbers(node["data"], f"key '{key}.data'")
        if rows < 0 or cols < 0 or rows * cols != len(data):
            source.fail(f"key '{key}.data'", f"expected rows x cols = {rows} x {cols} numbers, got {len(data)}")
        matrix = np.array(data, dtype=np.float64).reshape(rows, cols)
    else:
        data = source.numbers(node, where)
        matrix = np.array(data, dtype=np.float64).reshape(1, len(data))
    if shapes is not None and matrix.shape not in shapes:
        if matrix.size in [r * c for r, c in shapes] and matrix.shape[0] == 1:
            matrix = matrix.reshape(next((r, c) for r, c in shapes if r * c == matrix.size))
        else:
            wanted = " or ".join(f"{r} x {c}" for r, c in shapes)
            source.fail(where, f"expected a {wanted} matrix, got {matrix.shape[0]} x {matrix.shape[1]}")
    return matrix


def _size(document: dict[str, Any], key: str, source: Source, fallback: int | None) -> int:
    if key in document:
        return source.pixels(document[key], f"key {key!r}")
    if fallback is not None:
        return fallback
    source.fail(f"key {key!r}", "missing; pass image_size=(width, height)")


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """The one camera of a CameraInfo YAML file."""
    document = _load_yaml(text, source)
    width = _size(document, "image_width", source, image_size[0] if image_size else None)
    height = _size(document, "image_height", source, image_size[1] if image_size else None)
    K = _matrix(document, "camera_matrix", source, [(3, 3)], required=True)
    intrinsics = source.guard("key 'camera_matrix'", lambda: Intrinsics.from_matrix(K, width, height))
    _matrix(document, "rectification_matrix", source, [(3, 3)], required=False)
    _matrix(document, "projection_matrix", source, [(3, 4)], required=False)
    coefficients = _matrix(document, "distortion_coefficients", source, None, required=False)
    model = document.get("distortion_model")
    distortion = None
    if coefficients is not None and coefficients.size:
        values = tuple(coefficients.ravel().tolist())
        if model is None:
            model = {4: "plumb_bob", 5: "plumb_bob", 8: "rational_polynomial"}.get(len(values))
            if model is None:
                source.fail("key 'distortion_model'", f"missing, and {len(values)} coefficients name no model")
        if model not in ROS_MODELS:
            listed = ", ".join(repr(m) for m in ROS_MODELS)
            source.fail("key 'distortion_model'", f"must be one of {listed}; got {model!r}")
        distortion = source.guard("key 'distortion_coefficients'", lambda: Distortion(model, values))
    name = document.get("camera_name")
    name = None if name is None else str(name)
    return [source.guard(None, lambda: Camera(intrinsics, distortion, name=name, source_format=NAME))]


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
    source = Source(path if path is not None else "<output>")
    if len(cameras) != 1:
        source.fail(None, f"a ROS CameraInfo file holds one camera; got {len(cameras)}")
    camera = cameras[0]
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
