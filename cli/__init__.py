"""The ``camcal`` command-line converter (a thin layer over the camcal library)."""

from .main import main

__all__ = ["main"]
