"""Depth: eye distance ⇄ NDC depth ⇄ depth-buffer value round-trip in every clip space, agree
with the matrix, and the depth resolution matches the actual quantization of buffer values."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import camcal
from camcal.conventions import API_PRESETS, DEPTH_RANGES

SPACES = [camcal.clip_space(api, depth_range=d, reversed_z=r)
          for api, d, r in itertools.product(API_PRESETS, DEPTH_RANGES, (False, True))]


@pytest.mark.parametrize("space", SPACES, ids=[s.name for s in SPACES])
@given(near=st.floats(1e-3, 10), ratio=st.one_of(st.just(math.inf), st.floats(1.5, 1e5)), s=st.floats(0, 1))
def test_distance_to_buffer_to_distance_and_agreement_with_the_matrix(space, near, ratio, s):
    far = near * ratio
    d = near * (1 + s * (min(ratio, 1e5) - 1))
    w = camcal.depth_buffer_from_distance(d, near, far, space)
    assert 0 <= w <= 1
    assert camcal.distance_from_depth_buffer(w, near, far, space) == pytest.approx(d, rel=1e-9 * max(1, d / near))
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    P = camcal.projection_from_intrinsics(K, near, far, api=space)
    forward = -1.0 if space.handedness == "right" else 1.0
    clip = P @ np.array([0.0, 0.0, forward * d, 1.0])
    assert clip[2] / clip[3] == pytest.approx(camcal.ndc_depth_from_distance(d, near, far, space), abs=1e-12)


def test_depth_image_is_converted_at_once():
    buffer = np.random.default_rng(0).uniform(0, 1, (480, 640))
    distance = camcal.distance_from_depth_buffer(buffer, 0.1, 100.0)
    assert distance.shape == (480, 640) and np.all((distance >= 0.1 - 1e-12) & (distance <= 100.0 + 1e-9))


@pytest.mark.parametrize("fmt, bits", [("unorm16", 16), ("unorm24", 24)])
@pytest.mark.parametrize("space", [camcal.clip_space("opengl"), camcal.clip_space("vulkan", reversed_z=True)],
                         ids=["opengl", "vulkan-reversed"])
def test_unorm_resolution_matches_quantization(fmt, bits, space):
    """Count the distinct quantized buffer values over k Δd around d (k Δd <= 2% of d, where
    the resolution is locally constant): there are k ± 2."""
    near, far = 0.1, 100.0
    levels = 2**bits - 1
    checked = 0
    for d in (0.3, 1.0, 5.0, 20.0, 50.0):
        step = camcal.depth_resolution(d, near, far, fmt, space)
        k = min(40, int(0.02 * d / step))
        if k < 8:
            continue
        distances = np.linspace(d - k * step / 2, d + k * step / 2, 20001)
        codes = np.round(np.asarray(camcal.depth_buffer_from_distance(distances, near, far, space)) * levels)
        assert k - 2 <= len(np.unique(codes)) <= k + 2
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("space", [camcal.clip_space("vulkan"), camcal.clip_space("vulkan", reversed_z=True)],
                         ids=["forward", "reversed"])
def test_float32_resolution_matches_quantization(space):
    near, far = 0.1, 1000.0
    for d in (1.0, 10.0, 100.0):
        step = camcal.depth_resolution(d, near, far, "float32", space)
        distances = np.linspace(d - 20 * step, d + 20 * step, 20001)
        values = np.asarray(camcal.depth_buffer_from_distance(distances, near, far, space)).astype(np.float32)
        assert 36 <= len(np.unique(values)) <= 44


def test_reversed_float_depth_keeps_relative_resolution_and_forward_does_not():
    near, far = 0.1, 1e4
    reversed_z = camcal.clip_space("vulkan", reversed_z=True)
    relative = [camcal.depth_resolution(d, near, far, "float32", reversed_z) / d for d in (1.0, 100.0, 1000.0)]
    assert max(relative) / min(relative) < 4 and max(relative) < 1e-6
    forward = [camcal.depth_resolution(d, near, far, "float32", "vulkan") / d for d in (1.0, 100.0, 1000.0)]
    assert forward[-1] / forward[0] > 100


def test_invalid_depth_arguments():
    with pytest.raises(camcal.CamcalError, match="depth_format must be one of"):
        camcal.depth_resolution(1.0, 0.1, 10.0, "unorm32")
    with pytest.raises(camcal.CamcalError, match="far must be greater than near"):
        camcal.depth_buffer_from_distance(1.0, 1.0, 0.5)
