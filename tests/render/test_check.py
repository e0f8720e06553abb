"""camcal's own matrices, checked on real rasterizers (camcal.render.check_renderer) and
through ``camcal verify --renderer/--plot``.

Every preset runs on every backend that implements it (camcal.render.backends_for), for
cameras of very different shapes, finite and infinite far planes, forward and reversed Z;
in the same test three deliberately wrong matrices must fail the check, each for its reason.
Where a backend cannot start, the test skips with the reason, or fails when CI is set.
"""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from renderers import require_backend

import camcal
import camcal.render as render
from camcal import CamcalError
from camcal.render import backends_for, check_renderer, matrix_error_field
from cli.main import main

pytest.importorskip("cv2")

ROOT = Path(__file__).resolve().parents[2]
NEAR = 0.1
# OpenCV intrinsics of very different shapes (pixel (0, 0) is the top-left pixel's centre).
CAMERAS = {
    "wide-320x64": camcal.Intrinsics(180.0, 200.0, 170.4, 30.1, 320, 64),
    "tall-48x240": camcal.Intrinsics(210.0, 190.0, 21.2, 130.9, 48, 240),
    "off-centre-non-square-160x120": camcal.Intrinsics(150.0, 171.0, 61.3, 75.8, 160, 120),
    "skew-160x120": camcal.Intrinsics(150.0, 140.0, 83.3, 57.1, 160, 120, skew=4.5),
}
PRESET_BACKENDS = [(api, backend) for api in camcal.API_PRESETS for backend in backends_for(api)]
CAMERA_ARGS = ["--fx", "150", "--fy", "171", "--cx", "61.3", "--cy", "75.8", "--width", "160", "--height", "120",
               "--near", "0.1", "--far", "100"]


def flipped(space: camcal.ClipSpace) -> camcal.ClipSpace:
    return camcal.clip_space(space, ndc_y="down" if space.ndc_y == "up" else "up")


def other_depth_range(space: camcal.ClipSpace) -> camcal.ClipSpace:
    other = "zero_to_one" if space.depth_range == "negative_one_to_one" else "negative_one_to_one"
    return camcal.clip_space(space, depth_range=other)


# -- the identity, and the negative controls beside it ----------------------------------------


@pytest.mark.parametrize("reversed_z", [False, True], ids=["forward", "reversed"])
@pytest.mark.parametrize("far", [100.0, float("inf")], ids=["far100", "far-inf"])
@pytest.mark.parametrize("name", CAMERAS)
@pytest.mark.parametrize(("api", "backend"), PRESET_BACKENDS, ids=[f"{a}-on-{b}" for a, b in PRESET_BACKENDS])
def test_camcal_matrix_passes_and_wrong_matrices_fail(api, backend, name, far, reversed_z):
    require_backend(backend)
    K = CAMERAS[name]
    space = camcal.clip_space(api, reversed_z=reversed_z)
    check = check_renderer(K, NEAR, far, api=space, api_name=api, backend=backend)
    assert check.ok, check.failures
    assert check.covered_fraction == 1.0
    assert check.max_pixel_error <= 1e-3
    assert check.mean_pixel_error <= check.max_pixel_error
    assert check.depth_error_ratio <= 1.0
    assert check.distance_error_ratio <= 1.0
    assert check.pixel_error.shape == (K.height, K.width)
    assert np.isfinite(check.pixel_error).all()
    assert check.by_convention == (api != backend)
    assert check.api == api
    assert check.clip_space == space
    assert check.renderer

    def wrong(matrix_space, pixel_convention="opencv"):
        matrix = camcal.projection_from_intrinsics(K, NEAR, far, pixel_convention=pixel_convention, api=matrix_space)
        return check_renderer(K, NEAR, far, api=space, backend=backend, matrix=matrix)

    # The principal point read as if measured from the pixel corner: 1/2 px off everywhere.
    no_half_pixel = wrong(space, pixel_convention="corner")
    assert not no_half_pixel.ok
    assert abs(no_half_pixel.max_pixel_error - 0.5 * np.sqrt(2)) < 0.01
    assert "max pixel error 0.707 px > tolerance 0.001 px" in no_half_pixel.failures[0]
    # NDC y the wrong way up: the image mirrored top to bottom.
    y_flipped = wrong(flipped(space))
    assert not y_flipped.ok
    assert y_flipped.max_pixel_error > K.height / 2
    # The other API's depth range: pixels right, every depth value wrong.
    depth_range = wrong(other_depth_range(space))
    assert not depth_range.ok
    assert depth_range.depth_error_ratio > 100
    assert any("depth-buffer error" in failure for failure in depth_range.failures)


@pytest.mark.parametrize("backend", render.BACKENDS)
def test_corner_convention_and_every_depth_format(backend):
    require_backend(backend)
    K = CAMERAS["off-centre-non-square-160x120"]
    corner = check_renderer(K, NEAR, 50.0, api=backend, backend=backend, pixel_convention="corner")
    assert corner.ok, corner.failures
    assert corner.depth_format == "float32"
    assert corner.depth_quantum == 0.0
    for depth_format in camcal.DEPTH_FORMATS:
        if (backend, depth_format) == ("webgpu", "unorm24"):
            with pytest.raises(CamcalError, match="the webgpu backend cannot attach a 'unorm24' depth buffer "
                               r"\(WebGPU's 24-bit depth24plus cannot be copied out of a texture\); "
                               "it can attach 'unorm16' or 'float32'"):
                check_renderer(K, NEAR, 50.0, api=backend, backend=backend, depth_format=depth_format)
            continue
        check = check_renderer(K, NEAR, 50.0, api=backend, backend=backend, depth_format=depth_format)
        assert check.ok, (depth_format, check.failures)
        assert check.depth_format == depth_format
        assert check.depth_quantum == {"unorm16": 1 / 65535, "unorm24": 1 / (2**24 - 1), "float32": 0.0}[depth_format]


@pytest.mark.parametrize("backend", render.BACKENDS)
def test_a_unorm16_buffer_is_too_coarse_for_the_float32_allowance(backend):
    """The quantization step in the allowance is needed: a unorm16 buffer rounds to within
    half a step, several times what the float32 allowance alone would accept."""
    require_backend(backend)
    K = CAMERAS["off-centre-non-square-160x120"]
    check = check_renderer(K, NEAR, 50.0, api=backend, backend=backend, depth_format="unorm16")
    assert check.ok, check.failures
    assert 0.25 / 65535 < check.max_depth_error <= 1 / 65535
    assert check.max_depth_error > 4 * render.tolerances.depth_allowance(np.array([1.0]), "float32")


def test_opengl_runs_any_clip_space_through_clip_control():
    require_backend("opengl")
    K = CAMERAS["skew-160x120"]
    for space in (camcal.clip_space("opengl", ndc_y="down"), camcal.clip_space("opengl", reversed_z=True),
                  camcal.clip_space("vulkan", handedness="left", reversed_z=True)):
        check = check_renderer(K, NEAR, float("inf"), api=space, backend="opengl")
        assert check.ok, (space.name, check.failures)
        assert not check.by_convention
        assert check.api == space.name


def test_full_hd_with_skew_within_1e_3_px():
    require_backend("opengl")
    K = camcal.Intrinsics(1400.0, 1380.0, 955.3, 541.9, 1920, 1080, skew=0.7)
    check = check_renderer(K, NEAR, 1000.0, api="opengl", backend="opengl")
    assert check.ok, check.failures
    assert check.tolerance_px == 1e-3
    assert check.max_pixel_error <= 1e-3


def test_pixel_tolerance_grows_with_resolution_beyond_1920():
    assert render.tolerances.pixel_tolerance(1920, 1080) == 1e-3
    assert render.tolerances.pixel_tolerance(64, 48) == 1e-3
    assert render.tolerances.pixel_tolerance(7680, 4320) == pytest.approx(4e-3)


# -- which backend runs which clip space ------------------------------------------------------


def test_backends_for_each_preset():
    assert backends_for("opengl") == ("opengl",)
    assert backends_for("vulkan") == ("vulkan", "opengl")
    assert backends_for("webgpu") == ("webgpu", "opengl")
    assert backends_for("direct3d") == backends_for("metal") == ("webgpu", "opengl")
    assert backends_for(camcal.clip_space("webgpu", ndc_y="down")) == ("vulkan", "opengl")


@pytest.mark.parametrize(
    ("api", "backend", "message"),
    [
        ("opengl", "vulkan", rf"cannot check api 'opengl' \({re.escape(camcal.clip_space('opengl').name)}\) on the "
         r"vulkan backend: the vulkan backend's "
         r"NDC depth range is \[0, 1\] only; got depth_range = 'negative_one_to_one'; backends that can: opengl"),
        ("opengl", "webgpu", r"webgpu backend's NDC depth range is \[0, 1\] only"),
        ("vulkan", "webgpu", r"the webgpu backend's NDC y points up the image .*got ndc_y = 'down'; "
         r"backends that can: vulkan or opengl"),
        ("direct3d", "vulkan", r"the vulkan backend's NDC y points down the image"),
        ("webgpu", "metal", r"backend must be one of 'opengl', 'webgpu', 'vulkan'; got 'metal'"),
    ],
)
def test_impossible_combinations_are_refused_before_any_drawing(api, backend, message):
    with pytest.raises(CamcalError, match=message):
        check_renderer(CAMERAS["wide-320x64"], NEAR, 100.0, api=api, backend=backend)


def test_invalid_cameras_are_refused():
    batch = camcal.Intrinsics(np.array([100.0, 200.0]), 100.0, 31.5, 23.5, 64, 48)
    with pytest.raises(CamcalError, match=r"one camera; got fx with shape \(2,\)"):
        check_renderer(batch, NEAR, 100.0, backend="opengl")
    with pytest.raises(CamcalError, match=r"far must be greater than near .*; got far = 0\.5"):
        check_renderer(CAMERAS["wide-320x64"], 1.0, 0.5, backend="opengl")
    with pytest.raises(CamcalError, match=r"near must be positive and finite; got near = -1\.0"):
        check_renderer(CAMERAS["wide-320x64"], -1.0, 0.5, backend="opengl")


def test_matrix_path_field_without_a_rasterizer():
    """camcal's matrix lands every pixel of the reference plane on itself (rounding only); one
    whose principal point is half a pixel off in x and y lands every pixel 0.5·√2 px away."""
    K = CAMERAS["skew-160x120"]
    plane = render.reference_plane(K, NEAR, 100.0)
    own = camcal.projection_from_intrinsics(K, NEAR, 100.0, api="direct3d")
    assert matrix_error_field(plane, own, api="direct3d").max() < 1e-9
    shifted = camcal.projection_from_intrinsics(replace(K, cx=K.cx + 0.5, cy=K.cy + 0.5), NEAR, 100.0,
                                                api="direct3d")
    field = matrix_error_field(plane, shifted, api="direct3d")
    np.testing.assert_allclose(field, 0.5 * np.sqrt(2), rtol=1e-9)
    with pytest.raises(CamcalError, match="plane must be a camcal.render.ReferencePlane"):
        matrix_error_field(K, own)


@pytest.mark.parametrize(
    ("matrix", "message"),
    [
        (np.eye(3), r"matrix must have shape \(4, 4\); got shape \(3, 3\)"),
        (np.zeros((2, 4, 4)), r"matrix must have shape \(4, 4\); got shape \(2, 4, 4\)"),
        (np.full((4, 4), np.nan), r"matrix must be finite; got matrix\[0, 0\] = nan"),
        (np.eye(4, dtype=bool), r"matrix must be a number; .*\(a boolean is not a number\)"),
        ("P", r"matrix must be a real number or an array of real numbers; got 'P'"),
    ],
)
def test_a_matrix_to_check_is_one_finite_4x4_matrix(matrix, message):
    """Both paths refuse a matrix they cannot measure before drawing anything (a (3, 3) matrix
    was a numpy matmul error, a NaN one a field of NaN)."""
    K = CAMERAS["skew-160x120"]
    with pytest.raises(CamcalError, match=f"^{message}"):
        matrix_error_field(render.reference_plane(K, NEAR, 100.0), matrix)
    with pytest.raises(CamcalError, match=f"^{message}"):
        check_renderer(K, NEAR, 100.0, backend="opengl", matrix=matrix)


def test_reference_scene_lies_between_near_and_far_in_the_eye_frame():
    K = CAMERAS["tall-48x240"]
    for api, forward in (("opengl", -1.0), ("direct3d", 1.0)):
        scene = render.reference_plane(K, NEAR, 100.0).scene(api=api)
        opencv = scene["attributes"]
        assert ((opencv[:, 2] > NEAR) & (opencv[:, 2] < 100.0)).all()
        np.testing.assert_array_equal(scene["positions"], opencv * [1.0, -1.0, forward])


# -- the command line -------------------------------------------------------------------------


def run_cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    path = os.pathsep.join([str(ROOT), *(env or {}).pop("EXTRA_PATH", "").split(os.pathsep)]).rstrip(os.pathsep)
    return subprocess.run([sys.executable, "-m", "cli", "verify", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120, env={**os.environ, **(env or {}), "PYTHONPATH": path})


def test_cli_renderer_json_through_a_real_subprocess():
    require_backend("opengl")
    done = run_cli(*CAMERA_ARGS, "--renderer", "opengl", "--json")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["ok"] is True
    assert doc["renderers_skipped"] == {}
    (entry,) = doc["renderers"]
    assert entry["backend"] == "opengl"
    assert entry["ok"] is True
    assert entry["by_convention"] is False
    assert entry["max_pixel_error"] <= 1e-3
    assert entry["renderer"]
    assert entry["clip_space"]["name"] == camcal.clip_space("opengl").name
    assert len(entry["matrix"]) == 4
    assert entry["clip_space"]["framebuffer_origin"] == "bottom_left"
    assert entry["depth_format"] == "float32"
    assert "pixel_error" not in entry


def test_cli_renderer_all_says_which_are_verified_by_convention(capsys):
    for backend in backends_for("direct3d"):
        require_backend(backend)
    assert main(["verify", *CAMERA_ARGS, "--api", "direct3d", "--renderer", "all", "--reversed-z"]) == 0
    out = capsys.readouterr().out
    assert out.count("verified by convention") == 2
    assert "webgpu: PASS" in out
    assert "opengl: PASS" in out
    assert out.index("webgpu: PASS") < out.index("opengl: PASS")
    assert "pixel error max" in out
    assert "depth error max" in out


def test_cli_plot_writes_a_png_in_process_and_through_a_subprocess(tmp_path, capsys):
    require_backend("vulkan")
    path = tmp_path / "render.png"
    assert main(["verify", *CAMERA_ARGS, "--api", "vulkan", "--renderer", "vulkan", "--plot", str(path)]) == 0
    assert f"plot: {path}" in capsys.readouterr().out
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    matrix_only = tmp_path / "matrix.png"
    done = run_cli(*CAMERA_ARGS, "--plot", str(matrix_only), "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["plot"] == str(matrix_only)
    assert matrix_only.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_impossible_combination_exits_2_with_one_line(capsys):
    assert main(["verify", *CAMERA_ARGS, "--api", "opengl", "--renderer", "vulkan"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    name = camcal.clip_space("opengl").name
    assert captured.err.startswith(f"camcal: error: cannot check clip space {name} on the vulkan backend")
    assert captured.err.count("\n") == 1


def test_cli_failed_check_exits_1(monkeypatch, capsys):
    require_backend("opengl")
    import cli.verify_cmd as verify_cmd

    def half_pixel_off(K, near, far, **kwargs):
        shifted = replace(K, cx=K.cx + 0.5, cy=K.cy + 0.5)
        kwargs["matrix"] = camcal.projection_from_intrinsics(shifted, near, far, pixel_convention=kwargs["pixel_convention"],
                                                             api=kwargs["api"])
        return check_renderer(K, near, far, **kwargs)

    monkeypatch.setattr(verify_cmd, "check_renderer", half_pixel_off)
    assert main(["verify", *CAMERA_ARGS, "--renderer", "opengl"]) == 1
    out = capsys.readouterr().out
    assert "opengl: FAIL" in out
    assert "max pixel error 0.707 px > tolerance 0.001 px" in out


def test_cli_backend_that_cannot_start_exits_2_without_hanging(tmp_path):
    """A moderngl whose import hangs: the probe times out in its child, one error line."""
    fake = tmp_path / "fake"
    (fake / "moderngl").mkdir(parents=True)
    (fake / "moderngl" / "__init__.py").write_text("import time\ntime.sleep(60)\n")
    done = run_cli(*CAMERA_ARGS, "--renderer", "opengl",
                   env={"EXTRA_PATH": str(fake), "CAMCAL_PROBE_TIMEOUT_S": "2"})
    assert done.returncode == 2
    assert done.stdout == ""
    assert done.stderr.startswith("camcal: error: opengl backend: starting the driver took over 2 s")
    assert done.stderr.count("\n") == 1


def test_import_camcal_render_and_the_verify_command_load_numpy_only():
    heavy = ("cv2", "matplotlib", "moderngl", "wgpu", "vulkan", "glcontext", "torch", "kornia")
    code = ("import sys, camcal, camcal.render, cli.verify_cmd\n"
            f"print(sorted(m for m in {heavy!r} if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    assert done.stdout.strip() == "[]"


def test_a_finer_mesh_of_the_reference_scene_draws_the_same_plane():
    """The scene is reusable: subdivided (as a caller that moves vertices needs it), it still
    passes, and every pixel carries the plane's camera-frame point."""
    require_backend("opengl")
    K = CAMERAS["skew-160x120"]
    space = camcal.clip_space("opengl")
    plane = render.reference_plane(K, NEAR, 100.0)
    scene = plane.scene(8, api=space)
    assert scene["positions"].shape == (81, 3)
    assert scene["triangles"].shape == (128, 3)
    P = camcal.projection_from_intrinsics(K, NEAR, 100.0, api=space)
    result = render.rasterize(P, K.width, K.height, backend="opengl", api=space, **scene)
    u, v = plane.cam.pixel_grid()
    np.testing.assert_allclose(result.attributes, plane.points(u, v), rtol=2e-5, atol=1e-6)
    with pytest.raises(CamcalError, match=r"subdivisions must be an integer in \[1, 1024\]; got subdivisions = 0"):
        plane.scene(0)


@pytest.mark.parametrize("origin", ["bottom_left", "top_left"])
def test_opengl_reproduces_either_framebuffer_origin(origin):
    require_backend("opengl")
    for api in camcal.API_PRESETS:
        space = camcal.clip_space(api, framebuffer_origin=origin)
        check = check_renderer(CAMERAS["wide-320x64"], NEAR, 100.0, api=space, api_name=api, backend="opengl")
        assert check.ok, (api, origin, check.failures)


def test_cli_renderer_all_leaves_out_a_backend_that_cannot_attach_the_depth_format(capsys):
    require_backend("opengl")
    assert main(["verify", *CAMERA_ARGS, "--api", "webgpu", "--renderer", "all", "--depth-format", "unorm24",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [entry["backend"] for entry in doc["renderers"]] == ["opengl"]
    assert doc["renderers"][0]["depth_format"] == "unorm24"
    assert "cannot attach a 'unorm24' depth buffer" in doc["renderers_skipped"]["webgpu"]


def test_cli_explicit_backend_that_cannot_attach_the_depth_format_exits_2(capsys):
    assert main(["verify", *CAMERA_ARGS, "--api", "webgpu", "--renderer", "webgpu", "--depth-format",
                 "unorm24"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == ("camcal: error: --depth-format unorm24: the webgpu backend cannot attach a 'unorm24' "
                            "depth buffer (WebGPU's 24-bit depth24plus cannot be copied out of a texture); it can "
                            "attach 'unorm16' or 'float32'\n")


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_cli_renderer_all_shows_progress_on_a_terminal_only(monkeypatch, capsys):
    for backend in backends_for("vulkan"):
        require_backend(backend)
    args = ["verify", *CAMERA_ARGS, "--api", "vulkan", "--renderer", "all"]
    assert main(args) == 0
    assert capsys.readouterr().err == ""
    terminal = Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert main([*args, "--quiet"]) == 0
    assert terminal.getvalue() == ""
    assert main(args) == 0
    shown = terminal.getvalue()
    assert "camcal: rasterizers" in shown
    assert "vulkan" in shown
    assert "opengl" in shown


def test_wgpu_runs_without_xdg_runtime_dir_and_prints_nothing(tmp_path):
    """camcal gives its own process a private XDG_RUNTIME_DIR (mode 0700, under the temp
    dir) before wgpu looks for a Wayland display, which otherwise prints an error line."""
    require_backend("webgpu")
    code = ("import os, stat, tempfile, camcal, camcal.render as r\n"
            "K = camcal.Intrinsics(50.0, 50.0, 15.5, 11.5, 32, 24)\n"
            "assert r.check_renderer(K, 0.1, 10.0, api='webgpu', backend='webgpu').ok\n"
            "d = os.environ['XDG_RUNTIME_DIR']\n"
            "print(stat.S_IMODE(os.stat(d).st_mode) == 0o700, d.startswith(tempfile.gettempdir()))\n")
    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120,
                          env={**env, "PYTHONPATH": str(ROOT), "TMPDIR": str(tmp_path)})
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "True"]
    assert done.stderr == ""
    assert list(tmp_path.iterdir()) == []  # removed at exit


def test_a_set_xdg_runtime_dir_is_left_alone(monkeypatch, tmp_path):
    from camcal.render import _common

    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    _common.ensure_runtime_dir()
    assert os.environ["XDG_RUNTIME_DIR"] == str(tmp_path)
