"""Clip-space presets say what their specifications say; overrides replace single fields;
detect_clip_space recovers every field a matrix reveals and needs the depth range it cannot."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import camcal
from camcal.conventions import DEPTH_RANGES, HANDEDNESS, NDC_Y

K = camcal.Intrinsics(520.0, 510.0, 300.0, 260.0, 640, 480, skew=0.3)


def test_presets_follow_the_specifications():
    assert camcal.clip_space("opengl").ndc_depth_near_far == (-1.0, 1.0)
    for api in ("vulkan", "direct3d", "metal", "webgpu"):
        assert camcal.clip_space(api).ndc_depth_near_far == (0.0, 1.0)
        assert camcal.clip_space(api).framebuffer_origin == "top_left"
    assert camcal.clip_space("vulkan").ndc_y == "down"
    assert {api for api, s in camcal.API_PRESETS.items() if s.ndc_y == "up"} == {"opengl", "direct3d", "metal", "webgpu"}
    assert camcal.clip_space("direct3d").handedness == "left"
    assert camcal.clip_space("vulkan", reversed_z=True).ndc_depth_near_far == (1.0, 0.0)
    assert camcal.clip_space("opengl", reversed_z=True).ndc_depth_near_far == (1.0, -1.0)


def test_overrides_replace_one_field_and_names_spell_everything_out():
    space = camcal.clip_space("opengl", depth_range="zero_to_one", reversed_z=True)
    assert (space.depth_range, space.reversed_z, space.ndc_y, space.handedness) == ("zero_to_one", True, "up", "right")
    assert space.name == "RH_ZO_reversed_yup"
    assert camcal.clip_space(space) == space
    with pytest.raises(camcal.CamcalError, match="depth_range must be one of"):
        camcal.clip_space("opengl", depth_range="zero-to-one")
    with pytest.raises(camcal.CamcalError, match="reversed_z must be True or False"):
        camcal.ClipSpace(reversed_z="yes")  # type: ignore[arg-type]


@pytest.mark.parametrize("depth, reversed_z, ndc_y, hand",
                         list(itertools.product(DEPTH_RANGES, (False, True), NDC_Y, HANDEDNESS)))
@pytest.mark.parametrize("far", [50.0, float("inf")])
def test_detect_clip_space_reads_what_the_matrix_reveals(depth, reversed_z, ndc_y, hand, far):
    space = camcal.ClipSpace(depth, reversed_z, ndc_y, hand)
    P = camcal.projection_from_intrinsics(K, 0.1, far, api=space)
    for scale in (1.0, 3.5):
        found = camcal.detect_clip_space(scale * P, depth)
        assert (found.reversed_z, found.ndc_y, found.handedness) == (reversed_z, ndc_y, hand)
    # the depth range is not in the matrix: read with the other one it is refused (reversed
    # [0, 1] read as reversed [-1, 1] gives f' < 0) or is another valid camera (n' or f' moves)
    other = camcal.detect_clip_space(P, DEPTH_RANGES[1 - DEPTH_RANGES.index(depth)])
    try:
        K2, near2, far2 = camcal.intrinsics_from_projection(P, 640, 480, api=other)
    except camcal.CamcalError as error:
        assert reversed_z and depth == "zero_to_one" and "far must be greater than near" in str(error)
    else:
        assert K2.fx == pytest.approx(K.fx)
        assert near2 != pytest.approx(0.1) or far2 != pytest.approx(far)


def test_detect_clip_space_refuses_non_perspective_matrices():
    with pytest.raises(camcal.CamcalError, match="orthographic"):
        camcal.detect_clip_space(camcal.ortho(-1, 1, -1, 1, 0.1, 10), "negative_one_to_one")
    with pytest.raises(camcal.CamcalError, match="one 4x4 matrix"):
        camcal.detect_clip_space(np.eye(3), "zero_to_one")
