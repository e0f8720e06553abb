"""Camera projections: the 3x4 matrices P = K [R | t] ⇄ intrinsics and extrinsics.

Glossary (docs/conventions.md): K is the *camera matrix* (OpenCV's name; camcal's
:class:`~camcal.Intrinsics`), P = K [R | t] the *camera projection* (OpenCV's "projection
matrix"), and the 4x4 matrices of :func:`camcal.projection_from_intrinsics` the *render
projection*. The camera projection of KITTI's calib files, of ``cv2.stereoRectify`` and of
ROS's ``projection_matrix`` maps a homogeneous world point to homogeneous pixel coordinates:
``[u w, v w, w] = P [X, 1]``. P is homogeneous: P and s P (s != 0) are the same camera.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._backend import Array, as_python, coerce
from ._checks import check_intrinsics, check_rule, check_shape, first_index, indexed
from .errors import CamcalError
from .intrinsics import Intrinsics
from .poses import broadcast_extrinsics

__all__ = ["camera_projection_from_intrinsics", "intrinsics_from_camera_projection"]

# The left 3x3 block of P counts as singular below this ratio of its singular values.
_RANK_TOLERANCE = 1e-12


def _reversed(xp: Any, M: Array) -> Array:
    """J M J for the reversal permutation J: rows and columns in reverse order."""
    return xp.flip(xp.flip(M, axis=-2), axis=-1)


def _rq(xp: Any, M: Array) -> tuple[Array, Array]:
    """M = U Q with U upper triangular and Q orthogonal, for a stack of 3x3 matrices.

    With the reversal permutation J (J = J^T = J^-1): if (J M)^T = q r is a QR decomposition,
    then M = J r^T q^T = (J r^T J)(J q^T), and J r^T J is upper triangular.
    """
    q, r = xp.linalg.qr(xp.matrix_transpose(xp.flip(M, axis=-2)))
    return _reversed(xp, xp.matrix_transpose(r)), xp.flip(xp.matrix_transpose(q), axis=-2)


def intrinsics_from_camera_projection(P: Any, width: Any, height: Any) -> tuple[Intrinsics, Array, Array]:
    """Decompose camera projections P = s K [R | t] (RQ decomposition) into K, R and t.

    The decomposition is unique with fx > 0, fy > 0, K[2, 2] = 1 and det R = +1; the scale
    s (including its sign) is whatever P carries. The pixel convention of K is P's own.

    Args:
        P: camera projections, shape ``(*, 3, 4)``, numpy or torch; the left 3x3 block must
            be invertible (a finite pinhole camera), else :class:`CamcalError`.
        width: image width in pixels (P does not contain it).
        height: image height in pixels.

    Returns:
        ``(K, R, t)``: :class:`Intrinsics` (skew kept), world-to-camera rotations of shape
        ``(*, 3, 3)`` and translations of shape ``(*, 3)`` (OpenCV extrinsics), in P's
        array library and floating dtype (float64 for lists and integer arrays).

    >>> import numpy as np
    >>> P = np.array([[721.5377, 0.0, 609.5593, 44.85728],
    ...               [0.0, 721.5377, 172.854, 0.2163791],
    ...               [0.0, 0.0, 1.0, 0.002745884]])
    >>> K, R, t = intrinsics_from_camera_projection(P, 1242, 375)
    >>> round(K.fx, 4), round(K.cx, 4), t.round(4)
    (721.5377, 609.5593, array([ 0.0598, -0.0004,  0.0027]))
    """
    xp, (P,) = coerce([P], ["P"])
    check_shape(P, (3, 4), "P")
    check_rule(xp, xp.isfinite(P), P, "P", "be finite")
    # P and c P are the same camera: a power of two c near 1/max|M| (M the left 3x3 block) is
    # exact and keeps a P of 1e-300 or 1e300 entries inside float64's range through the
    # factorisation
    largest = xp.max(xp.abs(P[..., :3]), axis=(-2, -1))
    exponent = xp.where(largest > 0, xp.round(xp.log2(xp.where(largest > 0, largest, 1.0))), 0.0)
    with np.errstate(over="ignore"):
        P = P * (2.0 ** (-exponent))[..., None, None]
    check_rule(xp, xp.isfinite(P), P, "P", "have a translation column within float64's range of its 3x3 block")
    M = P[..., :3]
    singular = xp.linalg.svdvals(M)
    degenerate = ~(singular[..., 2] > _RANK_TOLERANCE * singular[..., 0])
    if bool(xp.any(degenerate)):
        index = first_index(xp, degenerate)
        values = [float(v) for v in singular[index]]
        raise CamcalError(
            f"{indexed('P', index)} is degenerate: its left 3x3 block has rank < 3 (singular values "
            f"{values}), so it is not a finite pinhole camera"
        )
    # P and -P are the same camera; pick the sign that makes det(M) > 0 so det R = +1.
    P = P * xp.sign(xp.linalg.det(M))[..., None, None]
    U, Q = _rq(xp, P[..., :3])
    signs = xp.sign(xp.stack([U[..., i, i] for i in range(3)], axis=-1))  # all non-zero: M is invertible
    U = U * signs[..., None, :]
    R = Q * signs[..., :, None]
    t = xp.linalg.solve(U, P[..., 3:])[..., 0]
    U = U / U[..., 2:, 2:]
    K = Intrinsics(
        fx=as_python(U[..., 0, 0]),
        fy=as_python(U[..., 1, 1]),
        cx=as_python(U[..., 0, 2]),
        cy=as_python(U[..., 1, 2]),
        width=width,
        height=height,
        skew=as_python(U[..., 0, 1]),
    )
    return K, R + 0.0, t + 0.0  # + 0.0: no -0.0 entries


def camera_projection_from_intrinsics(K: Intrinsics, R: Array, t: Array) -> Array:
    """The camera projections P = K [R | t], shape ``(*, 3, 4)``.

    Args:
        K: intrinsics (batch shape broadcasts with R's and t's).
        R: world-to-camera rotations (OpenCV), shape ``(*, 3, 3)``.
        t: world-to-camera translations (OpenCV), shape ``(*, 3)``.

    Returns:
        P in K's pixel convention, numpy or torch following the inputs.

    >>> import numpy as np
    >>> K = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
    >>> camera_projection_from_intrinsics(K, np.eye(3), np.zeros(3))[0]
    array([500. ,   0. , 319.5,   0. ])
    """
    check_intrinsics(K)
    _, R, t = broadcast_extrinsics(R, t)
    xp, (Km, R, t) = coerce([K.matrix(), R, t], ["K", "R", "t"])
    return Km @ xp.concat([R, t[..., None]], axis=-1)
