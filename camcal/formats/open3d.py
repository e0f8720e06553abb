"""Open3D camera JSON: ``PinholeCameraParameters``, ``PinholeCameraTrajectory`` and a bare
``PinholeCameraIntrinsic``, as ``open3d.io.write_pinhole_camera_parameters`` /
``write_pinhole_camera_trajectory`` / ``write_pinhole_camera_intrinsic`` write them.

Layout (isl-org/Open3D ``cpp/open3d/camera/PinholeCameraParameters.cpp``,
``ConvertToJsonValue`` at line 38; ``PinholeCameraIntrinsic.cpp``, ``ConvertToJsonValue``;
``PinholeCameraTrajectory.cpp``)::

    {"class_name": "PinholeCameraParameters",
     "extrinsic": [16 numbers],
     "intrinsic": {"width": 640, "height": 480, "intrinsic_matrix": [9 numbers]},
     "version_major": 1, "version_minor": 0}

    {"class_name": "PinholeCameraTrajectory", "parameters": [<PinholeCameraParameters>, ...],
     "version_major": 1, "version_minor": 0}

Both matrices are stored column-major (``utility/IJsonConvertible.cpp``,
``EigenMatrix3dToJsonArray`` / ``EigenMatrix4dToJsonArray`` write ``mat.data()`` in Eigen's
column-major order): the intrinsic array is ``[fx, 0, 0, s, fy, 0, cx, cy, 1]``. The
extrinsic is world → camera with OpenCV camera axes (x right, y down, z forwards), as
Open3D's RGB-D integration and ``create_from_depth_image`` use it. Pixel convention:
OpenCV's (Open3D's PrimeSense default is cx = 319.5 for a 640-pixel width,
``PinholeCameraIntrinsic.cpp`` line 47). No lens distortion: records read with
``distortion=None``; writing a distorted camera warns.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import check_rotation
from ..intrinsics import Intrinsics
from . import _strict as strict
from ._io import Source, json_object, load_json_object, require_keys
from ._record import Camera, warn_distortion_ignored

NAME = "open3d"
SUFFIXES = (".json",)
_CLASSES = ("PinholeCameraParameters", "PinholeCameraTrajectory")
_INTRINSIC_KEYS = ("width", "height", "intrinsic_matrix")


def sniff(path: Path, text: str) -> bool:
    """True for a JSON object of Open3D's camera classes (or a bare intrinsic: width, height, intrinsic_matrix)."""
    document = json_object(text)
    if document is None:
        return False
    return document.get("class_name") in _CLASSES or ("intrinsic_matrix" in document and "width" in document)


def _intrinsics(node: Any, source: Source, where: str) -> Intrinsics:
    require_keys(node, _INTRINSIC_KEYS, source, where, f"expected a JSON object ({', '.join(_INTRINSIC_KEYS)})")
    width = strict.pixels(source, node["width"], f"{where}: key 'width'")
    height = strict.pixels(source, node["height"], f"{where}: key 'height'")
    values = strict.numbers(source, node["intrinsic_matrix"], f"{where}: key 'intrinsic_matrix'", 9)
    K = np.array(values).reshape(3, 3).T  # column-major
    return source.guard(f"{where}: key 'intrinsic_matrix'", lambda: Intrinsics.from_matrix(K, width, height))


def _version(document: dict[str, Any], source: Source, where: str) -> None:
    for key, wanted in (("version_major", 1), ("version_minor", 0)):
        if key in document and document[key] != wanted:
            source.fail(f"{where}key {key!r}", f"camcal reads Open3D camera JSON version 1.0; got {document[key]!r}")


def _parameters(node: Any, source: Source, where: str, name: str | None) -> Camera:
    prefix = f"{where}: " if where else ""
    if not isinstance(node, dict):
        source.fail(where or None, "expected a JSON object")
    if node.get("class_name", "PinholeCameraParameters") != "PinholeCameraParameters":
        source.fail(f"{prefix}key 'class_name'", f"expected 'PinholeCameraParameters', got {node['class_name']!r}")
    _version(node, source, prefix)
    require_keys(node, ("extrinsic", "intrinsic"), source, where, "expected a JSON object")
    intrinsics = _intrinsics(node["intrinsic"], source, f"{prefix}key 'intrinsic'")
    T = np.array(strict.numbers(source, node["extrinsic"], f"{prefix}key 'extrinsic'", 16)).reshape(4, 4).T
    if not np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0]):
        source.fail(
            f"{prefix}key 'extrinsic'",
            f"the last row of the (column-major) extrinsic must be [0, 0, 0, 1]; got {T[3].tolist()}",
        )
    source.guard(
        f"{prefix}key 'extrinsic'", lambda: check_rotation(np, np.asarray(T[:3, :3], dtype=np.float64), "its rotation")
    )
    return source.guard(where or None, lambda: Camera(intrinsics, None, T[:3, :3], T[:3, 3], name, NAME))


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """One posed record (PinholeCameraParameters), one per trajectory entry (named ``"frame <i>"``),
    or one unposed record for a bare PinholeCameraIntrinsic."""
    document = load_json_object(text, source)
    kind = document.get("class_name")
    if kind == "PinholeCameraTrajectory":
        _version(document, source, "")
        entries = document.get("parameters")
        if not isinstance(entries, list) or not entries:
            source.fail("key 'parameters'", "expected a non-empty list of PinholeCameraParameters")
        return [_parameters(entry, source, f"parameters[{i}]", f"frame {i}") for i, entry in enumerate(entries)]
    if kind is None and "extrinsic" not in document:
        intrinsics = _intrinsics(document, source, "intrinsic")
        return [Camera(intrinsics, source_format=NAME)]
    return [_parameters(document, source, "", None)]


def _intrinsic_node(camera: Camera) -> dict[str, Any]:
    K = np.asarray(camera.intrinsics.matrix(), dtype=np.float64)
    return {
        "height": int(camera.intrinsics.height),
        "intrinsic_matrix": K.T.ravel().tolist(),
        "width": int(camera.intrinsics.width),
    }


def _parameters_node(camera: Camera) -> dict[str, Any]:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = camera.rotation, camera.translation
    return {
        "class_name": "PinholeCameraParameters",
        "extrinsic": T.T.ravel().tolist(),
        "intrinsic": _intrinsic_node(camera),
        "version_major": 1,
        "version_minor": 0,
    }


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """PinholeCameraParameters for one posed camera, a bare PinholeCameraIntrinsic for one
    unposed camera, a PinholeCameraTrajectory for several (each needs a pose)."""
    source = Source(path if path is not None else "the output")
    for index, camera in enumerate(cameras):
        warn_distortion_ignored(camera, "Open3D's PinholeCameraIntrinsic", stacklevel=3)
        if len(cameras) > 1 and not camera.has_pose:
            source.fail(
                None,
                f"every camera of a PinholeCameraTrajectory needs a pose; camera {index} ({camera.name!r}) has none",
            )
    if len(cameras) == 1:
        document = _parameters_node(cameras[0]) if cameras[0].has_pose else _intrinsic_node(cameras[0])
    else:
        document = {
            "class_name": "PinholeCameraTrajectory",
            "parameters": [_parameters_node(c) for c in cameras],
            "version_major": 1,
            "version_minor": 0,
        }
    return json.dumps(document, indent="\t", allow_nan=False) + "\n"
