"""Posed cameras: world points → clip space in one matrix, M = P · V.

V = diag(e, 1) · [[R, t], [0, 1]] maps world points to the eye frame of the clip space
(e = (1, -1, -1) right-handed, (1, -1, 1) left-handed: :func:`camcal.poses.eye_from_opencv`)
and P is :func:`camcal.projection_from_intrinsics`. For every world point X in front of the
camera, the viewport transform of M · [X, 1] is the pixel ``cv2.projectPoints(X, rvec, tvec,
K, None)`` gives (docs/conventions.md, "The mapping").
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._backend import Array, dask_blocks, in_blocks, is_dask
from ._checks import ROTATION_TOLERANCE, check_broadcast, check_finite, check_near_far, check_rotation, check_shape
from ._kernels import BlockCamera, flat, plane_terms, shared_plane_terms, view_projection_into
from ._perspective import PACK_4X4, depth_row, perspective_entries
from .conventions import ClipSpace, clip_space
from .intrinsics import Intrinsics, pixel_centre_offset
from .poses import eye_from_opencv
from .projection import CAMERA_NAMES, camera_arrays, camera_terms, scalar_perspective

__all__ = ["view_projection_from_camera"]

_FLOAT64 = np.dtype(np.float64)
_isfinite = math.isfinite


def view_projection_from_camera(
    K: Intrinsics,
    R: Array,
    t: Array,
    near: Any,
    far: Any,
    *,
    pixel_convention: str = "opencv",
    api: str | ClipSpace = "opengl",
) -> Array:
    """The model-view-projection matrix P · V of posed cameras, shape ``(*batch, 4, 4)``.

    ``R`` ``(*, 3, 3)`` and ``t`` ``(*, 3)`` are OpenCV extrinsics (world → camera, as
    ``cv2.solvePnP`` and ``cv2.Rodrigues`` give them); they broadcast with the fields of
    ``K`` and with near, far. V's last row is [0, 0, 0, 1], so M = P[:, :3] · V[:3] plus
    P's last column added to M's. With dask arrays among the inputs the result is a lazy dask
    array, converted chunk by chunk (:func:`camcal._backend.dask_blocks`).
    For ``api="opengl"`` the near and far clip planes correspond to NDC z of -1 and +1
    respectively (OpenGL clip volume definition).

    >>> import numpy as np
    >>> K = Intrinsics(100.0, 100.0, 49.5, 49.5, 100, 100)
    >>> M = view_projection_from_camera(K, np.eye(3), np.array([0.0, 0.0, 2.0]), 1.0, 3.0)
    >>> clip = M @ np.array([0.0, 0.0, 0.0, 1.0])     # the world origin, 2 in front of the camera
    >>> (clip[:3] / clip[3]).round(12)
    array([0. , 0. , 0.5])
    """
    entries = scalar_perspective(K, near, far, pixel_convention, api)
    if entries is not None:
        result = _scalar_view_projection(entries, R, t)
        if result is not None:
            return result
    space = clip_space(api)
    values = [K.fx, K.fy, K.cx, K.cy, K.width, K.height, K.skew, near, far, R, t] if type(K) is Intrinsics else []
    if any(map(is_dask, values)):

        def chunk(*given: Array) -> Array:
            fx, fy, cx, cy, w, h, s, n, f, R, t = given
            return view_projection_from_camera(
                Intrinsics(fx, fy, cx, cy, w, h, s), R, t, n, f, pixel_convention=pixel_convention, api=space
            )

        return dask_blocks(chunk, values, (4, 4), tails=[0] * 9 + [2, 1])
    xp, arrays = camera_arrays(K, near, far, pixel_convention, ("R", R), ("t", t), deferred=True)
    check_shape(arrays[-2], (3, 3), "R")
    check_shape(arrays[-1], (3,), "t")
    check_broadcast(arrays, [*CAMERA_NAMES, "R", "t"], [0] * 9 + [2, 1])
    if xp is np:  # deferred: cx, cy as given, integer fields unconverted
        arrays[-2:] = [np.asarray(a, dtype=np.result_type(a, 0.0)) for a in arrays[-2:]]
        return _view_projection_numpy(space, arrays, 0.5 - pixel_centre_offset(pixel_convention))
    eye_rows = xp.asarray(eye_from_opencv(api=space), dtype=arrays[0].dtype, device=arrays[0].device)[:, None]
    sign, y = space.forward_sign, space.y_sign

    def block(*values: Array, out: Array | None = None) -> Array:
        *camera, R, t = values
        check_rotation(xp, R)
        check_finite(xp, t, "t")
        fx, fy, px, py, w, h, s, n, f = camera
        check_near_far(xp, n, f)
        a, b = depth_row(xp, n, f, space)
        p = tuple(
            v if isinstance(v, float) else v[..., None]
            for v in perspective_entries(*camera_terms(fx, fy, px, py, w, h, s), a, b, sign, y)
        )
        pose = np.broadcast_shapes(tuple(R.shape[:-2]), tuple(t.shape[:-1]))
        R, t = xp.broadcast_to(R, (*pose, 3, 3)), xp.broadcast_to(t, (*pose, 3))
        view = xp.concat([R, t[..., None]], axis=-1) * eye_rows  # the top 3 rows of V
        rows = view_projection_rows(p, view[..., 0, :], view[..., 1, :], view[..., 2, :])
        if out is None:
            M = xp.stack(xp.broadcast_arrays(*rows), axis=-2)
        else:  # a block of a large numpy batch: straight into the output
            M = out
            for i, row in enumerate(rows):
                M[..., i, :] = row
        M[..., 2, 3] += p[6][..., 0]  # type: ignore[index]
        return M

    return in_blocks(block, arrays, tails=[0] * 9 + [2, 1], output_tail=(4, 4))


def _view_projection_numpy(space: ClipSpace, arrays: list[Array], offset: float) -> Array:
    """:func:`view_projection_from_camera` of numpy :func:`camcal.projection.camera_arrays`
    (deferred: ``offset`` is 1/2 - o): in cache-sized blocks written into the output
    (:func:`camcal._kernels.view_projection_into`), with planes shared by the whole batch
    checked and turned into the depth row once."""
    shared, dtype = shared_plane_terms(arrays, space)

    def block(*values: Any, out: np.ndarray | None = None) -> Array:
        *camera, n, f, R, t = values
        batch = np.broadcast_shapes(*(v.shape for v in (*camera, n, f)), R.shape[:-2], t.shape[:-1])
        count = math.prod(batch)
        depth = shared if shared is not None else plane_terms(n, f, space)
        if count == 0:
            return np.zeros((*batch, 4, 4), dtype=dtype)
        if not (t.max() < math.inf and t.min() > -math.inf):  # two reductions (NaN fails); the check names the entry
            check_finite(np, t, "t")
        camera[2], camera[3] = camera[2] + offset, camera[3] + offset
        given = BlockCamera(*(flat(v, batch) for v in (*camera, *depth)))
        given_R = R
        R, t = flat(R, batch, (3, 3)), flat(t, batch, (3,))
        target = np.empty((count, 4, 4), dtype=dtype) if out is None else out
        view_projection_into(target, given, R, t, space, lambda: check_rotation(np, given_R))
        return target.reshape(*batch, 4, 4)

    # a kernel of some fifty operations: blocks of 12,288 cameras cut their per-block cost;
    # its rotation test may overflow on a matrix that is no rotation (then refused by name)
    with np.errstate(all="ignore"):
        return in_blocks(block, arrays, tails=[0] * 9 + [2, 1], output_tail=(4, 4), block_bytes=PV_BLOCK_BYTES)


PV_BLOCK_BYTES = 3 << 20


def view_projection_rows(p: tuple[Any, ...], v0: Any, v1: Any, v2: Any) -> tuple[Any, Any, Any, Any]:
    """The rows of P · V from P's entries ``p`` (:func:`perspective_entries`) and V's rows
    ``v0, v1, v2`` (arrays of rows, or one column's Python floats), less P[2, 3]'s term, which
    the caller adds to entry [2, 3]: the one formula of the array and scalar paths."""
    p00, p01, p02, p11, p12, p22, _, p32 = p
    return p00 * v0 + p01 * v1 + p02 * v2, p11 * v1 + p12 * v2, p22 * v2, p32 * v2


def _scalar_view_projection(entries: tuple[float, ...], R: object, t: object) -> Array | None:
    """P · V of one camera's :func:`scalar_perspective` entries and one float64 numpy ``R``
    (3, 3), ``t`` (3,), bit for bit the array path's (the same :func:`view_projection_rows`
    per column of V); ``None`` when the inputs are anything else or ``R`` is not plainly a
    rotation (the array path then decides and names the error)."""
    if (
        type(R) is not np.ndarray
        or type(t) is not np.ndarray
        or R.dtype is not _FLOAT64
        or t.dtype is not _FLOAT64
        or R.shape != (3, 3)
        or t.shape != (3,)
    ):
        return None
    (a, b, c), (d, f, g), (p, q, r) = R.tolist()
    tx, ty, tz = t.tolist()
    if not _isfinite(a + b + c + d + f + g + p + q + r + tx + ty + tz):  # a finite sum: finite entries
        return None
    # check_rotation's test in its operations: every |R Rᵀ - I| entry within the tolerance
    # (a NaN from an overflow fails it) and a positive determinant
    tol = ROTATION_TOLERANCE
    if not (
        -tol <= a * a + b * b + c * c - 1.0 <= tol
        and -tol <= d * d + f * f + g * g - 1.0 <= tol
        and -tol <= p * p + q * q + r * r - 1.0 <= tol
        and -tol <= a * d + b * f + c * g - 0.0 <= tol
        and -tol <= a * p + b * q + c * r - 0.0 <= tol
        and -tol <= d * p + f * q + g * r - 0.0 <= tol
        and a * (f * r - g * q) - b * (d * r - g * p) + c * (d * q - f * p) > 0
    ):
        return None
    h = entries[7]  # V's rows: diag(1, -1, h) [R | t], as the array path's eye_rows product
    c0 = view_projection_rows(entries, a, -1.0 * d, h * p)
    c1 = view_projection_rows(entries, b, -1.0 * f, h * q)
    c2 = view_projection_rows(entries, c, -1.0 * g, h * r)
    c3 = view_projection_rows(entries, tx, -1.0 * ty, h * tz)
    out = np.empty((4, 4))
    PACK_4X4(out, 0, c0[0], c1[0], c2[0], c3[0], c0[1], c1[1], c2[1], c3[1],
             c0[2], c1[2], c2[2], c3[2] + entries[6], c0[3], c1[3], c2[3], c3[3])  # fmt: skip
    return out
