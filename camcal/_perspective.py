"""The one perspective-matrix kernel behind every camcal projection, and its inverse.

A perspective matrix is described by five image-plane terms in OpenGL's form (right-handed
eye space, NDC y up), exactly the glFrustum rows of "Perspective Projection — Derivation"::

    [[m00, m01, m02, 0],      m00 = 2n/(r-l)   m02 = (r+l)/(r-l)   m01 = skew term
     [0,   m11, m12, 0],      m11 = 2n/(t-b)   m12 = (t+b)/(t-b)
     [0,   0,   A,   B],
     [0,   0,   -1,  0]]

plus ``near``, ``far`` and a :class:`~camcal.conventions.ClipSpace`. Other clip spaces
change signs and the depth row only: ``ndc_y="down"`` negates row 1; a left-handed eye space
(looking down +z) negates column 2; the depth row maps the eye distance d = near to NDC
z = z_n and d = far to z = z_f (``ClipSpace.ndc_depth_near_far``):

    A = h (z_f f - z_n n) / (f - n),   B = (z_n - z_f) f n / (f - n),   h = ClipSpace.forward_sign

(h = -1 right-handed, +1 left-handed), which for OpenGL (z_n, z_f = -1, 1) is the
derivation's A = -(f+n)/(f-n), B = -2fn/(f-n), and for
f = inf its limit A = h z_f, B = (z_n - z_f) n.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ._backend import Array, assemble, coerce, device_of, epsilon, reciprocal
from ._checks import check_rule, check_shape
from .conventions import API_PRESETS, ClipSpace


class PerspectiveTerms(NamedTuple):
    """The five image-plane terms (OpenGL form) and the depth planes of a perspective matrix."""

    m00: Array
    m01: Array
    m02: Array
    m11: Array
    m12: Array
    near: Array
    far: Array


PRESET_SIGNS = {
    name: (space.forward_sign, space.y_sign, *space.ndc_depth_near_far) for name, space in API_PRESETS.items()
}


def api_signs(api: object) -> tuple[float, float, float, float] | None:
    """:func:`signs` of ``api`` when it is a lower-case preset name or a :class:`ClipSpace`
    (one look-up), else ``None``."""
    if type(api) is str:
        return PRESET_SIGNS.get(api)
    return signs(api) if type(api) is ClipSpace else None


_SIGNS: dict[int, tuple[ClipSpace, tuple[float, float, float, float]]] = {}


def signs(space: ClipSpace) -> tuple[float, float, float, float]:
    """``(h, y, z_n, z_f)`` of ``space``: forward sign, y sign, NDC depths of near and far
    (remembered per clip-space object: the scalar fast path reads them in one look-up)."""
    entry = _SIGNS.get(id(space))
    if entry is not None and entry[0] is space:
        return entry[1]
    if len(_SIGNS) > 256:
        _SIGNS.clear()
    values = (space.forward_sign, space.y_sign, *space.ndc_depth_near_far)
    _SIGNS[id(space)] = (space, values)
    return values


def depth_terms(near: Any, far: Any, z_near: float, z_far: float) -> tuple[Any, Any]:
    """``(A / h, B)`` for a finite far plane (module docstring), on arrays or Python floats."""
    return (z_far * far - z_near * near) / (far - near), (z_near - z_far) * far * near / (far - near)


def depth_row(xp: Any, near: Array, far: Array, space: ClipSpace) -> tuple[Array, Array]:
    """``(A / h, B)``: the depth row's terms before the handedness sign ``h`` (see module)."""
    z_near, z_far = space.ndc_depth_near_far
    finite = xp.isfinite(far)
    f = xp.where(finite, far, 2.0 * near)  # any finite stand-in: keeps NaN out of gradients
    with np.errstate(over="ignore"):  # f n past float64's range: refused by name below
        a, b = depth_terms(near, f, z_near, z_far)
        a_inf, b_inf = infinite_depth_terms(near, z_near, z_far)
    a, b = xp.where(finite, a, a_inf), xp.where(finite, b, b_inf)
    check_depth_terms(xp, b, far)
    return a, b


def check_depth_terms(xp: Any, b: Any, far: Any) -> None:
    """B = (z_n - z_f) f n / (f - n) is finite: f n overflows float64 for planes such as
    near = 1e300, far = 1e301, or far = 1e308 meant as an infinite far plane."""
    check_rule(
        xp,
        xp.isfinite(b),
        lambda: xp.broadcast_to(far, xp.broadcast_arrays(b, far)[0].shape),
        "far",
        "keep the depth row within float64's range with near (2 far near / (far - near) overflows; "
        "an infinite far plane is far = inf)",
    )


def infinite_depth_terms(near: Any, z_near: float, z_far: float) -> tuple[Any, Any]:
    """``(A / h, B)`` for far = inf: the limits of :func:`depth_terms`."""
    return z_far, (z_near - z_far) * near


ENTRY_INDEX = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2), (2, 3), (3, 2))
"""Where the values of :func:`perspective_entries` go; every other entry is zero."""


def perspective_entries(
    m00: Any, m01: Any, m02: Any, m11: Any, m12: Any, a: Any, b: Any, h: float, y: float
) -> tuple[Any, ...]:
    """The non-zero entries, at :data:`ENTRY_INDEX`, of the matrix of the image-plane terms
    with depth row terms ``a``, ``b`` (:func:`depth_row`), on arrays or Python floats."""
    return m00, m01, -h * m02, y * m11, -h * y * m12, h * a, b, h


def perspective_matrix(xp: Any, terms: PerspectiveTerms, space: ClipSpace, out: Array | None = None) -> Array:
    """The ``(*, 4, 4)`` matrix of ``terms`` in ``space`` (clip = P @ [x, y, z, 1]), written
    into the zero-filled ``out`` when given."""
    a, b = depth_row(xp, terms.near, terms.far, space)
    entries = perspective_entries(*terms[:5], a, b, space.forward_sign, space.y_sign)
    return assemble(xp, dict(zip(ENTRY_INDEX, entries, strict=True)), (4, 4), like=terms.m00, out=out)


PACK_4X4: Callable[..., None] = struct.Struct("=16d").pack_into  # numpy arrays are writable buffers
"""``PACK_4X4(out, 0, *values)``: 16 Python floats, row-major, into a C-contiguous float64
``(4, 4)`` numpy array, in one call (the scalar paths' way to fill their matrix)."""


_ZEROS = ((0, 3), (1, 0), (1, 3), (2, 0), (2, 1), (3, 0), (3, 1), (3, 3))
_SUMS = [[1.0, 1.0 if (k // 4, k % 4) in _ZEROS else 0.0] for k in range(16)]
_USED_FLAT = [0, 1, 2, 5, 6, 10, 11]  # m00 m01 m02 m11 m12 A B
_EPS64 = float(np.finfo(np.float64).eps)
_FLOAT64 = np.dtype(np.float64)
_isfinite = math.isfinite


def image_terms(Q00: Any, Q01: Any, Q02: Any, Q11: Any, Q12: Any, h: float, y: float) -> tuple[Any, ...]:
    """``(m00, m01, m02, m11, m12)`` (OpenGL form) of a matrix's entries scaled to P[3, 2] = h."""
    return Q00, Q01, -h * Q02, y * Q11, -h * y * Q12


def inverse_planes(a: Any, b: Any, z_near: float, z_far: float) -> tuple[Any, Any]:
    """``(1/near, 1/far)`` of the depth row terms ``a = h P[2, 2]``, ``b = P[2, 3]`` (scaled)."""
    return (z_near - a) / b, (z_far - a) / b


def far_slack(eps: float, a: Any, b: Any, z_far: float) -> Any:
    """How far below zero 1/far may land for an infinite or enormous far plane."""
    return 64 * eps * (abs(a) + abs(z_far)) / abs(b)


def perspective_terms_scalar(P: object, signs: tuple[float, float, float, float]) -> tuple[float, ...] | None:
    """:func:`perspective_terms` of one float64 numpy ``(4, 4)`` matrix in Python floats, as
    ``(m00, m01, m02, m11, m12, near, far)`` for the clip space of ``signs`` (:func:`signs`),
    or ``None`` when ``P`` is anything else or is not plainly valid (structural entries not
    exactly zero, a failed rule): the array path then decides and names the error."""
    if type(P) is not np.ndarray or P.dtype is not _FLOAT64 or P.shape != (4, 4):
        return None
    (Q00, Q01, Q02, z03), (z10, Q11, Q12, z13), (z20, z21, Q22, Q23), (z30, z31, w, z33) = P.tolist()
    # a finite sum means finite entries; the eight entries no camera produces exactly zero
    if (z03 or z10 or z13 or z20 or z21 or z30 or z31 or z33) or not _isfinite(
        Q00 + Q01 + Q02 + Q11 + Q12 + Q22 + Q23 + w
    ):
        return None
    h, y, z_near, z_far = signs
    scale = w * h
    if scale == 0:
        return None
    m00, m01, m02, m11, m12 = image_terms(Q00 / scale, Q01 / scale, Q02 / scale, Q11 / scale, Q12 / scale, h, y)
    a, b = h * (Q22 / scale), Q23 / scale
    if not (m00 > 0 and m11 > 0 and b != 0):
        return None
    inverse_near, inverse_far = inverse_planes(a, b, z_near, z_far)
    if not (inverse_near > 0 and -far_slack(_EPS64, a, b, z_far) <= inverse_far < inverse_near):
        return None
    return m00, m01, m02, m11, m12, 1 / inverse_near, 1 / inverse_far if inverse_far > 0 else math.inf


def perspective_terms(
    P: Array, space: ClipSpace, name: str = "P", *, mirrored_ok: bool = False
) -> tuple[Any, PerspectiveTerms]:
    """Recover :class:`PerspectiveTerms` from a ``(*, 4, 4)`` matrix built for ``space``.

    ``P`` may carry any non-zero homogeneous scale. Entries that no perspective camera
    produces must vanish (to 64 ulp of the sum of its entries' magnitudes); the focal terms must be
    positive (non-zero with ``mirrored_ok``, as glFrustum allows l > r or b > t) and the
    planes must satisfy 0 < near < far <= inf. Returns ``(xp, terms)``.
    """
    xp, (P,) = coerce([P], [name])
    check_shape(P, (4, 4), name)
    h = space.forward_sign
    flat = xp.reshape(P, (*P.shape[:-2], 16))
    # one matrix product gives, per matrix, the sum of all |entries| (finite iff every entry
    # is) and the sum of the |entries| that must vanish; exact per-entry tests, which name
    # the entry, run only when these bounds fail
    with np.errstate(over="ignore", invalid="ignore"):  # NaN or overflow: the exact tests below name it
        sums = xp.matmul(xp.abs(flat), xp.asarray(_SUMS, dtype=flat.dtype, device=device_of(flat)))
    total, structural = sums[..., 0], sums[..., 1]
    if not bool(xp.all(xp.isfinite(total))):
        check_rule(xp, xp.isfinite(P), P, name, "have finite entries")
    scale = flat[..., 14] * h
    check_rule(
        xp,
        scale != 0,
        P[..., 3, 2],
        f"{name}{{}}[3, 2]",
        "be non-zero in a perspective matrix (a zero there is an orthographic matrix)",
    )
    allowed = 64 * epsilon(xp, P) * total  # "zero": within 64 ulp of the sum of all |entries|
    if not bool(xp.all(structural <= allowed)):
        for i, j in _ZEROS:
            entry = P[..., i, j]
            check_rule(
                xp,
                xp.abs(entry) <= allowed,
                entry / scale,
                f"{name}{{}}[{i}, {j}]",
                f"be zero in a perspective projection of this form (after scaling {name}[3, 2] to {h:+.0f})",
            )
    Q00, Q01, Q02, Q11, Q12, Q22, Q23 = (flat[..., k] / scale for k in _USED_FLAT)
    y = space.y_sign
    m00, m01, m02, m11, m12 = image_terms(Q00, Q01, Q02, Q11, Q12, h, y)
    if mirrored_ok:
        check_rule(xp, m00 != 0, Q00, f"{name}{{}}[0, 0]", "be non-zero (left == right)")
        check_rule(xp, m11 != 0, Q11, f"{name}{{}}[1, 1]", "be non-zero (bottom == top)")
    else:
        check_rule(
            xp,
            m00 > 0,
            Q00,
            f"{name}{{}}[0, 0]",
            f"be positive (a mirrored x axis is no pinhole camera; after scaling {name}[3, 2] to {h:+.0f} "
            "for this handedness, a negative value also means the matrix has the other handedness)",
        )
        flip_hint = "down" if space.ndc_y == "up" else "up"
        check_rule(
            xp,
            m11 > 0,
            Q11,
            f"{name}{{}}[1, 1]",
            f"be {'positive' if y > 0 else 'negative'} for NDC y {space.ndc_y} "
            f"(a matrix with the other sign was built for ndc_y='{flip_hint}')",
        )
    z_near, z_far = space.ndc_depth_near_far
    a, b = h * Q22, Q23
    check_rule(xp, b != 0, b, f"{name}{{}}[2, 3]", "be non-zero (near and far planes are not recoverable)")
    inverse_near, inverse_far = inverse_planes(a, b, z_near, z_far)
    check_rule(
        xp,
        inverse_near > 0,
        lambda: reciprocal(xp, inverse_near),
        "near",
        f"be positive (recovered from {name}[2, 2] and {name}[2, 3] for depth range "
        f"{space.depth_range}{', reversed' if space.reversed_z else ''})",
    )
    # 1/far may land a few ulp below zero for an infinite or enormous far plane
    slack = far_slack(epsilon(xp, P), a, b, z_far)
    check_rule(
        xp,
        (inverse_far >= -slack) & (inverse_far < inverse_near),
        lambda: reciprocal(xp, inverse_far),
        "far",
        f"be greater than near (recovered from {name}[2, 2] and {name}[2, 3])",
    )
    near = 1 / inverse_near
    far = reciprocal(xp, xp.where(inverse_far > 0, inverse_far, 0.0))
    return xp, PerspectiveTerms(m00, m01, m02, m11, m12, near, far)
