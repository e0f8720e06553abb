"""A calibration record becomes render matrices, and a distorted lens says that the matrix
cannot express its distortion (a warning in the API, one stderr line in the CLI)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import camcal

K = camcal.Intrinsics(520.0, 515.0, 319.5, 239.5, 640, 480)


def test_projection_of_a_distorted_record_warns_and_equals_the_intrinsics_matrix():
    record = camcal.Camera(K, camcal.Distortion("plumb_bob", (-0.2, 0.05, 0.0, 0.0, 0.0)))
    with pytest.warns(camcal.DistortionIgnoredWarning, match="cv2.undistort"):
        P = record.projection(0.1, 100.0, api="vulkan")
    np.testing.assert_array_equal(P, camcal.projection_from_intrinsics(K, 0.1, 100.0, api="vulkan"))


def test_undistorted_record_is_silent_and_posed_record_gives_view_projection():
    R, t = camcal.rotation_from_rvec(np.array([0.1, 0.2, 0.3])), np.array([0.0, 0.0, 2.0])
    record = camcal.Camera(K, camcal.Distortion("plumb_bob", (0.0,) * 5), rotation=R, translation=t)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        M = record.view_projection(0.1, 100.0)
    np.testing.assert_allclose(M, camcal.view_projection_from_camera(K, R, t, 0.1, 100.0))
    with pytest.raises(camcal.CamcalError, match="has no pose"):
        camcal.Camera(K).view_projection(0.1, 100.0)
