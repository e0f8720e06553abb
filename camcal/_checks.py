"""Validation helpers: each raises :class:`CamcalError` naming the value and the rule."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from ._backend import Array, first_failure
from .errors import CamcalError

__all__ = ["check_choice", "check_rule"]


def check_rule(xp: Any, ok: Array, value: Array | Callable[[], Array], name: str, rule: str) -> None:
    """Raise ``CamcalError("<name> must <rule>; got <name>[i] = v")`` unless ``ok`` holds
    everywhere; the message names the first failing batch element. ``value`` may be a
    function that computes the values to show, called only when the rule fails.

    >>> import numpy as np
    >>> check_rule(np, np.array([True, False]), np.array([1.0, -2.0]), "fx", "be positive")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: fx must be positive; got fx[1] = -2.0
    """
    if not bool(xp.all(ok)):
        if callable(value):
            value = value()
        raise CamcalError(f"{name.format('')} must {rule}; got {first_failure(xp, ~ok, value, name)}")


def check_choice(value: object, name: str, choices: Sequence[str]) -> str:
    """The lower-cased ``value`` if it is one of ``choices``, else a :class:`CamcalError`
    listing them.

    >>> check_choice("OpenCV", "pixel_convention", ("opencv", "corner"))
    'opencv'
    """
    if isinstance(value, str) and value.lower() in choices:
        return value.lower()
    listed = ", ".join(repr(c) for c in choices)
    raise CamcalError(f"{name} must be one of {listed}; got {value!r}")
