"""Rotations and camera poses: OpenCV extrinsics ⇄ OpenGL view matrices and camera poses.

Camera frames (docs/conventions.md, "Camera frames"):

- OpenCV / COLMAP / ROS optical frame: [+x, +y, +z] == [right, down, forward].
- OpenGL / Blender / NeRF camera: [+x, +y, +z] == [right, up, backward]; the camera looks
  down -z. It is the OpenCV frame with y and z negated.

Extrinsics ``(R, t)`` are OpenCV's: they map a world point to the OpenCV camera frame,
``x_cam = R @ x_world + t`` (what ``cv2.solvePnP`` and COLMAP's images.txt give). A *pose* is
the inverse map, camera-to-world, with the camera axes of the convention named.

Every function is batched over leading dimensions (``(*, 3, 3)``) and runs on numpy arrays
and torch tensors alike (dtype policy: :mod:`camcal._backend`); torch stays differentiable.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._backend import Array, coerce, first_index
from ._checks import check_choice
from .conventions import ClipSpace, clip_space
from .errors import CamcalError

__all__ = [
    "POSE_CONVENTIONS",
    "ROTATION_TOLERANCE",
    "broadcast_extrinsics",
    "check_rotation",
    "check_shape",
    "eye_from_opencv",
    "extrinsics_from_pose",
    "extrinsics_from_view",
    "pose_from_extrinsics",
    "quaternion_from_rotation",
    "rotation_from_quaternion",
    "rotation_from_rvec",
    "rvec_from_rotation",
    "view_from_extrinsics",
]

POSE_CONVENTIONS: tuple[str, ...] = ("opengl", "opencv")

ROTATION_TOLERANCE = 1e-5
"""How far from orthonormal a rotation matrix may be: max |RRᵀ - I| over its entries.

Loose enough for matrices stored with 7 significant digits (KITTI, ROS files), tight
enough to reject anything that is not meant to be a rotation."""

# Below this squared angle (or squared sine) the Taylor series is exact to double precision.
_SMALL_ANGLE_SQUARED = 1e-8


def check_shape(array: Array, tail: tuple[int, ...], name: str) -> None:
    """Raise :class:`CamcalError` unless ``array`` has shape ``(*, *tail)``, quoting the shape received."""
    if array.ndim < len(tail) or tuple(array.shape[array.ndim - len(tail):]) != tail:
        wanted = ", ".join(("*", *map(str, tail)))
        raise CamcalError(f"{name} must have shape ({wanted}); got shape {tuple(array.shape)}")


def _indexed(name: str, index: tuple[int, ...]) -> str:
    return f"{name}[{', '.join(map(str, index))}]" if index else name


def check_rotation(R: Array, name: str = "R") -> None:
    """Raise :class:`CamcalError` unless every ``R`` of shape ``(*, 3, 3)`` is a rotation.

    A rotation is orthonormal (max |RRᵀ - I| <= :data:`ROTATION_TOLERANCE`, or 100 machine
    epsilons of a low-precision dtype) with determinant +1 (not a reflection). The message
    names the first failing batch element.

    >>> check_rotation(np.diag([1.0, 1.0, -1.0]))
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: R is not a rotation: its determinant is -1 (a reflection); a rotation has determinant +1
    """
    xp, (R,) = coerce([R], [name])
    check_shape(R, (3, 3), name)
    # whole-batch tests first (one reduction each); per-matrix values only to name a failure
    if not bool(xp.all(xp.isfinite(R))):
        finite = xp.all(xp.isfinite(xp.reshape(R, (*R.shape[:-2], 9))), axis=-1)
        raise CamcalError(f"{_indexed(name, first_index(xp, ~finite))} must be finite")
    # R Rᵀ - I entry by entry (rows r_i · r_j - δ_ij): elementwise, no batched 3x3 product
    e = [[R[..., i, k] for k in range(3)] for i in range(3)]
    tolerance = max(ROTATION_TOLERANCE, 100 * float(xp.finfo(R.dtype).eps))
    error = xp.zeros_like(e[0][0])
    for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)):
        entry = xp.abs(e[i][0] * e[j][0] + e[i][1] * e[j][1] + e[i][2] * e[j][2] - (1.0 if i == j else 0.0))
        error = xp.maximum(error, entry)
    if not bool(xp.all(error <= tolerance)):
        index = first_index(xp, ~(error <= tolerance))
        raise CamcalError(f"{_indexed(name, index)} is not a rotation: max |RRᵀ - I| = "
                          f"{float(error[index]):.3g} exceeds the tolerance {tolerance:g}")
    # det R = r0 · (r1 × r2) for the rows r0, r1, r2
    (a, b, c), (d, f, g), (p, q, r) = e
    det = a * (f * r - g * q) - b * (d * r - g * p) + c * (d * q - f * p)
    bad = det <= 0
    if bool(xp.any(bad)):
        index = first_index(xp, bad)
        raise CamcalError(f"{_indexed(name, index)} is not a rotation: its determinant is "
                          f"{float(det[index]):.3g} (a reflection); a rotation has determinant +1")


def _skew(xp: Any, v: Array) -> Array:
    """The cross-product matrix [v]x of shape (*, 3, 3), so that [v]x @ w == v × w."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    zero = xp.zeros_like(x)
    rows = [xp.stack([zero, -z, y], axis=-1), xp.stack([z, zero, -x], axis=-1),
            xp.stack([-y, x, zero], axis=-1)]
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
        R: rotation matrices, shape ``(*, 3, 3)``, validated by :func:`check_rotation`.

    Returns:
        rotation vectors, shape ``(*, 3)``.

    >>> rvec_from_rotation(np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])).round(12)
    array([0.        , 0.        , 1.57079633])
    """
    q = quaternion_from_rotation(R)
    xp, (q,) = coerce([q], ["q"])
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

    >>> rotation_from_quaternion(np.array([np.sqrt(0.5), 0, 0, np.sqrt(0.5)])).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    xp, (q,) = coerce([quaternion], ["quaternion"])
    check_shape(q, (4,), "quaternion")
    norm2 = xp.sum(q * q, axis=-1)
    bad = ~(xp.isfinite(norm2) & (norm2 > 0))
    if bool(xp.any(bad)):
        raise CamcalError(f"{_indexed('quaternion', first_index(xp, bad))} must be finite and non-zero")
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
        R: rotation matrices, shape ``(*, 3, 3)``, validated by :func:`check_rotation`.
        scalar_first: (w, x, y, z) when True (COLMAP), (x, y, z, w) when False (scipy, ROS).

    Returns:
        quaternions, shape ``(*, 4)``.

    >>> quaternion_from_rotation(np.eye(3))
    array([1., 0., 0., 0.])
    """
    check_rotation(R)
    xp, (R,) = coerce([R], ["R"])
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


def broadcast_extrinsics(R: Array, t: Array) -> tuple[Any, Array, Array]:
    """``(xp, R, t)`` checked (shapes, a rotation, finite t) and broadcast to one batch shape."""
    xp, (R, t) = coerce([R, t], ["R", "t"])
    check_shape(R, (3, 3), "R")
    check_shape(t, (3,), "t")
    check_rotation(R)
    if not bool(xp.all(xp.isfinite(t))):
        bad = ~xp.all(xp.isfinite(t), axis=-1)
        raise CamcalError(f"{_indexed('t', first_index(xp, bad))} must be finite")
    try:
        batch = np.broadcast_shapes(tuple(R.shape[:-2]), tuple(t.shape[:-1]))
    except ValueError:
        raise CamcalError(f"R and t must have broadcastable batch shapes; got R of shape "
                          f"{tuple(R.shape)} and t of shape {tuple(t.shape)}") from None
    return xp, xp.broadcast_to(R, (*batch, 3, 3)), xp.broadcast_to(t, (*batch, 3))


def _homogeneous(xp: Any, A: Array, b: Array) -> Array:
    """[[A, b], [0, 0, 0, 1]] of shape (*, 4, 4)."""
    top = xp.concat([A, b[..., None]], axis=-1)
    bottom = xp.zeros((*A.shape[:-2], 1, 4), dtype=A.dtype, device=getattr(A, "device", None))
    bottom[..., 0, 3] = 1
    return xp.concat([top, bottom], axis=-2)


def _gl_flip(xp: Any, like: Array) -> Array:
    """diag(1, -1, -1, 1): OpenCV camera axes ⇄ OpenGL camera axes (its own inverse)."""
    return xp.asarray([1.0, -1.0, -1.0, 1.0], dtype=like.dtype, device=getattr(like, "device", None))


def _eye_flip(xp: Any, like: Array, api: str | ClipSpace) -> Array:
    """diag(*eye_from_opencv(api), 1) as a vector (its own inverse)."""
    return xp.asarray([*eye_from_opencv(api), 1.0], dtype=like.dtype, device=getattr(like, "device", None))


def _split_homogeneous(T: Array, name: str) -> tuple[Any, Array, Array]:
    xp, (T,) = coerce([T], [name])
    check_shape(T, (4, 4), name)
    last = T[..., 3, :]
    expected = xp.asarray([0.0, 0.0, 0.0, 1.0], dtype=T.dtype, device=getattr(T, "device", None))
    bad = ~xp.all(last == expected, axis=-1)
    if bool(xp.any(bad)):
        index = first_index(xp, bad)
        row = [float(v) for v in last[index]]
        raise CamcalError(f"{_indexed(name, index)} must have the last row [0, 0, 0, 1]; got {row}")
    return xp, T[..., :3, :3], T[..., :3, 3]


def eye_from_opencv(api: str | ClipSpace = "opengl") -> tuple[float, float, float]:
    """The axis signs that turn an OpenCV camera point into ``api``'s eye frame.

    (1, -1, -1) for a right-handed eye space (OpenGL: x right, y up, looking down -z),
    (1, -1, 1) for a left-handed one (looking down +z); docs/conventions.md, "Camera frames".

    >>> eye_from_opencv("direct3d")
    (1.0, -1.0, 1.0)
    """
    return (1.0, -1.0, -1.0 if clip_space(api).handedness == "right" else 1.0)


def view_from_extrinsics(R: Array, t: Array, api: str | ClipSpace = "opengl") -> Array:
    """View matrices (world → eye frame of ``api``) from OpenCV extrinsics.

    .. math:: V = \\operatorname{diag}(1, -1, \\mp 1, 1) \\begin{bmatrix} R & t \\\\ 0 & 1 \\end{bmatrix}

    For every world point X, ``V @ [X, 1]`` is the point in the eye frame: for OpenGL's
    right-handed [right, up, backward] the OpenCV camera point ``R X + t`` with y and z
    negated, so a point in front of the camera has negative eye z; for a left-handed eye
    space (the ``direct3d`` preset) only y is negated.

    Args:
        R: world-to-camera rotations (OpenCV), shape ``(*, 3, 3)``.
        t: world-to-camera translations (OpenCV), shape ``(*, 3)``.
        api: preset name or :class:`~camcal.conventions.ClipSpace` whose eye frame is wanted.

    Returns:
        view matrices, shape ``(*, 4, 4)`` (batch shapes of R and t broadcast).

    >>> view_from_extrinsics(np.eye(3), np.array([0.0, 0.0, 5.0])) @ np.array([0, 0, 0, 1.0])
    array([ 0.,  0., -5.,  1.])
    """
    xp, R, t = broadcast_extrinsics(R, t)
    return _homogeneous(xp, R, t) * _eye_flip(xp, R, api)[:, None] + 0.0  # + 0.0: no -0.0 entries


def extrinsics_from_view(V: Array, api: str | ClipSpace = "opengl") -> tuple[Array, Array]:
    """OpenCV extrinsics ``(R, t)`` of view matrices; inverse of :func:`view_from_extrinsics`.

    Args:
        V: view matrices (world → eye of ``api``), shape ``(*, 4, 4)``, last row
            [0, 0, 0, 1], rotation part a rotation.
        api: preset name or :class:`~camcal.conventions.ClipSpace` whose eye frame V maps to.

    Returns:
        ``R`` of shape ``(*, 3, 3)`` and ``t`` of shape ``(*, 3)``, world → OpenCV camera.

    >>> R, t = extrinsics_from_view(np.diag([1.0, -1.0, -1.0, 1.0]))
    >>> R + 0.0
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    xp, A, b = _split_homogeneous(V, "V")
    flip = _eye_flip(xp, A, api)[:3]
    R, t = A * flip[:, None], b * flip
    check_rotation(R, "rotation part of V")
    return R, t


def pose_from_extrinsics(R: Array, t: Array, *, convention: str = "opengl") -> Array:
    """Camera-to-world poses from OpenCV extrinsics, with the camera axes of ``convention``.

    .. math:: T_\\text{opencv} = \\begin{bmatrix} R^\\top & -R^\\top t \\\\ 0 & 1 \\end{bmatrix},
              \\qquad T_\\text{opengl} = T_\\text{opencv} \\operatorname{diag}(1, -1, -1, 1)

    ``"opengl"`` gives the ``transform_matrix`` of NeRF's transforms.json and Blender's
    ``matrix_world`` of a camera object (axes [right, up, backward]); ``"opencv"`` gives the
    camera-to-world matrix with axes [right, down, forward]. The translation column is the
    camera centre in world coordinates in both.

    Args:
        R: world-to-camera rotations (OpenCV), shape ``(*, 3, 3)``.
        t: world-to-camera translations (OpenCV), shape ``(*, 3)``.
        convention: ``"opengl"`` or ``"opencv"`` (case-insensitive).

    Returns:
        poses, shape ``(*, 4, 4)``.

    >>> pose_from_extrinsics(np.eye(3), np.array([0.0, 0.0, 5.0]))[:3, 3] + 0.0
    array([ 0.,  0., -5.])
    """
    convention = check_choice(convention, "convention", POSE_CONVENTIONS)
    xp, R, t = broadcast_extrinsics(R, t)
    Rt = xp.matrix_transpose(R)
    centre = -(Rt @ t[..., None])[..., 0]
    axes = Rt * _gl_flip(xp, Rt)[:3] if convention == "opengl" else Rt
    return _homogeneous(xp, axes, centre)


def extrinsics_from_pose(T: Array, *, convention: str = "opengl") -> tuple[Array, Array]:
    """OpenCV extrinsics ``(R, t)`` of camera-to-world poses; inverse of :func:`pose_from_extrinsics`.

    Args:
        T: camera-to-world poses with camera axes of ``convention``, shape ``(*, 4, 4)``,
            last row [0, 0, 0, 1], rotation part a rotation.
        convention: ``"opengl"`` (NeRF, Blender) or ``"opencv"`` (case-insensitive).

    Returns:
        ``R`` of shape ``(*, 3, 3)`` and ``t`` of shape ``(*, 3)``, world → OpenCV camera.

    >>> R, t = extrinsics_from_pose(np.diag([1.0, -1.0, -1.0, 1.0]))
    >>> t + 0.0  # (+ 0.0 turns -0.0 into 0.0)
    array([0., 0., 0.])
    """
    convention = check_choice(convention, "convention", POSE_CONVENTIONS)
    xp, A, centre = _split_homogeneous(T, "T")
    if convention == "opengl":
        A = A * _gl_flip(xp, A)[:3]
    check_rotation(A, "rotation part of T")
    R = xp.matrix_transpose(A)
    return R, -(R @ centre[..., None])[..., 0]
