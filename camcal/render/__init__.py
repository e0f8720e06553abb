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

:func:`check_renderer` (module :mod:`camcal.render.check`) runs that check on camcal's own
matrix for a camera and a clip space and reports per-pixel and depth errors.

Only numpy is imported here; a backend's package loads the first time it is used.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from .._checks import check_choice
from ..errors import CamcalError
from ._common import (
    BACKENDS,
    DEPTH_FORMATS,
    ORIGINS,
    RenderJob,
    RenderResult,
    RendererUnavailable,
)
from .check import (
    RendererCheck,
    backends_for,
    check_backend,
    check_renderer,
    matrix_error_field,
    reference_scene,
)

__all__ = [
    "BACKENDS",
    "RenderResult",
    "RendererCheck",
    "RendererUnavailable",
    "available_backends",
    "backends_for",
    "check_backend",
    "check_renderer",
    "matrix_error_field",
    "probe_backend",
    "rasterize",
    "reference_scene",
]

_renderers: dict[str, Any] = {}
_lock = threading.Lock()  # one draw at a time: contexts and command buffers are shared
_probed: dict[str, str | RendererUnavailable] = {}


def _renderer_class(backend: str) -> Any:
    if backend == "opengl":
        from ._opengl import OpenGLRenderer

        return OpenGLRenderer
    if backend == "webgpu":
        from ._webgpu import WebGPURenderer

        return WebGPURenderer
    from ._vulkan import VulkanRenderer

    return VulkanRenderer


def _probe_function(backend: str) -> Any:
    if backend == "opengl":
        from ._opengl import probe
    elif backend == "webgpu":
        from ._webgpu import probe
    else:
        from ._vulkan import probe
    return probe


def _renderer(backend: str) -> Any:
    """The cached renderer for ``backend``, started after a probe in a child process."""
    if backend not in _renderers:
        probe_backend(backend)
        try:
            _renderers[backend] = _renderer_class(backend)()
        except RendererUnavailable as error:
            _probed[backend] = error
            raise
        except Exception as error:  # the driver said no in-process after a clean probe
            _probed[backend] = RendererUnavailable(
                f"{backend} backend failed to start ({type(error).__name__}: {error})"
            )
            raise _probed[backend] from error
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
        found = dict(zip(BACKENDS, pool.map(attempt, BACKENDS)))
    return {backend: renderer for backend, renderer in found.items() if renderer is not None}


def _check_array(value: Any, name: str, shape: tuple[int | None, ...], kind: str) -> np.ndarray:
    array = np.asarray(value)
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape)
    ):
        spelled = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise CamcalError(f"{name} must have shape {spelled}; got shape {array.shape}")
    if kind == "float" and not (
        np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)
    ):
        raise CamcalError(f"{name} must be real numbers; got dtype {array.dtype}")
    if kind == "float" and not np.all(np.isfinite(array)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise CamcalError(f"{name} must be finite; got {name}{list(index)} = {array[index]}")
    if kind == "index" and not np.issubdtype(array.dtype, np.integer):
        raise CamcalError(f"{name} must be integer vertex indices; got dtype {array.dtype}")
    return array


def rasterize(
    matrix: np.ndarray,
    width: int,
    height: int,
    *,
    backend: str,
    positions: np.ndarray,
    triangles: np.ndarray,
    attributes: np.ndarray,
    depth_zero_to_one: bool,
    reversed_z: bool = False,
    depth_format: str = "depth32f",
    origin: str = "lower_left",
) -> RenderResult:
    """Draw ``triangles`` with a real rasterizer and read back attribute and depth images.

    The vertex shader computes ``gl_Position = matrix @ [x, y, z, 1]`` (column vectors) for
    each eye-space vertex position; the fragment shader writes the perspective-correct
    interpolated ``attributes`` into an RGBA32F target. The viewport is the whole
    ``(0, 0, width, height)`` image, the depth range the default [0, 1], without MSAA or
    face culling. The depth test is LESS with the buffer cleared to 1.0, or GREATER with it
    cleared to 0.0 when ``reversed_z``.

    Args:
        matrix: (4, 4) clip-from-eye matrix, float64, in the chosen backend's clip space:
            NDC y up for ``"opengl"`` and ``"webgpu"``, NDC y down for ``"vulkan"``.
        width, height: image size in pixels.
        backend: ``"opengl"``, ``"webgpu"`` or ``"vulkan"``.
        positions: (N, 3) eye-space vertex positions.
        triangles: (M, 3) integer vertex indices into ``positions``.
        attributes: (N, 3) per-vertex values to interpolate, e.g. camera-frame points.
        depth_zero_to_one: NDC depth range [0, 1] (window depth ``z_ndc``) if True, else
            OpenGL's [-1, 1] (window depth ``(z_ndc + 1) / 2``). WebGPU and Vulkan only
            have [0, 1]; OpenGL gets it from ``glClipControl``.
        reversed_z: clear depth to 0.0 and keep the greater depth.
        depth_format: ``"depth24"`` (24-bit unorm) or ``"depth32f"`` (32-bit float).
            WebGPU has no readable 24-bit depth format and accepts only ``"depth32f"``.
        origin: OpenGL only, the ``glClipControl`` origin. ``"lower_left"`` maps NDC y = +1
            to the last window row, so the read-back is flipped; ``"upper_left"`` (Direct3D
            style) maps NDC y = +1 to window row 0, the first row read back, so nothing is
            flipped. With the same matrix both return the same images.

    Returns:
        :class:`RenderResult` with (H, W, 3) ``attributes`` (NaN where nothing was drawn),
        (H, W) ``covered`` and (H, W) float64 ``depth``, row 0 the top image row.

    Raises:
        CamcalError: a malformed argument.
        RendererUnavailable: the backend cannot start here (the message says what to
            install).
    """
    backend = check_choice(backend, "backend", BACKENDS)
    depth_format = check_choice(depth_format, "depth_format", DEPTH_FORMATS)
    origin = check_choice(origin, "origin", ORIGINS)
    matrix = _check_array(matrix, "matrix", (4, 4), "float").astype(np.float64)
    positions = _check_array(positions, "positions", (None, 3), "float")
    attributes = _check_array(attributes, "attributes", (None, 3), "float")
    triangles = _check_array(triangles, "triangles", (None, 3), "index")
    for name, size in (("width", width), ("height", height)):
        if not isinstance(size, (int, np.integer)) or not 1 <= size <= 16384:
            raise CamcalError(f"{name} must be an integer in [1, 16384]; got {name} = {size!r}")
    if len(attributes) != len(positions):
        raise CamcalError(
            f"attributes must have one row per position; got {len(attributes)} rows "
            f"for {len(positions)} positions"
        )
    if len(triangles) == 0:
        raise CamcalError("triangles must hold at least one triangle; got shape (0, 3)")
    if triangles.min() < 0 or triangles.max() >= len(positions):
        raise CamcalError(
            f"triangles must index positions 0..{len(positions) - 1}; "
            f"got indices {triangles.min()}..{triangles.max()}"
        )
    if backend != "opengl" and not depth_zero_to_one:
        raise CamcalError(
            f"depth_zero_to_one must be True for the {backend} backend, whose NDC depth "
            "range is [0, 1]; got depth_zero_to_one = False"
        )
    if backend != "opengl" and origin != "lower_left":
        raise CamcalError(f"origin is an OpenGL option; got origin = {origin!r} for {backend}")
    if backend == "webgpu" and depth_format != "depth32f":
        raise CamcalError(
            "depth_format must be 'depth32f' for the webgpu backend: WebGPU's 24-bit "
            "'depth24plus' cannot be copied out of a texture; got depth_format = 'depth24'"
        )
    job = RenderJob(
        matrix=matrix,
        width=int(width),
        height=int(height),
        positions=positions.astype(np.float32),
        triangles=triangles.astype(np.uint32),
        attributes=attributes.astype(np.float32),
        depth_zero_to_one=bool(depth_zero_to_one),
        reversed_z=bool(reversed_z),
        depth_format=depth_format,
        origin=origin,
    )
    with _lock:
        renderer = _renderer(backend)
        colour, depth = renderer.render(job)
    covered = colour[..., 3] > 0.5
    values = np.where(covered[..., None], colour[..., :3], np.float32(np.nan))
    return RenderResult(
        attributes=values.astype(np.float32),
        covered=covered,
        depth=depth,
        renderer=str(renderer.renderer),
        backend=backend,
    )
