"""Other resolutions and regions: scaling keeps image edges on image edges in both pixel
conventions, and tiles rendered with their own matrices reassemble the full image exactly."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import camcal


@given(fx=st.floats(50, 5000), cx=st.floats(-100, 2000), cy=st.floats(-100, 2000),
       w=st.integers(1, 4096), h=st.integers(1, 4096), w2=st.integers(1, 4096), h2=st.integers(1, 4096),
       convention=st.sampled_from(("opencv", "corner")))
def test_scaling_maps_edges_to_edges_and_round_trips(fx, cx, cy, w, h, w2, h2, convention):
    K = camcal.Intrinsics(fx, fx, cx, cy, w, h, skew=1.0)
    S = camcal.scale_intrinsics(K, w2, h2, pixel_convention=convention)
    # the ray through the image's left edge is the ray through the scaled image's left edge
    o = camcal.pixel_centre_offset(convention) - 0.5
    assert (o - K.cx) / K.fx == pytest.approx((o - S.cx) / S.fx, rel=1e-12, abs=1e-12)
    assert (o + w - K.cx) / K.fx == pytest.approx((o + w2 - S.cx) / S.fx, rel=1e-12, abs=1e-12)
    back = camcal.scale_intrinsics(S, w, h, pixel_convention=convention)
    assert back.cx == pytest.approx(K.cx, rel=1e-12, abs=1e-9) and back.fy == pytest.approx(K.fy, rel=1e-12)


def test_halving_is_not_halving_cx():
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    assert camcal.scale_intrinsics(K, 320, 240).cx == 159.5 != 319.5 / 2


@pytest.mark.parametrize("api", ["opengl", "vulkan", "direct3d"])
def test_tiles_reassemble_the_full_image_exactly(api):
    K = camcal.Intrinsics(600.0, 610.0, 300.3, 250.7, 643, 481, skew=0.8)
    points, pixels = camcal.synthetic_points(K, 0.1, 100.0, count=3000, seed=2)
    forward = -1.0 if camcal.clip_space(api).handedness == "right" else 1.0
    eye = np.c_[points[:, 0], -points[:, 1], forward * points[:, 2], np.ones(len(points))]
    tiles = camcal.tile_intrinsics(K, 3, 2)
    assert sum(t.width for t in tiles[0]) == 643 and sum(row[0].height for row in tiles) == 481
    x0 = np.cumsum([0] + [t.width for t in tiles[0]])
    y0 = np.cumsum([0] + [row[0].height for row in tiles])
    covered = 0
    for j, row in enumerate(tiles):
        for i, tile in enumerate(row):
            inside = (pixels[:, 0] >= x0[i] - 0.5) & (pixels[:, 0] < x0[i + 1] - 0.5) \
                & (pixels[:, 1] >= y0[j] - 0.5) & (pixels[:, 1] < y0[j + 1] - 0.5)
            P = camcal.projection_from_intrinsics(tile, 0.1, 100.0, api=api)
            clip = eye[inside] @ P.T
            u, v = camcal.pixel_from_ndc(clip[:, 0] / clip[:, 3], clip[:, 1] / clip[:, 3], tile.width, tile.height,
                                         api=api)
            np.testing.assert_allclose(np.c_[u + x0[i], v + y0[j]], pixels[inside], atol=1e-9)
            assert np.all(np.abs(clip[:, :2]) <= clip[:, 3:4] * (1 + 1e-12))  # inside the tile's frustum
            covered += int(inside.sum())
    assert covered == len(points)


def test_crop_and_tile_arguments_are_checked():
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    with pytest.raises(camcal.CamcalError, match="x must be a whole number of pixels"):
        camcal.crop_intrinsics(K, 0.5, 0, 10, 10)
    with pytest.raises(camcal.CamcalError, match=r"columns must be an integer in \[1, 640\]; got columns = 0"):
        camcal.tile_intrinsics(K, 0, 2)
    with pytest.raises(camcal.CamcalError, match=r"rows must be an integer in \[1, 480\]; got rows = True"):
        camcal.tile_intrinsics(K, 2, True)
    with pytest.raises(camcal.CamcalError, match="width must be a positive whole number"):
        camcal.scale_intrinsics(K, -1, 240)
