"""Array backend: one code path for numpy and torch (through array-api-compat).

Dtype policy (the same everywhere in camcal):

- Python numbers, lists and integer arrays become float64.
- Floating arrays keep their precision: numpy float32 stays float32, a torch tensor keeps
  its dtype and device, so autograd and the GPU keep working.
- Mixed inputs take the widest floating dtype among the arrays given.
- Torch wins over numpy: when any input is a torch tensor, numpy inputs are moved to its
  device, and the output is a torch tensor.

Nothing here imports torch: a torch tensor can only exist when torch is already imported.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

from ._checks import block_offset, check_number_dtype
from .threads import block_threads, run_blocks, serial

if TYPE_CHECKING:
    import torch

__all__ = [
    "SCALAR_TYPES",
    "Array",
    "as_python",
    "assemble",
    "coerce",
    "dask_blocks",
    "device_of",
    "epsilon",
    "in_blocks",
    "is_dask",
    "is_torch",
    "namespace",
    "reciprocal",
]

Array: TypeAlias = "np.ndarray[Any, Any] | torch.Tensor"
"""A numpy array or a torch tensor (shapes are given as ``(*, ...)`` in docstrings)."""


SCALAR_TYPES = frozenset(
    {int, float, np.float64, np.int64, np.int32, np.int16, np.int8, np.uint64, np.uint32, np.uint16, np.uint8}
)
"""Types that take the scalar fast path: Python numbers (not ``bool``) and numpy scalars that
become float64. The fast path computes with Python floats, which are IEEE float64 exactly as
numpy's float64, in the same operation order as the array kernel: results are bit for bit the
same as a one-element batch's (tests/test_scalar_path.py)."""


def is_dask(value: object) -> bool:
    """True when ``value`` is a dask array (without importing dask)."""
    dask_array = sys.modules.get("dask.array")
    return dask_array is not None and isinstance(value, dask_array.Array)


def dask_blocks(
    fn: Callable[..., Array],
    values: Sequence[object],
    output_tail: tuple[int, ...],
    tails: Sequence[int] | None = None,
) -> Any:
    """``fn(*values)`` for values of which some are dask arrays: a lazy dask array of shape
    ``(*batch, *output_tail)`` evaluated chunk by chunk on numpy blocks (each chunk of the
    broadcast batch is one call of ``fn``, which validates it: an error names the index in its
    chunk). ``tails[i]`` is the number of trailing non-batch axes of ``values[i]`` (2 for a
    matrix; 0 by default), kept whole in every chunk; the batch axes broadcast. Memory stays
    bounded by the chunks in flight, so a reduction of the result (or ``dask.array.store``)
    runs through any batch size, and dask.distributed spreads the chunks over a cluster.
    """
    import dask.array as da

    tails = [0] * len(values) if tails is None else list(tails)
    where = [i for i, v in enumerate(values) if hasattr(v, "shape")]  # arrays; numbers stay Python numbers
    arrays = [da.asarray(values[i]) for i in where]
    kept = [tails[i] for i in where]
    batch = np.broadcast_shapes(*(a.shape[: a.ndim - t] for a, t in zip(arrays, kept, strict=True)))
    floats = [a.dtype for a in arrays if np.issubdtype(a.dtype, np.floating)]
    dtype = np.result_type(*floats) if floats else np.dtype(np.float64)
    ndim = len(batch)
    batch_index = tuple(f"b{j}" for j in range(ndim))
    pairs: list[Any] = []
    for k, (a, t) in enumerate(zip(arrays, kept, strict=True)):
        a = da.broadcast_to(a, (*batch, *a.shape[a.ndim - t :]))
        if t:
            a = a.rechunk(dict.fromkeys(range(ndim, ndim + t), -1))  # the matrix axes in one piece
        pairs += [a, (*batch_index, *(f"t{k}_{j}" for j in range(t)))]
    _, unified = da.core.unify_chunks(*pairs)

    def chunk(*blocks: Array) -> Array:
        given = list(values)
        for i, block in zip(where, blocks, strict=True):
            given[i] = block
        with serial():  # dask runs the chunks in parallel
            return fn(*given)

    out_index = (*batch_index, *(f"o{j}" for j in range(len(output_tail))))
    inputs = [x for a, index in zip(unified, pairs[1::2], strict=True) for x in (a, index)]
    return da.blockwise(
        chunk,
        out_index,
        *inputs,
        new_axes={f"o{j}": size for j, size in enumerate(output_tail)},
        dtype=dtype,
        concatenate=True,
    )


def is_torch(value: object) -> bool:
    """True when ``value`` is a torch tensor (without importing torch)."""
    torch = sys.modules.get("torch")
    return torch is not None and isinstance(value, torch.Tensor)


def namespace(*values: object) -> Any:
    """The array-API namespace for ``values``: array-api-compat's torch namespace when any
    is a tensor, else numpy itself (numpy >= 2 implements the standard; its compat wrapper
    would cost the CLI tens of milliseconds of imports)."""
    tensors = [v for v in values if is_torch(v)]
    if tensors:
        from array_api_compat import array_namespace

        return array_namespace(*tensors)
    return np


def _is_float_array(value: object) -> bool:
    if is_torch(value):
        return bool(value.is_floating_point())  # type: ignore[attr-defined]
    return isinstance(value, np.ndarray | np.generic) and np.issubdtype(value.dtype, np.floating)


def coerce(values: Sequence[object], names: Sequence[str], *, keep_integers: bool = False) -> tuple[Any, list[Array]]:
    """Convert ``values`` to floating arrays of one namespace, dtype and device.

    Returns ``(xp, arrays)``; the arrays are not broadcast against each other. A value that
    is not real-valued numeric raises :class:`CamcalError` naming it (a boolean is not a
    number: :func:`camcal._checks.check_number_dtype`). With ``keep_integers``, numpy integer
    arrays are returned as they are when the common dtype is float64 (a block kernel converts
    each block while it is in cache: exactly, int → float64, inside its first operation).

    >>> xp, (a, b) = coerce([1, np.float32([2.0])], ["a", "b"])
    >>> a.dtype, b.dtype
    (dtype('float32'), dtype('float32'))
    """
    xp = namespace(*values)
    floats = [
        v.dtype if is_torch(v) else xp.asarray(np.zeros((), v.dtype)).dtype  # type: ignore[attr-defined]
        for v in values
        if _is_float_array(v)
    ]
    dtype = xp.result_type(*floats) if floats else xp.float64
    device = next((v.device for v in values if is_torch(v)), None)  # type: ignore[attr-defined]
    arrays = []
    for value, name in zip(values, names, strict=True):
        if is_torch(value):
            check_number_dtype(value.dtype, name, value)  # type: ignore[attr-defined]
            arrays.append(value.to(dtype=dtype, device=device))  # type: ignore[attr-defined]
            continue
        try:
            host = np.asarray(value)
        except (TypeError, ValueError):
            host = np.asarray(None)
        check_number_dtype(host.dtype, name, value)
        if keep_integers and xp is np and dtype == np.float64 and host.ndim and host.dtype.kind in "iu":
            arrays.append(host)
            continue
        if xp is not np and not host.flags.writeable:  # a frozen record's array: torch wants its own
            host = host.copy()
        arrays.append(xp.asarray(host, dtype=dtype, device=device))
    return xp, arrays


def assemble(
    xp: Any, entries: dict[tuple[int, int], Array | float], size: tuple[int, int], like: Array, out: Any = None
) -> Array:
    """A ``(*, m, n)`` matrix that is zero except for ``entries`` (``(row, col) -> value``).

    Array entries broadcast to one batch shape; the output has ``like``'s dtype and device,
    or is ``out`` (zero-filled, of that shape) when given. Writing into one preallocated
    output keeps a million-camera batch near the memory floor and stays differentiable in torch.
    """
    if out is None:
        arrays = [e for e in entries.values() if not isinstance(e, int | float)]
        shape = xp.broadcast_arrays(like, *arrays)[0].shape
        out = xp.zeros((*shape, *size), dtype=like.dtype, device=device_of(like))
    for (row, col), value in entries.items():
        out[..., row, col] = value + 0.0  # + 0.0 turns -0.0 into 0.0
    return out


BLOCK_BYTES = 1 << 20
"""Bytes per block in :func:`in_blocks`, counting the batch-varying inputs and the outputs
written in place (about 8000 cameras' 4x4 float64 matrices): a block, its temporaries and
its slice of the output stay in a core's L2 cache."""

THREADED_BLOCK_SCALE = 4
"""How many times larger a block is when the blocks run on several threads
(:mod:`camcal.threads`), and a batch gets one thread per such block at most: a thread holds
the GIL between numpy's loops, and with blocks of :data:`BLOCK_BYTES` the hand-overs cost more
than the second core gives (P → K of 1e6 matrices: 1 MiB blocks 77 ms on two threads, 60 ms
on one; 4 MiB blocks 49 ms on two; batches of 30,000 cameras: slower on two threads)."""


def in_blocks(
    fn: Callable[..., Any],
    arrays: Sequence[Array],
    tails: Sequence[int],
    output_tail: tuple[int, ...] | None = None,
    *,
    outputs: int = 1,
    block_bytes: int | None = None,
) -> Any:
    """``fn(*arrays)``, evaluated block by block along the flattened batch for large numpy
    batches (the same result, without a pass over main memory per matrix entry).

    ``tails[i]`` is the number of trailing non-batch axes of ``arrays[i]`` (2 for a matrix).
    ``fn`` returns an array or a tuple of arrays whose leading axis is the batch. With
    ``output_tail`` (e.g. ``(4, 4)``, or ``()`` for one value per element) the blocks instead
    fill preallocated, zero-filled outputs in place: ``fn(*block, out=view)`` writes its block of the
    result into ``view`` (a tuple of ``outputs`` views when ``outputs > 1``; ``fn`` called
    without ``out`` returns its result). Arrays of batch size one are passed whole; torch
    tensors are never split (one kernel per op suits the GPU). A :class:`CamcalError` raised
    in a block names the element's index in the whole batch
    (:func:`camcal._checks.block_offset`). ``block_bytes`` (default :data:`BLOCK_BYTES`)
    trades the cache against the per-block cost of a kernel of many operations. The blocks
    run on :func:`camcal.threads.run_blocks`' threads (:data:`THREADED_BLOCK_SCALE` times
    larger when there are several): each block does the same operations on any thread, so
    the result does not depend on the thread count.
    """
    if any(is_torch(a) for a in arrays):
        return fn(*arrays)
    batch = np.broadcast_shapes(*(a.shape[: a.ndim - t] for a, t in zip(arrays, tails, strict=True)))
    count = math.prod(batch)
    row_bytes = sum(
        a.itemsize * math.prod(a.shape[a.ndim - t :])
        for a, t in zip(arrays, tails, strict=True)
        if math.prod(a.shape[: a.ndim - t]) > 1
    )
    if output_tail is not None:
        row_bytes += outputs * np.result_type(*arrays).itemsize * math.prod(output_tail)
    rows = max(1024, (BLOCK_BYTES if block_bytes is None else block_bytes) // max(row_bytes, 1))
    if count <= 2 * rows:
        return fn(*arrays)
    threads = min(block_threads(), count // (rows * THREADED_BLOCK_SCALE))  # a large block each, or one thread
    if threads > 1:
        rows *= THREADED_BLOCK_SCALE
    flat = []
    for a, t in zip(arrays, tails, strict=True):
        if math.prod(a.shape[: a.ndim - t]) == 1:
            flat.append(a.reshape(a.shape[a.ndim - t :]) if t else a.reshape(()))
        else:
            flat.append(np.broadcast_to(a, (*batch, *a.shape[a.ndim - t :])).reshape(count, *a.shape[a.ndim - t :]))
    results: list[np.ndarray] = []
    single = False
    if output_tail is not None:
        dtype = np.result_type(*arrays)
        single = outputs == 1
        # several outputs are rows of one allocation: one stretch of fresh pages to fault in
        results = (
            [np.zeros((count, *output_tail), dtype=dtype)]
            if single
            else list(np.zeros((outputs, count, *output_tail), dtype=dtype))
        )

    def run(start: int) -> Any:
        part = [a[start : start + rows] if a.ndim > t else a for a, t in zip(flat, tails, strict=True)]
        with block_offset(start, batch, min(rows, count - start)):
            if output_tail is None:
                return fn(*part)
            views = tuple(out[start : start + rows] for out in results)
            return fn(*part, out=views[0] if single else views)

    def store(start: int, result: Any) -> None:
        for out, r in zip(results, result if isinstance(result, tuple) else (result,), strict=True):
            out[start : start + rows] = r

    starts = range(0, count, rows)
    if output_tail is None:  # the first block's result gives the outputs' dtypes and shapes
        first = run(0)
        single = not isinstance(first, tuple)
        parts = (first,) if single else first
        results = [np.empty((count, *np.shape(r)[1:]), dtype=np.asarray(r).dtype) for r in parts]
        store(0, first)
        run_blocks(lambda i: store(starts[i + 1], run(starts[i + 1])), len(starts) - 1, threads)
    else:
        run_blocks(lambda i: run(starts[i]), len(starts), threads)
    shaped = [out.reshape(*batch, *out.shape[1:]) for out in results]
    return shaped[0] if single else tuple(shaped)


def device_of(array: Array) -> Any:
    """The device of ``array`` (``"cpu"`` for numpy)."""
    return array.device


def epsilon(xp: Any, array: Array) -> float:
    """Machine epsilon of ``array``'s floating dtype."""
    return float(xp.finfo(array.dtype).eps)


def reciprocal(xp: Any, x: Array) -> Array:
    """1/x with 1/0 = inf, without a division-by-zero warning (and finite gradients)."""
    zero = x == 0
    return xp.where(zero, float("inf"), 1 / xp.where(zero, 1.0, x))


def as_python(value: Any, given: object = None) -> Any:
    """The one rule for what a scalar becomes: a 0-d numpy array or numpy scalar is returned
    as a Python ``float`` when it is float64 or when it stands for a Python number ``given``
    (an argument or dataclass field that was an ``int`` or ``float``); anything else —
    batches, float32 results, tensors — is returned unchanged.

    >>> as_python(np.float64(2.0)), as_python(np.float32(2.0)), as_python(np.float32(2.0), given=2)
    (2.0, np.float32(2.0), 2.0)
    """
    if isinstance(given, int | float) and not isinstance(given, bool):
        return float(value)
    if isinstance(value, np.ndarray | np.generic) and value.ndim == 0 and value.dtype == np.float64:
        return float(value)
    return value
