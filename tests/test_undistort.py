"""undistort_camera follows OpenCV's new-camera functions; undistort_maps equals cv2.initUndistortRectifyMap."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from test_lens import REAL, real_looking_cameras

import camcal
from camcal import CamcalError, Intrinsics
from camcal.formats import Camera, Distortion
from camcal.undistort import INVALID_MAP_VALUE, undistort_camera, undistort_maps
from cli.main import main

PLUMB = Camera(*REAL["usb_cam"], name="usb")
FISHEYE = Camera(Intrinsics(290.0, 290.0, 399.5, 251.5, 800, 503), Distortion("equidistant", (0.02, -0.01, 0.003, 0.0)))


def cv2_maps(camera, new):
    K, D, Kn = camera.intrinsics.matrix(), np.array(camera.distortion.coefficients), new.intrinsics.matrix()
    size = (int(new.intrinsics.width), int(new.intrinsics.height))
    if camera.distortion.model == "equidistant":
        return cv2.fisheye.initUndistortRectifyMap(K, D, np.eye(3), Kn, size, cv2.CV_32FC1)
    return cv2.initUndistortRectifyMap(K, D, None, Kn, size, cv2.CV_32FC1)


@pytest.mark.parametrize("alpha", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("size", [None, (800, 600)])
def test_new_camera_is_cv2_getOptimalNewCameraMatrix(alpha, size):
    new = undistort_camera(PLUMB, alpha=alpha, size=size)
    K, D = PLUMB.intrinsics.matrix(), np.array(PLUMB.distortion.coefficients)
    expected, _ = cv2.getOptimalNewCameraMatrix(K, D, (640, 480), alpha, size or (640, 480))
    np.testing.assert_allclose(new.intrinsics.matrix(), expected, rtol=1e-12)
    assert new.distortion is None
    assert new.name == "usb"
    assert (new.intrinsics.width, new.intrinsics.height) == (size or (640, 480))


@pytest.mark.parametrize("alpha", [0.0, 1.0])
def test_fisheye_new_camera_is_cv2_fisheye_estimate(alpha):
    new = undistort_camera(FISHEYE, alpha=alpha)
    expected = cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(
        FISHEYE.intrinsics.matrix(), np.array(FISHEYE.distortion.coefficients), (800, 503), np.eye(3), balance=alpha)
    np.testing.assert_allclose(new.intrinsics.matrix(), expected, rtol=1e-12)


@settings(max_examples=50)
@given(real_looking_cameras())
def test_maps_equal_cv2_initUndistortRectifyMap(camera):
    new = Camera(Intrinsics(camera.intrinsics.fx * 0.8, camera.intrinsics.fy * 0.8, camera.intrinsics.cx,
                            camera.intrinsics.cy, 160, 120))
    ours = undistort_maps(camera, new)
    theirs = cv2_maps(camera, new)
    valid = ours[0] != INVALID_MAP_VALUE
    for a, b in zip(ours, theirs, strict=False):
        assert a.dtype == np.float32
        assert a.shape == (120, 160)
        scale = np.maximum(1.0, np.abs(b[valid]))
        assert np.all(np.abs(a[valid] - b[valid]) <= 4e-7 * scale)


def test_fisheye_maps_equal_cv2_and_undistort_images():
    new = undistort_camera(FISHEYE, alpha=0.0)
    ours, theirs = undistort_maps(FISHEYE, new), cv2_maps(FISHEYE, new)
    assert max(np.abs(a - b).max() for a, b in zip(ours, theirs, strict=False)) < 1e-3
    # a 3-D point's undistorted pixel samples its distorted pixel (to the rounding of the lookup)
    line = np.stack([np.linspace(-1, 1, 50), np.full(50, 0.3), np.full(50, 1.5)], -1)
    distorted = camcal.pixels_from_points(FISHEYE, line)
    map_x, map_y = ours
    pixels = camcal.pixels_from_points(new, line)
    rows = np.clip(np.round(pixels[:, 1]).astype(int), 0, 502)
    columns = np.clip(np.round(pixels[:, 0]).astype(int), 0, 799)
    assert np.abs(np.c_[map_x[rows, columns], map_y[rows, columns]] - distorted).max() < 3.0


def test_invalid_rays_are_marked():
    folding = Camera(Intrinsics(300.0, 300.0, 319.5, 239.5, 640, 480), Distortion("plumb_bob", (-0.5, 0, 0, 0, 0)))
    wide = Camera(Intrinsics(100.0, 100.0, 319.5, 239.5, 640, 480))
    map_x, _ = undistort_maps(folding, wide)
    assert map_x[240, 320] != INVALID_MAP_VALUE
    assert map_x[0, 0] == INVALID_MAP_VALUE


def test_refusals():
    with pytest.raises(CamcalError, match="alpha must be a number in"):
        undistort_camera(PLUMB, alpha=2.0)
    with pytest.raises(CamcalError, match=r"size must be \(width, height\).*; got width = 0"):
        undistort_camera(PLUMB, size=(0, 10))
    with pytest.raises(CamcalError, match="new_camera must be a pinhole"):
        undistort_maps(PLUMB, PLUMB)


def test_cli_writes_calibration_and_maps(tmp_path, capsys):
    source = tmp_path / "ost.yaml"
    camcal.save(PLUMB, source, "ros")
    out, maps = tmp_path / "new.yaml", tmp_path / "maps.npz"
    assert main(["undistort", str(source), "--alpha", "1", "-o", str(out), "--maps", str(maps), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    new = camcal.load(out)
    assert not new.is_distorted
    expected = undistort_camera(camcal.load(source), alpha=1.0)
    np.testing.assert_allclose(new.intrinsics.matrix(), expected.intrinsics.matrix(), rtol=1e-9)
    assert doc["intrinsics"]["width"] == 640
    with np.load(maps) as stored:
        np.testing.assert_array_equal(stored["map_x"], undistort_maps(camcal.load(source), new)[0])


def test_cli_errors_are_one_line_and_write_nothing(tmp_path, capsys):
    source = tmp_path / "ost.yaml"
    camcal.save(PLUMB, source, "ros")
    maps = tmp_path / "maps.npz"
    assert main(["undistort", str(source), "--alpha", "3", "-o", str(tmp_path / "n.yaml"), "--maps", str(maps)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("camcal: error: --alpha")
    assert err.count("\n") == 1
    assert main(["undistort", str(source), "-o", str(tmp_path / "missing" / "n.yaml"), "--maps", str(maps)]) == 2
    assert not maps.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ost.yaml"]


def test_cli_warns_once_when_the_camera_has_no_lens_distortion(tmp_path, capsys):
    """A pinhole file still converts (its intrinsics unchanged), with one warning on stderr
    that says so; the same warning form as distort-map's."""
    source = tmp_path / "pinhole.yaml"
    camcal.save(Camera(PLUMB.intrinsics), source, "ros")
    out = tmp_path / "new.yaml"
    assert main(["undistort", str(source), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert err == f"camcal: warning: {source} has no lens distortion: the new calibration has the same intrinsics\n"
    np.testing.assert_array_equal(camcal.load(out).intrinsics.matrix(), PLUMB.intrinsics.matrix())
