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
    w = camcal.depth_buffer_from_distance(d, near, far, api=space)
    assert 0 <= w <= 1
    assert camcal.distance_from_depth_buffer(w, near, far, api=space) == pytest.approx(d, rel=1e-9 * max(1, d / near))
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    P = camcal.projection_from_intrinsics(K, near, far, api=space)
    forward = -1.0 if space.handedness == "right" else 1.0
    clip = P @ np.array([0.0, 0.0, forward * d, 1.0])
    assert clip[2] / clip[3] == pytest.approx(camcal.ndc_depth_from_distance(d, near, far, api=space), abs=1e-12)


def test_depth_image_is_converted_at_once():
    buffer = np.random.default_rng(0).uniform(0, 1, (480, 640))
    distance = camcal.distance_from_depth_buffer(buffer, 0.1, 100.0)
    assert distance.shape == (480, 640)
    assert np.all((distance >= 0.1 - 1e-12) & (distance <= 100.0 + 1e-9))


@pytest.mark.parametrize(("fmt", "bits"), [("unorm16", 16), ("unorm24", 24)])
@pytest.mark.parametrize("space", [camcal.clip_space("opengl"), camcal.clip_space("vulkan", reversed_z=True)],
                         ids=["opengl", "vulkan-reversed"])
def test_unorm_resolution_matches_quantization(fmt, bits, space):
    """Count the distinct quantized buffer values over k Δd around d (k Δd <= 2% of d, where
    the resolution is locally constant): there are k ± 2."""
    near, far = 0.1, 100.0
    levels = 2**bits - 1
    checked = 0
    for d in (0.3, 1.0, 5.0, 20.0, 50.0):
        step = camcal.depth_resolution(d, near, far, fmt, api=space)
        k = min(40, int(0.02 * d / step))
        if k < 8:
            continue
        distances = np.linspace(d - k * step / 2, d + k * step / 2, 20001)
        codes = np.round(np.asarray(camcal.depth_buffer_from_distance(distances, near, far, api=space)) * levels)
        assert k - 2 <= len(np.unique(codes)) <= k + 2
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("space", [camcal.clip_space("vulkan"), camcal.clip_space("vulkan", reversed_z=True)],
                         ids=["forward", "reversed"])
def test_float32_resolution_matches_quantization(space):
    near, far = 0.1, 1000.0
    for d in (1.0, 10.0, 100.0):
        step = camcal.depth_resolution(d, near, far, "float32", api=space)
        distances = np.linspace(d - 20 * step, d + 20 * step, 20001)
        values = np.asarray(camcal.depth_buffer_from_distance(distances, near, far, api=space)).astype(np.float32)
        assert 36 <= len(np.unique(values)) <= 44


def test_reversed_float_depth_keeps_relative_resolution_and_forward_does_not():
    near, far = 0.1, 1e4
    reversed_z = camcal.clip_space("vulkan", reversed_z=True)
    relative = [camcal.depth_resolution(d, near, far, "float32", api=reversed_z) / d for d in (1.0, 100.0, 1000.0)]
    assert max(relative) / min(relative) < 4
    assert max(relative) < 1e-6
    forward = [camcal.depth_resolution(d, near, far, "float32", api="vulkan") / d for d in (1.0, 100.0, 1000.0)]
    assert forward[-1] / forward[0] > 100


def test_invalid_depth_arguments():
    with pytest.raises(camcal.CamcalError, match="depth_format must be one of"):
        camcal.depth_resolution(1.0, 0.1, 10.0, "unorm32")
    with pytest.raises(camcal.CamcalError, match="far must be greater than near"):
        camcal.depth_buffer_from_distance(1.0, 1.0, 0.5)


def test_torch_keeps_dtype_device_and_gradients():
    torch = pytest.importorskip("torch")
    space = camcal.clip_space("vulkan", reversed_z=True)
    d = torch.tensor([0.5, 2.0, 1e6], dtype=torch.float64, requires_grad=True)
    w = camcal.depth_buffer_from_distance(d, 0.1, math.inf, api=space)
    assert w.dtype == torch.float64
    assert torch.allclose(w, 0.1 / d)
    w.sum().backward()
    assert torch.allclose(d.grad, -0.1 / d.detach() ** 2)
    buffer = torch.tensor([1.0, 0.5, 1e-30], dtype=torch.float32)
    back = camcal.distance_from_depth_buffer(buffer, 0.1, math.inf, api=space)
    assert back.dtype == torch.float32
    assert back[2].item() == pytest.approx(1e29, rel=1e-6)
    ndc = camcal.ndc_depth_from_distance(torch.tensor([0.1, 100.0]), 0.1, 100.0, api="opengl")
    assert ndc.tolist() == pytest.approx([-1.0, 1.0])


OUT_OF_RANGE = [
    (lambda: camcal.distance_from_depth_buffer(np.array([0.5, 1.5]), 0.1, 10.0),
     r"value must lie within \[0, 1\].*value\[1\] = 1.5"),
    (lambda: camcal.distance_from_depth_buffer(-0.25, 0.1, 10.0), r"got value = -0.25"),
    (lambda: camcal.distance_from_depth_buffer(np.array([[0.0, np.nan]]), 0.1, 10.0), r"value\[0, 1\] = nan"),
    (lambda: camcal.distance_from_depth_buffer(np.array([0, 40000], dtype=np.int32), 0.1, 10.0), "unsigned dtype"),
    (lambda: camcal.distance_from_depth_buffer(np.array([1], dtype=np.uint32), 0.1, 10.0), "unorm_bits=32"),
    (lambda: camcal.distance_from_depth_buffer(np.array([2**24], dtype=np.uint32), 0.1, 10.0, unorm_bits=24),
     "at most 16777215"),
    (lambda: camcal.distance_from_depth_buffer(0.5, 0.1, 10.0, unorm_bits=16), "unsigned integer depth buffer"),
    (lambda: camcal.distance_from_ndc_depth(-1.5, 0.1, 10.0), r"ndc_depth must lie within \[-1, 1\]"),
    (lambda: camcal.distance_from_ndc_depth(-0.5, 0.1, 10.0, api="vulkan"), r"within \[0, 1\]"),
    (lambda: camcal.depth_buffer_from_distance(0.01, 0.1, 10.0), r"distance must lie within \[near, far\].*= 0.01"),
    (lambda: camcal.depth_buffer_from_distance([1.0, 11.0], 0.1, 10.0), r"distance\[1\] = 11.0"),
    (lambda: camcal.depth_resolution(20.0, 0.1, 10.0), r"within \[near, far\]"),
    (lambda: camcal.ndc_depth_from_distance(-1.0, 0.1, 10.0), "distance must be positive"),
    (lambda: camcal.ndc_depth_from_distance(math.inf, 0.1, 10.0), "be finite"),
    (lambda: camcal.ndc_depth_from_distance("far", 0.1, 10.0), "distance must be a real number"),
    (lambda: camcal.depth_buffer_from_distance(None, 0.1, 10.0), "distance must be a real number"),
    (lambda: camcal.distance_from_depth_buffer(0.5, "0.1", 10.0), "near must be a real number"),
    (lambda: camcal.distance_from_ndc_depth(0.5, 0.1, None), "far must be a real number"),
    (lambda: camcal.depth_resolution(1.0, 0.1, 10.0, 24), "depth_format must be one of"),
    (lambda: camcal.depth_buffer_from_distance(1.0, 0.1, 10.0, api=3), "api must be one of"),
]


@pytest.mark.parametrize(("call", "message"), OUT_OF_RANGE, ids=range(len(OUT_OF_RANGE)))
def test_out_of_range_and_wrong_types_are_refused_by_name(call, message):
    with pytest.raises(camcal.CamcalError, match=message):
        call()


@pytest.mark.parametrize(("dtype", "bits"), [(np.uint8, 8), (np.uint16, 16)])
def test_unsigned_integer_buffers_are_unorm_of_their_width(dtype, bits):
    codes = np.array([0, 1, 2**bits // 2, 2**bits - 1], dtype=dtype)
    got = camcal.distance_from_depth_buffer(codes, 0.1, 100.0)
    expected = camcal.distance_from_depth_buffer(codes.astype(np.float64) / (2**bits - 1), 0.1, 100.0)
    np.testing.assert_array_equal(got, expected)
    assert got[0] == pytest.approx(0.1)
    assert got[-1] == pytest.approx(100.0)


def test_uint32_buffers_take_their_bit_depth():
    codes = np.array([0, 2**24 - 1], dtype=np.uint32)
    assert camcal.distance_from_depth_buffer(codes, 0.1, 100.0, unorm_bits=24).tolist() == pytest.approx([0.1, 100.0])
    full = np.array([2**31, 2**32 - 1], dtype=np.uint32)
    assert camcal.distance_from_depth_buffer(full, 0.1, 100.0, unorm_bits=32)[1] == pytest.approx(100.0)


@given(w=st.floats(0, 1), near=st.floats(1e-6, 1e3), ratio=st.one_of(st.just(math.inf), st.floats(1 + 1e-9, 1e12)))
@pytest.mark.parametrize("space", SPACES, ids=[s.name for s in SPACES])
def test_a_distance_is_never_negative_and_lies_in_near_far(space, w, near, ratio):
    far = near * ratio
    d = camcal.distance_from_depth_buffer(w, near, far, api=space)
    assert near * (1 - 1e-12) <= d <= far * (1 + 1e-12)
    assert 0.0 <= camcal.depth_buffer_from_distance(min(d, far), near, far, api=space) <= 1.0


def test_distances_a_rounding_outside_the_planes_clamp_to_them():
    near, far = 0.1, 100.0
    assert camcal.depth_buffer_from_distance(np.nextafter(far, math.inf), near, far) == 1.0
    assert camcal.depth_buffer_from_distance(np.nextafter(near, 0), near, far) == 0.0
