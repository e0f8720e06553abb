"""3D Gaussian Splatting ``cameras.json``, as graphdeco-inria/gaussian-splatting writes it.

Layout (``utils/camera_utils.py``, ``camera_to_JSON``): a JSON list, one object per camera::

    {"id": 0, "img_name": "DSC07956", "width": 1959, "height": 1090,
     "position": [x, y, z], "rotation": [[...], [...], [...]], "fy": 1164.6, "fx": 1159.5}

``rotation`` is the camera-to-world rotation in COLMAP's (OpenCV's) camera axes [right,
down, forwards], row by row, and ``position`` the camera centre in world coordinates
(``camera_to_JSON`` inverts the world-to-camera matrix [R | T] and keeps its rotation and
translation). ``fx``, ``fy`` are ``fov2focal(FoV, size)``, the focal lengths in pixels at the
trained resolution, ``width`` x ``height``.

Pixel convention: no principal point is stored. graphdeco's rasterizer centres the
projection (``getProjectionMatrix`` in ``utils/graphics_utils.py`` has no cx, cy) and maps
NDC to pixels with ``ndc2Pix(v, S) = ((v + 1) S - 1) / 2`` (diff-gaussian-rasterization
``cuda_rasterizer/auxiliary.h``), which puts NDC 0 at pixel index (S - 1) / 2: the OpenCV
principal point is ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2``. Writing a camera whose
principal point is elsewhere warns :class:`PrincipalPointIgnoredWarning`; writing a distorted
one warns :class:`DistortionIgnoredWarning` (records read with ``distortion=None``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..intrinsics import Intrinsics
from . import _strict as strict
from ._io import Source, check_document, load_json, require_keys
from ._pinhole import centre, check_pinhole
from ._record import Camera

NAME = "gaussian_splatting"
SUFFIXES = (".json",)
_KEYS = ("id", "img_name", "width", "height", "position", "rotation", "fy", "fx")
_TARGET = "3D Gaussian Splatting's cameras.json"


def sniff(path: Path, text: str) -> bool:
    """True for a JSON list whose first item has graphdeco's ``img_name``, ``rotation`` and ``fx``,
    or for any ``cameras.json`` that starts like a list (so its parse error is reported as this format's)."""
    head = text.lstrip()
    if not head.startswith("["):
        return False
    try:
        document = json.loads(text)
    except (ValueError, RecursionError):
        return path.name == "cameras.json"
    first = document[0] if isinstance(document, list) and document else None
    return isinstance(first, dict) and all(k in first for k in ("img_name", "rotation", "position", "fx"))


def _camera(entry: Any, index: int, source: Source) -> Camera:
    where = f"[{index}]"
    require_keys(entry, _KEYS, source, where, "expected a JSON object")
    width = strict.pixels(source, entry["width"], f"{where}: key 'width'")
    height = strict.pixels(source, entry["height"], f"{where}: key 'height'")
    fx = strict.number(source, entry["fx"], f"{where}: key 'fx'")
    fy = strict.number(source, entry["fy"], f"{where}: key 'fy'")
    position = np.array(strict.numbers(source, entry["position"], f"{where}: key 'position'", 3))
    rows = entry["rotation"]
    if not isinstance(rows, list) or len(rows) != 3:
        source.fail(f"{where}: key 'rotation'", "expected a 3 x 3 matrix (a list of 3 rows)")
    camera_to_world = np.array(
        [strict.numbers(source, r, f"{where}: key 'rotation'[{i}]", 3) for i, r in enumerate(rows)]
    )
    R = camera_to_world.T
    t = -R @ position
    cx, cy = centre(width, height)
    intrinsics = source.guard(where, lambda: Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=width, height=height))
    name = entry["img_name"]
    if not isinstance(name, str):
        source.fail(f"{where}: key 'img_name'", f"expected a string, got {name!r}")
    return source.guard(f"{where}: key 'rotation'", lambda: Camera(intrinsics, None, R, t, name, NAME))


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """One posed record per entry, named by ``img_name``, in file order."""
    document = check_document(load_json(text, source), list, "a JSON list of cameras", source)
    if not document:
        source.fail(None, "holds no cameras")
    return [_camera(entry, index, source) for index, entry in enumerate(document)]


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """A cameras.json as ``camera_to_JSON`` writes it (ids 0, 1, ... in record order)."""
    source = Source(path if path is not None else "the output")
    entries = []
    for index, camera in enumerate(cameras):
        check_pinhole(camera, index, source, _TARGET)
        assert camera.rotation is not None
        assert camera.translation is not None
        K = camera.intrinsics
        entries.append(
            {
                "id": index,
                "img_name": camera.name if camera.name is not None else f"{index:05d}",
                "width": int(K.width),
                "height": int(K.height),
                "position": (-camera.rotation.T @ camera.translation).tolist(),
                "rotation": camera.rotation.T.tolist(),
                "fy": float(K.fy),
                "fx": float(K.fx),
            }
        )
    return json.dumps(entries, allow_nan=False) + "\n"
