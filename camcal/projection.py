"""Pinhole intrinsics ⇄ render projection matrices and glFrustum arguments.

The defining identity (docs/conventions.md, "The mapping"): for every point (x, y, z) of
the OpenCV camera frame with near < z < far, the window coordinates of P @ [x, -y, -z, 1]
(OpenGL eye space) are the pixel (u, v) of K @ [x, y, z]: NDC x = 2 (u + 1/2 - o)/W - 1 and
NDC y = 1 - 2 (v + 1/2 - o)/H, where o is the pixel convention's offset (0 for "opencv",
1/2 for "corner"). With p_x = c_x + 1/2 - o, the principal point measured from the image's
left edge (likewise p_y from its top edge)::

    m00 = 2 f_x / W    m01 = -2 s / W    m02 = (W - 2 p_x) / W
    m11 = 2 f_y / H    m12 = (2 p_y - H) / H

which is glFrustum with l = -n p_x / f_x, r = n (W - p_x) / f_x, b = -n (H - p_y) / f_y,
t = n p_y / f_y. For ``api="opengl"`` the near and far clip planes correspond to NDC z of
-1 and +1 respectively (OpenGL clip volume definition).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._backend import SCALAR_TYPES, Array, as_python, coerce, dask_blocks, in_blocks, is_dask
from ._checks import (
    check_broadcast,
    check_instance,
    check_intrinsics,
    check_near_far,
    check_rule,
    check_shape,
    check_whole,
)
from ._kernels import BlockCamera, flat, matrix_terms_into, plane_terms, projection_into, shared_plane_terms
from ._perspective import (
    PACK_4X4,
    PRESET_SIGNS,
    PerspectiveTerms,
    api_signs,
    perspective_matrix,
    perspective_terms,
    perspective_terms_scalar,
)
from .conventions import API_PRESETS, ClipSpace, clip_space
from .frustum import Frustum
from .intrinsics import Intrinsics, pixel_centre_offset

__all__ = [
    "frustum_from_intrinsics",
    "intrinsics_from_frustum",
    "intrinsics_from_projection",
    "projection_from_intrinsics",
]


CAMERA_NAMES = ("fx", "fy", "px", "py", "width", "height", "skew", "near", "far")


def camera_arrays(
    K: Intrinsics, near: Any, far: Any, pixel_convention: str, *extra: tuple[str, Any], deferred: bool = False
) -> tuple[Any, list[Array]]:
    """``xp, [fx, fy, px, py, width, height, skew, near, far, *extra]`` of camera ``K``, in one
    namespace and dtype, with the principal point measured from the image's edges
    (p = c + 1/2 - o); ``extra`` are further ``(name, value)`` arguments coerced alongside.
    ``deferred`` leaves numpy's work for a block kernel: ``cx``, ``cy`` as they are (the kernel
    adds 1/2 - o) and integer arrays unconverted."""
    check_intrinsics(K)
    offset = 0.5 - pixel_centre_offset(pixel_convention)
    names = [*CAMERA_NAMES, *(name for name, _ in extra)]
    values = [K.fx, K.fy, K.cx, K.cy, K.width, K.height, K.skew, near, far, *(v for _, v in extra)]
    xp, arrays = coerce(values, names, keep_integers=deferred)
    check_broadcast(arrays[: len(CAMERA_NAMES)], CAMERA_NAMES)
    if not (deferred and xp is np):
        arrays[2], arrays[3] = arrays[2] + offset, arrays[3] + offset
    return xp, arrays


def camera_terms(fx: Any, fy: Any, px: Any, py: Any, w: Any, h: Any, s: Any) -> tuple[Any, Any, Any, Any, Any]:
    """``(m00, m01, m02, m11, m12)`` of a camera (module docstring's rows), on arrays or
    Python floats (the one formula of both paths)."""
    return 2 * fx / w, (0.0 - 2 * s) / w, (w - 2 * px) / w, 2 * fy / h, (2 * py - h) / h


def camera_projection_block(
    xp: Any,
    space: ClipSpace,
    fx: Array,
    fy: Array,
    px: Array,
    py: Array,
    w: Array,
    h: Array,
    s: Array,
    n: Array,
    f: Array,
    *,
    out: Array | None = None,
) -> Array:
    """The render projection matrices of :func:`camera_arrays`' values (module docstring's
    rows), checking the planes; written into the zero-filled ``out`` when given."""
    check_near_far(xp, n, f)
    terms = PerspectiveTerms(*camera_terms(fx, fy, px, py, w, h, s), n, f)
    return perspective_matrix(xp, terms, space, out)


_INF = math.inf
_OFFSETS = {"opencv": 0.5, "corner": 0.0}  # 1/2 - pixel_centre_offset: p = c + this


def scalar_camera(
    K: object, near: object, far: object, pixel_convention: object, api: object
) -> tuple[Any, ...] | None:
    """``(fx, fy, px, py, w, h, s, near, far, signs)``, Python floats and :func:`signs` of
    ``api``, when ``K`` holds one camera of Python numbers, ``near`` and ``far`` are such
    numbers with 0 < near < far <= inf, ``pixel_convention`` a lower-case name and ``api`` a
    lower-case preset or a :class:`ClipSpace`; else ``None`` (the array path decides, and
    names any error). ``K`` was validated when it was built (:attr:`Intrinsics._scalars`)."""
    values = K._scalars if type(K) is Intrinsics else None
    offset = _OFFSETS.get(pixel_convention) if type(pixel_convention) is str else None
    space = PRESET_SIGNS.get(api) if type(api) is str else api_signs(api)
    if values is None or offset is None or space is None:
        return None
    if type(near) is float and type(far) is float:
        n, f = near, far
    elif type(near) in SCALAR_TYPES and type(far) in SCALAR_TYPES:
        try:
            n, f = float(near), float(far)  # type: ignore[arg-type]
        except OverflowError:  # an int past float64's range: the array path refuses it by name
            return None
    else:
        return None
    if not (0 < n < _INF and f > n):
        return None
    fx, fy, cx, cy, w, h, s = values
    return fx, fy, cx + offset, cy + offset, w, h, s, n, f, space


def scalar_perspective(
    K: object, near: object, far: object, pixel_convention: object, api: object
) -> tuple[float, ...] | None:
    """:func:`perspective_entries` of :func:`scalar_camera`'s camera in Python floats (the same
    rules decide; ``None`` where it gives ``None``): the array path's operations
    (:func:`camera_terms`, :func:`camcal._perspective.depth_row`, in the same order) written
    out in one call, as one camera's whole cost is such calls. tests/test_scalar_path.py
    asserts bit equality with the array path."""
    camera = scalar_camera(K, near, far, pixel_convention, api)
    if camera is None:
        return None
    fx, fy, px, py, w, h, s, n, f, (h_sign, y, z_near, z_far) = camera
    if f < _INF:
        a, b = (z_far * f - z_near * n) / (f - n), (z_near - z_far) * f * n / (f - n)
    else:
        a, b = z_far, (z_near - z_far) * n
    if not b > -_INF:  # f n (or 2 n) past float64's range: the array path refuses it by name
        return None
    return (  # 2.0 for camera_terms' 2: the same product, without an int operand
        2.0 * fx / w,
        (0.0 - 2.0 * s) / w,
        -h_sign * ((w - 2.0 * px) / w),
        y * (2.0 * fy / h),
        -h_sign * y * ((2.0 * py - h) / h),
        h_sign * a,
        b,
        h_sign,
    )


def projection_from_intrinsics(
    K: Intrinsics, near: Any, far: Any, *, pixel_convention: str = "opencv", api: str | ClipSpace = "opengl"
) -> Array:
    """The render projection matrix of camera ``K``, shape ``(*batch, 4, 4)``.

    clip = P @ [x, y, z, 1] for eye-space points of ``api``'s clip space (OpenGL: x right,
    y up, looking down -z); rows are given in the module docstring, depth row as in
    :meth:`Frustum.matrix`. ``near``, ``far``: positive distances, 0 < near < far <= inf.
    Unlike a frustum, the matrix expresses skew. For ``api="opengl"`` the near and far clip
    planes correspond to NDC z of -1 and +1 respectively (OpenGL clip volume definition).
    With dask arrays among the fields or planes the result is a lazy dask array, converted
    chunk by chunk (:func:`camcal._backend.dask_blocks`).

    >>> K = Intrinsics(fx=100.0, fy=100.0, cx=49.5, cy=49.5, width=100, height=100)
    >>> projection_from_intrinsics(K, near=1.0, far=3.0)
    array([[ 2.,  0.,  0.,  0.],
           [ 0.,  2.,  0.,  0.],
           [ 0.,  0., -2., -3.],
           [ 0.,  0., -1.,  0.]])
    """
    entries = scalar_perspective(K, near, far, pixel_convention, api)
    if entries is not None:  # one camera of Python numbers: the same operations in Python floats
        e00, e01, e02, e11, e12, e22, e23, e32 = entries
        out = np.empty((4, 4))  # zero except at ENTRY_INDEX, each + 0.0 as assemble writes them
        PACK_4X4(out, 0, e00 + 0.0, e01 + 0.0, e02 + 0.0, 0.0, 0.0, e11 + 0.0, e12 + 0.0, 0.0,
                 0.0, 0.0, e22 + 0.0, e23 + 0.0, 0.0, 0.0, e32 + 0.0, 0.0)  # fmt: skip
        return out
    space = clip_space(api)
    values = [K.fx, K.fy, K.cx, K.cy, K.width, K.height, K.skew, near, far] if type(K) is Intrinsics else []
    if any(map(is_dask, values)):

        def chunk(
            fx: Array, fy: Array, cx: Array, cy: Array, w: Array, h: Array, s: Array, n: Array, f: Array
        ) -> Array:
            return projection_from_intrinsics(
                Intrinsics(fx, fy, cx, cy, w, h, s), n, f, pixel_convention=pixel_convention, api=space
            )

        return dask_blocks(chunk, values, (4, 4))
    xp, arrays = camera_arrays(K, near, far, pixel_convention, deferred=True)
    if xp is np:
        return _projection_numpy(space, arrays, 0.5 - pixel_centre_offset(pixel_convention))

    def block(*values: Array, out: Array | None = None) -> Array:
        return camera_projection_block(xp, space, *values, out=out)

    return in_blocks(block, arrays, tails=[0] * len(arrays), output_tail=(4, 4))


def _projection_numpy(space: ClipSpace, arrays: list[Array], offset: float) -> Array:
    """:func:`projection_from_intrinsics` of numpy :func:`camera_arrays` (deferred: ``offset``
    is 1/2 - o), in cache-sized blocks written into the output
    (:func:`camcal._kernels.projection_into`); planes shared by the whole batch are checked
    and turned into the depth row once."""
    shared, dtype = shared_plane_terms(arrays, space)

    def block(*values: Any, out: np.ndarray | None = None) -> Array:
        if out is None:
            out = np.zeros((*np.broadcast_shapes(*(v.shape for v in values)), 4, 4), dtype=dtype)
        a, b = shared if shared is not None else plane_terms(values[7], values[8], space)
        fx, fy, cx, cy, w, h, s = values[:7]
        return projection_into(out, BlockCamera(fx, fy, cx + offset, cy + offset, w, h, s, a, b), space)

    return in_blocks(block, arrays, tails=[0] * len(arrays), output_tail=(4, 4))


def camera_from_terms(t: PerspectiveTerms, w: Any, h: Any, offset: float) -> tuple[Any, ...]:
    """``(fx, fy, cx, cy, skew)`` of a matrix's terms for a ``w`` x ``h`` image, where
    ``offset`` = 1/2 - the pixel convention's offset (arrays or Python floats)."""
    return (
        t.m00 * w / 2,
        t.m11 * h / 2,
        w * (1 - t.m02) / 2 - offset,
        h * (1 + t.m12) / 2 - offset,
        0.0 - t.m01 * w / 2,
    )


def intrinsics_from_projection(
    P: Array, width: Any, height: Any, *, pixel_convention: str = "opencv", api: str | ClipSpace = "opengl"
) -> tuple[Intrinsics, Array, Array]:
    """``(K, near, far)`` of a render projection matrix ``P`` ``(*, 4, 4)`` for a
    ``width`` x ``height`` image: the inverse of :func:`projection_from_intrinsics`.

    f_x = m00 W/2, s = -m01 W/2, c_x = W (1 - m02)/2 - 1/2 + o, f_y = m11 H/2,
    c_y = H (1 + m12)/2 - 1/2 + o; near and far from the depth row [A, B]:
    1/n = (z_n - hA)/B and 1/f = (z_f - hA)/B, where z_n, z_f are the NDC depths of the planes
    and h the handedness sign (far = inf where 1/f = 0). ``P`` may carry any non-zero
    homogeneous scale. Raises :class:`CamcalError` for a matrix not of this form: non-zero
    entries that no pinhole camera produces, a wrong bottom row, non-positive focal terms,
    near/far not positive and ordered. The far plane's relative error is about
    eps · far/near (it sits in 1 - n/f); reversed-Z matrices recover it to a few ulp. With a
    dask array ``P`` (or sizes) the fields of ``K``, near and far are lazy dask arrays,
    computed chunk by chunk (:func:`camcal._backend.dask_blocks`).

    >>> P = projection_from_intrinsics(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.1, 10.0)
    >>> K, near, far = intrinsics_from_projection(P, 640, 480)
    >>> K.fx, K.cx, round(near, 12), round(far, 9)
    (500.0, 319.5, 0.1, 10.0)
    """
    offset = _OFFSETS.get(pixel_convention) if type(pixel_convention) is str else None
    signs = PRESET_SIGNS.get(api) if type(api) is str else api_signs(api)
    sized = type(width) in SCALAR_TYPES and type(height) in SCALAR_TYPES and 0 < width < 2**53 and 0 < height < 2**53
    if offset is not None and signs is not None and sized:  # (other sizes: the array path refuses them by name)
        terms = perspective_terms_scalar(P, signs)
        if terms is not None:  # camera_from_terms in Python floats (the same operations)
            m00, m01, m02, m11, m12, n, f = terms
            W, H = float(width), float(height)
            camera = Intrinsics(
                m00 * W / 2.0,
                m11 * H / 2.0,
                W * (1.0 - m02) / 2.0 - offset,
                H * (1.0 + m12) / 2.0 - offset,
                width,
                height,
                0.0 - m01 * W / 2.0,
            )
            return camera, n, f  # type: ignore[return-value]  # Python floats for one matrix
    space = API_PRESETS.get(api) if type(api) is str else api if type(api) is ClipSpace else None
    space = space if space is not None else clip_space(api)
    if any(map(is_dask, (P, width, height))):
        return _intrinsics_dask(P, width, height, pixel_convention, space)
    offset = 0.5 - pixel_centre_offset(pixel_convention)
    xp, (P, w, h) = coerce([P, width, height], ["P", "width", "height"])
    check_shape(P, (4, 4), "P")
    check_whole(xp, w, "width", positive=True)
    check_whole(xp, h, "height", positive=True)
    if xp is np:
        fx, fy, cx, cy, skew, near, far = _intrinsics_numpy(P, w, h, offset, space)
        K = Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=width, height=height, skew=skew)
        return K, as_python(near), as_python(far)

    def block(P: Array, w: Array, h: Array) -> tuple[Array, ...]:
        _, t = perspective_terms(P, space)
        return (*camera_from_terms(t, w, h, offset), t.near, t.far)

    fx, fy, cx, cy, skew, near, far = in_blocks(block, [P, w, h], tails=[2, 0, 0])
    K = Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=width, height=height, skew=skew)
    return K, as_python(near), as_python(far)


def _intrinsics_dask(P: Any, width: Any, height: Any, pixel_convention: str, space: ClipSpace) -> tuple[Any, ...]:
    """:func:`intrinsics_from_projection` of dask arrays: lazy arrays of the seven values,
    computed chunk by chunk (each chunk is validated as a numpy batch)."""

    def chunk(P: Array, w: Array, h: Array) -> Array:
        K, near, far = intrinsics_from_projection(P, w, h, pixel_convention=pixel_convention, api=space)
        values = np.broadcast_arrays(K.fx, K.fy, K.cx, K.cy, K.skew, near, far)
        return np.stack(values, axis=-1)

    values = dask_blocks(chunk, [P, width, height], (7,), tails=[2, 0, 0])
    fx, fy, cx, cy, skew, near, far = (values[..., i] for i in range(7))
    return Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=width, height=height, skew=skew), near, far


def _intrinsics_numpy(P: Any, w: Any, h: Any, offset: float, space: ClipSpace) -> tuple[Any, ...]:
    """``(fx, fy, cx, cy, skew, near, far)`` of numpy matrices ``P``, in cache-sized blocks
    written into the outputs (:func:`camcal._kernels.matrix_terms_into`)."""

    def block(P: np.ndarray, w: np.ndarray, h: np.ndarray, out: tuple[np.ndarray, ...] | None = None) -> Any:
        batch = np.broadcast_shapes(P.shape[:-2], w.shape, h.shape)
        # zero-filled (as in_blocks' outputs are): the kernel writes the skew only where there is one
        target = out if out is not None else tuple(np.zeros(math.prod(batch), dtype=P.dtype) for _ in range(7))

        def checked() -> PerspectiveTerms:
            terms = perspective_terms(P, space)[1]
            return PerspectiveTerms(*(np.broadcast_to(v, batch) for v in terms))

        if out is not None and P.ndim == 3:  # a block of in_blocks' matrices (sizes (m,) or 0-d)
            matrix_terms_into(out, P, w, h, offset, space, checked)
            return out
        if math.prod(batch):
            matrix_terms_into(target, flat(P, batch, (4, 4)), flat(w, batch), flat(h, batch), offset, space, checked)
        return tuple(v.reshape(batch) for v in target)

    with np.errstate(all="ignore"):
        return in_blocks(block, [P, w, h], tails=[2, 0, 0], output_tail=(), outputs=7)


def frustum_from_intrinsics(K: Intrinsics, near: Any, far: Any, *, pixel_convention: str = "opencv") -> Frustum:
    """The glFrustum arguments that image camera ``K`` exactly (OpenGL conventions).

    l = -n p_x/f_x, r = n (W - p_x)/f_x, b = -n (H - p_y)/f_y, t = n p_y/f_y with
    p_x = c_x + 1/2 - o, p_y = c_y + 1/2 - o (o: the pixel convention's offset). A skewed
    camera has no frustum: :class:`CamcalError` (use :func:`projection_from_intrinsics`).

    >>> f = frustum_from_intrinsics(Intrinsics(100.0, 100.0, 49.5, 49.5, 100, 100), 1.0, 3.0)
    >>> f.left, f.right, f.bottom, f.top
    (-0.5, 0.5, -0.5, 0.5)
    """
    camera = scalar_camera(K, near, far, pixel_convention, "opengl")
    if camera is not None and camera[6] == 0:
        return _scalar_frustum(*frustum_edges(*camera[:9]))
    xp, (fx, fy, px, py, w, h, s, n, f) = camera_arrays(K, near, far, pixel_convention)
    check_near_far(xp, n, f)
    check_rule(
        xp,
        s == 0,
        s,
        "skew",
        "be zero for a frustum: glFrustum cannot express skew (use projection_from_intrinsics for a skewed camera)",
    )
    with np.errstate(over="ignore", invalid="ignore"):  # an edge past float range: Frustum refuses it
        left, right, bottom, top = frustum_edges(fx, fy, px, py, w, h, s, n, f)[:4]
    return Frustum(left=left, right=right, bottom=bottom, top=top, near=as_python(n), far=as_python(f))


def _scalar_frustum(left: float, right: float, bottom: float, top: float, near: float, far: float) -> Frustum:
    """``Frustum(left, right, bottom, top, near, far)`` of Python floats: where they pass
    Frustum's own rules (``Frustum._scalar_valid``) it is filled without the dataclass
    machinery, which costs more than the rest of a one-camera conversion; else built as usual
    (which names the rule that fails)."""
    frustum = Frustum.__new__(Frustum)
    if not frustum._scalar_valid(left, right, bottom, top, near, far):
        return Frustum(left, right, bottom, top, near, far)
    fields = frustum.__dict__
    fields["left"], fields["right"], fields["bottom"], fields["top"] = left, right, bottom, top
    fields["near"], fields["far"] = near, far
    return frustum


def frustum_edges(fx: Any, fy: Any, px: Any, py: Any, w: Any, h: Any, s: Any, n: Any, f: Any) -> tuple[Any, ...]:
    """``(left, right, bottom, top, near, far)`` of an unskewed camera (arrays or floats)."""
    return -n * px / fx, n * (w - px) / fx, -n * (h - py) / fy, n * py / fy, n, f


def intrinsics_from_frustum(
    frustum: Frustum, width: Any, height: Any, *, pixel_convention: str = "opencv"
) -> Intrinsics:
    """The camera whose ``width`` x ``height`` image glFrustum ``frustum`` renders exactly.

    f_x = n W/(r - l), c_x = -l W/(r - l) - 1/2 + o, f_y = n H/(t - b),
    c_y = t H/(t - b) - 1/2 + o; needs r > l and t > b (a mirrored frustum has no camera).

    >>> intrinsics_from_frustum(Frustum(-0.5, 0.5, -0.5, 0.5, 1.0, 3.0), 100, 100).cx
    49.5
    """
    check_instance(frustum, Frustum, "frustum")
    xp, (l, r, b, t, n, w, h) = coerce(
        [frustum.left, frustum.right, frustum.bottom, frustum.top, frustum.near, width, height],
        ["left", "right", "bottom", "top", "near", "width", "height"],
    )
    check_whole(xp, w, "width", positive=True)
    check_whole(xp, h, "height", positive=True)
    check_rule(xp, r > l, xp.broadcast_arrays(r, l)[0], "right", "be greater than left for a camera")
    check_rule(xp, t > b, xp.broadcast_arrays(t, b)[0], "top", "be greater than bottom for a camera")
    offset = 0.5 - pixel_centre_offset(pixel_convention)
    return Intrinsics(
        fx=n * w / (r - l),
        fy=n * h / (t - b),
        cx=-l * w / (r - l) - offset,
        cy=t * h / (t - b) - offset,
        width=width,
        height=height,
    )
