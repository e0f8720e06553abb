"""camcal.verify: synthetic points through cv2.projectPoints, kornia and the matrix agree
within 1e-6 px at any resolution up to 16384 px, for every clip space — and the check fails
when the matrix is wrong."""

from __future__ import annotations

import io
import math
import sys
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camcal
from camcal import verification as verify_module
from camcal.conventions import API_PRESETS


@st.composite
def cameras(draw):
    width, height = draw(st.integers(1, 16384)), draw(st.integers(1, 16384))
    return camcal.Intrinsics(
        fx=draw(st.floats(1, 1e5)), fy=draw(st.floats(1, 1e5)),
        cx=draw(st.floats(-0.5 * width, 1.5 * width)), cy=draw(st.floats(-0.5 * height, 1.5 * height)),
        width=width, height=height, skew=draw(st.floats(-50, 50)),
    )


@settings(max_examples=40)
@given(K=cameras(), near=st.floats(1e-4, 1e2), ratio=st.one_of(st.just(math.inf), st.floats(1.01, 1e5)),
       api=st.sampled_from(tuple(API_PRESETS)), reversed_z=st.booleans(),
       convention=st.sampled_from(("opencv", "corner")))
def test_three_paths_agree_within_a_micro_pixel(K, near, ratio, api, reversed_z, convention):
    report = camcal.verify(K, near, near * ratio, api=camcal.clip_space(api, reversed_z=reversed_z),
                           pixel_convention=convention, points=200)
    assert report.ok, report
    assert set(report.pixel_errors) == {"opencv", "kornia", "matrix"}
    assert report.max_pixel_error <= 1e-6
    assert report.inside_clip_volume


def test_points_cover_the_image_and_the_depth_range():
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    points, pixels = camcal.synthetic_points(K, 0.1, 100.0, count=5000, seed=1)
    assert pixels[:, 0].min() < 1
    assert pixels[:, 0].max() > 638
    assert pixels[:, 1].max() > 478
    assert points[:, 2].min() < 0.11
    assert points[:, 2].max() > 99
    assert np.all((points[:, 2] > 0.1) & (points[:, 2] < 100.0))
    again, _ = camcal.synthetic_points(K, 0.1, 100.0, count=5000, seed=1)
    np.testing.assert_array_equal(points, again)


@pytest.mark.parametrize("wrong", ["no_half_pixel", "y_flipped", "wrong_depth_range"])
def test_a_wrong_matrix_fails_the_check(monkeypatch, wrong):
    """Negative controls: each classic mistake is caught by the matrix path."""
    correct = camcal.projection_from_intrinsics

    def broken(K, near, far, *, pixel_convention="opencv", api="opengl"):
        if wrong == "no_half_pixel":
            shifted = camcal.Intrinsics(K.fx, K.fy, K.cx + 0.5, K.cy + 0.5, K.width, K.height, K.skew)
            return correct(shifted, near, far, pixel_convention=pixel_convention, api=api)
        P = np.array(correct(K, near, far, pixel_convention=pixel_convention, api=api))
        if wrong == "y_flipped":
            P[1] *= -1
            return P
        return correct(K, near, far, pixel_convention=pixel_convention,
                       api=camcal.clip_space(api, depth_range="zero_to_one"))

    monkeypatch.setattr(verify_module, "projection_from_intrinsics", broken)
    report = camcal.verify(camcal.Intrinsics(500.0, 520.0, 300.0, 200.0, 640, 480), 0.1, 100.0)
    assert not report.ok
    if wrong == "wrong_depth_range":
        assert report.max_ndc_depth_error > 0.1 or not report.inside_clip_volume
    else:
        assert report.pixel_errors["matrix"] >= 0.5
        assert report.pixel_errors["opencv"] < 1e-6


def test_verify_takes_one_camera():
    K = camcal.Intrinsics(np.array([500.0, 600.0]), 500.0, 319.5, 239.5, 640, 480)
    with pytest.raises(camcal.CamcalError, match="verify takes one camera"):
        camcal.verify(K, 0.1, 10.0)


# -- hostile values: one clear error, never a traceback ----------------------------------------

K640 = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"near": 1.0, "far": 1.000001}, r"verify needs \(far - near\)/far >= 1e-05: .*far/\(far - near\) = 1e\+06"),
        ({"near": 1.0, "far": 1.0}, r"far must be greater than near .*; got far = 1.0"),
        ({"near": float("nan"), "far": 1.0}, r"near must be positive and finite; got near = nan"),
        ({"near": True, "far": 10.0}, r"near must be a number; got True \(a boolean is not a number\)"),
        ({"near": 0.1, "far": [10.0]}, r"far must be one number; got far = \[10.0\]"),
        ({"seed": -1}, r"seed must be an integer >= 0; got seed = -1"),
        ({"seed": 1.5}, r"seed must be an integer >= 0; got seed = 1.5"),
        ({"points": 10**8}, r"points must be an integer in \[0, 1000000\]; got points = 100000000"),
        ({"points": -1}, r"points must be an integer in \[0, 1000000\]"),
        ({"points": True}, r"points must be an integer in \[0, 1000000\]; got points = True"),
        ({"tolerance_px": float("nan")}, r"tolerance_px must be a finite number >= 0; got tolerance_px = nan"),
        ({"tolerance_ndc_depth": -1e-9}, r"tolerance_ndc_depth must be a finite number >= 0"),
    ],
)
def test_hostile_values_are_refused_by_name(kwargs, message):
    args = {"near": 0.1, "far": 10.0, **kwargs}
    with pytest.raises(camcal.CamcalError, match=message):
        camcal.verify(K640, args.pop("near"), args.pop("far"), **args)


@given(near=st.floats(1e-6, 1e6), span=st.floats(1.0001e-5, 1e-3))
def test_planes_just_far_enough_apart_pass(near, span):
    """At the smallest span verify accepts, the NDC depth still meets its 1e-9 tolerance."""
    far = near / (1 - span)
    report = camcal.verify(K640, near, far, points=50)
    assert report.ok, report


@given(near=st.floats(1e-6, 1e6), ratio=st.floats(1 + 1e-15, 1.1))
def test_synthetic_points_stay_strictly_inside_any_depth_range(near, ratio):
    far = near * ratio
    if not far > near:
        return
    points, _ = camcal.synthetic_points(K640, near, far, count=20, seed=3)
    assert np.all(points[:, 2] >= near)
    assert np.all(points[:, 2] <= far)


def test_tensors_that_require_grad_are_verified_detached():
    torch = pytest.importorskip("torch")
    fx = torch.tensor(500.0, dtype=torch.float64, requires_grad=True)
    K = camcal.Intrinsics(fx, torch.tensor(510.0, dtype=torch.float64, requires_grad=True), 319.5, 239.5, 640, 480)
    report = camcal.verify(K, 0.1, 10.0, api="vulkan", points=100)
    assert report.ok, report
    assert set(report.pixel_errors) == {"opencv", "kornia", "matrix"}
    assert fx.requires_grad  # the caller's tensors are untouched


def test_float32_tensors_are_checked_in_their_own_precision():
    """The matrix and kornia paths run in the camera's dtype; float32 misses 1e-6 px and says so."""
    torch = pytest.importorskip("torch")
    K = camcal.Intrinsics(*(torch.tensor(v) for v in (500.0, 500.0, 319.5, 239.5)), 640, 480)
    strict = camcal.verify(K, 0.1, 10.0, points=200)
    assert not strict.ok
    assert strict.pixel_errors["opencv"] < 1e-9
    assert camcal.verify(K, 0.1, 10.0, points=200, tolerance_px=1e-3, tolerance_ndc_depth=1e-5).ok


# -- the command line -------------------------------------------------------------------------

CAMERA = ["verify", "--fx", "500", "--fy", "500", "--cx", "319.5", "--cy", "239.5", "--width", "640", "--height",
          "480"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--near", "1", "--far", "1.000001"], "verify needs (far - near)/far >= 1e-05"),
        (["--near", "0.1", "--far", "10", "--seed", "-1"], "verify: argument --seed: must be >= 0; got -1"),
        (["--near", "0.1", "--far", "10", "--seed", "0.5"], "verify: argument --seed: must be a whole number"),
        (["--near", "0.1", "--far", "10", "--points", "1e8"],
         "verify: argument --points: must be from 0 to 1000000; got 1e8"),
        (["--near", "0.1", "--far", "10", "--points", "nan"], "verify: argument --points: must be a whole number"),
        (["--near", "0.1", "--far", "10", "--tolerance", "inf"],
         "verify: argument --tolerance: must be a finite number >= 0; got inf"),
        (["--near", "0.1", "--far", "10", "--depth-format", "unorm24"],
         "--depth-format picks the depth buffer of --renderer; add --renderer BACKEND"),
        (["--near", "0.1", "--far", "10", "--depth-format", "depth24"], "argument --depth-format: invalid choice"),
    ],
)
def test_cli_hostile_values_give_one_error_line(capsys, args, message):
    from cli.main import main

    assert main([*CAMERA, *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("camcal: error: ")
    assert message in captured.err
    assert captured.err.count("\n") == 1


def test_cli_points_take_scientific_notation(capsys):
    from cli.main import main

    assert main([*CAMERA, "--near", "0.1", "--far", "10", "--points", "2e2", "--json"]) == 0
    import json

    assert json.loads(capsys.readouterr().out)["points"] == 208


class Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def test_cli_says_what_it_loads_on_a_terminal_only(monkeypatch, capsys):
    """A slow step (importing torch and kornia: seconds on a first run) says so on a terminal;
    in a pipe or with --quiet stderr stays empty. Here every step counts as slow, and the
    imports wait (at most 10 s) until the status line is out."""
    import importlib

    from cli import progress
    from cli.main import main

    monkeypatch.setattr(progress, "STATUS_AFTER_S", 0.0)
    real_import = importlib.import_module
    terminal = Terminal()

    def slow_import(name, package=None):
        deadline = time.monotonic() + 10
        while name == "cv2" and "camcal: loading" not in terminal.getvalue() and time.monotonic() < deadline:
            time.sleep(0.01)
        return real_import(name, package)

    args = [*CAMERA, "--near", "0.1", "--far", "10", "--points", "10"]
    assert main(args) == 0
    assert capsys.readouterr().err == ""  # not a terminal
    monkeypatch.setattr("sys.stderr", terminal)
    assert main([*args, "--quiet"]) == 0
    assert terminal.getvalue() == ""
    monkeypatch.setattr(importlib, "import_module", slow_import)
    assert main(args) == 0
    line = terminal.getvalue()
    assert line.startswith("camcal: loading cv2")
    assert line.endswith(" for the reference projections …\n")


def test_kornia_is_skipped_below_its_divide_threshold_and_the_rest_still_checks():
    pytest.importorskip("kornia")
    report = camcal.verify(K640, 1e-300, 1e300, points=100)
    assert report.ok, report
    assert set(report.pixel_errors) == {"opencv", "matrix"}
    assert "z <= 1e-8 undivided" in report.skipped["kornia"]
    assert "kornia" in camcal.verify(K640, verify_module.KORNIA_MIN_DEPTH, 10.0, points=10).pixel_errors


@pytest.mark.parametrize("fx", [1e-300, 1e-100])
def test_a_field_of_view_beyond_float64_is_refused_not_reported_as_nan(fx):
    K = camcal.Intrinsics(fx, 500.0, 319.5, 239.5, 640, 480)
    with pytest.raises(camcal.CamcalError, match=r"verify cannot check this camera: the opencv path gives "
                       r"non-finite pixels for rays up to \|x/z\| = .*\(fx = 1e-"):
        camcal.verify(K, 0.1, 10.0, points=10)


def test_progress_without_tqdm_rewrites_one_line_and_clears_it(monkeypatch):
    from cli import progress

    terminal = Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm now raises ImportError
    assert list(progress.progress(["vulkan", "opengl"], total=2, what="rasterizers", quiet=False)) == [
        "vulkan", "opengl"]
    shown = terminal.getvalue()
    assert "\rcamcal: rasterizers 0/2 vulkan" in shown
    assert "\rcamcal: rasterizers 1/2 opengl" in shown
    assert shown.endswith("\r")
    assert shown.rstrip("\r ").endswith("opengl")
