"""The threads camcal's numpy batch kernels run their blocks on.

A large numpy batch is converted in cache-sized blocks (:func:`camcal._backend.in_blocks`);
the blocks are independent, so they run on several threads at once: numpy releases the GIL
in its loops. Each block does the same operations whatever thread runs it, so the result is
bit for bit the same for every thread count, and an error names the same element: the first
failing block in batch order (blocks after it are not started).

How many: :func:`set_num_threads`, else the environment variable ``CAMCAL_NUM_THREADS``,
else the CPUs this process may run on, at most :data:`DEFAULT_MAX_THREADS` (the kernels
are bound by memory bandwidth, which a few cores fill). Scalars, small batches and torch
tensors run on the caller's thread; so does each chunk of a dask array (dask runs the chunks
in parallel itself), and a kernel called from inside a block.

>>> set_num_threads(1); get_num_threads()
1
>>> set_num_threads(None)  # back to CAMCAL_NUM_THREADS or the CPU count
"""

from __future__ import annotations

import contextvars
import os
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from ._checks import check_integer

__all__ = [
    "DEFAULT_MAX_THREADS",
    "MAX_THREADS",
    "block_threads",
    "get_num_threads",
    "run_blocks",
    "serial",
    "set_num_threads",
]

DEFAULT_MAX_THREADS = 8
"""The most threads used by default (``set_num_threads`` and ``CAMCAL_NUM_THREADS`` may ask for more)."""

MAX_THREADS = 1024
"""The most threads ``set_num_threads`` and ``CAMCAL_NUM_THREADS`` take."""

_chosen: int | None = None
_SERIAL: contextvars.ContextVar[bool] = contextvars.ContextVar("camcal_serial", default=False)


def set_num_threads(n: int | None) -> None:
    """Use ``n`` threads (1 … :data:`MAX_THREADS`) for the blocks of large numpy batches;
    ``None`` goes back to the default (``CAMCAL_NUM_THREADS``, else the CPUs available, at
    most :data:`DEFAULT_MAX_THREADS`). Results do not depend on it (module docstring).

    >>> set_num_threads(2); get_num_threads()
    2
    >>> set_num_threads(None)
    """
    global _chosen
    _chosen = None if n is None else check_integer(n, "n", 1, MAX_THREADS)


def get_num_threads() -> int:
    """The number of threads the blocks of a large numpy batch run on (:func:`set_num_threads`).

    >>> get_num_threads() >= 1
    True
    """
    if _chosen is not None:
        return _chosen
    given = os.environ.get("CAMCAL_NUM_THREADS", "").strip()
    if given:  # decimal digits, else refused as the text it is
        return check_integer(
            int(given) if given.isascii() and given.isdigit() else given, "CAMCAL_NUM_THREADS", 1, MAX_THREADS
        )
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(1, min(cpus, DEFAULT_MAX_THREADS))


def block_threads() -> int:
    """The threads a batch converted now would run on: 1 inside :func:`serial` (and inside a
    block), else :func:`get_num_threads`."""
    return 1 if _SERIAL.get() else get_num_threads()


@contextmanager
def serial() -> Iterator[None]:
    """Within this context (of the calling thread), batches run on that thread alone.

    >>> with serial():
    ...     pass
    """
    token = _SERIAL.set(True)
    try:
        yield
    finally:
        _SERIAL.reset(token)


def run_blocks(task: Callable[[int], None], count: int, threads: int | None = None) -> None:
    """``task(i)`` for every block ``i`` in ``range(count)``, on up to ``threads`` threads
    (default :func:`block_threads`; the caller's thread among them), each in a copy of the
    caller's context (numpy's ``errstate``, :func:`camcal._checks.block_offset`). Blocks
    start in order; when one raises, no later block starts, and the exception of the first
    failing block is raised once every running block has finished.

    >>> done = []
    >>> run_blocks(done.append, 5); sorted(done)
    [0, 1, 2, 3, 4]
    """
    threads = min(block_threads() if threads is None else threads, count)
    if threads <= 1:
        for i in range(count):
            task(i)
        return
    lock = threading.Lock()
    state = {"next": 0, "stop": count}  # the next block to start; no block from "stop" on starts
    failures: dict[int, BaseException] = {}

    def work() -> None:
        token = _SERIAL.set(True)  # a kernel called inside a block runs on this thread
        try:
            while True:
                with lock:
                    i = state["next"]
                    if i >= state["stop"]:
                        return
                    state["next"] = i + 1
                try:
                    task(i)
                except BaseException as error:
                    with lock:
                        failures[i] = error
                        state["stop"] = min(state["stop"], i)
        finally:
            _SERIAL.reset(token)

    helpers = [
        threading.Thread(target=contextvars.copy_context().run, args=(work,), daemon=True, name=f"camcal-{k}")
        for k in range(threads - 1)
    ]
    for helper in helpers:
        helper.start()
    try:
        contextvars.copy_context().run(work)
    finally:
        with lock:
            state["stop"] = 0  # an interrupt of the caller: nothing more starts
        for helper in helpers:
            helper.join()
    if failures:
        raise failures[min(failures)]
