"""Prove the distorted render on real rasterizers (docs/distortion.md, "Accuracy").

:func:`check_distorted_render` draws a scene in which every pixel carries its OpenCV
camera-frame point, with :func:`camcal.distorted_render`'s render projection (each cube
face with its view), warps it into the distorted image with the map (or with
:func:`camcal.distortion_shader` on the GPU), and projects the point that landed on each
valid distorted pixel through the lens with OpenCV (``cv2.projectPoints``;
``cv2.fisheye.projectPoints`` for the equidistant model in front of the camera and the
model's own formula behind it, where cv2 is wrong). The residual field is the distance to
the pixel's own coordinates. Metric depth read back through the warp is compared with the
exact depth of the scene along each pixel's ray.

The scene is camcal's reference plane (:meth:`camcal.render.ReferencePlane.scene` of the render
camera) for a single pinhole render; a cubemap sees every direction, so it gets a box
around the camera instead, its six walls at different distances inside (near, far).

The negative control (``control=True``) draws the reference plane with the camera's own
pinhole matrix, as if the lens had no distortion, and reports the same residual: the
distortion's size in pixels, what the warning "undistort first" is about.

cv2 and the backend load when a check runs; only numpy is imported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._checks import check_choice
from .conventions import ClipSpace, clip_space
from .errors import CamcalError
from .formats._record import Camera
from .lens import lens_from_camera
from .lens_render import DistortedRender, distorted_render
from .poses import eye_from_opencv
from .projection import projection_from_intrinsics

__all__ = ["DistortedRenderCheck", "check_distorted_render", "lens_pixels"]

PINHOLE_BOUND_PX = 0.02
"""Largest residual accepted for a single pinhole render (plumb_bob, rational_polynomial, ...)."""

CUBEMAP_BOUND_PX = 0.05
"""Largest residual accepted through a cubemap."""

DEPTH_BOUND = 1e-4
"""Largest relative error of the metric depth read back through the warp (float32 depth buffer)."""


def _draw(
    matrix: np.ndarray,
    width: int,
    height: int,
    *,
    backend: str,
    space: ClipSpace,
    positions: np.ndarray,
    triangles: np.ndarray,
    attributes: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(attributes (H, W, 3), window depth (H, W)) drawn by a real rasterizer, row 0 the top
    image row, NaN attributes where nothing was drawn. The one call into camcal.render."""
    from .render import rasterize

    result = rasterize(
        matrix,
        width,
        height,
        backend=backend,
        api=space,
        depth_format="float32",
        positions=positions,
        triangles=triangles,
        attributes=attributes,
    )
    colour = np.where(np.asarray(result.covered)[..., None], np.asarray(result.attributes, dtype=np.float64), np.nan)
    depth = result.depth
    return np.asarray(colour), np.asarray(depth, dtype=np.float64)


def lens_pixels(camera: Camera, points: np.ndarray) -> np.ndarray:
    """(N, 2) pixels of (N, 3) camera-frame points by OpenCV: ``cv2.projectPoints``, or for
    the equidistant model ``cv2.fisheye.projectPoints`` where Z > 0 and the model's formula
    θd = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸), r = f θd elsewhere (cv2 is wrong there).

    >>> from camcal import Intrinsics
    >>> from camcal.formats import Distortion
    >>> camera = Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), Distortion("plumb_bob", (-0.2, 0, 0, 0, 0)))
    >>> lens_pixels(camera, np.array([[0.0, 0.0, 2.0]])).tolist()
    [[319.5, 239.5]]
    """
    import cv2

    from .lens import pixels_from_points

    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    K = np.asarray(camera.intrinsics.matrix())
    if camera.distortion is None:
        out, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), K, None)
        return out.reshape(-1, 2)
    D = np.array(camera.distortion.coefficients, dtype=np.float64)
    if camera.distortion.model != "equidistant":
        out, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), K, D)
        return out.reshape(-1, 2)
    pixels = pixels_from_points(camera, points)  # the formula, for every direction
    front = points[:, 2] > 0
    if front.any():
        skew = float(K[0, 1])
        K0 = K.copy()
        K0[0, 1] = 0.0
        out, _ = cv2.fisheye.projectPoints(
            points[front][:, None], np.zeros(3), np.zeros(3), K0, D, alpha=skew / float(K[0, 0])
        )
        pixels[front] = out.reshape(-1, 2)
    return pixels


def _box(near: float, far: float) -> list[tuple[np.ndarray, float]]:
    """Six walls (outward normal n, distance d: n · X = d) around the camera, inside (near, far)."""
    from .render.scene import scene_depths

    nearest, _ = scene_depths(near, far)
    distances = nearest * np.array([1.0, 1.3, 1.6, 1.9, 2.2, 2.5])
    if not math.sqrt(3) * distances.max() < far:
        raise CamcalError(
            f"far must be at least {math.sqrt(3) * distances.max():.3g} for the cubemap check's box "
            f"scene (near = {near!r}); got far = {far!r}"
        )
    axes = [np.array(a, float) for a in ([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1])]
    return list(zip(axes, distances.tolist(), strict=True))


def _box_mesh(walls: list[tuple[np.ndarray, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Corner positions (8, 3) and 12 triangles of the box ``walls`` bound."""
    (_, px), (_, nx), (_, py), (_, ny), (_, pz), (_, nz) = walls
    corners = np.array([[x, y, z] for x in (-nx, px) for y in (-ny, py) for z in (-nz, pz)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    triangles = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    return corners, triangles


def _plane_of(points: np.ndarray) -> tuple[np.ndarray, float]:
    normal = np.cross(points[1] - points[0], points[2] - points[0])
    normal /= np.linalg.norm(normal)
    return normal, float(normal @ points[0])


def _exact_distance(rays: np.ndarray, planes: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """Distance t along unit rays to the nearest plane n · X = d in front (t > 0)."""
    best = np.full(rays.shape[:-1], np.inf)
    for normal, d in planes:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = d / (rays @ normal)
        best = np.where((t > 0) & (t < best), t, best)
    return best


def _one_plane(result: DistortedRender, planes: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """(H, W) bool: the four render pixels a distorted pixel interpolates see the same plane
    of the scene (where a bilinear depth is exact; False next to a box crease)."""
    if len(planes) == 1:
        return result.valid.copy()
    K = result.render_intrinsics
    size = int(K.height)
    face = np.maximum(result.face, 0).astype(np.int64)
    rotations = np.stack([f.rotation for f in result.faces])[face]
    hits = []
    for dr in (0, 1):
        for dc in (0, 1):
            column = np.floor(result._map[..., 0]) + dc
            row = np.floor(result._map[..., 1]) + dr - face * size
            q = np.stack([(column - K.cx) / K.fx, (row - K.cy) / K.fy, np.ones_like(row)], -1)
            rays = np.einsum("...ji,...j->...i", rotations, q)
            rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
            along = np.stack([rays @ n for n, _ in planes])
            distance = np.array([d for _, d in planes])[:, None, None]
            t = np.where(along > 0, distance / np.where(along > 0, along, 1.0), np.inf)
            hits.append(np.argmin(t, axis=0))
    return result.valid & np.all([h == hits[0] for h in hits], axis=0)


@dataclass(frozen=True, eq=False)
class DistortedRenderCheck:
    """What :func:`check_distorted_render` measured for one camera on one backend.

    ``residual``: (H, W) px, |OpenCV's pixel of the point drawn there − the pixel| (NaN where
    invalid or nothing was drawn); ``depth_error``: (H, W) relative metric-depth error;
    ``max_depth_error`` is over the pixels whose four interpolated render pixels see one
    plane (bilinear window depth is exact there), ``max_depth_error_at_creases`` over the
    rest (next to a crease of the cubemap's box; 0 when there are none);
    ``points``: (H, W, 3) the camera-frame point warped onto each pixel;
    ``control_residual``: the same residual of the plain pinhole render without the warp
    (None unless asked for), whose maximum is the distortion's size in pixels.
    """

    ok: bool
    failures: tuple[str, ...]  # why not ok (empty when ok)
    backend: str
    renderer: str
    path: str
    max_residual: float
    mean_residual: float
    max_depth_error: float
    max_depth_error_at_creases: float
    bound_px: float
    control_max_residual: float | None
    residual: np.ndarray = field(repr=False)
    points: np.ndarray = field(repr=False)
    depth_error: np.ndarray = field(repr=False)
    control_residual: np.ndarray | None = field(repr=False)
    render: DistortedRender = field(repr=False)

    # what the check drew, read from ``render``
    @property
    def model(self) -> str:
        """The camera's lens model (:attr:`camcal.lens.Lens.model`)."""
        return lens_from_camera(self.render.camera).model

    @property
    def width(self) -> int:
        """The distorted image's width."""
        return int(self.render.camera.intrinsics.width)

    @property
    def height(self) -> int:
        """The distorted image's height."""
        return int(self.render.camera.intrinsics.height)

    @property
    def render_width(self) -> int:
        """Each face's render width."""
        return self.render.render_size[0]

    @property
    def render_height(self) -> int:
        """Each face's render height."""
        return self.render.render_size[1]

    @property
    def faces(self) -> int:
        """How many faces were drawn: 1 for a pinhole render."""
        return len(self.render.faces)

    @property
    def oversample(self) -> float:
        """:attr:`camcal.DistortedRender.oversample`."""
        return self.render.oversample

    @property
    def valid_fraction(self) -> float:
        """The share of the image's pixels that the lens images a ray onto."""
        return float(self.render.valid.mean())

    def as_dict(self) -> dict[str, Any]:
        """Every scalar figure (:data:`_SUMMARY`), JSON-ready."""
        out = {name: getattr(self, name) for name in _SUMMARY}
        out["failures"] = list(self.failures)
        return out


_SUMMARY = (
    "ok",
    "backend",
    "renderer",
    "model",
    "path",
    "width",
    "height",
    "render_width",
    "render_height",
    "faces",
    "oversample",
    "valid_fraction",
    "max_residual",
    "mean_residual",
    "max_depth_error",
    "max_depth_error_at_creases",
    "bound_px",
    "control_max_residual",
    "failures",
)
"""The scalar figures of a :class:`DistortedRenderCheck`, in the order its dict lists them."""


def _residual(camera: Camera, points: np.ndarray, drawn: np.ndarray) -> np.ndarray:
    K = camera.intrinsics
    rows, columns = np.mgrid[0 : int(K.height), 0 : int(K.width)].astype(np.float64)
    residual = np.full(drawn.shape, np.nan)
    if drawn.any():
        pixels = lens_pixels(camera, points[drawn])
        residual[drawn] = np.hypot(pixels[:, 0] - columns[drawn], pixels[:, 1] - rows[drawn])
    return residual


def _failures(
    valid: np.ndarray, drawn: np.ndarray, max_residual: float, bound: float, max_depth_error: float
) -> tuple[str, ...]:
    """Why a distorted-render check fails (none: it passes)."""
    failures = []
    if not valid.any():
        failures.append("no pixel of the image is valid")
    if (valid & ~drawn).any():
        failures.append(
            f"{int((valid & ~drawn).sum())} valid pixels got nothing from the render "
            "(the render camera does not hold their rays)"
        )
    if not max_residual <= bound:
        failures.append(f"max residual {max_residual:.3g} px > bound {bound:g} px")
    if not max_depth_error <= DEPTH_BOUND:
        failures.append(f"max relative metric-depth error {max_depth_error:.3g} > {DEPTH_BOUND:g}")
    return tuple(failures)


def check_distorted_render(
    camera: Camera,
    near: float,
    far: float,
    *,
    backend: str,
    api: str | ClipSpace | None = None,
    oversample: float = 1.0,
    cubemap: bool | None = None,
    shader: str | None = None,
    interpolation: str = "linear",
    control: bool = False,
    bound_px: float | None = None,
) -> DistortedRenderCheck:
    """Render the reference scene into ``camera``'s lens on a real rasterizer and measure
    every pixel (module docstring).

    Args:
        camera: a distorted camera (:data:`camcal.lens.LENS_MODELS`).
        near, far: clip planes of the render, 0 < near < far < inf.
        backend: ``"opengl"``, ``"vulkan"`` or ``"webgpu"``.
        api: clip space of the render; default the backend's own API.
        oversample, cubemap: as :func:`camcal.distorted_render`.
        shader: warp on the GPU with :func:`camcal.distortion_shader` in this language
            (``"glsl"`` on opengl, ``"wgsl"`` on webgpu) instead of the map; single pinhole only.
        interpolation: of the map warp, ``"linear"`` or ``"nearest"``.
        control: also draw the plain pinhole render without the warp (``control_residual``).
        bound_px: the residual accepted; default :data:`PINHOLE_BOUND_PX`, or
            :data:`CUBEMAP_BOUND_PX` through a cubemap.

    ``ok`` holds when at least one pixel is valid, every valid pixel was drawn, its
    residual is within ``bound_px`` and its metric depth within :data:`DEPTH_BOUND`.

    Raises:
        CamcalError: an invalid argument. RendererUnavailable: the backend cannot start.

    >>> from camcal import Intrinsics, render
    >>> from camcal.formats import Distortion
    >>> camera = Camera(Intrinsics(110.0, 110.0, 79.5, 59.5, 160, 120), Distortion("plumb_bob", (-0.3, 0.1, 0, 0, 0)))
    >>> if "opengl" in render.available_backends():
    ...     check = check_distorted_render(camera, 0.5, 50.0, backend="opengl", control=True)
    ...     assert check.ok and check.max_residual < 0.02 < 1.0 < check.control_max_residual, check
    """
    from .render import BACKENDS

    backend = check_choice(backend, "backend", BACKENDS)
    space = clip_space(backend if api is None else api)
    result = distorted_render(camera, near, far, api=space, oversample=oversample, cubemap=cubemap)
    width, height = result.render_size
    E = np.array(eye_from_opencv(api=space))
    if result.is_cubemap:
        walls = _box(result.near, result.far)
        corners, triangles = _box_mesh(walls)
        planes = walls
    else:
        from .render.scene import reference_plane

        scene = reference_plane(result.render_intrinsics, result.near, result.far).scene(api=space)
        corners, triangles = np.asarray(scene["attributes"]), np.asarray(scene["triangles"])
        planes = [_plane_of(corners)]
    images, depths = [], []
    for face in result.faces:  # vertices in the face's eye frame: E (R_k X)
        image, depth = _draw(
            result.projection,
            width,
            height,
            backend=backend,
            space=space,
            positions=(corners @ face.rotation.T) * E,
            triangles=triangles,
            attributes=corners,
        )
        images.append(image)
        depths.append(depth)
    from .render import probe_backend

    renderer = probe_backend(backend)
    if shader is not None:
        if result.is_cubemap:
            raise CamcalError("shader= warps a single pinhole render; this camera's render is a cubemap")
        from .lens_shader import run_distortion_shader

        warped = run_distortion_shader(result, images[0], backend=backend, language=shader)
        path = f"shader ({shader})"
    else:
        warped = result.warp(images, interpolation, depth=[np.nan_to_num(d, nan=np.inf) for d in depths])
        path = "cubemap" if result.is_cubemap else "pinhole"
        path += f" + map ({interpolation})"
    drawn = result.valid & np.isfinite(warped).all(axis=-1)
    residual = _residual(camera, warped, drawn)
    depth = result.metric_depth(depths)
    expected = _exact_distance(result.rays, planes) * result.rays[..., 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        depth_error = np.where(result.valid, np.abs(depth - expected) / np.abs(expected), np.nan)
    control_residual = None
    if control:
        from .render.scene import reference_plane

        scene = reference_plane(camera.intrinsics, result.near, result.far).scene(api=space)
        plain = np.asarray(
            projection_from_intrinsics(camera.intrinsics, result.near, result.far, pixel_convention="opencv", api=space)
        )
        image, _ = _draw(
            plain,
            int(camera.intrinsics.width),
            int(camera.intrinsics.height),
            backend=backend,
            space=space,
            positions=scene["positions"],
            triangles=scene["triangles"],
            attributes=scene["attributes"],
        )
        covered = np.isfinite(image).all(axis=-1)
        control_residual = _residual(camera, image, covered)
    bound = (CUBEMAP_BOUND_PX if result.is_cubemap else PINHOLE_BOUND_PX) if bound_px is None else float(bound_px)
    picked = residual[drawn]
    measured_max = float(picked.max()) if picked.size else math.inf
    planar = _one_plane(result, planes) & drawn
    measured_depth = float(np.nanmax(depth_error[planar])) if planar.any() else math.inf
    creases = drawn & ~planar
    at_creases = float(np.nanmax(depth_error[creases])) if creases.any() else 0.0
    failures = _failures(result.valid, drawn, measured_max, bound, measured_depth)
    return DistortedRenderCheck(
        ok=not failures,
        failures=failures,
        backend=backend,
        renderer=renderer,
        path=path,
        max_residual=measured_max,
        mean_residual=float(picked.mean()) if picked.size else math.inf,
        max_depth_error=measured_depth,
        max_depth_error_at_creases=at_creases,
        bound_px=bound,
        control_max_residual=None if control_residual is None else float(np.nanmax(control_residual)),
        residual=residual,
        points=warped,
        depth_error=depth_error,
        control_residual=control_residual,
        render=result,
    )
