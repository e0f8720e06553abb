"""Status and progress lines on stderr, only for a person watching a terminal.

Nothing is printed when stderr is not a terminal (a pipe, a file, a test) or with
``--quiet``: scripts see only the command's own output and its error line.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

__all__ = ["PROGRESS_AT_LEAST", "STATUS_AFTER_S", "counter", "progress", "status", "watched"]

T = TypeVar("T")

STATUS_AFTER_S = 1.0
"""A step that takes longer than this many seconds says what it is doing."""

PROGRESS_AT_LEAST = 10_000
"""Reading or writing at least this many records shows a progress bar (:func:`counter`)."""


def watched(quiet: bool) -> bool:
    """True when status lines are wanted: stderr is a terminal and ``--quiet`` is not given."""
    isatty = getattr(sys.stderr, "isatty", None)
    return not quiet and callable(isatty) and bool(isatty())


def _tqdm() -> Any:
    """tqdm's bar class, or None when tqdm is not installed (a one-line fallback is drawn)."""
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm


@contextlib.contextmanager
def status(message: str, *, quiet: bool) -> Iterator[None]:
    """Print ``camcal: <message> …`` on stderr if the block runs past :data:`STATUS_AFTER_S`.

    >>> with status("importing torch", quiet=True):
    ...     pass
    """
    if not watched(quiet):
        yield
        return
    stream = sys.stderr
    timer = threading.Timer(STATUS_AFTER_S, lambda: print(f"camcal: {message} …", file=stream, flush=True))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def progress(items: Iterable[T], *, total: int, what: str, quiet: bool, unit: str = "item") -> Iterator[T]:
    """``items``, with a progress bar on stderr (tqdm when installed, else one line that is
    rewritten) when :func:`watched`; the bar is removed when done.

    >>> list(progress(["opengl", "vulkan"], total=2, what="rasterizers", quiet=True))
    ['opengl', 'vulkan']
    """
    if not watched(quiet):
        yield from items
        return
    stream = sys.stderr
    tqdm = _tqdm()
    if tqdm is not None:
        with tqdm(items, total=total, desc=f"camcal: {what}", file=stream, leave=False, unit=unit) as bar:
            for item in bar:
                bar.set_postfix_str(str(item))
                yield item
        return
    width = 0
    for done, item in enumerate(items):
        line = f"\rcamcal: {what} {done}/{total} {item}"
        width = max(width, len(line))
        print(line.ljust(width), end="", file=stream, flush=True)
        yield item
    print("\r" + " " * width + "\r", end="", file=stream, flush=True)


@contextlib.contextmanager
def counter(
    total: int, *, what: str, quiet: bool, unit: str = "record", at_least: int = PROGRESS_AT_LEAST
) -> Iterator[Callable[[int], None]]:
    """A function ``advance(count)`` to call as records are done, drawing a progress bar of
    ``total`` on stderr (tqdm when installed, else one line that is rewritten) when
    :func:`watched` and ``total >= at_least``; otherwise ``advance`` does nothing. The bar is
    removed when the block ends.

    >>> with counter(20_000, what="writing", quiet=True) as advance:
    ...     advance(20_000)
    """
    if total < at_least or not watched(quiet):
        yield lambda count: None
        return
    stream = sys.stderr
    tqdm = _tqdm()
    if tqdm is not None:
        with tqdm(total=total, desc=f"camcal: {what}", file=stream, leave=False, unit=unit, unit_scale=True) as bar:
            yield bar.update
        return
    done = [0]
    width = [0]

    def advance(count: int) -> None:
        done[0] += count
        line = f"\rcamcal: {what} {done[0]}/{total} {unit}s"
        width[0] = max(width[0], len(line))
        print(line.ljust(width[0]), end="", file=stream, flush=True)

    try:
        yield advance
    finally:
        print("\r" + " " * width[0] + "\r", end="", file=stream, flush=True)
