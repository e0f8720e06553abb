"""Camera poses: OpenCV extrinsics ⇄ view matrices of every clip space and camera poses.

Rotation conversions (rvec, quaternions) are in :mod:`camcal.rotations`.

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

from ._backend import Array, coerce, device_of
from ._checks import check_choice, check_finite, check_rotation, check_shape, first_index, indexed
from .conventions import ClipSpace, clip_space
from .errors import CamcalError

__all__ = [
    "POSE_CONVENTIONS",
    "broadcast_extrinsics",
    "extrinsics_from_pose",
    "extrinsics_from_view",
    "eye_from_opencv",
    "pose_from_extrinsics",
    "view_from_extrinsics",
]

POSE_CONVENTIONS: tuple[str, ...] = ("opengl", "opencv")


def broadcast_extrinsics(R: Array, t: Array) -> tuple[Any, Array, Array]:
    """``(xp, R, t)`` checked (shapes, a rotation, finite t) and broadcast to one batch shape."""
    xp, (R, t) = coerce([R, t], ["R", "t"])
    check_shape(R, (3, 3), "R")
    check_shape(t, (3,), "t")
    check_rotation(xp, R)
    check_finite(xp, t, "t")
    try:
        batch = np.broadcast_shapes(tuple(R.shape[:-2]), tuple(t.shape[:-1]))
    except ValueError:
        raise CamcalError(
            f"R and t must have broadcastable batch shapes; got R of shape "
            f"{tuple(R.shape)} and t of shape {tuple(t.shape)}"
        ) from None
    return xp, xp.broadcast_to(R, (*batch, 3, 3)), xp.broadcast_to(t, (*batch, 3))


def _homogeneous(xp: Any, A: Array, b: Array) -> Array:
    """[[A, b], [0, 0, 0, 1]] of shape (*, 4, 4)."""
    top = xp.concat([A, b[..., None]], axis=-1)
    bottom = xp.zeros((*A.shape[:-2], 1, 4), dtype=A.dtype, device=device_of(A))
    bottom[..., 0, 3] = 1
    return xp.concat([top, bottom], axis=-2)


def _gl_flip(xp: Any, like: Array) -> Array:
    """diag(1, -1, -1, 1): OpenCV camera axes ⇄ OpenGL camera axes (its own inverse)."""
    return xp.asarray([1.0, -1.0, -1.0, 1.0], dtype=like.dtype, device=device_of(like))


def _eye_flip(xp: Any, like: Array, api: str | ClipSpace) -> Array:
    """diag(*eye_from_opencv(api), 1) as a vector (its own inverse)."""
    return xp.asarray([*eye_from_opencv(api=api), 1.0], dtype=like.dtype, device=device_of(like))


def _split_homogeneous(T: Array, name: str) -> tuple[Any, Array, Array]:
    xp, (T,) = coerce([T], [name])
    check_shape(T, (4, 4), name)
    last = T[..., 3, :]
    expected = xp.asarray([0.0, 0.0, 0.0, 1.0], dtype=T.dtype, device=device_of(T))
    bad = ~xp.all(last == expected, axis=-1)
    if bool(xp.any(bad)):
        index = first_index(xp, bad)
        row = [float(v) for v in last[index]]
        raise CamcalError(f"{indexed(name, index)} must have the last row [0, 0, 0, 1]; got {row}")
    return xp, T[..., :3, :3], T[..., :3, 3]


def eye_from_opencv(*, api: str | ClipSpace = "opengl") -> tuple[float, float, float]:
    """The axis signs that turn an OpenCV camera point into ``api``'s eye frame.

    (1, -1, h) with h = ``ClipSpace.forward_sign``: (1, -1, -1) for a right-handed eye space
    (OpenGL: x right, y up, looking down -z), (1, -1, 1) for a left-handed one (looking down
    +z); docs/conventions.md, "Camera frames".

    >>> eye_from_opencv(api="direct3d")
    (1.0, -1.0, 1.0)
    """
    return (1.0, -1.0, clip_space(api).forward_sign)


def view_from_extrinsics(R: Array, t: Array, *, api: str | ClipSpace = "opengl") -> Array:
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


def extrinsics_from_view(V: Array, *, api: str | ClipSpace = "opengl") -> tuple[Array, Array]:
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
    check_rotation(xp, R, "rotation part of V")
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
    check_rotation(xp, A, "rotation part of T")
    R = xp.matrix_transpose(A)
    return R, -(R @ centre[..., None])[..., 0]
