"""What every adapter takes: a camera (``Intrinsics`` or a ``formats.Camera`` record) and its pose."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._checks import check_instance, check_rotation, real_array
from ..errors import CamcalError
from ..formats import Camera, warn_distortion_ignored
from ..intrinsics import Intrinsics

__all__ = ["single_camera", "world_to_camera"]


def single_camera(
    camera: Intrinsics | Camera, rotation: Any, translation: Any, target: str
) -> tuple[Intrinsics, np.ndarray | None, np.ndarray | None]:
    """``(K, R, t)`` of one camera: the pose from ``rotation``/``translation`` (OpenCV world →
    camera, ``x_cam = R x_world + t``), else from the record, else ``(None, None)``. Warns
    :class:`~camcal.DistortionIgnoredWarning` for a distorted record (``target`` names what
    cannot express it)."""
    if isinstance(camera, Camera):
        warn_distortion_ignored(camera, target, stacklevel=3)
        K = camera.intrinsics
        if rotation is None and translation is None and camera.has_pose:
            rotation, translation = camera.rotation, camera.translation
    elif isinstance(camera, Intrinsics):
        K = camera
    else:
        check_instance(camera, (Intrinsics, Camera), "camera")
    if K.batch_shape != ():
        raise CamcalError(f"an adapter takes one camera; got intrinsics of batch shape {K.batch_shape}")
    if (rotation is None) != (translation is None):
        raise CamcalError("rotation and translation go together (or neither)")
    if rotation is None:
        return K, None, None
    R = real_array(rotation, "rotation", (3, 3), batched=False)
    t = real_array(translation, "translation", (3,), batched=False, finite=True)
    check_rotation(np, R, "rotation")
    return K, R, t


def world_to_camera(R: np.ndarray | None, t: np.ndarray | None) -> np.ndarray:
    """(4, 4) float64 world → camera matrix [[R, t], [0, 0, 0, 1]] (OpenCV axes) of the pose
    :func:`single_camera` returns; the identity without one (the world is the camera frame)."""
    V = np.eye(4)
    if R is not None and t is not None:
        V[:3, :3], V[:3, 3] = R, t
    return V
