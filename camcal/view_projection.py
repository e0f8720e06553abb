"""Posed cameras: world points → clip space in one matrix, M = P · V.

V = diag(e, 1) · [[R, t], [0, 1]] maps world points to the eye frame of the clip space
(e = (1, -1, -1) right-handed, (1, -1, 1) left-handed: :func:`camcal.poses.eye_from_opencv`)
and P is :func:`camcal.projection_from_intrinsics`. For every world point X in front of the
camera, the viewport transform of M · [X, 1] is the pixel ``cv2.projectPoints(X, rvec, tvec,
K, None)`` gives (docs/conventions.md, "The mapping").
"""

from __future__ import annotations

from typing import Any

from ._backend import Array, coerce, in_blocks
from .conventions import ClipSpace, clip_space
from .intrinsics import Intrinsics
from .poses import check_rotation, check_shape, eye_from_opencv
from .projection import projection_from_intrinsics

__all__ = ["view_projection_from_camera"]


def view_projection_from_camera(
    K: Intrinsics, R: Array, t: Array, near: Any, far: Any, pixel_convention: str = "opencv",
    api: str | ClipSpace = "opengl",
) -> Array:
    """The model-view-projection matrix P · V of posed cameras, shape ``(*batch, 4, 4)``.

    ``R`` ``(*, 3, 3)`` and ``t`` ``(*, 3)`` are OpenCV extrinsics (world → camera, as
    ``cv2.solvePnP`` and ``cv2.Rodrigues`` give them); they broadcast with the fields of
    ``K`` and with near, far. V's last row is [0, 0, 0, 1], so M = P[:, :3] · V[:3] plus
    P's last column added to M's.
    For ``api="opengl"`` the near and far clip planes correspond to NDC z of -1 and +1
    respectively (OpenGL clip volume definition).

    >>> import numpy as np
    >>> K = Intrinsics(100.0, 100.0, 49.5, 49.5, 100, 100)
    >>> M = view_projection_from_camera(K, np.eye(3), np.array([0.0, 0.0, 2.0]), 1.0, 3.0)
    >>> clip = M @ np.array([0.0, 0.0, 0.0, 1.0])     # the world origin, 2 in front of the camera
    >>> (clip[:3] / clip[3]).round(12)
    array([0. , 0. , 0.5])
    """
    space = clip_space(api)
    signs = eye_from_opencv(space)
    names = ["fx", "fy", "cx", "cy", "width", "height", "skew", "near", "far", "R", "t"]
    xp, arrays = coerce([K.fx, K.fy, K.cx, K.cy, K.width, K.height, K.skew, near, far, R, t], names)
    R, t = arrays[-2], arrays[-1]
    check_shape(R, (3, 3), "R")
    check_shape(t, (3,), "t")

    def block(fx: Array, fy: Array, cx: Array, cy: Array, w: Array, h: Array, s: Array, n: Array, f: Array,
              R: Array, t: Array) -> Array:
        check_rotation(R)
        P = projection_from_intrinsics(Intrinsics(fx, fy, cx, cy, w, h, s), n, f, pixel_convention, space)
        eye_rows = xp.asarray(signs, dtype=P.dtype, device=P.device)[:, None]
        view = xp.concat([R, t[..., None]], axis=-1) * eye_rows  # the top 3 rows of V
        M = P[..., :, :3] @ view
        M[..., :, 3] += P[..., :, 3]
        return M

    return in_blocks(block, arrays, tails=[0] * 9 + [2, 1])
