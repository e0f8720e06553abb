"""Depth: eye distance ⇄ NDC depth ⇄ depth-buffer value, and depth-buffer resolution.

NDC depth is affine in 1/d (d: the eye distance, a positive number in front of the eye)::

    z_ndc(d) = z_n + (z_f - z_n) φ,   φ = (1/n - 1/d) / (1/n - 1/f)

so z_ndc(n) = z_n and z_ndc(f) = z_f (``ClipSpace.ndc_depth_near_far``; 1/f = 0 for an
infinite far plane). For OpenGL (z_n, z_f = -1, 1) this is z' = (f+n)/(f-n) - 2fn/(d(f-n))
of G. Matthews, "Projective Transforms" (WWU, 2011). The depth-buffer (window) value follows
glDepthRange's defaults [0, 1] (``ClipSpace.window_depth_from_ndc``): in every clip space
it is the fraction of the way through the depth range in 1/d, counted from the plane that
maps to 0::

    w = φ = (1 - n/d) / (1 - n/f)              forward depth (near → 0)
    w = ψ = 1 - φ = (n/d) (f - d) / (f - n)    reversed-Z   (far → 0; ψ = n/d for f = inf)

and back, with ψ = w (reversed) or 1 - w (forward)::

    d = n / (ψ (1 - n/f) + n/f)

Precision. These direct forms never compute a reversed value as 1 - φ (which cancels as
w → 0, exactly where reversed-Z is meant to be precise). Each is built from products and
quotients of terms that carry one rounding each, and sums of non-negative terms; the only
differences, d - n, f - d, f - n and 1 - w, are of input values (exact when they are close,
by Sterbenz' lemma). So the computed value is the exact value for inputs perturbed by at
most eight roundings of u (2^-53 in float64, 2^-24 in float32): it is backward stable, and
its error is

    |F̂ - F| <= c u (|F| + Σ_x |x ∂F/∂x|)       (x: the inputs d or w, n, f; c = 8)

i.e. a few ulps times the condition number κ = Σ_x |x ∂F/∂x| / |F|: the error that rounding
the inputs alone already causes. κ is at most about 3 for d(w) of reversed-Z and for w(d)
with an infinite far plane; it is large only where the map itself is: w(d) next to the
plane that maps to 0 (κ_d = n/(d - n) forward, f/(f - d) reversed), d(w) of forward depth
near the far plane, and the [-1, 1] NDC value z = 2w - 1 near z = 0 (κ = 2w/|2w - 1|).
tests/test_depth_precision.py checks the bound against exact rational arithmetic for w from
1 down to 1e-30.

Depth buffers hold values in [0, 1]; camcal refuses others, and distances outside
[near, far] where a depth-buffer value is asked for (such a point is clipped). An unsigned
integer array is a unorm buffer (docs/conventions.md, "Depth").
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import numpy as np

from ._backend import (
    Array,
    as_python,
    coerce,
    dask_blocks,
    device_of,
    epsilon,
    in_blocks,
    is_dask,
    is_torch,
    namespace,
)
from ._checks import check_broadcast, check_choice, check_integer, check_near_far, check_rule
from .conventions import ClipSpace, clip_space
from .errors import CamcalError

__all__ = [
    "DEPTH_FORMATS",
    "depth_buffer_from_distance",
    "depth_resolution",
    "distance_from_depth_buffer",
    "distance_from_ndc_depth",
    "ndc_depth_from_distance",
]

RANGE_SLACK_ULPS = 4
"""A distance up to this many ulps outside [near, far] (rounding in the caller's own
arithmetic) still has a depth-buffer value: the one of the plane, clamped into [0, 1]."""


def _lazy(function: Callable[..., Array], values: list[Any], **options: Any) -> Any:
    """``function(*values, **options)`` of dask arrays: a lazy dask array of the values'
    broadcast shape, evaluated chunk by chunk on numpy blocks (each validated as a numpy
    batch: :func:`camcal._backend.dask_blocks`)."""

    def chunk(*given: Any) -> Array:
        return np.asarray(function(*given, **options))

    return dask_blocks(chunk, values, ())


def _planes(distance: Any, near: Any, far: Any, name: str, *, in_range: bool) -> tuple[Any, Array, Array, Array]:
    """Coerce and check: 0 < near < far <= inf, and ``distance`` positive (infinite only with
    an infinite far plane), or with ``in_range`` within [near, far] (to a few ulps)."""
    xp, (d, n, f) = coerce([distance, near, far], [name, "near", "far"])
    check_broadcast([d, n, f], [name, "near", "far"])
    check_near_far(xp, n, f)
    check_rule(xp, d > 0, d, name, "be positive (an eye distance in front of the camera)")
    check_rule(xp, xp.isfinite(d) | ~xp.isfinite(f), d, name, "be finite (with a finite far plane)")
    if in_range:
        slack = RANGE_SLACK_ULPS * epsilon(xp, d)
        ok = (d >= n * (1 - slack)) & (d <= f * (1 + slack))
        check_rule(
            xp,
            ok,
            d,
            name,
            "lie within [near, far] (a point outside the depth range is clipped and has no depth-buffer value)",
        )
    return xp, d, n, f


def _far_terms(xp: Any, n: Array, f: Array) -> tuple[Array, Array, Array, Array]:
    """``(finite, f_safe, g, r)``: g = 1 - n/f as (f - n)/f and r = n/f (1 and 0 for an
    infinite far plane); ``f_safe`` is f where finite (a finite stand-in elsewhere, which keeps
    NaN out of values and gradients)."""
    finite = xp.isfinite(f)
    f_safe = xp.where(finite, f, 2 * n)
    g = xp.where(finite, (f_safe - n) / f_safe, 1.0)
    r = xp.where(finite, n / f_safe, 0.0)
    return finite, f_safe, g, r


def _window(xp: Any, d: Array, n: Array, f: Array, space: ClipSpace) -> Array:
    """The window value w(d) in [0, 1]-scale: φ forward, ψ reversed (module docstring)."""
    finite, f_safe, g, _ = _far_terms(xp, n, f)
    d_finite = xp.isfinite(d)
    d_safe = xp.where(d_finite, d, 2 * n)
    if space.reversed_z:
        with np.errstate(over="ignore"):  # the finite-far branch of a huge d with f = inf, discarded
            psi = xp.where(finite, (n / d_safe) * ((f_safe - d_safe) / (f_safe - n)), n / d_safe)
        return xp.where(d_finite, psi, 0.0)
    return xp.where(d_finite, (d_safe - n) / d_safe, 1.0) / g


def _distance(xp: Any, w: Array, n: Array, f: Array, reversed_z: bool) -> Array:
    """d(w) = n / (ψ g + r), ψ = w reversed, 1 - w forward (inf where ψ g + r = 0, and where
    the distance exceeds the float range: its correctly rounded value, only with f = inf)."""
    _, _, g, r = _far_terms(xp, n, f)
    psi = w if reversed_z else 1 - w
    x = psi * g + r  # >= +0 for w in [0, 1]
    zero = x == 0
    with np.errstate(over="ignore"):
        return xp.where(zero, float("inf"), n / xp.where(zero, 1.0, x))  # finite gradients at x = 0


def _distance_in_place(w: Any, g: Any, r: Any, n: Any, reversed_z: bool, out: np.ndarray) -> np.ndarray:
    """:func:`_distance` of a numpy block with the far terms ``g``, ``r`` of one pair of planes
    (:func:`_far_terms`), written into ``out``: the same operations in the same order (ψ g + r,
    then n over it with n/0 = inf), each in place."""
    if reversed_z:
        np.multiply(w, g, out=out)
    else:
        np.subtract(1, w, out=out)
        out *= g
    out += r
    with np.errstate(divide="ignore", over="ignore"):
        np.divide(n, out, out=out)  # ψ g + r >= +0 and n > 0: n/0 = inf, as _distance gives
    return out


def _of_window(
    public: Callable[..., Array],
    distance: Any,
    near: Any,
    far: Any,
    api: str | ClipSpace,
    in_range: bool,
    finish: Callable[[Any, Array, ClipSpace], Array],
) -> Array:
    """``finish(xp, w, space)`` of the window value w of eye ``distance`` (:func:`_window`,
    the inputs checked by :func:`_planes`), or for dask inputs ``public``'s lazy array."""
    space = clip_space(api)
    if any(map(is_dask, (distance, near, far))):
        return _lazy(public, [distance, near, far], api=space)
    xp, d, n, f = _planes(distance, near, far, "distance", in_range=in_range)
    return as_python(finish(xp, _window(xp, d, n, f, space), space))


def ndc_depth_from_distance(distance: Any, near: Any, far: Any, *, api: str | ClipSpace = "opengl") -> Array:
    """NDC z of points at eye ``distance`` (any shape, broadcast with near, far).

    For ``api="opengl"`` the near and far clip planes correspond to NDC z of -1 and +1
    respectively (OpenGL clip volume definition). A distance outside [near, far] gives the NDC
    z of a clipped point (outside the NDC depth range); ``distance`` must be positive, and
    finite unless far is. Precise to a few ulps times the condition number (module docstring).

    >>> ndc_depth_from_distance([1.0, 2.0, 4.0], near=1.0, far=4.0)
    array([-1.        ,  0.33333333,  1.        ])
    """
    return _of_window(ndc_depth_from_distance, distance, near, far, api, False, lambda xp, w, space: space._ndc(w))


def distance_from_ndc_depth(ndc_depth: Any, near: Any, far: Any, *, api: str | ClipSpace = "opengl") -> Array:
    """Eye distance of NDC z ``ndc_depth``: the inverse of :func:`ndc_depth_from_distance`.

    ``ndc_depth`` must lie in the clip space's NDC depth range ([-1, 1] or [0, 1]); the value
    at an infinite far plane gives inf. d = n / (ψ (1 - n/f) + n/f) with ψ = w for reversed-Z,
    1 - w otherwise, w the window value of z (module docstring).

    >>> distance_from_ndc_depth([-1.0, 1.0], near=0.5, far=float("inf"))
    array([0.5, inf])
    >>> print(f'{distance_from_ndc_depth(1e-7, 0.1, float("inf"), api=clip_space("vulkan", reversed_z=True)):.6g} m')
    1e+06 m
    """
    space = clip_space(api)
    if any(map(is_dask, (ndc_depth, near, far))):
        return _lazy(distance_from_ndc_depth, [ndc_depth, near, far], api=space)
    xp, (z, n, f) = coerce([ndc_depth, near, far], ["ndc_depth", "near", "far"])
    check_broadcast([z, n, f], ["ndc_depth", "near", "far"])
    check_near_far(xp, n, f)
    low = -1.0 if space.depth_range == "negative_one_to_one" else 0.0
    check_rule(
        xp, (z >= low) & (z <= 1), z, "ndc_depth", f"lie within [{low:g}, 1] (the NDC depth range {space.depth_range})"
    )
    return as_python(_distance(xp, space._window(z), n, f, space.reversed_z))


def depth_buffer_from_distance(distance: Any, near: Any, far: Any, *, api: str | ClipSpace = "opengl") -> Array:
    """Depth-buffer value in [0, 1] (glDepthRange(0, 1), the default everywhere) at ``distance``.

    ``distance`` must lie within [near, far] (a point outside is clipped; a few ulps of
    rounding outside are clamped to the plane's value). w = φ = (1 - n/d)/(1 - n/f) for
    forward depth, w = ψ = (n/d)(f - d)/(f - n) for reversed-Z (module docstring).

    >>> depth_buffer_from_distance(1.0, near=1.0, far=10.0, api="vulkan")
    0.0
    """
    return _of_window(depth_buffer_from_distance, distance, near, far, api, True, lambda xp, w, _: xp.clip(w, 0.0, 1.0))


_UNORM_DTYPES = {"uint8": 8, "uint16": 16, "uint32": None, "uint64": None}


def _unorm_values(value: Any, unorm_bits: int | None) -> Any:
    """An unsigned integer array as floats in [0, 1] (code / (2^bits - 1)); anything else as given."""
    if is_torch(value):
        dtype_name = str(value.dtype).removeprefix("torch.")
    elif isinstance(value, np.ndarray | np.generic):
        dtype_name = value.dtype.name
    else:
        dtype_name = type(value).__name__
    if dtype_name not in _UNORM_DTYPES:
        if unorm_bits is not None:
            raise CamcalError(f"unorm_bits applies to an unsigned integer depth buffer; got dtype {dtype_name}")
        return value
    bits = unorm_bits if unorm_bits is not None else _UNORM_DTYPES[dtype_name]
    if bits is None:
        raise CamcalError(
            f"a {dtype_name} depth buffer is ambiguous: pass unorm_bits=32 for a unorm32 "
            "buffer (glReadPixels with GL_UNSIGNED_INT), unorm_bits=24 for 24-bit depth in the "
            "low bits (mask Vulkan X8_D24 words with & 0xFFFFFF, shift GL_UNSIGNED_INT_24_8 "
            "words right by 8 first)"
        )
    bits = check_integer(bits, "unorm_bits", 1, 32)
    top = 2**bits - 1
    if is_torch(value):
        torch = sys.modules["torch"]
        host = value.to(torch.float64)
    else:
        host = np.asarray(value, dtype=np.float64)
    check_rule(namespace(host), host <= top, host, "value", f"be at most {top} in a {bits}-bit unorm depth buffer")
    return host / top


_ONE_BITS = {np.dtype(np.float32): (np.uint32, 0x3F800000), np.dtype(np.float64): (np.uint64, 0x3FF0000000000000)}


def _in_unit_interval(w: Any) -> bool:
    """Every value of ``w`` in [+0, 1], in one reduction: a float's bits, read as an unsigned
    integer, are at most those of 1.0 exactly for +0 ≤ w ≤ 1 (negative values, -0.0 and NaN
    read larger). False also for -0.0, which the element-wise check then accepts."""
    bits = _ONE_BITS.get(w.dtype)
    if bits is None:
        return bool(w.min() >= 0 and w.max() <= 1)  # NaN fails too
    unsigned, one = bits
    return bool(w.view(unsigned).max() <= one)


def distance_from_depth_buffer(
    value: Any, near: Any, far: Any, *, api: str | ClipSpace = "opengl", unorm_bits: int | None = None
) -> Array:
    """Metric eye distance of depth-buffer values (e.g. a whole read-back depth image).

    ``value`` holds window values in [0, 1] (glDepthRange(0, 1)); others are refused, naming
    the first bad element. An unsigned integer array is a unorm buffer, value = code /
    (2^N - 1): uint8 N = 8, uint16 N = 16 (a 16-bit depth PNG); for uint32 pass ``unorm_bits``
    (32: glReadPixels with GL_UNSIGNED_INT; 24: a 24-bit depth in the low bits). Signed
    integer and float arrays are the values themselves. d = n / (ψ (1 - n/f) + n/f) with ψ = w
    for reversed-Z, 1 - w otherwise (module docstring); the value at an infinite far plane
    gives inf. Evaluated in cache-sized blocks.

    >>> distance_from_depth_buffer(0.5, near=1.0, far=float("inf"), api=clip_space("vulkan", reversed_z=True))
    2.0
    >>> distance_from_depth_buffer(np.array([0, 65535], dtype=np.uint16), 0.1, 100.0).tolist()
    [0.1, 100.0]
    """
    space = clip_space(api)
    if any(map(is_dask, (value, near, far))):
        return _lazy(distance_from_depth_buffer, [value, near, far], api=space, unorm_bits=unorm_bits)
    xp, (w, n, f) = coerce([_unorm_values(value, unorm_bits), near, far], ["value", "near", "far"])
    check_broadcast([w, n, f], ["value", "near", "far"])
    check_near_far(xp, n, f)
    shared = _far_terms(np, n, f)[2:] if xp is np and n.ndim == 0 and f.ndim == 0 else None

    def block(w: Array, n: Array, f: Array, out: Any = None) -> Array:
        # checked block by block (in order, so the first bad element is still named, by its
        # index in the whole buffer), while the block is in cache
        if not (xp is np and w.size and _in_unit_interval(w)):
            check_rule(
                xp,
                (w >= 0) & (w <= 1),
                w,
                "value",
                "lie within [0, 1] (a depth-buffer value under "
                "glDepthRange(0, 1); an integer image in a signed dtype: convert it to its unsigned dtype)",
            )
        if shared is not None and w.ndim:
            target = np.empty(w.shape, dtype=w.dtype) if out is None else out
            return _distance_in_place(w, *shared, n, space.reversed_z, target)
        return _distance(xp, w, n, f, space.reversed_z)

    return as_python(in_blocks(block, [w, n, f], tails=[0, 0, 0], output_tail=() if shared is not None else None))


DEPTH_FORMATS: tuple[str, ...] = ("unorm16", "unorm24", "float32")


def _buffer_step(xp: Any, w: Array, depth_format: str) -> Array:
    """The spacing of representable depth-buffer values at ``w``."""
    if depth_format == "float32":
        host = w.detach().cpu().numpy() if is_torch(w) else w  # type: ignore[union-attr]
        w32 = np.asarray(host, dtype=np.float32)
        step = np.spacing(np.abs(w32)).astype(np.float64)
        return xp.asarray(step, dtype=w.dtype, device=device_of(w)) if is_torch(w) else step
    bits = 16 if depth_format == "unorm16" else 24
    return xp.full(w.shape, 1.0 / (2**bits - 1), dtype=w.dtype, device=device_of(w))


def depth_resolution(
    distance: Any, near: Any, far: Any, depth_format: str = "unorm24", *, api: str | ClipSpace = "opengl"
) -> Array:
    """The smallest eye-distance difference the depth buffer resolves at ``distance``.

    Δd = Δw / |dw/dd| with Δw the spacing of ``depth_format``'s values at w(d) (1/(2^N - 1)
    for ``"unorm16"`` and ``"unorm24"``, the float32 spacing for ``"float32"``) and, from the
    z-fighting formula z' = (f+n)/(f-n) + 2fn/(z(f-n)) of G. Matthews, "Projective
    Transforms" (WWU, 2011) generalised to every clip space, |dw/dd| = 1/((1/n - 1/f) d²) (w is affine in
    1/d and spans [0, 1] between 1/n and 1/f). ``distance`` must lie within [near, far].
    Surfaces closer together than this z-fight. Reversed-Z with a float32 buffer keeps Δd/d
    nearly constant; a unorm buffer loses precision as d², reversed or not. This is the
    buffer's own resolution; the rasterizer's float32 depth arithmetic adds a few float32 ulps
    of w on top (measured on Mesa: 2 to 4).

    >>> print(f"{depth_resolution(10.0, 0.1, 100.0, 'unorm24'):.3g} m")
    5.95e-05 m
    """
    space = clip_space(api)
    name = check_choice(depth_format, "depth_format", DEPTH_FORMATS)
    if any(map(is_dask, (distance, near, far))):
        return _lazy(depth_resolution, [distance, near, far, name], api=space)
    xp, d, n, f = _planes(distance, near, far, "distance", in_range=True)
    _, _, g, _ = _far_terms(xp, n, f)
    # 1/|dw/dd| = (1/n - 1/f) d² = (g/n) d², written so that it overflows only with the result
    inverse_slope = (g * (d / n)) * d
    w = xp.clip(_window(xp, d, n, f, space), 0.0, 1.0)
    return as_python(_buffer_step(xp, w, name) * inverse_slope)
