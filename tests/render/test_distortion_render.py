"""Rendering into real lenses on the real rasterizers (OpenGL, Vulkan, WebGPU), end to end.

The reference scene carries its OpenCV camera-frame point at every pixel; after the render
and the warp, cv2.projectPoints (cv2.fisheye.projectPoints) with the camera's distortion
must put each valid pixel's point back on that pixel. Where a backend cannot start, the
test skips with the reason, or fails when CI is set.
"""

from __future__ import annotations

import numpy as np
import pytest
from renderers import require_backend

from camcal import Intrinsics
from camcal.formats import Camera, Distortion
from camcal.lens_check import CUBEMAP_BOUND_PX, PINHOLE_BOUND_PX, check_distorted_render, lens_pixels

pytest.importorskip("cv2")

# real calibrations (ROS camera_info_manager's test camera, usb_cam, COLMAP's mikro OPENCV
# and FULL_OPENCV cameras, instant-ngp's fox at 1920 x 1080), written as fixtures
REAL = {
    "usb_cam_640x480": Camera(Intrinsics(438.78, 435.4, 305.6, 243.7, 640, 480),
                              Distortion("plumb_bob", (-0.361976, 0.11051, 0.001014, 0.000505, 0.0))),
    "strong_barrel_640x480": Camera(Intrinsics(1168.68, 1164.0, 295.0, 245.0, 640, 480),
                                    Distortion("plumb_bob", (-1.04482, 1.59252, -0.0196308, 0.0287906, 0.0))),
    "mikro_rational_480x848": Camera(Intrinsics(979.75, 979.75, 239.5, 423.5, 480, 848),
                                     Distortion("rational_polynomial",
                                                (-0.19896, 1.90065, 0.0, 0.0, -4.76914, 0.0, 0.0, 0.0))),
}
NGP_FOX_1920x1080 = Camera(Intrinsics(1375.52, 1374.49, 554.55, 965.76, 1080, 1920),
                           Distortion("plumb_bob", (0.0578421, -0.0805099, -0.000980296, 0.00015575, 0.0)))
# a real 3264 x 3264 COLMAP OPENCV_FISHEYE camera (past 180°), at 1/8 size
WIDE_FISHEYE = Camera(Intrinsics(123.875, 123.875, 203.5, 203.5, 408, 408),
                      Distortion("equidistant", (0.024943, 0.004998, -0.017542, 0.004552)))


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_cameras_within_0_02_px_and_the_plain_pinhole_is_caught(backend: str, name: str) -> None:
    check = check_distorted_render(REAL[name], 0.5, 50.0, backend=backend, control=True)
    assert check.ok, check.failures
    assert check.valid_fraction == 1.0
    assert check.max_residual <= PINHOLE_BOUND_PX
    assert check.max_depth_error <= 1e-4
    # negative control: without the warp every pixel is off by the distortion, pixels to tens of pixels
    assert check.control_max_residual > 50 * PINHOLE_BOUND_PX
    assert np.nanmax(check.control_residual) > 50 * check.max_residual


def test_full_hd_camera_on_opengl() -> None:
    require_backend("opengl")
    check = check_distorted_render(NGP_FOX_1920x1080, 0.5, 50.0, backend="opengl", api="direct3d")
    assert check.ok, check.failures
    assert check.max_residual <= PINHOLE_BOUND_PX


def test_wide_fisheye_through_the_cubemap_within_0_05_px(backend: str) -> None:
    check = check_distorted_render(WIDE_FISHEYE, 0.5, 50.0, backend=backend)
    assert check.path.startswith("cubemap")
    assert check.faces == 5
    # what was drawn is read from the render the check holds; the JSON lists it in this order
    doc = check.as_dict()
    assert list(doc) == ["ok", "backend", "renderer", "model", "path", "width", "height", "render_width",
                         "render_height", "faces", "oversample", "valid_fraction", "max_residual", "mean_residual",
                         "max_depth_error", "max_depth_error_at_creases", "bound_px", "control_max_residual",
                         "failures"]
    assert (doc["model"], doc["width"], doc["height"]) == ("equidistant", 408, 408)
    assert (doc["render_width"], doc["render_height"]) == check.render.render_size
    assert doc["valid_fraction"] == float(check.render.valid.mean())
    assert isinstance(doc["failures"], list)
    assert check.ok, check.failures
    assert check.max_residual <= CUBEMAP_BOUND_PX
    behind = check.render.rays[..., 2] < 0  # rays past 90°, checked with the model's formula
    assert behind.sum() > 1000
    assert np.nanmax(check.residual[behind]) <= CUBEMAP_BOUND_PX


def test_a_wrong_map_is_caught(backend: str) -> None:
    """The check is not blind: a warp built for k1 off by 2 % misses the real lens."""
    camera = REAL["usb_cam_640x480"]
    k = list(camera.distortion.coefficients)
    k[0] *= 1.02
    check = check_distorted_render(Camera(camera.intrinsics, Distortion("plumb_bob", tuple(k))), 0.5, 50.0,
                                   backend=backend)
    assert check.ok
    drawn = np.isfinite(check.points).all(axis=-1)
    rows, columns = np.nonzero(drawn)
    pixels = lens_pixels(camera, check.points[drawn])
    assert np.hypot(pixels[:, 0] - columns, pixels[:, 1] - rows).max() > 50 * PINHOLE_BOUND_PX
