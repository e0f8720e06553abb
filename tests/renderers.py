"""The one rule for a test that needs a real rasterizer: where the backend cannot start here it
skips with the reason, and fails instead when CI is set (CI installs every backend)."""

from __future__ import annotations

import os

import pytest

from camcal import render
from camcal.render import RendererUnavailable


def require_backend(name: str) -> str:
    """``name`` if renderer backend ``name`` starts here; else skip (fail when CI is set)."""
    try:
        render.probe_backend(name)
    except RendererUnavailable as error:
        if os.environ.get("CI"):
            pytest.fail(f"CI is set and {error}")
        pytest.skip(str(error))
    return name
