"""Shared helpers for the format tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from camcal.formats import Camera

FIXTURES = Path(__file__).parent / "fixtures"


@pytest.fixture
def fixtures() -> Path:
    return FIXTURES


def canonical(d):
    """The same lens in its shortest spelling: None for no distortion, plumb_bob for a
    rational_polynomial whose denominator terms k4..k6 are zero."""
    if d is None or d.is_zero:
        return None
    if d.model == "rational_polynomial" and not any(d.coefficients[5:]):
        return ("plumb_bob", d.coefficients[:5])
    return (d.model, d.coefficients)


def same_distortion(a, b) -> bool:
    return canonical(a) == canonical(b)


def assert_same_camera(a: Camera, b: Camera, *, rel: float = 0.0, pose_atol: float = 0.0, names: bool = True):
    """Field-by-field comparison; ``rel == 0`` means bit-exact intrinsics."""
    for field in ("fx", "fy", "cx", "cy", "skew"):
        x, y = getattr(a.intrinsics, field), getattr(b.intrinsics, field)
        K = a.intrinsics
        scale = max(abs(K.fx), abs(K.fy), abs(K.cx), abs(K.cy), K.width, K.height, 1.0)
        assert abs(x - y) <= rel * scale, (field, x, y)
    assert (a.intrinsics.width, a.intrinsics.height) == (b.intrinsics.width, b.intrinsics.height)
    if rel == 0:
        assert same_distortion(a.distortion, b.distortion), (a.distortion, b.distortion)
    else:
        da, db = canonical(a.distortion), canonical(b.distortion)
        if da is None or db is None:
            assert da == db
        else:
            assert da[0] == db[0]
            np.testing.assert_allclose(da[1], db[1], rtol=rel, atol=rel)
    assert a.has_pose == b.has_pose
    if a.has_pose:
        if pose_atol == 0:
            assert np.array_equal(a.rotation, b.rotation) and np.array_equal(a.translation, b.translation)
        else:
            np.testing.assert_allclose(a.rotation, b.rotation, atol=pose_atol)
            scale = 1 + np.abs(a.translation).max()
            np.testing.assert_allclose(a.translation, b.translation, atol=pose_atol * scale)
    if names:
        assert a.name == b.name


@pytest.fixture
def same_camera():
    """The :func:`assert_same_camera` check (a fixture, so test modules need no imports)."""
    return assert_same_camera
