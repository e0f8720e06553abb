"""Fused numpy kernels of the batch conversions, evaluated block by block (cache-sized).

Each kernel evaluates the formulas of the array-API path it stands for
(:func:`camcal.projection.camera_terms`, :func:`camcal._perspective.perspective_entries`,
:func:`camcal._perspective.depth_row`, :func:`camcal._perspective.perspective_terms`,
:func:`camcal.view_projection.view_projection_rows`) with the same IEEE operations in the same
order, so its results are bit for bit theirs and the scalar path's
(tests/test_scalar_path.py, tests/test_kernels.py). What changes is how they are evaluated:

- results are written straight into a preallocated output, structure-of-arrays temporaries
  are contiguous rows of the block;
- a factor that is exactly ±1 (a handedness or y sign) becomes an exact negation or nothing,
  and ``x + 0.0`` (which turns -0.0 into 0.0) is fused into the write;
- work that depends only on a plane or a sign shared by the whole batch is done once;
- validation is a few whole-block reductions (a minimum, a maximum, a finite sum, a bitwise
  OR for entries that must be exactly zero) that accept no input the element-wise rules
  refuse; when one fails, the element-wise check of :mod:`camcal._checks` runs on the block,
  names the first failing element or accepts what the reduction could not decide.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ._backend import reciprocal
from ._checks import check_near_far, rotation_tolerance, rotations_plainly_valid
from ._perspective import _ZEROS, check_depth_terms, depth_row, far_slack
from .conventions import ClipSpace

__all__ = ["BlockCamera", "flat", "matrix_terms_into", "plane_terms", "projection_into", "view_projection_into"]

Float = Any  # a numpy array or numpy scalar of a floating dtype


class BlockCamera(NamedTuple):
    """One block's cameras as the kernels take them: ``fx, fy, px, py, w, h, s`` with the
    principal point deferred (p = c + 1/2 - o, o the pixel convention's offset), and the
    depth row terms ``a, b`` (:func:`plane_terms`); each of batch ``(m,)`` or a scalar."""

    fx: Float
    fy: Float
    px: Float
    py: Float
    w: Float
    h: Float
    s: Float
    a: Float
    b: Float


def flat(value: np.ndarray, batch: tuple[int, ...], tail: tuple[int, ...] = ()) -> np.ndarray:
    """``value`` ``(*, *tail)`` broadcast to ``(*batch, *tail)`` with the batch axes flattened
    into one (a single value without a tail as a 0-d array)."""
    count = math.prod(batch)
    if value.shape == (count, *tail):
        return value
    if not tail and value.size == 1:
        return value.reshape(())
    return np.broadcast_to(value, (*batch, *tail)).reshape(count, *tail)


def _write(value: Float, sign: float, out: np.ndarray) -> None:
    """``out[...] = sign * value + 0.0`` for ``sign`` = ±1, in one operation (0.0 - x is
    -x + 0.0 bit for bit, signed zeros included)."""
    if sign > 0:
        np.add(value, 0.0, out=out)
    else:
        np.subtract(0.0, value, out=out)


def near_far_ok(n: np.ndarray, f: np.ndarray) -> bool:
    """``0 < near < inf`` and ``far > near`` everywhere, as two reductions (NaN fails; a near
    plane below a far plane is finite)."""
    return bool(n.size == 0 or f.size == 0 or (n.min() > 0 and (f > n).all()))


def plane_terms(n: np.ndarray, f: np.ndarray, space: ClipSpace) -> tuple[Float, Float]:
    """:func:`camcal._checks.check_near_far` and :func:`camcal._perspective.depth_row`'s
    ``(A / h, B)`` of near and far (numpy): without ``where`` when every far plane is finite."""
    if not near_far_ok(n, f):
        check_near_far(np, n, f)
    z_near, z_far = space.ndc_depth_near_far
    if f.size and f.max() < math.inf:  # every far plane finite: depth_terms as they are
        span = f - n
        with np.errstate(over="ignore"):  # f n past float64's range: refused by name below
            a, b = (z_far * f - z_near * n) / span, (z_near - z_far) * f * n / span
        check_depth_terms(np, b, f)
        return a, b
    with np.errstate(over="ignore", invalid="ignore"):
        return depth_row(np, n, f, space)


def shared_plane_terms(arrays: list[Any], space: ClipSpace) -> tuple[tuple[Float, Float] | None, np.dtype]:
    """For :func:`camcal.projection.camera_arrays` ``arrays`` (near, far at 7 and 8): the
    :func:`plane_terms` of planes that the whole batch shares (checked once), else ``None``
    (each block checks its own), and the result dtype."""
    n, f = arrays[7], arrays[8]
    shared = plane_terms(n, f, space) if n.size == 1 and f.size == 1 else None
    return shared, np.result_type(*arrays)


def projection_into(out: np.ndarray, camera: BlockCamera, space: ClipSpace) -> np.ndarray:
    """The render projection matrices of ``camera``, written into the zero-filled ``out``
    ``(*, 4, 4)``: :func:`camcal.projection.camera_terms`, then
    :func:`camcal._perspective.perspective_entries`, each entry + 0.0."""
    fx, fy, px, py, w, h, s, a, b = camera
    hand, y = space.forward_sign, space.y_sign
    np.divide(2 * fx, w, out=out[..., 0, 0])  # m00 = 2 fx / w >= +0: + 0.0 changes nothing
    _write((0.0 - 2 * s) / w, 1.0, out[..., 0, 1])
    _write((w - 2 * px) / w, -hand, out[..., 0, 2])
    if y > 0:
        np.divide(2 * fy, h, out=out[..., 1, 1])  # likewise m11 >= +0
    else:
        _write(2 * fy / h, -1.0, out[..., 1, 1])
    _write((2 * py - h) / h, -hand * y, out[..., 1, 2])
    _write(a, hand, out[..., 2, 2])
    _write(b, 1.0, out[..., 2, 3])
    out[..., 3, 2] = hand + 0.0
    return out


def _rotations_plain(r: np.ndarray, tolerance: float) -> bool:
    """True when every matrix of a block is a rotation by
    :func:`camcal._checks.check_rotation`'s rule (max |RRᵀ - I| <= ``tolerance``,
    determinant > 0); ``r`` ``(3, 3, m)`` holds the entries R[i, k] as rows (structure of
    arrays). False says only "not plainly" (the caller's check decides and names the matrix).

    A sufficient test in fewer operations than the six Gram entries and the determinant
    (:func:`camcal._checks.rotations_plainly_valid`, which decides when it fails): with
    ε = tolerance/8, |r0|² - 1, |r1|² - 1, r0 · r1 within ±ε and every entry of r2 - r0 × r1
    within ±ε. Then c = r0 × r1 has | |c|² - 1 | <= 2ε + ε², so |r2|² - 1 is within
    2ε + ε² + 2√3 ε (1 + ε) + 3ε² < 0.69 tolerance, r0 · r2 = r0 · (r2 - c) and r1 · r2
    within √3 ε (1 + ε), and det R = c · r2 >= 1 - 2ε - ε² - √3 ε (1 + ε) > 0; the rounding
    of either computation (a few ulp of numbers below 2) is far inside the margins. NaN,
    inf and overflow fail every bound. Float64 and float32 only (other dtypes: the full test).
    The caller holds ``np.errstate(all="ignore")`` (a huge or NaN entry overflows quietly).
    """
    if r.dtype != np.float64 and r.dtype != np.float32:
        return rotations_plainly_valid(r, tolerance)
    margin = tolerance / 8
    (a, b, c), (d, f, g) = r[:2]
    m = r.shape[-1]
    bounds = np.empty((6, m), dtype=r.dtype)  # |r0|² - 1, |r1|² - 1, r0 · r1, r2 - r0 × r1
    term = np.empty((2, m), dtype=r.dtype)
    norms = bounds[:2]
    np.multiply(r[:2, 0], r[:2, 0], out=norms)
    np.multiply(r[:2, 1], r[:2, 1], out=term)
    norms += term
    np.multiply(r[:2, 2], r[:2, 2], out=term)
    norms += term
    norms -= 1.0
    dot = bounds[2]
    np.multiply(a, d, out=dot)
    np.multiply(b, f, out=term[0])
    dot += term[0]
    np.multiply(c, g, out=term[0])
    dot += term[0]
    cross = bounds[3:]  # r0 × r1 = (b g - c f, c d - a g, a f - b d)
    for k, (x, y, u, v) in enumerate(((b, g, c, f), (c, d, a, g), (a, f, b, d))):
        np.multiply(x, y, out=cross[k])
        np.multiply(u, v, out=term[0])
        cross[k] -= term[0]
    np.subtract(r[2], cross, out=cross)
    if not (bounds.max() <= margin and bounds.min() >= -margin):
        return rotations_plainly_valid(r, tolerance)
    return True


def view_projection_into(
    out: np.ndarray, camera: BlockCamera, R: np.ndarray, t: np.ndarray, space: ClipSpace, checked: Callable[[], Any]
) -> np.ndarray:
    """P · V of one block, ``out`` ``(m, 4, 4)`` for ``R`` ``(m, 3, 3)``, ``t`` ``(m, 3)``
    and ``camera`` of batch ``(m,)`` or ``()``; checks every ``R``: when they are not
    plainly rotations, ``checked()`` runs :func:`camcal._checks.check_rotation` on them as the
    caller holds them (naming the first that is not one). Called under
    ``np.errstate(all="ignore")``, once for all blocks (:func:`_rotations_plain`).

    :func:`camcal.view_projection.view_projection_rows` on V's rows v0 = r0, v1 = -r1,
    v2 = h r2 (r_i = [R_i, t_i]) with the signs folded into P's entries, which is exact:
    M0 = m00 r0 + (-m01) r1 + (-m02) r2, M1 = (-y m11) r1 + (-y m12) r2, M2 = a r2 (+ b at
    [2, 3]), M3 = r2, in structure-of-arrays rows of the block.
    """
    m = R.shape[0]
    dtype = out.dtype
    # result[i] will be row i of M; rows 0..2 of V = [R | t] first sit in result[1..3]
    result = np.empty((4, 4, m), dtype=dtype)
    rows = result[1:]
    rows[:, :3] = R.transpose(1, 2, 0)
    rows[:, 3] = t.T
    if not _rotations_plain(rows[:, :3], rotation_tolerance(dtype)):
        checked()
    fx, fy, px, py, w, h, s, a, b = camera
    y = space.y_sign
    # coefficients of r1 and r2 in M0 and M1: [[-m01, -m02], [-y m11, -y m12]] (a shared
    # camera's stay scalars); a negated coefficient of a later term becomes a subtraction of
    # its term, bit for bit the same (x + (-q) r is x - q r)
    term = np.empty((4, m), dtype=dtype)  # one c_ij r_(j+1) at a time, in cache
    np.multiply(rows[0], 2 * fx / w, out=result[0])  # M0 over r0 (in result[1])
    np.multiply(rows[1], (0.0 - 2 * s) / w, out=term)
    result[0] -= term
    np.multiply(rows[2], (w - 2 * px) / w, out=term)
    result[0] -= term
    if y > 0:  # M1 over r0 (no longer needed)
        np.multiply(rows[1], np.negative(2 * fy / h), out=result[1])
        np.multiply(rows[2], (2 * py - h) / h, out=term)
        result[1] -= term
    else:
        np.multiply(rows[1], 2 * fy / h, out=result[1])
        np.multiply(rows[2], (2 * py - h) / h, out=term)
        result[1] += term
    np.multiply(rows[2], a, out=result[2])  # M2 over r1, from r2
    result[2, 3] += b
    # M3 = r2, already in result[3]
    out.reshape(m, 16)[...] = result.reshape(16, m).T
    return out


_STRUCTURAL = [k for k in range(16) if (k // 4, k % 4) in _ZEROS]  # row-major indices of _ZEROS
_MAGNITUDE_BITS: dict[int, np.unsignedinteger[Any]] = {  # every bit of a float but its sign, by item size
    2: np.uint16(0x7FFF),
    4: np.uint32(0x7FFF_FFFF),
    8: np.uint64(0x7FFF_FFFF_FFFF_FFFF),
}


def _structural_zero(flat: np.ndarray) -> bool:
    """Every entry of ``flat`` ``(m, 16)`` (row-major 4x4 matrices) that must vanish in a
    perspective matrix (:data:`camcal._perspective._ZEROS`) is exactly ±0 (NaN is not), in one
    contiguous reduction: the bitwise OR of every matrix's entries, read as unsigned integers
    :data:`_OR_ROW` matrices to a row (an entry's position in a row is k mod 16), has no
    magnitude bit where an entry must vanish. False for other layouts and dtype sizes."""
    mask = _MAGNITUDE_BITS.get(flat.itemsize)
    if mask is None or not flat.flags.c_contiguous:
        return False
    bits = flat.view(mask.dtype)
    whole = bits.shape[0] // _OR_ROW * _OR_ROW
    ors = np.bitwise_or.reduce(bits[:whole].reshape(-1, 16 * _OR_ROW), axis=0).reshape(_OR_ROW, 16)
    ors = np.bitwise_or.reduce(np.concatenate([ors, bits[whole:]]), axis=0)
    return not (ors[_STRUCTURAL] & mask).any()


_OR_ROW = 512  # matrices per row of _structural_zero's reduction: long rows, few inner loops


def matrix_terms_into(
    out: tuple[np.ndarray, ...],
    P: np.ndarray,
    w: Float,
    h: Float,
    offset: float,
    space: ClipSpace,
    checked: Callable[[], Any],
) -> None:
    """``(fx, fy, cx, cy, skew, near, far)`` of a block of render projection matrices ``P``
    ``(m, 4, 4)`` written into the seven ``(m,)`` arrays ``out`` (the skew, ``out[4]``,
    zero-filled by the caller: it is written only where a matrix has a skew term):
    :func:`camcal._perspective.perspective_terms`, then
    :func:`camcal.projection.camera_from_terms`, the same operations. Its checks are block
    reductions that imply the element-wise rules: the entries that must vanish are exactly ±0
    (:func:`_structural_zero`); the seven quotients by P[3, 2] have a finite sum, so every
    entry is finite and P[3, 2] is non-zero (an infinite P[3, 2] makes m00 zero or NaN); the
    signs and planes as minima. When one fails, ``checked()`` runs ``perspective_terms`` on
    the block as the caller holds it: it names the matrix by its index there, or accepts what
    the reductions could not (an entry within its tolerance of zero, a sum that overflows),
    and gives its terms. Called under ``np.errstate(all="ignore")``, once for all blocks."""
    m = P.shape[0]
    dtype = P.dtype
    hand, y = space.forward_sign, space.y_sign
    z_near, z_far = space.ndc_depth_near_far
    flat = P.reshape(m, 16)
    plain = _structural_zero(flat)
    if plain:
        scale = flat[:, 14] * hand
        q = np.empty((7, m), dtype=dtype)
        for rows, columns in ((slice(0, 3), slice(0, 3)), (slice(3, 5), slice(5, 7)), (slice(5, 7), slice(10, 12))):
            np.divide(flat[:, columns].T, scale, out=q[rows])
        m00, m01, m02, m11, m12, q22, b = q
        if hand > 0:  # m02 = -h Q02, m12 = -h y Q12: exact negations
            m02 = np.negative(m02)
        if y < 0:
            m11 = np.negative(m11)
        if -hand * y < 0:
            m12 = np.negative(m12)
        a = q22 if hand > 0 else np.negative(q22)
        plain = bool(np.isfinite(q.sum()) and m00.min() > 0 and m11.min() > 0 and b.all())
    if plain:
        inverse_near = (z_near - a) / b
        inverse_far = (z_far - a) / b
        lowest = inverse_far.min()
        plain = bool(
            inverse_near.min() > 0
            and (lowest >= 0 or np.all(inverse_far >= -far_slack(float(np.finfo(dtype).eps), a, b, z_far)))
            and np.all(inverse_far < inverse_near)
        )
    if not plain:  # the element-wise checks name the matrix (or accept what the bounds could not)
        terms = [np.reshape(v, -1) for v in checked()]
        m00, m01, m02, m11, m12 = terms[:5]
        np.copyto(out[5], terms[5])
        np.copyto(out[6], terms[6])
    else:
        np.divide(1, inverse_near, out=out[5])
        if lowest > 0:
            np.divide(1, inverse_far, out=out[6])
        else:
            np.copyto(out[6], reciprocal(np, np.where(inverse_far > 0, inverse_far, 0.0)))
    fx, fy, cx, cy, skew = out[:5]
    # camera_from_terms: m00 w / 2, m11 h / 2, ..., with x / 2 as x * 0.5 (the same correctly
    # rounded value for every x) and x - 0.0 (x, signed zeros included) left out
    np.multiply(m00, w, out=fx)
    fx *= 0.5
    np.multiply(m11, h, out=fy)
    fy *= 0.5
    np.subtract(1, m02, out=cx)  # w (1 - m02) / 2 - offset
    cx *= w
    cx *= 0.5
    np.add(1, m12, out=cy)  # h (1 + m12) / 2 - offset
    cy *= h
    cy *= 0.5
    if offset != 0.0 or math.copysign(1.0, offset) < 0:  # x - (+0.0) is x; x - (-0.0) is x + 0.0
        cx -= offset
        cy -= offset
    if m01.any():
        np.multiply(m01, w, out=skew)  # 0.0 - m01 w / 2
        skew *= 0.5
        np.subtract(0.0, skew, out=skew)
    # else 0.0 - (±0 w) / 2 is +0.0, whatever the signs: skew stays as given (zero-filled)
