"""Output formatting: strict JSON and readable matrices."""

from __future__ import annotations

import contextlib
import json
import math
import sys
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np

from camcal.errors import CamcalError


class NonFiniteResult(CamcalError):
    """A number about to be printed is not finite (an input out of the range the arithmetic
    can take). ``where`` names it (``matrix[0][0]``); the command line adds the input."""

    def __init__(self, where: str, value: float) -> None:
        self.where, self.value = where, value
        super().__init__(f"the result {where} would be {value!r}: an input is out of the range camcal computes in")


def number(value: Any, where: str = "a result") -> float | None:
    """A JSON number: a finite float, or ``None`` (JSON null) for +inf (an infinite far plane).
    NaN and -inf are never printed: :class:`NonFiniteResult`."""
    value = float(value)
    if math.isfinite(value):
        return value
    if value == math.inf:
        return None
    raise NonFiniteResult(where, value)


def check_finite(document: Any, where: str = "") -> None:
    """Raise :class:`NonFiniteResult` naming the first non-finite number in ``document``
    (nested dicts, lists, tuples, numpy arrays; ``None`` is JSON null, an infinite plane)."""
    if isinstance(document, dict):
        for key, value in document.items():
            check_finite(value, f"{where}.{key}" if where else str(key))
    elif isinstance(document, list | tuple):
        for i, value in enumerate(document):
            check_finite(value, f"{where}[{i}]")
    elif isinstance(document, np.ndarray):
        bad = ~np.isfinite(document)
        if np.any(bad):
            index = tuple(int(i) for i in np.argwhere(bad)[0])
            check_finite(float(document[index]), where + "".join(f"[{i}]" for i in index))
    elif isinstance(document, float | np.floating) and not math.isfinite(document):
        raise NonFiniteResult(where or "a result", float(document))


def non_finite(documents: list[Any]) -> Iterator[tuple[int, NonFiniteResult]]:
    """``(i, error)`` for each of ``documents`` (JSON-ready: dicts, lists, floats, ``None``)
    that holds a non-finite number; one C-speed ``json.dumps`` pass when all are finite.

    >>> [(i, e.where) for i, e in non_finite([{"a": 1.0}, {"a": [0.0, float("nan")]}])]
    [(1, 'a[1]')]
    """
    try:
        json.dumps(documents, allow_nan=False)
        return
    except ValueError:
        pass
    for i, document in enumerate(documents):
        try:
            check_finite(document)
        except NonFiniteResult as error:
            yield i, error


def dumps(document: Any) -> str:
    """Strict RFC 8259 JSON (no NaN or Infinity tokens: :func:`check_finite` names the first)."""
    try:
        return json.dumps(document, indent=2, allow_nan=False)
    except ValueError:
        check_finite(document)
        raise


def emit(text: str, document: Any = None) -> None:
    """Print ``text`` after checking that every number of ``document`` (the values ``text``
    shows) is finite: the one output path of the commands."""
    check_finite(document)
    print(text)


def emit_json(document: Any) -> None:
    """Print ``document`` as strict JSON (every number finite; ``None`` for an infinite plane)."""
    print(dumps(document))


def intrinsics_fields(K: Any, *, skew: bool = True) -> dict[str, Any]:
    """One camera's fx, fy, cx, cy, width, height (and skew) as JSON numbers."""
    fields = {name: float(getattr(K, name)) for name in ("fx", "fy", "cx", "cy")}
    fields |= {"width": int(K.width), "height": int(K.height)}
    return fields | ({"skew": float(K.skew)} if skew else {})


def rows(M: Any) -> list[list[float]]:
    """A 4x4 matrix as 4 lists of 4 floats (row-major)."""
    return [[float(v) for v in row] for row in np.asarray(M, dtype=np.float64)]


def matrix_text(M: Any, indent: str = "  ") -> str:
    """The matrix with aligned columns of exact (shortest round-trip) numbers."""
    host = np.asarray(M, dtype=np.float64)
    check_finite(host, "matrix")
    cells = [[repr(float(v)) for v in row] for row in host]
    width = max(len(c) for row in cells for c in row)
    return "\n".join(indent + "[" + "  ".join(c.rjust(width) for c in row) + "]" for row in cells)


def plane(value: float) -> str:
    """A near/far value for text output: ``inf`` for the infinite far plane."""
    if value == math.inf:
        return "inf"
    check_finite(float(value), "a plane")
    return repr(float(value))


def warn(message: str) -> None:
    """One ``camcal: warning: …`` line on stderr (the result still goes to stdout)."""
    print(f"camcal: warning: {' '.join(message.split())}", file=sys.stderr)


@contextlib.contextmanager
def distortion_warnings() -> Iterator[None]:
    """Print each :class:`~camcal.DistortionIgnoredWarning` raised inside as a warning line."""
    from camcal.formats import DistortionIgnoredWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DistortionIgnoredWarning)
        yield
    for warning in caught:
        if issubclass(warning.category, DistortionIgnoredWarning):
            warn(str(warning.message))
