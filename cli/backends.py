"""``--renderer``: one check on each chosen backend, leaving out (with ``all``) the backends
that cannot start here."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TypeVar

Result = TypeVar("Result")


def on_backends(
    backends: Iterable[str], check: Callable[[str], Result], *, every: bool, skipped: dict[str, str], nothing: str
) -> list[Result]:
    """``check(backend)`` of each backend, in order. With ``every`` (``--renderer all``) a
    backend that cannot start (:class:`camcal.render.RendererUnavailable`) is left out and its
    reason kept in ``skipped``, and when none could start, ``RendererUnavailable("<nothing>
    can start here: <reasons>")``; without ``every`` the backend's own error is raised."""
    from camcal.render import RendererUnavailable

    results = []
    for backend in backends:
        try:
            results.append(check(backend))
        except RendererUnavailable as error:
            if not every:
                raise
            skipped[backend] = str(error)
    if not results:
        raise RendererUnavailable(f"{nothing} can start here: " + "; ".join(skipped.values()))
    return results
