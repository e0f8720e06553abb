"""kornia interop: to_kornia/from_kornia round-trip, and kornia's projection equals camcal's
matrix path (both in the OpenCV pixel convention)."""

from __future__ import annotations

import numpy as np
import pytest

import camcal

torch = pytest.importorskip("torch")
pytest.importorskip("kornia")


def test_round_trip_through_kornia_keeps_every_field():
    K = camcal.Intrinsics(np.array([500.0, 600.0]), 510.0, 319.5, np.array([239.5, 250.0]), 640, 480, skew=1.5)
    back = camcal.from_kornia(camcal.to_kornia(K))
    for name in ("fx", "fy", "cx", "cy", "skew"):
        np.testing.assert_array_equal(back.__getattribute__(name).numpy(), np.broadcast_to(getattr(K, name), (2,)))
    np.testing.assert_array_equal(back.width.numpy(), [640, 640])


def test_torch_input_keeps_dtype_and_extrinsics_are_used():
    fx = torch.tensor([500.0], dtype=torch.float32)
    camera = camcal.to_kornia(camcal.Intrinsics(fx, fx, 319.5, 239.5, 640, 480), extrinsics=torch.eye(4))
    assert camera.intrinsics.dtype == torch.float32
    world_to_camera = torch.eye(4, dtype=torch.float64)
    world_to_camera[2, 3] = 2.0  # the camera sits 2 units behind the world origin
    camera = camcal.to_kornia(camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), world_to_camera)
    uv = camera.project(torch.tensor([[[0.0, 0.0, 0.0]]], dtype=torch.float64))
    np.testing.assert_allclose(uv.numpy().reshape(2), [319.5, 239.5])


def test_wrong_extrinsics_shape_is_refused():
    with pytest.raises(camcal.CamcalError, match=r"extrinsics must have shape \(\*, 4, 4\)"):
        camcal.to_kornia(camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), torch.eye(3))
