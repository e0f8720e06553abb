"""Real rasterizers put each pixel where the OpenCV camera sees it.

The identity under test: for every camera-frame point X with near < z < far, the renderer
draws X on row v, column u of the image, where (u, v) is the OpenCV pixel of K @ X, and the
depth buffer holds the window depth that the matrix predicts. The projection matrix is built
here from the formula alone, so this file needs none of camcal's math; a camcal.ClipSpace
only tells rasterize how to read it.

Where a backend cannot start, the test skips with the reason, or fails when CI is set.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

import camcal.render as render
from camcal import CamcalError, ClipSpace
from camcal.render import RendererUnavailable, _common, rasterize

cv2 = pytest.importorskip("cv2")

NEAR, FAR = 0.1, 100.0
PIXEL_TOLERANCE = 1e-3
#: Float32 vertex and rasterizer arithmetic, not the depth format, limits depth accuracy:
#: llvmpipe and lavapipe stay within 3.6 float32 ulps of the exact window depth.
DEPTH_ULPS = 8
UNORM_STEP = {"unorm16": 1 / (2**16 - 1), "unorm24": 1 / (2**24 - 1), "float32": 0.0}

# Depth conventions: (NDC depth range, reversed_z).
CONVENTIONS = {
    "negative_one_to_one": ("negative_one_to_one", False),
    "zero_to_one": ("zero_to_one", False),
    "reversed_zero_to_one": ("zero_to_one", True),
}


def clip_space_of(backend: str, convention: str = "zero_to_one", **fields: str) -> ClipSpace:
    """The clip space of this file's matrices: NDC y down on vulkan, up elsewhere."""
    depth_range, reversed_z = CONVENTIONS[convention]
    return ClipSpace(depth_range, reversed_z, "down" if backend == "vulkan" else "up", **fields)


@dataclass(frozen=True)
class Camera:
    """OpenCV intrinsics; pixel (0, 0) is the centre of the top-left pixel."""

    fx: float
    fy: float
    cx: float
    cy: float
    skew: float
    width: int
    height: int

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


CAMERAS = {
    "centred-64x48": Camera(60.0, 60.0, 31.5, 23.5, 0.0, 64, 48),
    "off-centre-non-square-640x480": Camera(500.0, 540.0, 301.3, 255.8, 0.0, 640, 480),
    "wide-320x64": Camera(180.0, 200.0, 170.4, 30.1, 0.0, 320, 64),
    "tall-60x300": Camera(210.0, 190.0, 27.2, 160.9, 0.0, 60, 300),
    "skew-160x120": Camera(150.0, 140.0, 83.3, 57.1, 4.5, 160, 120),
    "skew-1920x1080": Camera(1400.0, 1380.0, 955.3, 541.9, 0.7, 1920, 1080),
}
DEPTH_CAMERA = CAMERAS["off-centre-non-square-640x480"]

# The slanted plane z = Z0 + A x + B y (OpenCV camera frame) that fills every view.
PLANE = (4.0, 0.15, -0.1)


def projection_matrix(
    camera: Camera, convention: str, *, y_down: bool, near: float = NEAR, far: float = FAR
) -> np.ndarray:
    """clip = P @ [x, -y, -z, 1] for an OpenCV camera point (x, y, z); rows as in the spec."""
    c, n, f = camera, near, far
    depth_rows = {
        "negative_one_to_one": (-(f + n) / (f - n), -2 * f * n / (f - n)),
        "zero_to_one": (-f / (f - n), -f * n / (f - n)),
        "reversed_zero_to_one": (n / (f - n), f * n / (f - n)),
    }
    a, b = depth_rows[convention]
    w, h = c.width, c.height
    matrix = np.array(
        [
            [2 * c.fx / w, -2 * c.skew / w, (w - 2 * c.cx - 1) / w, 0.0],
            [0.0, 2 * c.fy / h, (2 * c.cy + 1 - h) / h, 0.0],
            [0.0, 0.0, a, b],
            [0.0, 0.0, -1.0, 0.0],
        ]
    )
    if y_down:  # Vulkan's NDC y points down the image
        matrix[1] *= -1
    return matrix


def plane_points(camera: Camera, pixels: np.ndarray) -> np.ndarray:
    """(N, 3) OpenCV-frame points where the rays through (N, 2) pixels (u, v) meet PLANE."""
    z0, a, b = PLANE
    rays = np.c_[pixels, np.ones(len(pixels))] @ np.linalg.inv(camera.K).T
    depth = z0 / (rays[:, 2] - a * rays[:, 0] - b * rays[:, 1])
    assert np.all(depth > NEAR)
    assert np.all(depth < FAR)
    return rays * depth[:, None]


def plane_scene(camera: Camera, margin: float = 8.0) -> dict[str, np.ndarray]:
    """Two triangles of PLANE reaching ``margin`` pixels past every image border."""
    w, h = camera.width, camera.height
    corners = np.array([[-margin, -margin], [w + margin, -margin], [w + margin, h + margin],
                        [-margin, h + margin]])
    opencv = plane_points(camera, corners)
    return {
        "positions": opencv * [1.0, -1.0, -1.0],  # OpenGL eye frame
        "triangles": np.array([[0, 1, 2], [0, 2, 3]]),
        "attributes": opencv,
    }


def opencv_pixels(points: np.ndarray, camera: Camera) -> np.ndarray:
    """(N, 2) OpenCV pixels (u, v) of (N, 3) camera points.

    cv2.projectPoints reads only fx, fy, cx, cy from K and drops the skew K[0, 1] (OpenCV
    5.1), so it projects without skew and the skew term s * y / z is added here.
    """
    no_skew = camera.K.copy()
    no_skew[0, 1] = 0.0
    uv, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), no_skew, None)
    uv = uv.reshape(-1, 2)
    uv[:, 0] += camera.skew * points[:, 1] / points[:, 2]
    return uv


def pixel_error(result: render.RenderResult, camera: Camera) -> float:
    """Largest distance, in pixels, between where each point was drawn and where OpenCV puts it."""
    rows, columns = np.nonzero(result.covered)
    points = result.attributes[rows, columns].astype(np.float64)
    uv = opencv_pixels(points, camera)
    return float(np.max(np.abs(uv - np.c_[columns, rows])))


def predicted_depth(camera: Camera, matrix: np.ndarray, zero_to_one: bool) -> np.ndarray:
    """(H, W) window depth at each pixel centre: the matrix's NDC z mapped by the default
    depth range [0, 1] (glDepthRange, VkViewport minDepth/maxDepth, WebGPU viewport)."""
    rows, columns = np.mgrid[0 : camera.height, 0 : camera.width]
    pixels = np.c_[columns.ravel(), rows.ravel()].astype(np.float64)
    opencv = plane_points(camera, pixels)
    clip = np.c_[opencv * [1.0, -1.0, -1.0], np.ones(len(opencv))] @ matrix.T
    z_ndc = clip[:, 2] / clip[:, 3]
    window = z_ndc if zero_to_one else (z_ndc + 1.0) / 2.0
    return window.reshape(camera.height, camera.width)


def depth_error(result: render.RenderResult, expected: np.ndarray, depth_format: str) -> float:
    """Largest depth difference as a fraction of the tolerance (<= 1 passes)."""
    tolerance = DEPTH_ULPS * np.spacing(expected.astype(np.float32)).astype(np.float64)
    tolerance += UNORM_STEP[depth_format]
    return float(np.max(np.abs(result.depth - expected) / tolerance))


def draw(backend: str, camera: Camera, matrix: np.ndarray, convention: str = "zero_to_one",
         depth_format: str = "float32", **fields: str) -> render.RenderResult:
    return rasterize(matrix, camera.width, camera.height, backend=backend,
                     api=clip_space_of(backend, convention, **fields), depth_format=depth_format,
                     **plane_scene(camera))


# -- the identity ----------------------------------------------------------------------------


@pytest.mark.parametrize("camera", CAMERAS.values(), ids=CAMERAS.keys())
def test_every_pixel_shows_the_point_opencv_projects_there(backend: str, camera: Camera) -> None:
    matrix = projection_matrix(camera, "zero_to_one", y_down=backend == "vulkan")
    result = draw(backend, camera, matrix)
    assert result.covered.all()
    assert result.attributes.shape == (camera.height, camera.width, 3)
    assert pixel_error(result, camera) <= PIXEL_TOLERANCE
    assert depth_error(result, predicted_depth(camera, matrix, True), "float32") <= 1.0
    assert result.depth_format == "float32"
    assert result.backend == backend


@pytest.mark.parametrize("depth_format", ["unorm16", "unorm24", "float32"])
@pytest.mark.parametrize("convention", CONVENTIONS)
def test_depth_buffer_holds_the_predicted_window_depth(
    backend: str, convention: str, depth_format: str
) -> None:
    zero_to_one = CONVENTIONS[convention][0] == "zero_to_one"
    matrix = projection_matrix(DEPTH_CAMERA, convention, y_down=backend == "vulkan")
    if backend != "opengl" and not zero_to_one:
        with pytest.raises(CamcalError, match=rf"the {backend} backend's NDC depth range is \[0, 1\] only; "
                           "got depth_range = 'negative_one_to_one'; backends that can: opengl"):
            draw(backend, DEPTH_CAMERA, matrix, convention, depth_format=depth_format)
        return
    if (backend, depth_format) == ("webgpu", "unorm24"):
        with pytest.raises(CamcalError, match=r"the webgpu backend cannot attach a 'unorm24' depth buffer .*"
                           "it can attach 'unorm16' or 'float32'"):
            draw(backend, DEPTH_CAMERA, matrix, convention, depth_format=depth_format)
        return
    result = draw(backend, DEPTH_CAMERA, matrix, convention, depth_format=depth_format)
    expected = predicted_depth(DEPTH_CAMERA, matrix, zero_to_one)
    assert depth_error(result, expected, depth_format) <= 1.0
    assert pixel_error(result, DEPTH_CAMERA) <= PIXEL_TOLERANCE


def test_framebuffer_origin_changes_the_layout_not_the_images(backend: str) -> None:
    """OpenGL draws a top-left framebuffer origin with glClipControl(GL_UPPER_LEFT), which
    stores NDC y = +1 in window row 0, and skips the read-back flip: the same images, up to
    float32 rounding (the rasterizer interpolates from a different corner). Vulkan and WebGPU
    have one framebuffer layout; the origin changes nothing there."""
    camera = CAMERAS["skew-160x120"]
    matrix = projection_matrix(camera, "zero_to_one", y_down=backend == "vulkan")
    lower = draw(backend, camera, matrix, framebuffer_origin="bottom_left")
    upper = draw(backend, camera, matrix, framebuffer_origin="top_left")
    assert pixel_error(upper, camera) <= PIXEL_TOLERANCE
    assert pixel_error(lower, camera) <= PIXEL_TOLERANCE
    np.testing.assert_allclose(upper.attributes, lower.attributes, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(upper.depth, lower.depth, rtol=1e-6, atol=0.0)


def test_row_zero_is_the_top_and_uncovered_pixels_are_nan(backend: str) -> None:
    camera = CAMERAS["centred-64x48"]
    matrix = projection_matrix(camera, "zero_to_one", y_down=backend == "vulkan")
    # One triangle over the top-left part of the image only (OpenCV y < 0 is up).
    opencv = plane_points(camera, np.array([[-10.0, -10.0], [40.0, -10.0], [-10.0, 20.0]]))
    result = rasterize(
        matrix, camera.width, camera.height, backend=backend,
        positions=opencv * [1.0, -1.0, -1.0], triangles=[[0, 1, 2]], attributes=opencv,
        api=clip_space_of(backend),
    )
    assert result.covered[0, 0]
    assert not result.covered[-1, -1]
    assert np.isnan(result.attributes[~result.covered]).all()
    assert np.all(result.depth[~result.covered] == 1.0)
    assert pixel_error(result, camera) <= PIXEL_TOLERANCE


# -- negative controls: the checks above must catch a wrong matrix ---------------------------


def test_matrix_without_half_pixel_correction_fails_the_check(backend: str) -> None:
    camera = CAMERAS["off-centre-non-square-640x480"]
    corner_convention = replace(camera, cx=camera.cx + 0.5, cy=camera.cy + 0.5)
    matrix = projection_matrix(corner_convention, "zero_to_one", y_down=backend == "vulkan")
    error = pixel_error(draw(backend, camera, matrix), camera)
    assert error > 100 * PIXEL_TOLERANCE
    assert abs(error - 0.5) < 0.01


def test_y_flipped_matrix_fails_the_check(backend: str) -> None:
    camera = CAMERAS["off-centre-non-square-640x480"]
    flipped = projection_matrix(camera, "zero_to_one", y_down=backend != "vulkan")
    assert pixel_error(draw(backend, camera, flipped), camera) > 10.0


def test_depth_range_mismatch_fails_the_check(backend: str) -> None:
    camera = DEPTH_CAMERA
    y_down = backend == "vulkan"
    wrong = projection_matrix(camera, "negative_one_to_one", y_down=y_down)
    result = draw(backend, camera, wrong, "zero_to_one")
    right = projection_matrix(camera, "zero_to_one", y_down=y_down)
    assert depth_error(result, predicted_depth(camera, right, True), "float32") > 100.0


# -- errors, probing, imports, speed ---------------------------------------------------------


def test_invalid_arguments_raise_camcal_error() -> None:
    camera = CAMERAS["centred-64x48"]
    scene = plane_scene(camera)
    matrix = projection_matrix(camera, "zero_to_one", y_down=False)
    space = clip_space_of("opengl")
    with pytest.raises(CamcalError, match=r"matrix must have shape \(4, 4\); got shape \(3, 4\)"):
        rasterize(matrix[:3], 64, 48, backend="opengl", api=space, **scene)
    with pytest.raises(CamcalError, match=r"backend must be one of 'opengl', 'webgpu', 'vulkan'"):
        rasterize(matrix, 64, 48, backend="metal", api=space, **scene)
    with pytest.raises(CamcalError, match="api must be one of 'opengl', 'vulkan'"):
        rasterize(matrix, 64, 48, backend="opengl", api="d3d", **scene)
    with pytest.raises(CamcalError, match=r"triangles must index positions 0\.\.3"):
        rasterize(matrix, 64, 48, backend="opengl", api=space, **{**scene, "triangles": [[0, 1, 4]]})
    with pytest.raises(CamcalError, match="triangles must hold at least one triangle"):
        rasterize(matrix, 64, 48, backend="opengl", api=space, **{**scene, "triangles": np.zeros((0, 3), int)})
    for size in (0, True, 64.0):
        with pytest.raises(CamcalError, match="width must be an integer"):
            rasterize(matrix, size, 48, backend="opengl", api=space, **scene)  # type: ignore[arg-type]
    with pytest.raises(CamcalError, match="depth_format must be one of 'unorm16', 'unorm24', 'float32'; "
                       "got 'depth32f'"):
        rasterize(matrix, 64, 48, backend="opengl", api=space, depth_format="depth32f", **scene)
    with pytest.raises(CamcalError, match="the vulkan backend's NDC y points down the image"):
        rasterize(matrix, 64, 48, backend="vulkan", api="webgpu", **scene)


def test_missing_package_names_the_install_command() -> None:
    with pytest.raises(RendererUnavailable, match=r"package no_such_gl: pip install no_such_gl$"):
        _common.require_module("no_such_gl", "opengl", "pip install no_such_gl")


def test_probe_that_fails_or_hangs_raises_quickly(monkeypatch: pytest.MonkeyPatch) -> None:
    hint = "apt-get install -y libegl1"
    with pytest.raises(RendererUnavailable, match=r"cannot start \(OSError: libEGL.so.1.*apt-get"):
        _common.run_probe("opengl", "raise OSError('libEGL.so.1: cannot open')", hint)
    monkeypatch.setattr(_common, "PROBE_TIMEOUT_S", 1.0)
    with pytest.raises(RendererUnavailable, match="took over 1 s"):
        _common.run_probe("opengl", "import time; time.sleep(60)", hint)


def test_available_backends_lists_renderer_strings() -> None:
    found = render.available_backends()
    assert set(found) <= set(render.BACKENDS)
    assert all(isinstance(name, str) and name for name in found.values())
    if os.environ.get("CI"):
        assert set(found) == set(render.BACKENDS)


def test_import_loads_no_backend_package() -> None:
    root = Path(render.__file__).resolve().parents[2]
    code = (
        "import sys, camcal.render\n"
        "print(sorted(m for m in ('moderngl', 'wgpu', 'vulkan', 'glcontext') if m in sys.modules))"
    )
    path = os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=60, check=True)
    assert done.stdout.strip() == "[]"


def test_repeated_render_on_the_kept_context_is_identical(backend: str) -> None:
    camera = CAMERAS["off-centre-non-square-640x480"]
    matrix = projection_matrix(camera, "zero_to_one", y_down=backend == "vulkan")
    first = draw(backend, camera, matrix)
    again = draw(backend, camera, matrix)
    assert first.covered.any()
    np.testing.assert_array_equal(again.covered, first.covered)
    np.testing.assert_array_equal(again.depth, first.depth)
    np.testing.assert_array_equal(again.attributes, first.attributes)
