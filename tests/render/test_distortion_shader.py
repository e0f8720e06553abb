"""distortion_shader on real GPUs: GLSL on OpenGL (moderngl, EGL), WGSL on WebGPU (wgpu),
HLSL compiled by glslang to SPIR-V and run by wgpu; and the ST-map EXR."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess

import numpy as np
import pytest
from renderers import require_backend
from test_distortion_render import REAL

from camcal import CamcalError, Intrinsics, distorted_render, distortion_shader, write_st_map
from camcal.formats import Camera, Distortion
from camcal.lens_check import PINHOLE_BOUND_PX, check_distorted_render
from camcal.lens_shader import read_st_map, run_distortion_shader

CAMERAS = {
    "plumb_bob": REAL["usb_cam_640x480"],
    "rational_polynomial": REAL["mikro_rational_480x848"],
    "tilted": Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480),
                     Distortion("tilted", (-0.2, 0.05, 0.001, 0.002, 0.01, 0.1, 0.01, 0.001, 0.001, 0.0005, -0.001,
                                           0.0003, 0.02, -0.03))),
    "equidistant": Camera(Intrinsics(400.0, 400.0, 319.5, 239.5, 640, 480),
                          Distortion("equidistant", (0.02, -0.01, 0.003, 0.0))),
}
RUNS = {"glsl": "opengl", "wgsl": "webgpu", "hlsl": "webgpu"}


@functools.cache
def render_of(model: str):
    return distorted_render(CAMERAS[model], 0.5, 50.0)


def require(backend: str, language: str) -> None:
    require_backend(backend)
    if language == "hlsl" and shutil.which("glslangValidator") is None:
        if os.environ.get("CI"):
            pytest.fail("CI is set and glslangValidator (glslang-tools) is missing")
        pytest.skip("HLSL needs glslangValidator: apt-get install -y glslang-tools")


@pytest.mark.parametrize("language", sorted(RUNS))
@pytest.mark.parametrize("model", sorted(CAMERAS))
def test_shader_computes_the_map_within_1e3_px(language: str, model: str) -> None:
    require(RUNS[language], language)
    result = render_of(model)
    width, height = result.render_size
    out = run_distortion_shader(result, np.zeros((height, width, 3), np.float32), backend=RUNS[language],
                                language=language, output="coordinates")
    assert np.array_equal(out[..., 2] > 0.5, result.valid)
    both = result.valid
    error = np.hypot(out[..., 0] - result._map[..., 0], out[..., 1] - result._map[..., 1])[both]
    assert error.max() <= 1e-3, error.max()


@pytest.mark.parametrize("language", sorted(RUNS))
def test_shader_path_end_to_end_within_0_02_px(language: str) -> None:
    require(RUNS[language], language)
    check = check_distorted_render(REAL["strong_barrel_640x480"], 0.5, 50.0, backend=RUNS[language],
                                   shader=language)
    assert check.path == f"shader ({language})"
    assert check.ok, check.failures
    assert check.max_residual <= PINHOLE_BOUND_PX


def test_nearest_shader_never_blends() -> None:
    require("opengl", "glsl")
    result = distorted_render(REAL["usb_cam_640x480"], 0.5, 50.0)
    width, height = result.render_size
    ids = (np.arange(width)[None, :] // 5 + 1000 * (np.arange(height)[:, None] // 5)).astype(np.float32)
    out = run_distortion_shader(result, np.repeat(ids[..., None], 3, -1), backend="opengl", language="glsl",
                                interpolation="nearest")
    assert set(np.unique(out[..., 0][result.valid])) <= set(np.unique(ids))


def test_glsl_also_passes_the_reference_compiler(tmp_path) -> None:
    tool = shutil.which("glslangValidator")
    if tool is None:
        pytest.skip("glslangValidator is not installed")
    path = tmp_path / "lens.frag"
    path.write_text(distortion_shader(render_of("tilted"), "glsl"))
    done = subprocess.run([tool, str(path)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout


VARIANTS = [(output, interpolation, origin) for output in ("image", "coordinates")
            for interpolation in ("linear", "nearest") for origin in ("bottom", "top")]
PINHOLE = Camera(Intrinsics(80.0, 80.0, 39.5, 29.5, 80, 60))


def variants(language: str):
    for result in (distorted_render(PINHOLE, 0.5, 50.0), *(render_of(model) for model in sorted(CAMERAS))):
        for output, interpolation, origin in VARIANTS:
            yield distortion_shader(result, language, output=output, interpolation=interpolation,
                                    texture_origin=origin)


@pytest.mark.parametrize("language", ["glsl", "hlsl"])
def test_every_variant_compiles_with_the_reference_compiler(language: str, tmp_path) -> None:
    """The shader is written once and translated; each language's every variant must compile."""
    tool = shutil.which("glslangValidator")
    if tool is None:
        pytest.skip("glslangValidator is not installed")
    path = tmp_path / ("lens.frag" if language == "glsl" else "lens.frag.hlsl")
    flags = [] if language == "glsl" else ["-D", "-V", "-S", "frag", "-e", "main", "-o", str(tmp_path / "out.spv")]
    for source in variants(language):
        assert not any(word in source for word in (" fn ", "let ", ": f32")), source  # translated
        path.write_text(source)
        done = subprocess.run([tool, *flags, str(path)], capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stdout + source


def test_every_wgsl_variant_is_valid_wgsl() -> None:
    require("webgpu", "wgsl")
    import wgpu

    device = wgpu.gpu.request_adapter_sync().request_device_sync()
    for source in variants("wgsl"):
        device.create_shader_module(code=source)  # naga validates it, raising on an error


def test_shader_refuses_a_cubemap_and_a_wrong_language() -> None:
    wide = Camera(Intrinsics(123.875, 123.875, 203.5, 203.5, 408, 408),
                  Distortion("equidistant", (0.024943, 0.004998, -0.017542, 0.004552)))
    with pytest.raises(CamcalError, match="cubemap"):
        distortion_shader(distorted_render(wide, 0.5, 50.0))
    with pytest.raises(CamcalError, match="language must be one of"):
        distortion_shader(render_of("plumb_bob"), "msl")


def test_st_map_exr_round_trip_and_convention(tmp_path) -> None:
    pytest.importorskip("OpenEXR")
    result = render_of("rational_polynomial")
    path = tmp_path / "stmap.exr"
    write_st_map(result, path)
    st = read_st_map(path)
    assert st.dtype == np.float32
    assert st.shape == (848, 480, 4)
    width, height = result.render_size
    valid = st[..., 3] == 1
    assert np.array_equal(valid, result.valid)
    # s = (x + 1/2) / W from the left edge, t = 1 - (y + 1/2) / H from the bottom edge
    x = st[..., 0] * width - 0.5
    y = (1 - st[..., 1]) * height - 0.5
    assert np.abs(x - result._map[..., 0])[valid].max() < 1e-3
    assert np.abs(y - result._map[..., 1])[valid].max() < 1e-3
    assert [p.name for p in tmp_path.iterdir()] == ["stmap.exr"]  # written atomically, nothing left over
