"""The public API is a contract: a name that disappears from camcal fails this test
(tests/public_api.txt is the checked-in listing; add new names there deliberately)."""

from __future__ import annotations

from pathlib import Path

import camcal

LISTING = Path(__file__).with_name("public_api.txt")


def test_every_listed_name_is_still_exported():
    listed = {line.strip() for line in LISTING.read_text().splitlines() if line.strip() and not line.startswith("#")}
    missing = sorted(name for name in listed if not hasattr(camcal, name))
    assert not missing, f"removed from camcal's public API: {missing}"
    unlisted = sorted(set(camcal.__all__) - listed)
    assert not unlisted, f"exported but not in tests/public_api.txt: {unlisted}"


def test_every_public_function_has_a_docstring_with_an_example_and_types():
    import inspect

    for name in camcal.__all__:
        obj = getattr(camcal, name)
        if inspect.isfunction(obj):
            assert obj.__doc__ and ">>>" in obj.__doc__, f"{name} lacks a doctest example"
            hints = inspect.get_annotations(obj)
            assert "return" in hints, f"{name} lacks a return annotation"
