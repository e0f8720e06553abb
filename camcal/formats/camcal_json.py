"""camcal's own JSON: intrinsics, distortion and pose of one camera (or ``{"cameras": [...]}``).

Layout (written by :func:`layout` alone: ``camcal.save`` and the document ``camcal to-gl
--json`` prints, which adds ``matrix``, ``view``, ``frustum`` … and whose intrinsics are in its
``pixel_convention``; extra keys are ignored on reading, so a to-gl document loads back with
its K and pose)::

    {
      "intrinsics": {"fx": 500.0, "fy": 500.0, "cx": 319.5, "cy": 239.5, "skew": 0.0,
                     "width": 640, "height": 480},
      "pixel_convention": "opencv",
      "distortion": {"model": "plumb_bob", "coefficients": [k1, k2, p1, p2, k3]},
      "pose": {"rotation": [[...], [...], [...]], "translation": [tx, ty, tz]},
      "name": "cam0"
    }

``distortion``, ``pose``, ``name`` and ``pixel_convention`` (default ``"opencv"``; ``"corner"``
is converted) are optional; ``pose`` is the OpenCV world → camera extrinsics. Floats are
written with ``repr``: a round trip is bit-exact.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import check_instance
from ..errors import CamcalError
from ..intrinsics import Intrinsics, convert_pixel_convention
from ._io import Source, json_object
from ._record import Camera, Distortion

NAME = "camcal"
SUFFIXES = (".json",)


def sniff(path: Path, text: str) -> bool:
    """True for a JSON object with ``intrinsics`` (or a ``cameras`` list of such)."""
    document = json_object(text)
    return document is not None and (
        isinstance(document.get("intrinsics"), dict) or isinstance(document.get("cameras"), list)
    )


def _node(
    document: Any, key: str, fields: tuple[str, ...], source: Source, prefix: str, expected: str
) -> dict[str, Any] | None:
    """``document[key]`` (None when absent or null), refused with ``expected`` unless it is an
    object holding every one of ``fields``."""
    node = document.get(key)
    if node is not None and (not isinstance(node, dict) or any(f not in node for f in fields)):
        source.fail(f"{prefix}key '{key}'", expected)
    return node


def _camera(document: Any, source: Source, where: str) -> Camera:
    prefix = f"{where}: " if where else ""
    if not isinstance(document, dict):
        source.fail(where or None, "expected a JSON object")
    values = document.get("intrinsics")
    if not isinstance(values, dict):
        source.fail(f"{prefix}key 'intrinsics'", "missing or not an object")
    numbers = {}
    for key in ("fx", "fy", "cx", "cy", "width", "height", "skew"):
        if key not in values:
            if key == "skew":
                continue
            source.fail(f"{prefix}key 'intrinsics.{key}'", "missing")
        numbers[key] = (source.pixels if key in ("width", "height") else source.number)(
            values[key], f"{prefix}key 'intrinsics.{key}'"
        )
    intrinsics = source.guard(f"{prefix}key 'intrinsics'".strip(), lambda: Intrinsics(**numbers))
    convention: Any = document.get("pixel_convention", values.get("pixel_convention", "opencv"))
    intrinsics = source.guard(
        f"{prefix}key 'pixel_convention'",
        lambda: convert_pixel_convention(intrinsics, source=convention, target="opencv"),
    )
    distortion = None
    node = _node(
        document,
        "distortion",
        ("model", "coefficients"),
        source,
        prefix,
        'expected {"model": ..., "coefficients": [...]}',
    )
    if node is not None:
        model = str(node["model"])
        coefficients = source.numbers(node["coefficients"], f"{prefix}key 'distortion.coefficients'")
        distortion = source.guard(f"{prefix}key 'distortion'", lambda: Distortion(model, tuple(coefficients)))
    R = t = None
    node = _node(
        document, "pose", ("rotation", "translation"), source, prefix, 'expected {"rotation": 3 x 3, "translation": 3}'
    )
    if node is not None:
        rows = node["rotation"]
        if not isinstance(rows, list) or len(rows) != 3:
            source.fail(f"{prefix}key 'pose.rotation'", "expected a 3 x 3 matrix (a list of 3 rows)")
        R = np.array([source.numbers(r, f"{prefix}key 'pose.rotation'[{i}]", 3) for i, r in enumerate(rows)])
        t = np.array(source.numbers(node["translation"], f"{prefix}key 'pose.translation'", 3))
    name = document.get("name")
    return source.guard(
        where or None, lambda: Camera(intrinsics, distortion, R, t, None if name is None else str(name), NAME)
    )


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """The camera(s) of a camcal JSON document."""
    from ._io import load_json

    document = load_json(text, source)
    if isinstance(document, dict) and "cameras" in document and "intrinsics" not in document:
        if not isinstance(document["cameras"], list) or not document["cameras"]:
            source.fail("key 'cameras'", "expected a non-empty list of cameras")
        return [_camera(c, source, f"cameras[{i}]") for i, c in enumerate(document["cameras"])]
    return [_camera(document, source, "")]


def layout(
    intrinsics: Intrinsics,
    *,
    pixel_convention: str = "opencv",
    distortion: Distortion | None = None,
    rotation: Any = None,
    translation: Any = None,
    name: str | None = None,
) -> dict[str, Any]:
    """The one writer of camcal's JSON layout (module docstring): ``intrinsics`` as given, in
    ``pixel_convention``; ``pose`` the OpenCV world → camera ``rotation`` (3, 3) and
    ``translation`` (3,), or ``null``. ``camcal.save`` and ``camcal to-gl --json`` both write
    through it, so :func:`read` gives back exactly what was written.

    >>> from camcal import Intrinsics
    >>> layout(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480))["intrinsics"]["cx"]
    319.5
    """
    K = intrinsics
    if not isinstance(K, Intrinsics):
        raise CamcalError(
            f"intrinsics must be a camcal.Intrinsics; got {type(K).__name__} (build one with "
            "camcal.Intrinsics(fx=, fy=, cx=, cy=, width=, height=))"
        )
    check_instance(distortion, Distortion, "distortion", optional=True)
    if (rotation is None) != (translation is None):
        raise CamcalError("a pose needs both rotation and translation")
    out: dict[str, Any] = {
        "intrinsics": {
            "fx": float(K.fx),
            "fy": float(K.fy),
            "cx": float(K.cx),
            "cy": float(K.cy),
            "skew": float(K.skew),
            "width": int(K.width),
            "height": int(K.height),
        },
        "pixel_convention": pixel_convention,
        "distortion": None
        if distortion is None
        else {"model": distortion.model, "coefficients": [float(c) for c in distortion.coefficients]},
        "pose": None
        if rotation is None
        else {
            "rotation": np.asarray(rotation, dtype=np.float64).tolist(),
            "translation": np.asarray(translation, dtype=np.float64).reshape(3).tolist(),
        },
    }
    if name is not None:
        out["name"] = name
    return out


def document(camera: Camera) -> dict[str, Any]:
    """The JSON-ready dictionary of one record (the layout in the module docstring)."""
    check_instance(camera, Camera, "camera")
    pose = (camera.rotation, camera.translation) if camera.has_pose else (None, None)
    return layout(
        camera.intrinsics, distortion=camera.distortion, rotation=pose[0], translation=pose[1], name=camera.name
    )


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """camcal JSON text: one object, or ``{"cameras": [...]}`` for several records."""
    if not cameras:
        Source(path if path is not None else "the output").fail(None, "no cameras to write")
    body = document(cameras[0]) if len(cameras) == 1 else {"cameras": [document(c) for c in cameras]}
    return json.dumps(body, indent=2, allow_nan=False) + "\n"
