"""The one exception camcal raises for invalid input."""

from __future__ import annotations

__all__ = ["CamcalError"]


class CamcalError(ValueError):
    """Invalid input to camcal.

    The message names the value that was wrong (with its batch index when the input is a
    batch) and the rule it breaks, e.g. ``fx must be positive and finite; got fx[3] = -1.0``.
    It is a :class:`ValueError`, so ``except ValueError`` catches it too.

    >>> import camcal
    >>> try:
    ...     camcal.Intrinsics(fx=-1.0, fy=1.0, cx=0.0, cy=0.0, width=2, height=2)
    ... except camcal.CamcalError as error:
    ...     print(error)
    fx must be positive and finite; got fx = -1.0
    """
