"""Prove camcal's own matrices on real rasterizers (docs/rendering.md).

:func:`check_renderer` builds ``P = camcal.projection_from_intrinsics(K, near, far,
pixel_convention=..., api=space)``, draws the reference scene (:mod:`camcal.render.scene`)
with it on a real driver, and checks the defining identity (docs/conventions.md, "The
mapping") at every pixel:

- **pixels**: the perspective-correct interpolated OpenCV camera-frame point that the
  renderer drew on pixel (row i, column j) projects with ``cv2.projectPoints`` through K
  (:func:`camcal.reference.opencv_pixels`) to that pixel's own coordinates (j + o, i + o),
  o = 0 for ``"opencv"``, 1/2 for ``"corner"``;
- **depth**: the depth buffer holds ``camcal.depth_buffer_from_distance`` of the depth z of
  the scene point on the pixel's ray, and ``camcal.distance_from_depth_buffer`` of what was
  read back gives that z again, within the bound that the depth allowance implies
  (:mod:`camcal.render.tolerances`);
- **coverage**: every pixel is drawn.

The render settings come from the :class:`~camcal.ClipSpace` (:func:`camcal.render.rasterize`);
which backend can draw which clip space is :mod:`camcal.render.capabilities`.

Only numpy is imported here; cv2 and the backend's package load when a check runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._checks import check_choice, check_instance, check_planes, real_array
from ..conventions import API_PRESETS, ClipSpace, clip_space
from ..intrinsics import Intrinsics
from ..projection import projection_from_intrinsics
from ..reference import matrix_projection, opencv_pixels
from .capabilities import by_convention, check_backend, check_depth_format
from .scene import ReferencePlane, reference_plane
from .tolerances import DEPTH_ULPS, depth_errors, depth_quantum, pixel_tolerance

__all__ = ["RendererCheck", "check_renderer", "matrix_error_field"]


@dataclass(frozen=True, eq=False)
class RendererCheck:
    """What :func:`check_renderer` measured on one backend.

    Errors are over every covered pixel. ``depth_error_ratio`` and ``distance_error_ratio``
    are the largest error divided by its per-pixel allowance: at most 1 passes.
    ``pixel_error`` is the (H, W) field of distances, in pixels, between where OpenCV puts
    each drawn point and the pixel it was drawn on (NaN where nothing was drawn).
    """

    ok: bool
    backend: str
    renderer: str
    api: str
    clip_space: ClipSpace
    by_convention: bool
    width: int
    height: int
    depth_format: str
    covered_fraction: float
    max_pixel_error: float
    mean_pixel_error: float
    max_depth_error: float
    depth_error_ratio: float
    max_distance_relative_error: float
    distance_error_ratio: float
    tolerance_px: float
    tolerance_depth_ulps: float
    depth_quantum: float
    failures: tuple[str, ...]
    matrix: np.ndarray = field(repr=False)
    pixel_error: np.ndarray = field(repr=False)

    def as_dict(self) -> dict[str, Any]:
        """Every field but the error field, JSON-ready (clip space as its name and fields)."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if name == "pixel_error":
                continue
            if name == "clip_space":
                value = {"name": value.name, **{key: getattr(value, key) for key in value.__dataclass_fields__}}
            elif name == "matrix":
                value = [[float(x) for x in row] for row in value]
            elif name == "failures":
                value = list(value)
            out[name] = value
        return out


def _one_matrix(matrix: Any) -> np.ndarray:
    """The (4, 4) matrix checked, as float64: real numbers (numpy or torch), all finite."""
    return real_array(matrix, "matrix", (4, 4), batched=False, finite=True)


def _worst(values: np.ndarray, covered: np.ndarray) -> float:
    """The largest of ``values`` over the covered pixels (NaN counts as infinite)."""
    picked = np.nan_to_num(values[covered], nan=np.inf)
    return float(picked.max()) if picked.size else math.inf


def _failures(measured: dict[str, float], covered: np.ndarray, tolerance: float, quantum: float) -> tuple[str, ...]:
    failures = []
    if not covered.all():
        failures.append(
            f"{int((~covered).sum())} of {covered.size} pixels were not drawn "
            "(the scene covers the whole view; the matrix clipped or moved it)"
        )
    if not measured["max_pixel_error"] <= tolerance:
        failures.append(f"max pixel error {measured['max_pixel_error']:.3g} px > tolerance {tolerance:.3g} px")
    if not measured["depth_error_ratio"] <= 1.0:
        failures.append(
            f"max depth-buffer error {measured['max_depth_error']:.3g} is "
            f"{measured['depth_error_ratio']:.3g} x the allowance ({DEPTH_ULPS:g} float32 ulps"
            f"{' + one quantization step' if quantum else ''})"
        )
    if not measured["distance_error_ratio"] <= 1.0:
        failures.append(
            f"metric depth from the depth buffer is off by up to "
            f"{measured['max_distance_relative_error']:.3g} (relative), "
            f"{measured['distance_error_ratio']:.3g} x what the depth allowance implies"
        )
    return tuple(failures)


def check_renderer(
    K: Intrinsics,
    near: float,
    far: float,
    *,
    backend: str,
    api: str | ClipSpace = "opengl",
    pixel_convention: str = "opencv",
    depth_format: str = "float32",
    matrix: Any = None,
    tolerance_px: float | None = None,
    api_name: str | None = None,
) -> RendererCheck:
    """Draw the reference scene with camcal's matrix of ``K`` on a real rasterizer and check
    every pixel and its depth (module docstring).

    Args:
        K: one camera; width and height whole numbers (the image that is rendered).
        near, far: positive distances, 0 < near < far <= inf.
        backend: ``"opengl"``, ``"vulkan"`` or ``"webgpu"`` (:func:`~camcal.render.backends_for`).
        api: preset name or :class:`~camcal.ClipSpace`. A preset run on another API's
            backend (direct3d or metal on webgpu, vulkan on opengl) is *by convention*.
        pixel_convention: of ``K``'s principal point and of the pixel coordinates compared.
        depth_format: the depth buffer, one of :data:`camcal.DEPTH_FORMATS` (``"unorm16"``,
            ``"unorm24"``, ``"float32"``); the default ``"float32"`` every backend attaches,
            and reversed Z needs it for its precision.
        matrix: (4, 4) matrix to check instead of camcal's, e.g. a deliberately wrong one;
            the scene and every reference still come from ``K``.
        tolerance_px: pixel tolerance; None is :func:`~camcal.render.tolerances.pixel_tolerance`.
        api_name: the preset whose matrix this is, when ``api`` is a :class:`~camcal.ClipSpace`
            made from it with overrides (``clip_space("direct3d", reversed_z=True)``); it
            names the check and decides ``by_convention``. Default: ``api`` if a name.

    ``ok`` holds when every pixel was drawn, the largest pixel error is within the
    tolerance, and every depth-buffer value and recovered distance within its allowance
    (:func:`~camcal.render.tolerances.depth_errors`).

    Raises:
        CamcalError: an invalid argument, a clip space the backend cannot draw or a depth
            format it cannot attach.
        RendererUnavailable: the backend cannot start here (says what to install).

    >>> from camcal.render import backends_for
    >>> backends_for(clip_space("webgpu", reversed_z=True, handedness="left"))
    ('webgpu', 'opengl')
    """
    from . import rasterize  # probes the backend first, in a child process with a timeout

    space = clip_space(api)
    preset = (
        (None if isinstance(api, ClipSpace) else check_choice(api, "api", tuple(API_PRESETS)))
        if api_name is None
        else check_choice(api_name, "api_name", tuple(API_PRESETS))
    )
    backend = check_backend(backend, api=api)
    depth_format = check_depth_format(backend, depth_format)
    near, far = check_planes(near, far)
    plane = reference_plane(K, near, far, pixel_convention=pixel_convention)
    if matrix is None:
        matrix = projection_from_intrinsics(K, near, far, pixel_convention=pixel_convention, api=space)
    matrix = _one_matrix(matrix)
    cam = plane.cam
    result = rasterize(
        matrix, cam.width, cam.height, backend=backend, api=space, depth_format=depth_format, **plane.scene(api=space)
    )
    covered = result.covered

    u, v = cam.pixel_grid()
    pixel_error = np.full((cam.height, cam.width), np.nan)
    if covered.any():
        projected = opencv_pixels(result.attributes[covered], cam)
        pixel_error[covered] = np.hypot(projected[:, 0] - u[covered], projected[:, 1] - v[covered])
    depth_fields = depth_errors(result.depth, plane.depth(u, v), near, far, space, depth_format)

    tolerance = pixel_tolerance(cam.width, cam.height) if tolerance_px is None else float(tolerance_px)
    measured = {
        "max_pixel_error": _worst(pixel_error, covered),
        "mean_pixel_error": float(np.mean(pixel_error[covered])) if covered.any() else math.inf,
        **{key: _worst(values, covered) for key, values in depth_fields.items()},
    }
    quantum = depth_quantum(depth_format)
    failures = _failures(measured, covered, tolerance, quantum)
    return RendererCheck(
        ok=not failures,
        backend=backend,
        renderer=result.renderer,
        api=preset or space.name,
        clip_space=space,
        by_convention=by_convention(preset, backend),
        width=cam.width,
        height=cam.height,
        depth_format=depth_format,
        covered_fraction=float(covered.mean()),
        **measured,
        tolerance_px=tolerance,
        tolerance_depth_ulps=DEPTH_ULPS,
        depth_quantum=quantum,
        failures=failures,
        matrix=matrix,
        pixel_error=pixel_error,
    )


def matrix_error_field(plane: ReferencePlane, matrix: Any, *, api: str | ClipSpace = "opengl") -> np.ndarray:
    """(H, W) pixel error of the (4, 4) ``matrix`` of clip space ``api`` on the matrix path,
    in float64, without a rasterizer.

    For each pixel centre of ``plane``'s camera, the plane's point on that pixel's ray goes
    through :func:`camcal.reference.matrix_projection` (clip = P @ [X_eye, 1], NDC = clip / w,
    the viewport transform, in the plane's pixel convention); the field is the distance, in
    pixels, to the pixel it came from. Rounding only (about 1e-13 px) for camcal's matrix;
    0.71 px everywhere for one half a pixel off.

    >>> K = Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    >>> P = projection_from_intrinsics(K, 0.1, 100.0)
    >>> bool(matrix_error_field(reference_plane(K, 0.1, 100.0), P).max() < 1e-9)
    True
    """
    check_instance(plane, ReferencePlane, "plane")
    space = clip_space(api)
    cam = plane.cam
    u, v = cam.pixel_grid()
    projected = matrix_projection(_one_matrix(matrix), plane.points(u, v), cam, api=space)
    pixels = projected.pixels.reshape(cam.height, cam.width, 2)
    return np.hypot(pixels[..., 0] - u, pixels[..., 1] - v)
