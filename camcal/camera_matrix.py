"""3x4 camera (projection) matrices P = K [R | t] ⇄ intrinsics and extrinsics.

The P of KITTI's calib files, of ``cv2.stereoRectify`` and of ROS's ``projection_matrix``
maps a homogeneous world point to homogeneous pixel coordinates: ``[u w, v w, w] = P [X, 1]``.
P is homogeneous: P and s P (s != 0) are the same camera.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._backend import Array, coerce
from .errors import CamcalError
from .intrinsics import Intrinsics
from .poses import broadcast_extrinsics

__all__ = ["camera_matrix_from_intrinsics", "intrinsics_from_camera_matrix"]

# The left 3x3 block of P counts as singular below this ratio of its singular values.
_RANK_TOLERANCE = 1e-12


def _rq(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M = U Q with U upper triangular and Q orthogonal, for a stack of 3x3 matrices.

    With the reversal permutation J (J = J^T = J^-1): if (J M)^T = q r is a QR decomposition,
    then M = J r^T q^T = (J r^T J)(J q^T), and J r^T J is upper triangular.
    """
    J = np.eye(3)[::-1]
    q, r = np.linalg.qr(np.swapaxes(J @ M, -1, -2))
    return J @ np.swapaxes(r, -1, -2) @ J, J @ np.swapaxes(q, -1, -2)


def intrinsics_from_camera_matrix(P: Any, width: Any, height: Any) -> tuple[Intrinsics, np.ndarray, np.ndarray]:
    """Decompose camera matrices P = s K [R | t] (RQ decomposition) into K, R and t.

    The decomposition is unique with fx > 0, fy > 0, K[2, 2] = 1 and det R = +1; the scale
    s (including its sign) is whatever P carries. The pixel convention of K is P's own.

    Args:
        P: camera matrices, shape ``(*, 3, 4)``; the left 3x3 block must be invertible
            (a finite pinhole camera), else :class:`CamcalError`.
        width: image width in pixels (P does not contain it).
        height: image height in pixels.

    Returns:
        ``(K, R, t)``: :class:`Intrinsics` (skew kept), world-to-camera rotations of shape
        ``(*, 3, 3)`` and translations of shape ``(*, 3)`` (OpenCV extrinsics), numpy float64.

    >>> P = np.array([[721.5377, 0.0, 609.5593, 44.85728],
    ...               [0.0, 721.5377, 172.854, 0.2163791],
    ...               [0.0, 0.0, 1.0, 0.002745884]])
    >>> K, R, t = intrinsics_from_camera_matrix(P, 1242, 375)
    >>> round(K.fx, 4), round(K.cx, 4), t.round(4)
    (721.5377, 609.5593, array([ 0.0598, -0.0004,  0.0027]))
    """
    _, (P,) = coerce([P], ["P"])
    P = np.asarray(P, dtype=np.float64)
    if P.ndim < 2 or P.shape[-2:] != (3, 4):
        raise CamcalError(f"P must have shape (*, 3, 4); got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise CamcalError("P must be finite; it contains NaN or infinity")
    M = P[..., :3]
    singular = np.linalg.svd(M, compute_uv=False)
    degenerate = ~(singular[..., 2] > _RANK_TOLERANCE * singular[..., 0])
    if np.any(degenerate):
        index = tuple(int(i) for i in np.argwhere(degenerate)[0]) if degenerate.ndim else ()
        where = f"P[{', '.join(map(str, index))}]" if index else "P"
        raise CamcalError(f"{where} is degenerate: its left 3x3 block has rank < 3 (singular values "
                          f"{singular[index].tolist()}), so it is not a finite pinhole camera")
    # P and -P are the same camera; pick the sign that makes det(M) > 0 so det R = +1.
    P = P * np.sign(np.linalg.det(M))[..., None, None]
    U, Q = _rq(P[..., :3])
    signs = np.sign(np.diagonal(U, axis1=-2, axis2=-1))  # all non-zero: M is invertible
    U = U * signs[..., None, :]
    R = Q * signs[..., :, None]
    t = np.linalg.solve(U, P[..., 3:])[..., 0]
    U = U / U[..., 2:, 2:]
    K = Intrinsics(fx=_scalar(U[..., 0, 0]), fy=_scalar(U[..., 1, 1]), cx=_scalar(U[..., 0, 2]),
                   cy=_scalar(U[..., 1, 2]), width=width, height=height, skew=_scalar(U[..., 0, 1]))
    return K, R + 0.0, t + 0.0  # + 0.0: no -0.0 entries


def _scalar(value: np.ndarray) -> Any:
    return float(value) if value.ndim == 0 else value


def camera_matrix_from_intrinsics(K: Intrinsics, R: Array, t: Array) -> Array:
    """The camera matrices P = K [R | t], shape ``(*, 3, 4)``.

    Args:
        K: intrinsics (batch shape broadcasts with R's and t's).
        R: world-to-camera rotations (OpenCV), shape ``(*, 3, 3)``.
        t: world-to-camera translations (OpenCV), shape ``(*, 3)``.

    Returns:
        P in K's pixel convention, numpy or torch following the inputs.

    >>> K = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
    >>> camera_matrix_from_intrinsics(K, np.eye(3), np.zeros(3))[0]
    array([500. ,   0. , 319.5,   0. ])
    """
    _, R, t = broadcast_extrinsics(R, t)
    xp, (Km, R, t) = coerce([K.matrix(), R, t], ["K", "R", "t"])
    return Km @ xp.concat([R, t[..., None]], axis=-1)
