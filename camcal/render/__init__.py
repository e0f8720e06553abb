"""Headless real rasterizers that show where a 4x4 projection matrix puts each pixel.

:func:`rasterize` draws triangles with a real driver (OpenGL through moderngl and EGL,
WebGPU through wgpu-py, Vulkan through the ``vulkan`` package; in CI all on Mesa's CPU
drivers llvmpipe and lavapipe) and reads back the interpolated vertex attribute and the
depth buffer. The defining identity it lets a test check: for every camera-frame point with
near < z < far, the pixel that the renderer draws it on is the OpenCV pixel (u, v) of
``K @ [x, y, z]``, i.e. row ``v``, column ``u`` of the returned images.

Every returned image has row 0 at the TOP of the image and column 0 at the left; pixel
(row i, column j) has its centre at window coordinates (j + 0.5, i + 0.5) measured from the
top-left corner, in every backend.

Modules, one concern each:

- :mod:`camcal.render.scene`: the reference scene, a plane filling the view whose vertices
  carry their OpenCV camera-frame points (:func:`reference_plane`, :meth:`ReferencePlane.scene`);
- :mod:`camcal.render.capabilities`: which backend draws which clip space and attaches
  which depth format (:func:`backends_for`, :func:`check_backend`);
- :mod:`camcal.render.tolerances`: how close a rasterizer must come, and why;
- :mod:`camcal.render.check`: :func:`check_renderer` runs the check on camcal's own matrix
  for a camera and a clip space and reports per-pixel and depth errors.

Only numpy is imported here; a backend's package loads the first time it is used.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._checks import check_choice, check_finite, check_integer, check_shape
from ..conventions import ClipSpace, clip_space
from ..errors import CamcalError
from ._common import BACKENDS, Renderer, RendererUnavailable, RenderJob, RenderResult, ensure_runtime_dir
from .capabilities import backends_for, check_backend, check_depth_format
from .check import RendererCheck, check_renderer, matrix_error_field
from .scene import ReferencePlane, Scene, reference_plane

__all__ = [
    "BACKENDS",
    "ReferencePlane",
    "RenderResult",
    "RendererCheck",
    "RendererUnavailable",
    "Scene",
    "available_backends",
    "backends_for",
    "check_backend",
    "check_renderer",
    "matrix_error_field",
    "probe_backend",
    "rasterize",
    "reference_plane",
]

_renderers: dict[str, Renderer] = {}
_lock = threading.Lock()  # one draw at a time: contexts and command buffers are shared
_probed: dict[str, str | RendererUnavailable] = {}


def _renderer_class(backend: str) -> Callable[[], Renderer]:
    if backend == "opengl":
        from ._opengl import OpenGLRenderer

        return OpenGLRenderer
    if backend == "webgpu":
        from ._webgpu import WebGPURenderer

        return WebGPURenderer
    from ._vulkan import VulkanRenderer

    return VulkanRenderer


def _probe_function(backend: str) -> Callable[[], str]:
    if backend == "opengl":
        from ._opengl import probe
    elif backend == "webgpu":
        from ._webgpu import probe
    else:
        from ._vulkan import probe
    return probe


def _renderer(backend: str) -> Renderer:
    """The cached renderer for ``backend``, started after a probe in a child process."""
    if backend not in _renderers:
        probe_backend(backend)
        try:
            _renderers[backend] = _renderer_class(backend)()
        except RendererUnavailable as error:
            _probed[backend] = error
            raise
        except Exception as error:  # the driver said no in-process after a clean probe
            failed = RendererUnavailable(f"{backend} backend failed to start ({type(error).__name__}: {error})")
            _probed[backend] = failed
            raise failed from error
    return _renderers[backend]


def probe_backend(backend: str) -> str:
    """The renderer string of ``backend`` (e.g. ``"llvmpipe (LLVM 15.0.6, 256 bits)"``).

    Starts the driver in a child process with a timeout, so a broken driver cannot hang the
    caller; the outcome is cached for the life of the process. Raises
    :class:`RendererUnavailable` naming what is missing and how to install it.
    """
    backend = check_choice(backend, "backend", BACKENDS)
    if backend in _renderers:
        return str(_renderers[backend].renderer)
    ensure_runtime_dir()  # before any driver loads, here and in the probe's child
    if backend not in _probed:
        try:
            _probed[backend] = str(_probe_function(backend)())
        except RendererUnavailable as error:
            _probed[backend] = error
    outcome = _probed[backend]
    if isinstance(outcome, RendererUnavailable):
        raise outcome
    return outcome


def available_backends() -> dict[str, str]:
    """Each backend that can start here mapped to its renderer string; the rest left out.

    >>> set(available_backends()) <= {"opengl", "webgpu", "vulkan"}
    True
    """

    def attempt(backend: str) -> str | None:
        try:
            return probe_backend(backend)
        except RendererUnavailable:
            return None

    with ThreadPoolExecutor(len(BACKENDS)) as pool:
        found = dict(zip(BACKENDS, pool.map(attempt, BACKENDS), strict=True))
    return {backend: renderer for backend, renderer in found.items() if renderer is not None}


def _check_array(value: Any, name: str, shape: tuple[int | None, ...], kind: str) -> np.ndarray:
    array = np.asarray(value)
    check_shape(array, shape, name, batched=False)
    if kind == "float" and not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise CamcalError(f"{name} must be real numbers; got dtype {array.dtype}")
    if kind == "float":
        check_finite(np, array, name)
    if kind == "index" and not np.issubdtype(array.dtype, np.integer):
        raise CamcalError(f"{name} must be integer vertex indices; got dtype {array.dtype}")
    return array


def rasterize(
    matrix: ArrayLike,
    width: int,
    height: int,
    *,
    backend: str,
    api: str | ClipSpace,
    positions: ArrayLike,
    triangles: ArrayLike,
    attributes: ArrayLike,
    depth_format: str = "float32",
) -> RenderResult:
    """Draw ``triangles`` with a real rasterizer and read back attribute and depth images.

    The vertex shader computes ``gl_Position = matrix @ [x, y, z, 1]`` (column vectors) for
    each eye-space vertex position; the fragment shader writes the perspective-correct
    interpolated ``attributes`` into an RGBA32F target. The viewport is the whole
    ``(0, 0, width, height)`` image with depth range [0, 1], without MSAA or face culling.

    The clip space ``api`` says how to read ``matrix``, and each backend takes what it needs
    from it: ``depth_range`` (OpenGL's ``glClipControl`` depth mode; Vulkan and WebGPU have
    [0, 1] only), ``reversed_z`` (depth cleared to 1.0 with test LESS, or to 0.0 with
    GREATER), ``ndc_y`` (Vulkan draws NDC y down only, WebGPU up only) and, on OpenGL,
    ``framebuffer_origin``: ``glClipControl`` puts the clip space's framebuffer row 0 in
    window row 0 (``GL_LOWER_LEFT`` or ``GL_UPPER_LEFT``, whichever reproduces its viewport
    transform) and a ``"bottom_left"`` read-back is flipped. Whatever the clip space, the
    images come back with row 0 the top image row. A clip space a backend cannot draw is
    refused (:func:`backends_for` lists those that can).

    Args:
        matrix: (4, 4) clip-from-eye matrix, float64, built for clip space ``api``.
        width, height: image size in pixels, 1 to 16384.
        backend: ``"opengl"``, ``"webgpu"`` or ``"vulkan"``.
        api: the clip space, a preset name (``"vulkan"``) or a :class:`~camcal.ClipSpace`.
        positions: (N, 3) eye-space vertex positions (e.g. :meth:`ReferencePlane.scene`).
        triangles: (M, 3) integer vertex indices into ``positions``.
        attributes: (N, 3) per-vertex values to interpolate, e.g. camera-frame points.
        depth_format: the depth buffer's storage, one of :data:`camcal.DEPTH_FORMATS`:
            ``"unorm16"``, ``"unorm24"`` (not on webgpu, whose 24-bit format cannot be copied
            out) or ``"float32"`` (default; every backend).

    Returns:
        :class:`RenderResult` with (H, W, 3) float32 ``attributes`` (NaN where nothing was
        drawn), (H, W) bool ``covered`` and (H, W) float64 ``depth`` (window depth, exact
        k/(2^N - 1) for a unorm buffer), row 0 the top image row.

    Raises:
        CamcalError: a malformed argument, a clip space the backend cannot draw, or a depth
            format it cannot attach (the message names the ones it can).
        RendererUnavailable: the backend cannot start here (the message says what to
            install).

    >>> import camcal
    >>> K = camcal.Intrinsics(50.0, 50.0, 15.5, 11.5, 32, 24)
    >>> P = camcal.projection_from_intrinsics(K, 0.1, 100.0, api="vulkan")
    >>> result = rasterize(P, 32, 24, backend="vulkan", api="vulkan",
    ...                    **reference_plane(K, 0.1, 100.0).scene(api="vulkan"))  # doctest: +SKIP
    >>> result.attributes.shape, bool(result.covered.all())  # doctest: +SKIP
    ((24, 32, 3), True)
    """
    backend = check_backend(backend, api=api, action="draw")
    space = clip_space(api)
    depth_format = check_depth_format(backend, depth_format)
    matrix = _check_array(matrix, "matrix", (4, 4), "float").astype(np.float64)
    positions = _check_array(positions, "positions", (None, 3), "float")
    attributes = _check_array(attributes, "attributes", (None, 3), "float")
    triangles = _check_array(triangles, "triangles", (None, 3), "index")
    width, height = check_integer(width, "width", 1, 16384), check_integer(height, "height", 1, 16384)
    if len(attributes) != len(positions):
        raise CamcalError(
            f"attributes must have one row per position; got {len(attributes)} rows for {len(positions)} positions"
        )
    if len(triangles) == 0:
        raise CamcalError("triangles must hold at least one triangle; got shape (0, 3)")
    if triangles.min() < 0 or triangles.max() >= len(positions):
        raise CamcalError(
            f"triangles must index positions 0..{len(positions) - 1}; got indices {triangles.min()}..{triangles.max()}"
        )
    job = RenderJob(
        matrix=matrix,
        width=int(width),
        height=int(height),
        positions=positions.astype(np.float32),
        triangles=triangles.astype(np.uint32),
        attributes=attributes.astype(np.float32),
        clip_space=space,
        depth_format=depth_format,
    )
    with _lock:
        renderer = _renderer(backend)
        check_depth_format(backend, depth_format, tuple(renderer.depth_formats))
        colour, depth = renderer.render(job)
    covered = colour[..., 3] > 0.5
    values = np.where(covered[..., None], colour[..., :3], np.float32(np.nan))
    return RenderResult(
        attributes=values.astype(np.float32),
        covered=covered,
        depth=depth,
        renderer=str(renderer.renderer),
        backend=backend,
        depth_format=depth_format,
    )
