"""``camcal to-gl --format NAME`` for the renderer adapters (camcal.adapters), and the near/far
planes a calibration file may carry (LLFF's per-image bounds)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from camcal.errors import CamcalError
from camcal.intrinsics import Intrinsics

from . import output

if TYPE_CHECKING:  # camcal.formats loads every format's module: not on the to-gl path
    from camcal.formats import Camera


def planes(near: float | None, far: float | None, record: Camera | None) -> tuple[float, float]:
    """``--near`` / ``--far``, each taken from the file's bounds (``record.near``, ``record.far``,
    LLFF's poses_bounds.npy) when not given."""
    bounds = None if record is None or record.near is None else (record.near, record.far)
    return file_planes(near, far, bounds, from_file=record is not None)


def file_planes(near: Any, far: Any, bounds: tuple[Any, Any] | None, *, from_file: bool) -> tuple[Any, Any]:
    """``--near`` / ``--far`` (``near``, ``far``; None when not given), each replaced by the
    file's ``bounds`` (near, far: numbers or per-camera arrays) when not given; an error
    line naming the flags still missing."""
    if bounds is not None:
        near = bounds[0] if near is None else near
        far = bounds[1] if far is None else far
    missing = [flag for flag, value in (("--near", near), ("--far", far)) if value is None]
    if missing:
        raise CamcalError(
            f"the following arguments are required: {', '.join(missing)}"
            + (" (the camera file has no depth bounds to use)" if from_file else "")
        )
    return near, far


def _pose(pose: tuple[np.ndarray, np.ndarray] | None) -> dict[str, Any]:
    return {} if pose is None else {"rotation": pose[0], "translation": pose[1]}


def _rows(M: np.ndarray) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.asarray(M)]


def _threejs(K: Intrinsics, near: float, far: float, pose: Any) -> str:
    from camcal.adapters import threejs

    return threejs(K, near, far, **_pose(pose)).snippet()


def _graphdeco(K: Intrinsics, near: float, far: float, pose: Any) -> str:
    from camcal.adapters import centring_crop, graphdeco

    cam = graphdeco(K, near, far, **_pose(pose))
    doc: dict[str, Any] = {
        "FoVx": cam.FoVx,
        "FoVy": cam.FoVy,
        "image_width": cam.width,
        "image_height": cam.height,
        "znear": cam.znear,
        "zfar": cam.zfar,
        "world_view_transform": _rows(cam.world_view_transform),
        "projection_matrix": _rows(cam.projection_matrix),
        "full_proj_transform": _rows(cam.full_proj_transform),
        "camera_center": [float(v) for v in cam.camera_center],
        "layout": "graphdeco's: transposed (row vectors), COLMAP camera axes, NDC z in [0, 1]; "
        "projection_matrix keeps the principal point",
    }
    try:
        crop = centring_crop(K)
        doc["centring_crop"] = {"left": crop.left, "top": crop.top, "width": crop.width, "height": crop.height}
    except CamcalError as error:
        doc["centring_crop"] = None
        doc["centring_crop_problem"] = str(error)
    return output.dumps(doc)


def _gsplat(K: Intrinsics, near: float, far: float, pose: Any) -> str:
    from camcal.adapters import gsplat

    cam = gsplat(K, near, far, **_pose(pose))
    return output.dumps(
        {
            "viewmats": _rows(cam.viewmats),
            "Ks": _rows(cam.Ks),
            "width": cam.width,
            "height": cam.height,
            "near_plane": cam.near_plane,
            "far_plane": cam.far_plane,
            "pixel_convention": "corner (gsplat evaluates pixel i at i + 0.5)",
        }
    )


def _pytorch3d(K: Intrinsics, near: float, far: float, pose: Any) -> str:
    from camcal.adapters import pytorch3d

    cam = pytorch3d(K, **_pose(pose))
    return output.dumps(
        {
            "focal_length": list(cam.focal_length),
            "principal_point": list(cam.principal_point),
            "image_size": list(cam.image_size),
            "in_ndc": False,
            "R": _rows(cam.R),
            "T": [float(v) for v in cam.T],
            "focal_length_ndc": list(cam.focal_length_ndc),
            "principal_point_ndc": list(cam.principal_point_ndc),
        }
    )


def _unity(K: Intrinsics, near: float, far: float, pose: Any) -> str:
    from camcal.adapters import unity

    return unity(K, near, far, **_pose(pose)).snippet()


def _open3d(K: Intrinsics, near: float, far: float, pose: Any) -> str:
    from camcal.adapters import open3d

    return open3d(K, near, far, **_pose(pose)).snippet()


FORMATTERS: dict[str, Callable[[Intrinsics, float, float, Any], str]] = {
    "threejs": _threejs,
    "graphdeco": _graphdeco,
    "gsplat": _gsplat,
    "unity": _unity,
    "pytorch3d": _pytorch3d,
    "open3d": _open3d,
}
"""``to-gl --format NAME`` → the function that prints NAME's setup of the camera (camcal.adapters)."""


def render(name: str, args: Any, K: Intrinsics, pose: tuple[np.ndarray, np.ndarray] | None) -> str:
    """What ``to-gl --format NAME`` prints; refuses the clip-space and layout options, which
    the renderer's own conventions fix (docs/conventions.md, "Renderer adapters")."""
    fixed = [
        flag
        for flag, value, default in (
            ("--api", args.api, "opengl"),
            ("--depth-range", args.depth_range, None),
            ("--reversed-z", args.reversed_z, None),
            ("--ndc-y", args.ndc_y, None),
            ("--handedness", args.handedness, None),
            ("--layout", args.layout, "row_major"),
        )
        if value != default
    ]
    if fixed:
        verb = "does" if len(fixed) == 1 else "do"
        raise CamcalError(f"--format {name} prints {name}'s own conventions; {', '.join(fixed)} {verb} not apply")
    if args.pixel_convention != "opencv":  # the adapters take OpenCV intrinsics
        from camcal.intrinsics import convert_pixel_convention

        K = convert_pixel_convention(K, source=args.pixel_convention, target="opencv")
    return FORMATTERS[name](K, args.near, args.far, pose)
