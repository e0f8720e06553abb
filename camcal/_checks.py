"""Validation: every argument check of camcal, each raising :class:`CamcalError` naming the
value, the rule it breaks and, for a batch, the index of the first element that breaks it.

One rule per kind of value:

- numbers: real-valued (integer or floating) numbers or arrays; a boolean is never a number
  (``True``, ``np.True_``, boolean arrays and tensors are refused);
- flags: exactly ``True`` or ``False`` (:func:`check_flag`);
- choices: case-insensitive strings among a listed set (:func:`check_choice`);
- shapes: ``(*, *tail)`` (:func:`check_shape`, the one place that says "must have shape");
- batches: a message names ``name[i, j]``, the first failing element of the whole batch, also
  when :func:`camcal._backend.in_blocks` evaluates it block by block (:func:`block_offset`).

This module imports only numpy and :mod:`camcal.errors`; ``xp`` arguments are array-API
namespaces (numpy or array-api-compat's torch).
"""

from __future__ import annotations

import contextlib
import errno
import math
import operator
import os
import sys
from collections.abc import Callable, Sequence
from contextvars import ContextVar
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CamcalError

__all__ = [
    "ROTATION_TOLERANCE",
    "block_offset",
    "check_broadcast",
    "check_choice",
    "check_finite",
    "check_flag",
    "check_image_size",
    "check_instance",
    "check_integer",
    "check_intrinsics",
    "check_near_far",
    "check_number",
    "check_number_dtype",
    "check_path",
    "check_planes",
    "check_positive",
    "check_positive_scalar",
    "check_rank",
    "check_rotation",
    "check_rule",
    "check_scalar",
    "check_scene_bounds",
    "check_shape",
    "check_whole",
    "excerpt",
    "first_failure",
    "first_index",
    "host",
    "indexed",
    "real_array",
    "rotation_tolerance",
    "rotations_plainly_valid",
]

ROTATION_TOLERANCE = 1e-5
"""How far from orthonormal a rotation matrix may be: max |RRᵀ - I| over its entries.

Loose enough for matrices stored with 7 significant digits (KITTI, ROS files), tight
enough to reject anything that is not meant to be a rotation."""

# (start, batch shape, block length) of the block being evaluated by in_blocks, if any (a
# context variable: each thread of camcal.threads.run_blocks evaluates its own block)
_BLOCK: ContextVar[tuple[int, tuple[int, ...], int] | None] = ContextVar("camcal_block", default=None)


def excerpt(value: object, limit: int = 60) -> str:
    """``repr(value)`` on one line (an array's line breaks and padding folded into single
    spaces), shortened to about ``limit`` characters with its length noted.

    Use it for every value a message quotes, so a 1 MB token gives a short message.

    >>> excerpt("x" * 1000, 20)
    "'xxxxxx…xxxxxx' (1000 characters)"
    >>> excerpt(1.5), excerpt(10**5000), excerpt(np.eye(2))
    ('1.5', 'an integer of 16610 bits', 'array([[1., 0.], [0., 1.]])')
    """
    try:
        text = repr(value)
    except ValueError:  # an int past Python's digit limit for str()
        return f"an integer of {value.bit_length()} bits" if isinstance(value, int) else type(value).__name__
    if not isinstance(value, str):
        text = " ".join(text.split())
    if len(text) <= limit:
        return text
    half = max(1, (limit - 6) // 2)
    length = f" ({len(value)} characters)" if isinstance(value, str) else f" ({len(text)} characters as text)"
    return f"{text[:half]}…{text[-half:]}{length}"


class block_offset:  # lower case: a context manager used as a function, ``with block_offset(...)``
    """Within this context, an index found by :func:`first_index` in an array whose leading
    axis has ``length`` (the block's rows, ``start`` … ``start + length - 1`` of the flattened
    ``batch``) is reported as the index in the whole ``batch``."""

    __slots__ = ("entry", "token")

    def __init__(self, start: int, batch: tuple[int, ...], length: int) -> None:
        self.entry = (start, batch, length)

    def __enter__(self) -> None:
        self.token = _BLOCK.set(self.entry)

    def __exit__(self, *exc: object) -> None:
        _BLOCK.reset(self.token)


def _local_index(xp: Any, bad: Any) -> tuple[int, ...]:
    """The index of the first ``True`` of ``bad`` in ``bad`` itself (``()`` for a scalar)."""
    shape = tuple(bad.shape)
    if not shape:
        return ()
    position = int(xp.nonzero(xp.reshape(bad, (-1,)))[0][0])
    return tuple(int(i) for i in np.unravel_index(position, shape))


def first_index(xp: Any, bad: Any) -> tuple[int, ...]:
    """The index of the first ``True`` of ``bad`` (``()`` for a scalar), in the whole batch
    when inside :func:`block_offset`."""
    index = _local_index(xp, bad)
    shape = tuple(bad.shape)
    block = _BLOCK.get()
    if block is not None and index:
        start, batch, length = block
        if shape[0] == length:  # the leading axis is the flattened batch
            outer = tuple(int(i) for i in np.unravel_index(start + index[0], batch)) if batch else ()
            return outer + index[1:]
    return index


def indexed(name: str, index: tuple[int, ...]) -> str:
    """``"name[i, j]"`` (``"name"`` for ``()``); a ``{}`` in ``name`` marks where the index
    goes: ``"P{}[0, 3]"`` → ``"P[7][0, 3]"``."""
    where = f"[{', '.join(map(str, index))}]" if index else ""
    return name.format(where) if "{}" in name else name + where


def first_failure(xp: Any, bad: Any, value: Any, name: str) -> str:
    """``"name[i, j] = v"`` for the first ``True`` of ``bad`` (``"name = v"`` for a scalar);
    ``v`` as the Python float, or int for an integer array (an index, a pixel count)."""
    shown = xp.broadcast_to(value, tuple(bad.shape))[_local_index(xp, bad)]
    shown = shown.item() if hasattr(shown, "item") else shown
    if type(shown) is not int:
        shown = float(shown)
    return f"{indexed(name, first_index(xp, bad))} = {shown!r}"


def check_rule(xp: Any, ok: Any, value: Any | Callable[[], Any], name: str, rule: str) -> None:
    """Raise ``CamcalError("<name> must <rule>; got <name>[i] = v")`` unless ``ok`` holds
    everywhere; the message names the first failing batch element. ``value`` may be a
    function that computes the values to show, called only when the rule fails.

    >>> check_rule(np, np.array([True, False]), np.array([1.0, -2.0]), "fx", "be positive")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: fx must be positive; got fx[1] = -2.0
    """
    if not bool(xp.all(ok)):
        if callable(value):
            value = value()
        raise CamcalError(f"{name.format('')} must {rule}; got {first_failure(xp, ~xp.asarray(ok), value, name)}")


def _within(value: Any, low: float, high: float) -> bool:
    """``low < value < high`` everywhere for a non-empty numpy float array, as a minimum and
    a maximum (a NaN makes both NaN: False); False for anything else (the caller then checks
    element by element)."""
    return (
        type(value) is np.ndarray
        and value.dtype.kind == "f"
        and value.size > 0
        and bool(value.min() > low)
        and bool(value.max() < high)
    )


def check_finite(xp: Any, value: Any, name: str) -> None:
    """``value`` finite everywhere (no NaN, no ±inf)."""
    if not _within(value, -math.inf, math.inf):
        check_rule(xp, xp.isfinite(value), value, name, "be finite")


def check_positive(xp: Any, value: Any, name: str) -> None:
    """``value`` positive and finite everywhere."""
    if not _within(value, 0.0, math.inf):
        check_rule(xp, xp.isfinite(value) & (value > 0), value, name, "be positive and finite")


def check_whole(xp: Any, value: Any, name: str, *, positive: bool = False) -> None:
    """``value`` a whole number everywhere (and positive with ``positive``), e.g. pixels."""
    ok = xp.isfinite(value) & (value > 0) if positive else xp.isfinite(value)
    safe = xp.where(ok, value, 0.0)
    ok = ok & (xp.floor(safe) == safe)
    check_rule(xp, ok, value, name, f"be a {'positive ' if positive else ''}whole number of pixels")


def check_near_far(xp: Any, near: Any, far: Any) -> None:
    """0 < near < far <= inf, near finite, neither NaN (messages name the batch element)."""
    check_positive(xp, near, "near")
    ok = far > near  # False for NaN
    check_rule(
        xp,
        ok,
        xp.broadcast_to(far, xp.broadcast_arrays(near, far)[0].shape),
        "far",
        "be greater than near (an infinite far plane is far = inf)",
    )


def check_planes(near: Any, far: Any) -> tuple[float, float]:
    """One camera's near and far planes as Python floats: each one real number (Python,
    numpy or a torch scalar; a boolean or a string is not one) with 0 < near < far <= inf
    (:func:`check_near_far`). The rule of every function that takes one camera's planes.

    >>> check_planes(0.1, np.inf)
    (0.1, inf)
    >>> check_planes(0.1, [5.0])
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: far must be one number; got far = [5.0]
    """
    planes = []
    for name, value in (("near", near), ("far", far)):
        array = real_array(value, name)
        if array.ndim != 0:
            raise CamcalError(f"{name} must be one number; got {name} = {excerpt(value)}")
        planes.append(float(array.reshape(())))
    check_near_far(np, *planes)
    return planes[0], planes[1]


def check_scene_bounds(near: Any, far: Any) -> tuple[np.ndarray, np.ndarray]:
    """A scene's depth bounds (LLFF's poses_bounds, ``Camera.near`` / ``far``,
    ``CameraBatch.near`` / ``far``) as float64 arrays: numbers (a boolean is not one) with
    0 < near < far < inf, the rule of :func:`check_near_far` and a finite far; messages name
    the batch element.

    >>> check_scene_bounds(0.5, 2)
    (array(0.5), array(2.))
    >>> check_scene_bounds(np.array([1.0, 2.0]), np.array([3.0, np.inf]))
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: far must be finite (a scene's depth bound); got far[1] = inf
    """
    near, far = real_array(near, "near"), real_array(far, "far")
    check_near_far(np, near, far)
    check_rule(np, far < math.inf, far, "far", "be finite (a scene's depth bound)")
    return near, far


def check_choice(value: object, name: str, choices: Sequence[str]) -> str:
    """The lower-cased ``value`` if it is one of ``choices``, else a :class:`CamcalError`
    listing them.

    >>> check_choice("OpenCV", "pixel_convention", ("opencv", "corner"))
    'opencv'
    """
    if isinstance(value, str) and value.lower() in choices:
        return value.lower()
    listed = ", ".join(repr(c) for c in choices)
    raise CamcalError(f"{name} must be one of {listed}; got {excerpt(value)}")


def check_flag(value: object, name: str) -> bool:
    """``value`` as a ``bool`` if it is ``True`` or ``False`` (numpy's too), else a
    :class:`CamcalError`: a number is not a flag (``reversed_z=1`` is refused).

    >>> check_flag(np.True_, "reversed_z")
    True
    """
    if isinstance(value, bool | np.bool_):
        return bool(value)
    raise CamcalError(f"{name} must be True or False; got {value!r}")


def check_path(value: object, name: str = "path") -> Path:
    """``value`` as a :class:`pathlib.Path` if it names a file or folder (a ``str`` or an
    ``os.PathLike``), else a :class:`CamcalError`.

    >>> check_path(None)
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: path must be a file name (a str or an os.PathLike); got NoneType
    """
    if not isinstance(value, str | os.PathLike):
        raise CamcalError(f"{name} must be a file name (a str or an os.PathLike); got {type(value).__name__}")
    try:
        os.stat(value)
    except OSError as error:  # a missing file is for the caller to judge; a name too long is not a name
        if error.errno == errno.ENAMETOOLONG:
            raise CamcalError(f"{excerpt(os.fspath(value))}: the file name is too long for the file system") from None
    except ValueError:  # an embedded NUL byte
        raise CamcalError(f"{name} must not contain a NUL character; got {excerpt(os.fspath(value))}") from None
    return Path(value)


def check_image_size(value: Any, name: str = "size", *, largest: int = 65536) -> tuple[int, int]:
    """``value`` as an image size ``(width, height)``: two whole numbers of pixels (Python or
    numpy integers, never a bool) in [1, ``largest``], else a :class:`CamcalError`.

    >>> check_image_size((640, np.int64(480)))
    (640, 480)
    """
    try:
        width, height = value
    except (TypeError, ValueError):
        raise CamcalError(f"{name} must be (width, height); got {excerpt(value)}") from None
    sides = []
    for side, given in (("width", width), ("height", height)):
        number = _integer(given)
        if number is None or not 1 <= number <= largest:
            rule = f"be (width, height), whole numbers of pixels in [1, {largest}]"
            raise CamcalError(f"{name} must {rule}; got {side} = {excerpt(given)}")
        sides.append(number)
    return sides[0], sides[1]


def _integer(value: object) -> int | None:
    """``value`` as an int if it is a Python or numpy integer (never a bool, nor a float such
    as 2.0), else ``None``."""
    if isinstance(value, bool | np.bool_):
        return None
    try:
        return operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        return None


def check_integer(value: object, name: str, low: int, high: int | None = None) -> int:
    """``value`` as an int if it is a Python or numpy integer (never a bool, nor a float
    such as 2.0) in [``low``, ``high``], else a :class:`CamcalError` naming ``name``: the one
    rule for a count, a seed, a size in pixels, a number of bits.

    >>> check_integer(np.int64(3), "subdivisions", 1, 1024)
    3
    >>> check_integer(2.0, "points", 0)
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: points must be an integer >= 0; got points = 2.0
    """
    number = _integer(value)
    if number is None or number < low or (high is not None and number > high):
        bound = f"an integer in [{low}, {high}]" if high is not None else f"an integer >= {low}"
        raise CamcalError(f"{name} must be {bound}; got {name} = {excerpt(value)}")
    return number


def check_scalar(value: object, name: str, rule: str, ok: Callable[[float], bool]) -> float:
    """``value`` as a float if it is one real number (Python or numpy; a boolean is not a
    number) for which ``ok`` holds, else ``CamcalError("<name> must <rule>; got <name> = v")``.
    The one rule for a scalar argument: a tolerance, a sensor width, ``alpha``.

    >>> check_scalar(np.float32(0.5), "alpha", "be a number in [0, 1]", lambda a: 0 <= a <= 1)
    0.5
    >>> check_scalar(True, "alpha", "be a number in [0, 1]", lambda a: 0 <= a <= 1)
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: alpha must be a number in [0, 1]; got alpha = True
    """
    number = math.nan
    if not isinstance(value, bool | np.bool_) and isinstance(value, int | float | np.floating | np.integer):
        try:
            number = float(value)
        except OverflowError:  # an int past float64's range
            number = math.inf if value > 0 else -math.inf
    if not ok(number) or math.isnan(number):
        raise CamcalError(f"{name} must {rule}; got {name} = {excerpt(value)}")
    return number


def check_number(value: Any, name: str) -> float:
    """``value`` as a float if it is one real number, NaN excepted (:func:`check_scalar`).

    >>> check_number(np.int32(3), "near")
    3.0
    """
    return check_scalar(value, name, "be a number", lambda v: True)


def check_tolerance(value: Any, name: str) -> float:
    """``value`` as a float if it is a finite real number >= 0 (:func:`check_scalar`).

    >>> check_tolerance(np.float32(0.5), "tolerance_px")
    0.5
    """
    return check_scalar(value, name, "be a finite number >= 0", lambda v: math.isfinite(v) and v >= 0)


def check_positive_scalar(value: Any, name: str, rule: str = "be a positive finite number") -> float:
    """``value`` as a float if it is a finite real number > 0 (:func:`check_scalar`).

    >>> check_positive_scalar(36, "sensor_width")
    36.0
    """
    return check_scalar(value, name, rule, lambda v: math.isfinite(v) and v > 0)


def check_number_dtype(dtype: Any, name: str, value: object) -> None:
    """``dtype`` (of ``value`` converted to an array) is an integer or floating dtype: a
    boolean is never a number, nor is a string, complex number or object.

    >>> check_number_dtype(np.asarray(True).dtype, "fx", True)
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: fx must be a number; got True (a boolean is not a number)
    """
    if str(dtype) in ("bool", "torch.bool"):
        raise CamcalError(f"{name} must be a number; got {excerpt(value)} (a boolean is not a number)")
    if str(dtype).startswith("torch."):  # a torch dtype: real unless complex
        real = not dtype.is_complex
    else:
        real = np.issubdtype(dtype, np.integer) or np.issubdtype(dtype, np.floating)
    if not real:
        raise CamcalError(f"{name} must be a real number or an array of real numbers; got {excerpt(value)}")


def host(value: Any) -> np.ndarray:
    """``value`` as a numpy array on the host, its dtype kept: a torch tensor is detached and
    copied from its device (one that requires grad converts instead of raising).

    >>> host([1, 2]).dtype
    dtype('int64')
    """
    return np.asarray(value.detach().cpu().numpy() if hasattr(value, "detach") else value)


def real_array(
    value: Any,
    name: str,
    shape: tuple[int | None, ...] | list[tuple[int | None, ...]] | None = None,
    *,
    batched: bool = True,
    finite: bool = False,
) -> np.ndarray:
    """``value`` as a float64 numpy array (a copy) if it holds real numbers: Python, numpy or
    torch (a tensor that requires grad is detached); a boolean, text, a complex number, an
    object or an integer past float64's range is not one (:func:`check_number_dtype`). With
    ``shape``, also :func:`check_shape` (``shape``, ``batched``); with ``finite``, also
    :func:`check_finite`.

    >>> real_array([1, 2], "t").dtype
    dtype('float64')
    >>> real_array(np.array([1 + 2j]), "points")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: points must be a real number or an array of real numbers; got array([1.+2.j])
    """
    try:
        given = host(value)
    except (TypeError, ValueError, OverflowError):  # a ragged list
        raise CamcalError(f"{name} must be an array of numbers; got {excerpt(value)}") from None
    check_number_dtype(given.dtype, name, value)
    array = given.astype(np.float64)
    if shape is not None:
        check_shape(array, shape, name, batched=batched)
    if finite:
        check_finite(np, array, name)
    return array


def check_shape(
    array: Any, tail: tuple[int | None, ...] | list[tuple[int | None, ...]], name: str, *, batched: bool = True
) -> None:
    """``array`` has shape ``(*, *tail)`` (exactly ``tail`` when not ``batched``), else a
    :class:`CamcalError` quoting the shape received. A ``None`` in ``tail`` is an axis of any
    length (spelled ``N``); a list of tails is the shapes that are accepted, in order.

    >>> check_shape(np.zeros((2, 3)), (4, 4), "P")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: P must have shape (*, 4, 4); got shape (2, 3)
    >>> check_shape(np.zeros((5, 2)), (None, 3), "positions", batched=False)
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: positions must have shape (N, 3); got shape (5, 2)
    >>> check_shape(np.zeros((2, 4, 3)), [(None, 4, 4), (None, 3, 3)], "matrices", batched=False)
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: matrices must have shape (N, 4, 4) or (N, 3, 3); got shape (2, 4, 3)
    """
    shape = tuple(array.shape)
    tails = tail if isinstance(tail, list) else [tail]

    def fits(axes: tuple[int, ...], want: tuple[int | None, ...]) -> bool:
        return len(axes) == len(want) and all(w is None or got == w for got, w in zip(axes, want, strict=True))

    for want in tails:
        if batched and len(shape) >= len(want) and fits(shape[len(shape) - len(want) :], want):
            return
        if not batched and fits(shape, want):
            return

    def spelled(want: tuple[int | None, ...]) -> str:
        axes = ", ".join((*("*" if batched else ()), *("N" if n is None else str(n) for n in want)))
        return f"({axes},)" if len(want) == 1 and not batched else f"({axes})"

    names = [spelled(want) for want in tails]
    wanted = names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"
    raise _wrong_shape(name, wanted, shape)


def check_broadcast(arrays: Sequence[Any], names: Sequence[str], tails: Sequence[int] | None = None) -> tuple[int, ...]:
    """The batch shape that ``arrays`` broadcast to (each without its last ``tails[i]`` axes,
    its matrix or vector axes), else a :class:`CamcalError` naming two that do not.

    >>> check_broadcast([np.zeros(2), np.zeros(3)], ["near", "far"])
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: far (batch shape (3,)) does not broadcast with near (batch shape (2,))
    """
    kept = [0] * len(arrays) if tails is None else tails
    shapes = [tuple(a.shape[: len(a.shape) - t]) for a, t in zip(arrays, kept, strict=True)]
    try:
        return np.broadcast_shapes(*shapes)
    except ValueError:
        for i, shape in enumerate(shapes):
            for j in range(i):
                try:
                    np.broadcast_shapes(shapes[j], shape)
                except ValueError:
                    raise CamcalError(
                        f"{names[i]} (batch shape {shape}) does not broadcast with {names[j]} (batch shape {shapes[j]})"
                    ) from None
        raise  # three shapes that broadcast pairwise always broadcast together: not reached


def check_rank(array: object, minimum: int, name: str, shape: str) -> None:
    """``array`` is an array with at least ``minimum`` axes (``shape`` spells them out).

    >>> check_rank(np.zeros(4), 2, "framebuffer", "(H, W, ...)")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: framebuffer must have shape (H, W, ...); got shape (4,)
    """
    got = getattr(array, "shape", None)
    if got is None:
        raise CamcalError(f"{name} must be an array of shape {shape}; got {type(array).__name__}")
    if len(got) < minimum:
        raise _wrong_shape(name, shape, tuple(got))


def _wrong_shape(name: str, wanted: str, shape: tuple[int, ...]) -> CamcalError:
    """The one "must have shape" error of camcal."""
    return CamcalError(f"{name} must have shape {wanted}; got shape {shape}")


def rotation_tolerance(dtype: Any) -> float:
    """max |RRᵀ - I| allowed for a rotation of ``dtype``: :data:`ROTATION_TOLERANCE`, or 100
    machine epsilons of a low-precision dtype."""
    return max(ROTATION_TOLERANCE, 100 * float(np.finfo(dtype).eps))


_ROTATION_BLOCK = 4096  # rotations per block of the numpy test: its rows stay in cache


def _rows(R: np.ndarray) -> np.ndarray:
    """:func:`rotations_plainly_valid`'s ``(3, 3, m)`` entries of ``m`` matrices ``R`` ``(m, 3, 3)``."""
    return np.ascontiguousarray(R.transpose(1, 2, 0))


def rotations_plainly_valid(r: np.ndarray, tolerance: float) -> bool:
    """True when every matrix of a numpy block is a rotation by :func:`check_rotation`'s
    rule. ``r`` ``(3, 3, m)`` holds the entries R[i, k] of m matrices as rows of the block
    (structure of arrays). The same arithmetic as the element-wise test,
    (R_i0 R_j0 + R_i1 R_j1) + R_i2 R_j2 - δ_ij and the determinant r0 · (r1 × r2), with each
    bound tested by a minimum and a maximum of the block (rounding is monotonic, so
    max fl(x - 1) = fl(max x - 1)); NaN, inf and overflow fail. False says only "not
    plainly": :func:`check_rotation` decides and names the matrix.
    """
    with np.errstate(all="ignore"):
        gram = r[:, 0] * r[:, 0]  # R_i · R_i for the three rows at once
        term = r[:, 1] * r[:, 1]
        gram += term
        np.multiply(r[:, 2], r[:, 2], out=term)
        gram += term
        if not (gram.max() - 1.0 <= tolerance and gram.min() - 1.0 >= -tolerance):
            return False
        gram = r[:2, 0] * r[1:, 0]  # R_0 · R_1 and R_1 · R_2
        term = r[:2, 1] * r[1:, 1]
        gram += term
        np.multiply(r[:2, 2], r[1:, 2], out=term)
        gram += term
        if not (gram.max() <= tolerance and gram.min() >= -tolerance):
            return False
        (a, b, c), (d, f, g), (p, q, s) = r
        gram = a * p + b * q  # R_0 · R_2
        gram += c * s
        if not (gram.max() <= tolerance and gram.min() >= -tolerance):
            return False
        # a (f s - g q) - b (d s - g p) + c (d q - f p), with b (g p - d s) = -b (d s - g p) exactly
        cross = f * s
        cross -= g * q
        det = a * cross
        for x, y, u, v, weight in ((g, p, d, s, b), (d, q, f, p, c)):  # + b (g p - d s) + c (d q - f p)
            np.multiply(x, y, out=cross)
            cross -= u * v
            cross *= weight
            det += cross
        return bool(det.min() > 0)


def check_rotation(xp: Any, R: Any, name: str = "R") -> None:
    """Every ``R`` of shape ``(*, 3, 3)`` (already a floating array of ``xp``) is a rotation.

    A rotation is orthonormal (max |RRᵀ - I| <= :data:`ROTATION_TOLERANCE`, or 100 machine
    epsilons of a low-precision dtype) with determinant +1 (not a reflection). The message
    names the first failing batch element. A numpy batch is tested in cache-sized blocks
    (:func:`rotations_plainly_valid`); the element-wise test below runs only to name a failure.

    >>> check_rotation(np, np.diag([1.0, 1.0, -1.0]))
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: R is not a rotation: its determinant is -1 (a reflection); a rotation has determinant +1
    """
    check_shape(R, (3, 3), name)
    tolerance = rotation_tolerance(R.dtype) if xp is np else max(ROTATION_TOLERANCE, 100 * float(xp.finfo(R.dtype).eps))
    if xp is np and R.size:
        flat = R.reshape(-1, 3, 3)
        if all(
            rotations_plainly_valid(_rows(flat[i : i + _ROTATION_BLOCK]), tolerance)
            for i in range(0, len(flat), _ROTATION_BLOCK)
        ):
            return
    # whole-batch tests first (one reduction each); per-matrix values only to name a failure
    if not bool(xp.all(xp.isfinite(R))):
        finite = xp.all(xp.isfinite(xp.reshape(R, (*R.shape[:-2], 9))), axis=-1)
        raise CamcalError(f"{indexed(name, first_index(xp, ~finite))} must be finite")
    # entries beyond ±1 first: no rotation has them, and squaring a 1e308 would overflow
    large = xp.any(xp.reshape(xp.abs(R), (*R.shape[:-2], 9)) > 1 + tolerance, axis=-1)
    if bool(xp.any(large)):
        raise CamcalError(f"{indexed(name, first_index(xp, large))} is not a rotation: it has an entry beyond ±1")
    # R Rᵀ - I entry by entry (rows r_i · r_j - δ_ij): elementwise, no batched 3x3 product
    e = [[R[..., i, k] for k in range(3)] for i in range(3)]
    error = xp.zeros_like(e[0][0])
    for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)):
        entry = xp.abs(e[i][0] * e[j][0] + e[i][1] * e[j][1] + e[i][2] * e[j][2] - (1.0 if i == j else 0.0))
        error = xp.maximum(error, entry)
    _refuse_rotation(
        xp, name, ~(error <= tolerance), error, lambda e: f"max |RRᵀ - I| = {e:.3g} exceeds the tolerance {tolerance:g}"
    )
    # det R = r0 · (r1 × r2) for the rows r0, r1, r2
    (a, b, c), (d, f, g), (p, q, r) = e
    det = a * (f * r - g * q) - b * (d * r - g * p) + c * (d * q - f * p)
    _refuse_rotation(
        xp, name, det <= 0, det, lambda d: f"its determinant is {d:.3g} (a reflection); a rotation has determinant +1"
    )


def _refuse_rotation(xp: Any, name: str, bad: Any, values: Any, why: Callable[[float], str]) -> None:
    """Raise "``name``[i] is not a rotation: ``why(values[i])``" for the first batch element i
    that is ``bad``, if any."""
    if bool(xp.any(bad)):
        picked = values[_local_index(xp, bad)]
        value = float(picked.item() if hasattr(picked, "item") else picked)
        raise CamcalError(f"{indexed(name, first_index(xp, bad))} is not a rotation: {why(value)}")


def check_instance(value: object, kind: type | tuple[type, ...], name: str, *, optional: bool = False) -> None:
    """``value`` is a ``kind`` (one class or a tuple of them; ``None`` too with ``optional``),
    else a :class:`CamcalError` naming what it must be and the type it is (camcal's classes by
    their public name, ``camcal.Camera``).

    >>> check_instance(3.0, (int, str), "label", optional=True)
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: label must be an int or a str (or None); got float
    """
    if isinstance(value, kind) or (optional and value is None):
        return
    kinds = kind if isinstance(kind, tuple) else (kind,)
    names = [_public_name(k) for k in kinds]
    wanted = " or ".join(f"{'an' if n[0] in 'aeiouAEIOU' else 'a'} {n}" for n in names)
    raise CamcalError(f"{name} must be {wanted}{' (or None)' if optional else ''}; got {type(value).__name__}")


def _public_name(kind: type) -> str:
    """A class by the name users import it under: ``camcal.Camera``,
    ``camcal.render.ReferencePlane``; other classes by their own name (``float``)."""
    parts = kind.__module__.split(".")
    if parts[0] != "camcal":
        return kind.__name__
    for depth in range(1, len(parts) + 1):
        module = sys.modules.get(".".join(parts[:depth]))
        if module is not None and getattr(module, kind.__name__, None) is kind:
            return f"{module.__name__}.{kind.__name__}"
    return f"{kind.__module__}.{kind.__name__}"


def check_intrinsics(K: object, name: str = "K") -> None:
    """``K`` is a :class:`camcal.Intrinsics`; a 3x3 camera-matrix array (or anything else)
    gets a :class:`CamcalError` saying how to make one.

    >>> check_intrinsics(np.eye(3))
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: K must be a camcal.Intrinsics; got an array of shape (3, 3): build one with ...
    """
    from .intrinsics import Intrinsics

    if isinstance(K, Intrinsics):
        return
    shape = getattr(K, "shape", None)
    if shape is None and isinstance(K, list | tuple):
        with contextlib.suppress(ValueError, TypeError):
            shape = np.shape(K)
    if shape is not None and tuple(shape)[-2:] == (3, 3):
        got = f"an array of shape {tuple(shape)}"
        raise CamcalError(
            f"{name} must be a camcal.Intrinsics; got {got}: build one with "
            f"camcal.Intrinsics.from_matrix({name}, width, height)"
        )
    kind = f"an array of shape {tuple(shape)}" if shape is not None else f"{type(K).__name__} {K!r}"
    raise CamcalError(
        f"{name} must be a camcal.Intrinsics (camcal.Intrinsics(fx, fy, cx, cy, width, height) or "
        f"camcal.Intrinsics.from_matrix); got {kind}"
    )
