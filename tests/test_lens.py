"""camcal.lens against cv2.projectPoints / cv2.fisheye.projectPoints, and its exact inverse."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camcal import CamcalError, Intrinsics
from camcal.formats import Camera, Distortion
from camcal.lens import LENS_MODELS, lens_from_camera, pixels_from_points, rays_from_pixels

SIZES = [(640, 480), (800, 600), (1280, 720), (1440, 1080), (1920, 1080)]
# real calibrations (ROS camera_info_manager test camera, usb_cam, a COLMAP fisheye, ...) written as fixtures
REAL = {
    "strong_barrel": (Intrinsics(1168.68, 1164.0, 295.0, 245.0, 640, 480),
                      Distortion("plumb_bob", (-1.04482, 1.59252, -0.0196308, 0.0287906, 0.0))),
    "usb_cam": (Intrinsics(438.78, 435.4, 305.6, 243.7, 640, 480),
                Distortion("plumb_bob", (-0.361976, 0.11051, 0.001014, 0.000505, 0.0))),
    "charuco_k3": (Intrinsics(452.51, 451.1, 330.0, 238.5, 640, 480),
                   Distortion("plumb_bob", (0.12137, -1.08547, 0.00011787, -0.00046241, 2.95426))),
    "mikro_rational": (Intrinsics(979.75, 979.75, 239.5, 423.5, 480, 848),
                       Distortion("rational_polynomial", (-0.19896, 1.90065, 0.0, 0.0, -4.76914, 0.0, 0.0, 0.0))),
}


def camera_of(name):
    return Camera(*REAL[name])


def cv2_pixels(camera, points):
    K = camera.intrinsics.matrix()
    D = np.array(camera.distortion.coefficients)
    if camera.distortion.model == "equidistant":
        out, _ = cv2.fisheye.projectPoints(points[:, None, :], np.zeros(3), np.zeros(3), K, D)
    else:
        out, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), K, D)
    return out.reshape(-1, 2)


@st.composite
def real_looking_cameras(draw, models=LENS_MODELS[:4]):
    width, height = draw(st.sampled_from(SIZES))
    f = width * draw(st.floats(0.4, 1.6))
    K = Intrinsics(f, f * draw(st.floats(0.97, 1.03)), (width - 1) / 2 + draw(st.floats(-0.05, 0.05)) * width,
                   (height - 1) / 2 + draw(st.floats(-0.05, 0.05)) * height, width, height)
    model = draw(st.sampled_from(models))
    k = [draw(st.floats(-1.0, 1.0)), draw(st.floats(-1.5, 1.5)), draw(st.floats(-0.01, 0.01)),
         draw(st.floats(-0.01, 0.01)), draw(st.floats(-3.0, 3.0))]
    if model != "plumb_bob":
        k += [draw(st.floats(-0.5, 0.5)), draw(st.floats(-1.0, 1.0)), draw(st.floats(-2.0, 2.0))]
    if model in ("thin_prism", "tilted"):
        k += [draw(st.floats(-0.01, 0.01)) for _ in range(4)]
    if model == "tilted":
        k += [draw(st.floats(-0.05, 0.05)), draw(st.floats(-0.05, 0.05))]
    return Camera(K, Distortion(model, tuple(k)))


@st.composite
def fisheyes(draw):
    size = draw(st.sampled_from([(640, 640), (1024, 768), (1280, 960)]))
    f = size[0] / draw(st.floats(1.5, 6.0))
    K = Intrinsics(f, f, (size[0] - 1) / 2 + draw(st.floats(-10, 10)), (size[1] - 1) / 2 + draw(st.floats(-10, 10)),
                   *size)
    return Camera(K, Distortion("equidistant", tuple(draw(st.floats(-0.05, 0.05)) for _ in range(4))))


def image_pixels(camera, n=500, seed=0):
    K = camera.intrinsics
    rng = np.random.default_rng(seed)
    corners = np.array([[0, 0], [K.width - 1, 0], [0, K.height - 1], [K.width - 1, K.height - 1]], float)
    return np.r_[corners, rng.uniform([-0.5, -0.5], [K.width - 0.5, K.height - 0.5], (n, 2))]


@given(real_looking_cameras())
def test_forward_model_is_cv2_projectPoints(camera):
    rng = np.random.default_rng(1)
    points = rng.uniform([-0.6, -0.6, 1.0], [0.6, 0.6, 3.0], (300, 3))
    assert np.abs(pixels_from_points(camera, points) - cv2_pixels(camera, points)).max() < 1e-8


@settings(max_examples=60)
@given(real_looking_cameras())
def test_inverse_reprojects_through_cv2_within_1e4_px(camera):
    pixels = image_pixels(camera)
    rays, valid = rays_from_pixels(camera, pixels)
    lens = lens_from_camera(camera)
    assert valid.any()
    error = np.abs(cv2_pixels(camera, rays[valid]) - pixels[valid]).max()
    assert error < 1e-4, error
    # an invalid pixel lies at the edge of the lens's reach (beyond the image of the radial
    # monotone domain, give or take the tangential, prism and tilt terms)
    xd, yd = lens.distorted_from_pixels(pixels[~valid, 0], pixels[~valid, 1])
    untilted = np.linalg.solve(lens.tilt, np.stack([xd, yd, np.ones_like(xd)]))
    c, L = lens.coefficients, lens.limit
    shift = (3 * (abs(c["p1"]) + abs(c["p2"])) * L**2 + (abs(c["s1"]) + abs(c["s3"])) * L**2
             + (abs(c["s2"]) + abs(c["s4"])) * L**4)  # the most the non-radial terms move a point there
    assert np.all(np.hypot(*(untilted[:2] / untilted[2])) > lens.image_limit - shift - 1e-9)


@settings(max_examples=60)
@given(real_looking_cameras())
def test_inverse_recovers_every_ray_inside_the_monotone_domain(camera):
    lens = lens_from_camera(camera)
    rng = np.random.default_rng(2)
    r = min(lens.limit, 1.2) * np.sqrt(rng.uniform(0, 0.98, 400))
    phi = rng.uniform(0, 2 * np.pi, 400)
    rays = np.stack([r * np.cos(phi), r * np.sin(phi), np.ones_like(r)], -1)
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    pixels = pixels_from_points(camera, rays)
    back, valid = rays_from_pixels(camera, pixels)
    # with tangential/prism/tilt terms the 2-D map may fold a little inside the radial limit
    ok = valid & np.isfinite(pixels).all(-1)
    assert ok.mean() > 0.9
    assert np.abs(pixels_from_points(camera, back[ok]) - pixels[ok]).max() < 1e-6


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_cameras_invert_where_cv2_undistortPoints_default_stops_early(name):
    camera = camera_of(name)
    pixels = image_pixels(camera, 2000)
    rays, valid = rays_from_pixels(camera, pixels)
    assert valid.all()
    ours = np.abs(cv2_pixels(camera, rays) - pixels).max()
    assert ours < 1e-9
    K, D = camera.intrinsics.matrix(), np.array(camera.distortion.coefficients)
    default = cv2.undistortPoints(pixels[:, None], K, D).reshape(-1, 2)
    cv2_default = np.abs(cv2_pixels(camera, np.c_[default, np.ones(len(default))]) - pixels).max()
    if name in ("usb_cam", "charuco_k3"):
        assert cv2_default > 0.1  # the trap of ../shared/convention-sources.md, shown on a real camera
    assert ours < cv2_default


@given(fisheyes())
def test_equidistant_formula_is_cv2_fisheye_in_front_and_inverts_everywhere(camera):
    rng = np.random.default_rng(3)
    front = rng.uniform([-2, -2, 0.05], [2, 2, 2], (300, 3))
    assert np.abs(pixels_from_points(camera, front) - cv2_pixels(camera, front)).max() < 1e-8
    pixels = image_pixels(camera)
    rays, valid = rays_from_pixels(camera, pixels)
    assert np.abs(pixels_from_points(camera, rays[valid]) - pixels[valid]).max() < 1e-7


def test_cv2_fisheye_misprojects_rays_behind_and_the_formula_does_not():
    K = Intrinsics(200.0, 200.0, 399.5, 399.5, 800, 800)
    k = (0.02, -0.004, 0.001, -0.0002)
    camera = Camera(K, Distortion("equidistant", k))
    theta = np.radians([100.0, 120.0, 150.0, 175.0])
    rays = np.stack([np.sin(theta), np.zeros(4), np.cos(theta)], -1)
    ours = pixels_from_points(camera, rays)
    t2 = theta**2
    theta_d = theta * (1 + k[0] * t2 + k[1] * t2**2 + k[2] * t2**3 + k[3] * t2**4)
    np.testing.assert_allclose(ours[:, 0], 200.0 * theta_d + 399.5, rtol=0, atol=1e-9)  # r = f θd
    assert np.all(np.abs(cv2_pixels(camera, rays)[:, 0] - ours[:, 0]) > 50)  # cv2 folds them in front


def test_fisheye_skew_is_cv2_alpha():
    K = Intrinsics(300.0, 310.0, 320.0, 240.0, 640, 480, skew=3.0)
    camera = Camera(K, Distortion("equidistant", (0.01, 0.0, 0.0, 0.0)))
    points = np.random.default_rng(4).uniform([-1, -1, 0.5], [1, 1, 2], (50, 3))
    ref, _ = cv2.fisheye.projectPoints(points[:, None], np.zeros(3), np.zeros(3),
                                       np.array([[300.0, 0, 320], [0, 310, 240], [0, 0, 1]]),
                                       np.array([0.01, 0, 0, 0.0]), alpha=3.0 / 300.0)
    assert np.abs(pixels_from_points(camera, points) - ref.reshape(-1, 2)).max() < 1e-9


def test_pixels_beyond_the_fold_are_invalid_not_wrong():
    # k1 < 0 alone: r_d = r (1 + k1 r²) peaks at r = 1/sqrt(-3 k1); nothing lies beyond it
    camera = Camera(Intrinsics(300.0, 300.0, 319.5, 239.5, 640, 480), Distortion("plumb_bob", (-0.5, 0, 0, 0, 0)))
    lens = lens_from_camera(camera)
    assert lens.limit == pytest.approx(1 / math.sqrt(1.5), rel=1e-9)
    _, valid = rays_from_pixels(camera, [[319.5, 239.5], [639.0, 479.0]])
    assert valid.tolist() == [True, False]


def test_refusals_name_the_problem():
    K = Intrinsics(300.0, 300.0, 319.5, 239.5, 640, 480, skew=1.0)
    with pytest.raises(CamcalError, match="skew must be 0"):
        lens_from_camera(Camera(K, Distortion("plumb_bob", (-0.1, 0, 0, 0, 0))))
    with pytest.raises(CamcalError, match="not one OpenCV projects"):
        lens_from_camera(Camera(K, Distortion("fov", (0.9,))))
    with pytest.raises(CamcalError, match=r"shape \(\*, 2\)"):
        rays_from_pixels(Camera(K), [1.0, 2.0, 3.0])


def test_a_lens_holds_the_reference_cameras_intrinsics_and_compares_by_identity() -> None:
    from camcal.reference import ScalarCamera, scalar_camera

    K = Intrinsics(500.0, 510.0, 319.5, 239.5, 640, 480)
    distortion = Distortion("plumb_bob", (-0.2, 0.0, 0.0, 0.0, 0.0))
    lens = lens_from_camera(Camera(K, distortion))
    assert isinstance(lens, ScalarCamera)
    assert ScalarCamera(lens.fx, lens.fy, lens.cx, lens.cy, lens.skew, lens.width, lens.height) == scalar_camera(K)
    assert lens.pixel_convention == "opencv"
    u, v = lens.pixel_grid()
    assert u.shape == (480, 640)
    assert (u[0, 0], v[-1, 0]) == (0.0, 479.0)
    other = lens_from_camera(Camera(K, Distortion("plumb_bob", (0.1, 0.0, 0.0, 0.0, 0.0))))
    assert lens != other
    assert len({lens, other}) == 2
