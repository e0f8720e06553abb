"""``--renderer``: with ``all``, the backends that cannot start are left out and their reasons
kept; when none can start, or when the one named cannot, the error says why."""

from __future__ import annotations

import pytest

from camcal.render import RendererUnavailable
from cli.backends import on_backends


def _check(backend: str) -> str:
    if backend == "vulkan":
        raise RendererUnavailable("vulkan backend needs a Vulkan driver")
    return f"checked {backend}"


def test_all_leaves_out_the_backends_that_cannot_start_and_keeps_why():
    skipped: dict[str, str] = {}
    results = on_backends(["opengl", "vulkan", "webgpu"], _check, every=True, skipped=skipped, nothing="no backend")
    assert results == ["checked opengl", "checked webgpu"]
    assert skipped == {"vulkan": "vulkan backend needs a Vulkan driver"}


def test_all_with_none_started_names_every_reason():
    skipped: dict[str, str] = {}
    with pytest.raises(RendererUnavailable, match=r"^no backend can start here: vulkan backend needs a Vulkan driver$"):
        on_backends(["vulkan"], _check, every=True, skipped=skipped, nothing="no backend")


def test_one_named_backend_that_cannot_start_raises_its_own_error():
    skipped: dict[str, str] = {}
    with pytest.raises(RendererUnavailable, match=r"^vulkan backend needs a Vulkan driver$"):
        on_backends(["vulkan", "opengl"], _check, every=False, skipped=skipped, nothing="no backend")
    assert not skipped
