"""``python -m cli``: the same as the ``camcal`` console script."""

from .main import entry_point

entry_point()
