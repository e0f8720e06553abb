"""Fixtures of the rasterizer tests."""

from __future__ import annotations

import pytest
from renderers import require_backend

from camcal import render


@pytest.fixture(scope="module", params=render.BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    """Each backend that starts here; one that cannot skips, or fails when CI is set."""
    return require_backend(request.param)
