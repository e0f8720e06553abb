"""Rotation conversions: rotation vectors (cv2.Rodrigues) and unit quaternions ⇄ matrices.

A rotation matrix R acts on column vectors, v' = R v. Every function is batched over leading
dimensions and runs on numpy arrays and torch tensors alike (dtype policy:
:mod:`camcal._backend`); torch stays differentiable, also at and around the identity.
"""

from __future__ import annotations

from typing import Any

from ._backend import Array, coerce
from ._checks import check_flag, check_rotation, check_rule, check_shape

__all__ = ["quaternion_from_rotation", "rotation_from_quaternion", "rotation_from_rvec", "rvec_from_rotation"]

# Below this squared angle (or squared sine) the Taylor series is exact to double precision.
_SMALL_ANGLE_SQUARED = 1e-8


def _skew(xp: Any, v: Array) -> Array:
    """The cross-product matrix [v]x of shape (*, 3, 3), so that [v]x @ w == v × w."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    zero = xp.zeros_like(x)
    rows = [xp.stack([zero, -z, y], axis=-1), xp.stack([z, zero, -x], axis=-1), xp.stack([-y, x, zero], axis=-1)]
    return xp.stack(rows, axis=-2)


def rotation_from_rvec(rvec: Array) -> Array:
    """Rotation matrices from rotation vectors (axis times angle in radians), as cv2.Rodrigues.

    .. math:: R = I + \\frac{\\sin\\theta}{\\theta}[r]_\\times
              + \\frac{1 - \\cos\\theta}{\\theta^2}[r]_\\times^2, \\qquad \\theta = \\lVert r\\rVert

    Near θ = 0 the coefficients come from their Taylor series, so the result and its
    gradient stay exact at and around the identity.

    Args:
        rvec: rotation vectors, shape ``(*, 3)``.

    Returns:
        rotation matrices, shape ``(*, 3, 3)``.

    >>> import numpy as np
    >>> rotation_from_rvec(np.array([0.0, 0.0, np.pi / 2])).round(12)
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    xp, (r,) = coerce([rvec], ["rvec"])
    check_shape(r, (3,), "rvec")
    theta2 = xp.sum(r * r, axis=-1)
    small = theta2 < _SMALL_ANGLE_SQUARED
    theta = xp.sqrt(xp.where(small, xp.ones_like(theta2), theta2))
    a = xp.where(small, 1 - theta2 / 6 + theta2 * theta2 / 120, xp.sin(theta) / theta)
    b = xp.where(small, 0.5 - theta2 / 24 + theta2 * theta2 / 720, (1 - xp.cos(theta)) / (theta * theta))
    k = _skew(xp, r)
    eye = xp.eye(3, dtype=r.dtype, device=getattr(r, "device", None))
    return eye + a[..., None, None] * k + b[..., None, None] * (k @ k)


def rvec_from_rotation(R: Array) -> Array:
    """Rotation vectors (axis times angle, angle in [0, π]) of rotation matrices.

    The inverse of :func:`rotation_from_rvec`: ``rotation_from_rvec(rvec_from_rotation(R))
    == R``. It goes through :func:`quaternion_from_rotation`, which is accurate for every
    angle; at exactly π both ±π·axis are valid and either may be returned.

    Args:
        R: rotation matrices, shape ``(*, 3, 3)``, validated by
            :func:`camcal._checks.check_rotation`.

    Returns:
        rotation vectors, shape ``(*, 3)``.

    >>> import numpy as np
    >>> rvec_from_rotation(np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])).round(12)
    array([0.        , 0.        , 1.57079633])
    """
    xp, (R,) = coerce([R], ["R"])
    q = quaternion_from_rotation(R)
    w, v = q[..., 0], q[..., 1:]
    s2 = xp.sum(v * v, axis=-1)
    small = s2 < _SMALL_ANGLE_SQUARED
    s = xp.sqrt(xp.where(small, xp.ones_like(s2), s2))
    w_safe = xp.where(small, w, xp.ones_like(w))  # w >= sqrt(1 - 1e-8) where small
    # angle / sin(angle / 2) with angle = 2 atan2(s, w); Taylor series of 2 atan(s/w)/s.
    factor = xp.where(small, 2 / w_safe * (1 - s2 / (3 * w_safe * w_safe)), 2 * xp.atan2(s, w) / s)
    return v * factor[..., None]


def rotation_from_quaternion(quaternion: Array, *, scalar_first: bool = True) -> Array:
    """Rotation matrices from unit quaternions (normalised here; q and -q give the same R).

    ``scalar_first=True`` reads (w, x, y, z), COLMAP's QW QX QY QZ order; ``False`` reads
    (x, y, z, w), scipy's and ROS's order. The rotation maps v to q v q*.

    Args:
        quaternion: shape ``(*, 4)``, non-zero and finite.

    Returns:
        rotation matrices, shape ``(*, 3, 3)``.

    >>> import numpy as np
    >>> R = rotation_from_quaternion(np.array([np.sqrt(0.5), 0, 0, np.sqrt(0.5)]))  # 90° about z
    >>> (R @ [1.0, 0.0, 0.0]).round(12) + 0.0
    array([0., 1., 0.])
    """
    scalar_first = check_flag(scalar_first, "scalar_first")
    xp, (q,) = coerce([quaternion], ["quaternion"])
    check_shape(q, (4,), "quaternion")
    norm2 = xp.sum(q * q, axis=-1)
    check_rule(
        xp,
        xp.isfinite(norm2) & (norm2 > 0),
        norm2,
        "quaternion",
        "be finite and non-zero (the value shown is its squared norm)",
    )
    q = q / xp.sqrt(norm2)[..., None]
    if scalar_first:
        w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    else:
        x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        xp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        xp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        xp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ]
    return xp.stack(rows, axis=-2)


def quaternion_from_rotation(R: Array, *, scalar_first: bool = True) -> Array:
    """Unit quaternions of rotation matrices, canonical with w >= 0.

    Shepperd's method: of the four formulas (one per quaternion component) it uses the one
    whose component is largest, so the result is accurate for every rotation. The inverse of
    :func:`rotation_from_quaternion`.

    Args:
        R: rotation matrices, shape ``(*, 3, 3)``, validated by
            :func:`camcal._checks.check_rotation`.
        scalar_first: (w, x, y, z) when True (COLMAP), (x, y, z, w) when False (scipy, ROS).

    Returns:
        quaternions, shape ``(*, 4)``.

    >>> import numpy as np
    >>> quaternion_from_rotation(np.eye(3))
    array([1., 0., 0., 0.])
    """
    scalar_first = check_flag(scalar_first, "scalar_first")
    xp, (R,) = coerce([R], ["R"])
    check_rotation(xp, R)
    r = [[R[..., i, j] for j in range(3)] for i in range(3)]
    trace = r[0][0] + r[1][1] + r[2][2]
    # Each candidate equals 4 q_k q for the component k it is named after.
    candidates = [
        xp.stack([1 + trace, r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]], axis=-1),
        xp.stack([r[2][1] - r[1][2], 1 + r[0][0] - r[1][1] - r[2][2], r[0][1] + r[1][0], r[0][2] + r[2][0]], axis=-1),
        xp.stack([r[0][2] - r[2][0], r[0][1] + r[1][0], 1 + r[1][1] - r[0][0] - r[2][2], r[1][2] + r[2][1]], axis=-1),
        xp.stack([r[1][0] - r[0][1], r[0][2] + r[2][0], r[1][2] + r[2][1], 1 + r[2][2] - r[0][0] - r[1][1]], axis=-1),
    ]
    largest = xp.argmax(xp.stack([trace, r[0][0], r[1][1], r[2][2]], axis=-1), axis=-1)[..., None]
    q = candidates[3]
    for k in (2, 1, 0):
        q = xp.where(largest == k, candidates[k], q)
    q = q / xp.sqrt(xp.sum(q * q, axis=-1))[..., None]  # |4 q_k q| >= 2: never zero
    q = xp.where(q[..., :1] < 0, -q, q)
    if scalar_first:
        return q
    return xp.concat([q[..., 1:], q[..., :1]], axis=-1)
