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


def number(value: Any) -> float | None:
    """A JSON number: a finite float, or ``None`` (JSON null) for an infinite far plane."""
    value = float(value)
    return value if math.isfinite(value) else None


def dumps(document: Any) -> str:
    """Strict RFC 8259 JSON (``allow_nan=False``: no NaN or Infinity tokens)."""
    return json.dumps(document, indent=2, allow_nan=False)


def rows(M: Any) -> list[list[float]]:
    """A 4x4 matrix as 4 lists of 4 floats (row-major)."""
    return [[float(v) for v in row] for row in np.asarray(M, dtype=np.float64)]


def matrix_text(M: Any, indent: str = "  ") -> str:
    """The matrix with aligned columns of exact (shortest round-trip) numbers."""
    cells = [[repr(float(v)) for v in row] for row in np.asarray(M, dtype=np.float64)]
    width = max(len(c) for row in cells for c in row)
    return "\n".join(indent + "[" + "  ".join(c.rjust(width) for c in row) + "]" for row in cells)


def plane(value: float) -> str:
    """A near/far value for text output: ``inf`` for the infinite far plane."""
    return "inf" if math.isinf(value) else repr(float(value))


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
