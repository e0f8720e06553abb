"""intrinsics_from_projection and Frustum.from_matrix refuse matrices that no pinhole camera
produces, each with a message naming the offending entry."""

from __future__ import annotations

import numpy as np
import pytest

import camcal

K = camcal.Intrinsics(500.0, 510.0, 300.0, 200.0, 640, 480)
P = camcal.projection_from_intrinsics(K, 0.1, 100.0)


@pytest.mark.parametrize("entry", [(0, 3), (1, 0), (1, 3), (2, 0), (2, 1), (3, 0), (3, 1), (3, 3)])
def test_terms_no_pinhole_camera_produces(entry):
    bad = P.copy()
    bad[entry] = 0.5
    with pytest.raises(camcal.CamcalError, match=rf"P\[{entry[0]}, {entry[1]}\] must be zero"):
        camcal.intrinsics_from_projection(bad, 640, 480)


def test_orthographic_bottom_row():
    with pytest.raises(camcal.CamcalError, match=r"P\[3, 2\] must be non-zero"):
        camcal.intrinsics_from_projection(camcal.ortho(-1, 1, -1, 1, 0.1, 10), 640, 480)


def test_y_flipped_matrix_names_the_convention():
    flipped = P.copy()
    flipped[1] *= -1
    with pytest.raises(camcal.CamcalError, match="ndc_y='down'"):
        camcal.intrinsics_from_projection(flipped, 640, 480)
    K2, _, _ = camcal.intrinsics_from_projection(flipped, 640, 480, api=camcal.clip_space("opengl", ndc_y="down"))
    assert K2.fy == pytest.approx(510.0, rel=1e-14)


def test_planes_not_positive_and_ordered():
    swapped = P.copy()
    swapped[2, 2], swapped[2, 3] = -swapped[2, 2], -swapped[2, 3]
    with pytest.raises(camcal.CamcalError, match="(near|far) must be"):
        camcal.intrinsics_from_projection(swapped, 640, 480)
    with pytest.raises(camcal.CamcalError, match=r"P\[2, 3\] must be non-zero"):
        bad = P.copy()
        bad[2, 3] = 0
        camcal.intrinsics_from_projection(bad, 640, 480)


def test_non_finite_shape_and_batch_index():
    bad = np.stack([P, P, P])
    bad[1, 0, 3] = 1.0
    with pytest.raises(camcal.CamcalError, match=r"P\[0, 3\] must be zero .*; got P\[1\]\[0, 3\] = 1.0"):
        camcal.intrinsics_from_projection(bad, 640, 480)
    nan = P.copy()
    nan[2, 2] = np.nan
    with pytest.raises(camcal.CamcalError, match=r"P must have finite entries; got P\[2, 2\] = nan"):
        camcal.intrinsics_from_projection(nan, 640, 480)
    with pytest.raises(camcal.CamcalError, match=r"shape \(\*, 4, 4\); got shape \(3, 4\)"):
        camcal.intrinsics_from_projection(P[:3], 640, 480)


def test_reversed_and_forward_depth_cannot_be_confused():
    """A forward matrix read as reversed-Z (or the reverse) gives far < near: refused."""
    with pytest.raises(camcal.CamcalError, match="far must be greater than near"):
        camcal.intrinsics_from_projection(P, 640, 480, api=camcal.clip_space("opengl", reversed_z=True))
    R = camcal.projection_from_intrinsics(K, 0.1, 100.0, api=camcal.clip_space("opengl", reversed_z=True))
    with pytest.raises(camcal.CamcalError, match="far must be greater than near"):
        camcal.intrinsics_from_projection(R, 640, 480)


def test_y_flip_and_handedness_cannot_be_confused():
    with pytest.raises(camcal.CamcalError, match=r"P\[1, 1\] must be negative for NDC y down"):
        camcal.intrinsics_from_projection(P, 640, 480, api="vulkan")
    with pytest.raises(camcal.CamcalError, match=r"P\[0, 0\] must be positive"):
        camcal.intrinsics_from_projection(P, 640, 480, api="direct3d")


def test_frustum_and_ortho_invalid_arguments():
    with pytest.raises(camcal.CamcalError, match="left must differ from right"):
        camcal.Frustum(1.0, 1.0, -1.0, 1.0, 0.1, 10.0)
    with pytest.raises(camcal.CamcalError, match="bottom must differ from top"):
        camcal.Frustum(-1.0, 1.0, 2.0, 2.0, 0.1, 10.0)
    with pytest.raises(camcal.CamcalError, match="far must be greater than near"):
        camcal.Frustum(-1.0, 1.0, -1.0, 1.0, 0.1, 0.1)
    with pytest.raises(camcal.CamcalError, match="far must be finite"):
        camcal.Ortho(-1.0, 1.0, -1.0, 1.0, 0.1, float("inf"))
    with pytest.raises(camcal.CamcalError, match="near must differ from far"):
        camcal.Ortho(-1.0, 1.0, -1.0, 1.0, 2.0, 2.0)
    with pytest.raises(camcal.CamcalError, match="right must be greater than left"):
        camcal.intrinsics_from_frustum(camcal.Frustum(1.0, -1.0, -1.0, 1.0, 0.1, 10.0), 640, 480)
