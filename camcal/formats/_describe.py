"""A plain summary of a :class:`Camera` (what ``camcal info`` prints)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._checks import check_instance
from ._record import Camera

__all__ = ["camera_centres", "describe"]


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a / np.max(np.abs(a)), b / np.max(np.abs(b))  # no overflow in the products below
    return math.degrees(math.atan2(math.hypot(*(float(c) for c in np.cross(a, b))), float(a @ b)))


def describe(camera: Camera) -> dict[str, Any]:
    """A JSON-ready summary of one camera: size, K, fields of view, distortion, pose.

    Fields of view are measured as the angle between the rays through opposite image edges
    (the outer edges of the border pixels, u = -0.5 and u = W - 0.5 in the OpenCV
    convention): horizontal along the row through the principal point, vertical along its
    column, diagonal between the top-left and bottom-right image corners. With the principal
    point off-centre this is the angle the image really spans, not 2 atan(W / 2 fx). They
    ignore lens distortion (the pinhole part only).

    ``distortion_state`` is :attr:`Camera.distortion_state`: ``"absent"`` (no distortion in
    the file), ``"zero"`` (a model with every coefficient zero) or ``"distorted"``.
    ``principal_point_offset`` is (cx, cy) minus the image centre ((W - 1) / 2, (H - 1) / 2),
    in pixels; ``camera_centre`` is the camera position in world coordinates (-Rᵀ t) when
    the record has a pose.

    >>> from camcal import Intrinsics
    >>> info = describe(Camera(Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)))
    >>> round(info["fov_horizontal_deg"], 4), info["principal_point_offset"]
    (65.2385, [0.0, 0.0])
    """
    check_instance(camera, Camera, "camera")
    K = camera.intrinsics
    width, height = int(K.width), int(K.height)
    fx, fy, cx, cy, skew = (float(v) for v in (K.fx, K.fy, K.cx, K.cy, K.skew))
    scale = max(fx, fy)
    sx, sy, ss = fx / scale, fy / scale, skew / scale

    def ray(u: float, v: float) -> np.ndarray:
        # K⁻¹ [u, v, 1] times fx fy / scale, with no 1/fx that could overflow
        return np.array([sy * (u - cx) - ss * (v - cy), sx * (v - cy), sx * sy * scale])

    left, right, top, bottom = -0.5, width - 0.5, -0.5, height - 0.5
    summary: dict[str, Any] = {
        "name": camera.name,
        "source_format": camera.source_format,
        "width": width,
        "height": height,
        "pixel_convention": "opencv",
        "fx": fx,
        "fy": fy,
        "cx": cx,
        "cy": cy,
        "skew": skew,
        "fov_horizontal_deg": _angle_deg(ray(left, cy), ray(right, cy)),
        "fov_vertical_deg": _angle_deg(ray(cx, top), ray(cx, bottom)),
        "fov_diagonal_deg": _angle_deg(ray(left, top), ray(right, bottom)),
        "principal_point_offset": [cx - (width - 1) / 2, cy - (height - 1) / 2],
        "distortion_state": camera.distortion_state,
        "distortion_model": None if camera.distortion is None else camera.distortion.model,
        "distortion_coefficients": None if camera.distortion is None else camera.distortion.named(),
        "has_pose": camera.has_pose,
    }
    if camera.rotation is not None and camera.translation is not None:
        summary["camera_centre"] = camera_centres(camera.rotation, camera.translation).tolist()
    return summary


def camera_centres(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Camera positions in world coordinates, C = -Rᵀ t, shape (..., 3) from R (..., 3, 3) and
    t (..., 3): the same element-wise sums for one camera and for a batch, so both give the
    same bits; never -0.

    >>> camera_centres(np.eye(3), np.array([1.0, -2.0, 0.0])).tolist()
    [-1.0, 2.0, 0.0]
    """
    return -(R[..., 0, :] * t[..., 0, None] + R[..., 1, :] * t[..., 1, None] + R[..., 2, :] * t[..., 2, None]) + 0.0
