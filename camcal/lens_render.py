"""Render into a real lens: a pinhole render (or a cubemap) and the exact warp into the
distorted image (docs/distortion.md).

Pixels in the OpenCV convention ((0, 0) is the centre of the top-left pixel); points and
rays in the OpenCV camera frame (x right, y down, z forward); matrices as
:func:`camcal.projection_from_intrinsics` builds them for ``api``.

For every pixel (u, v) of the distorted image, :func:`camcal.rays_from_pixels` gives the
ray r the lens images there (exactly: reprojecting r through the lens gives (u, v) back to
float64 rounding). The render camera is a pinhole K_r (or six 90° faces sharing one K_r,
each with its rotation R_k) whose frustum holds every such ray with a margin of
:data:`MARGIN_PX` render pixels; the map sends (u, v) to the render pixel of r,
K_r · (R_k r) / (R_k r)_z. Its resolution is chosen so the warp never undersamples: at every
distorted pixel, a step of one pixel in any direction moves at least ``oversample`` render
pixels (the smallest singular value of the map's Jacobian is ≥ ``oversample``).

**Pinhole or cubemap.** A pinhole render of rays θ off the axis needs a width growing like
tan θ, and its pixels are stretched 1/cos²θ at the edge; at 90° it cannot exist. A
cubemap's six 90° faces hold every direction with at most 2x stretch. The render is a
cubemap when it needs fewer pixels than the pinhole (for an ideal equidistant lens from
about 72° off the axis (a square image of ±52°); :data:`CUBEMAP_ANGLE_DEG` where a ray is too close to 90° for a
pinhole at all) or when ``cubemap=True``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._checks import check_choice, check_flag, check_integer, check_planes, check_scalar, host
from .conventions import ClipSpace, clip_space
from .depth import distance_from_depth_buffer
from .errors import CamcalError
from .formats._record import Camera
from .intrinsics import Intrinsics
from .lens import Lens, lens_from_camera, rays_from_pixels
from .poses import eye_from_opencv
from .projection import projection_from_intrinsics

__all__ = [
    "CUBEMAP_ANGLE_DEG",
    "CUBE_FACES",
    "MARGIN_PX",
    "MAX_RENDER_SIZE",
    "DistortedRender",
    "RenderFace",
    "distorted_render",
]

MARGIN_PX = 2
"""Render pixels kept past the outermost ray on every side (bilinear sampling reads one)."""

MAX_RENDER_SIZE = 16384
"""The largest render (or cube face) width or height: the rasterizers' texture limit."""

CUBEMAP_ANGLE_DEG = 80.0
"""A ray further than this off the optical axis always makes the render a cubemap."""

CUBE_WORTH_DEG = 45.0
"""Below this largest ray angle a cubemap never needs fewer pixels than a pinhole (not tried)."""

DEPTH_EDGE = 0.01
"""Second difference of the depth across a render pixel, relative to its depth, beyond which
the pixel lies on a depth edge (:meth:`DistortedRender.warp`)."""

# face-from-camera rotations of the OpenCV camera frame: each face looks down its axis
CUBE_FACES: dict[str, np.ndarray] = {
    "+z": np.eye(3),
    "+x": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    "-x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
    "+y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "-y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
    "-z": np.diag([-1.0, 1.0, -1.0]),
}
"""Cube face name → its rotation R (face frame from the OpenCV camera frame, q = R r); each
face is an OpenCV camera looking down the named camera axis."""


def _host(image: Any, name: str) -> np.ndarray:
    """One image as a numpy array of numbers or booleans (a torch tensor copied to the host)."""
    array = host(image)
    if array.dtype.kind not in "biuf" or array.ndim < 2:
        what = f"dtype {array.dtype}" if array.dtype.kind not in "biuf" else f"shape {array.shape}"
        raise CamcalError(f"{name} must be an (H, W, ...) array of numbers (or one per face); got {what}")
    return array


def _numbers(atlas: np.ndarray, name: str) -> np.ndarray:
    """A depth atlas as float64: numbers, not booleans."""
    if atlas.dtype.kind == "b":
        raise CamcalError(f"{name} must hold numbers; got a boolean image (a boolean is not a number)")
    return np.asarray(atlas, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class RenderFace:
    """One pinhole render of a :class:`DistortedRender` (the only one, or a cube face).

    ``rotation``: (3, 3) face-from-camera rotation of OpenCV frames (identity for a single
    pinhole). ``view``: (4, 4) the same rotation in ``api``'s eye frame; render the face
    with ``projection @ view @ V`` where V is the camera's own view matrix. ``rows``: the
    face's first row in the atlas (faces stacked top to bottom) that ``map_y`` indexes.
    """

    name: str
    rotation: np.ndarray = field(repr=False)
    view: np.ndarray = field(repr=False)
    rows: int


@dataclass(frozen=True, eq=False)
class DistortedRender:
    """What :func:`distorted_render` computed: the render camera and the warp into the lens.

    Attributes:
        camera: the distorted camera (its image is W x H).
        near, far, clip_space: of ``projection``.
        oversample: the least number of render pixels one distorted pixel step spans.
        render_intrinsics: K_r of every face, OpenCV convention.
        projection: (4, 4) the render projection matrix of ``render_intrinsics`` for the API.
        faces: one :class:`RenderFace` (pinhole), or the cube faces the lens sees.
        map_x, map_y: (H, W) float32, the render pixel (OpenCV convention) each distorted
            pixel samples, ready for ``cv2.remap`` on the render (for a cubemap: on the
            atlas, the face images stacked top to bottom, ``map_y`` its row); invalid pixels
            hold :data:`camcal.undistort.INVALID_MAP_VALUE`.
        face: (H, W) int8 index into ``faces``; -1 where invalid.
        valid: (H, W) bool, True where the lens images a ray.
        rays: (H, W, 3) float64 unit ray of each pixel (NaN where invalid).
    """

    camera: Camera
    near: float
    far: float
    clip_space: ClipSpace
    oversample: float
    render_intrinsics: Intrinsics
    projection: np.ndarray = field(repr=False)
    faces: tuple[RenderFace, ...]
    map_x: np.ndarray = field(repr=False)
    map_y: np.ndarray = field(repr=False)
    face: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)
    rays: np.ndarray = field(repr=False)
    _map: np.ndarray = field(repr=False)  # (H, W, 2) float64 atlas coordinates

    @property
    def is_cubemap(self) -> bool:
        """True when the render is a set of cube faces rather than one pinhole."""
        return self.faces[0].name != "pinhole"

    @property
    def render_size(self) -> tuple[int, int]:
        """(width, height) of each face's render."""
        return int(self.render_intrinsics.width), int(self.render_intrinsics.height)

    def face_projection(self, index: int) -> np.ndarray:
        """``projection @ faces[index].view``: the clip-from-camera-eye matrix of one face."""
        index = check_integer(index, "index", 0, len(self.faces) - 1)
        return np.asarray(self.projection @ self.faces[index].view)

    def atlas(self, images: np.ndarray | Sequence[np.ndarray], *, name: str = "image") -> np.ndarray:
        """The face images stacked top to bottom (one image passes through), checked for size
        and for holding numbers (numpy or torch; booleans too, as a mask)."""
        width, height = self.render_size
        stack = [_host(images, name)] if not isinstance(images, list | tuple) else [_host(i, name) for i in images]
        if len(stack) == 1 and stack[0].shape[:2] == (height * len(self.faces), width):
            return stack[0]
        if len(stack) != len(self.faces) or any(i.shape[:2] != (height, width) for i in stack):
            got = [tuple(i.shape) for i in stack]
            raise CamcalError(
                f"the render must be {len(self.faces)} image(s) of {height} x {width} pixels (one per "
                f"face, or their atlas of {height * len(self.faces)} rows); got shapes {got}"
            )
        return np.concatenate(stack, axis=0) if len(stack) > 1 else stack[0]

    def warp(
        self,
        image: np.ndarray | Sequence[np.ndarray],
        interpolation: str = "linear",
        *,
        depth: np.ndarray | Sequence[np.ndarray] | None = None,
        fill: float = math.nan,
    ) -> np.ndarray:
        """The distorted image (H, W, ...) of a render (one image, or one per face).

        ``"linear"``: bilinear in float64 at the exact float64 map position, so attribute
        images keep their precision (``cv2.remap`` also is exact for float32 images on
        OpenCV ≥ 4.11; older releases and 8-bit images round the weights to 1/32 px, about
        0.02 px). Where a neighbour is not finite, or lies on an edge of ``depth`` (the
        render's metric depth, z or distance, same layout; second differences beyond
        :data:`DEPTH_EDGE`, see :meth:`_edges`), the pixel takes its nearest neighbour, so
        depth, ids and normals are never blended across an edge. ``"nearest"``: the
        nearest render pixel. Invalid pixels get ``fill`` (0 for integer images with
        ``"nearest"``); ``"linear"`` returns float64 (float32 for float32 images). The
        example of :func:`distorted_render` warps a render of each pixel's column into
        ``map_x``.
        """
        interpolation = check_choice(interpolation, "interpolation", ("linear", "nearest"))
        if not (isinstance(fill, float | np.floating) and math.isnan(fill)):  # NaN: a fill like any other
            fill = check_scalar(fill, "fill", "be a number (NaN included)", lambda v: True)
        atlas = self.atlas(image)
        edges = None if depth is None else _numbers(self.atlas(depth, name="depth"), "depth")
        if edges is not None and edges.shape != atlas.shape[:2]:
            raise CamcalError(f"depth must be one value per render pixel, shape {atlas.shape[:2]}; got {edges.shape}")
        rows, columns = self._map[..., 1][self.valid], self._map[..., 0][self.valid]
        height, width = atlas.shape[:2]
        flat = atlas.reshape(height * width, *atlas.shape[2:])
        nearest = flat[np.rint(rows).astype(np.intp) * width + np.rint(columns).astype(np.intp)]
        integer = not np.issubdtype(atlas.dtype, np.floating)
        if interpolation == "nearest":
            values = nearest
            out_dtype = atlas.dtype
        else:
            out_dtype = np.dtype(np.float32 if atlas.dtype == np.float32 else np.float64)
            # the map keeps MARGIN_PX from every edge, so the four neighbours exist
            r0 = np.clip(np.floor(rows).astype(np.intp), 0, height - 2)
            c0 = np.clip(np.floor(columns).astype(np.intp), 0, width - 2)
            wr, wc = rows - r0, columns - c0
            extra = (1,) * (atlas.ndim - 2)
            wr, wc = wr.reshape(-1, *extra), wc.reshape(-1, *extra)
            i00 = r0 * width + c0
            a = flat.astype(np.float64, copy=False)
            top = a[i00] + wc * (a[i00 + 1] - a[i00])
            bottom = a[i00 + width] + wc * (a[i00 + width + 1] - a[i00 + width])
            values = top + wr * (bottom - top)
            broken = ~np.isfinite(values).reshape(len(values), -1).all(axis=1)
            if edges is not None:
                edge = self._edges(edges).ravel()
                broken |= edge[i00] | edge[i00 + 1] | edge[i00 + width] | edge[i00 + width + 1]
            values[broken] = nearest[broken]
        if out_dtype == np.float32 and math.isfinite(fill) and abs(fill) > float(np.finfo(np.float32).max):
            raise CamcalError(f"fill must fit the float32 image it fills; got fill = {fill!r}")
        out = np.full(
            (*self.valid.shape, *atlas.shape[2:]),
            0 if integer and interpolation == "nearest" else fill,
            dtype=out_dtype,
        )
        out[self.valid] = values
        return out

    def _edges(self, depth: np.ndarray) -> np.ndarray:
        """(rows, columns) bool: render pixels on a depth edge. A pixel is on an edge when the
        second difference of ``depth`` across it, along a row or a column, exceeds
        :data:`DEPTH_EDGE` of its value (zero for a plane in 1/z, tiny for any smooth
        surface, the jump itself at an edge), or when it or a neighbour is not finite."""
        d = np.where(np.isfinite(depth), depth, np.nan)
        edge = np.zeros(d.shape, bool)
        with np.errstate(invalid="ignore"):
            scale = DEPTH_EDGE * np.abs(d[1:-1, 1:-1])
            across_row = np.abs(d[1:-1, :-2] - 2 * d[1:-1, 1:-1] + d[1:-1, 2:])
            across_column = np.abs(d[:-2, 1:-1] - 2 * d[1:-1, 1:-1] + d[2:, 1:-1])
            edge[1:-1, 1:-1] = ~((across_row <= scale) & (across_column <= scale))
        height = int(self.render_intrinsics.height)
        for face in range(len(self.faces)):  # a face's first and last rows are margin, never sampled
            edge[face * height] = edge[face * height + height - 1] = True
        edge[:, 0] = edge[:, -1] = True
        return edge

    def metric_depth(self, depth_buffer: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
        """(H, W) OpenCV depth z of the surface on each distorted pixel's ray, from the render's
        depth buffer(s) (window depth of ``clip_space``, as read back); NaN where invalid.

        The window depth w is affine in 1/z across a planar triangle, so its bilinear
        interpolation at the exact map position is exact for planes (it falls back to the
        nearest pixel at depth edges, as :meth:`warp`); z_face = 1/(a + b w) (camcal's
        :func:`~camcal.distance_from_depth_buffer`), and along the ray r, z = z_face · r_z / (R r)_z.
        """
        atlas = _numbers(self.atlas(depth_buffer, name="depth_buffer"), "depth_buffer")
        face_z = np.asarray(
            distance_from_depth_buffer(atlas, self.near, self.far, api=self.clip_space), dtype=np.float64
        )
        w = self.warp(atlas, depth=face_z)
        z_face = np.asarray(
            distance_from_depth_buffer(np.where(self.valid, w, 0.5), self.near, self.far, api=self.clip_space),
            dtype=np.float64,
        )
        rotations = np.stack([f.rotation for f in self.faces])[np.maximum(self.face, 0)]
        q_z = np.einsum("...j,...j->...", rotations[..., 2, :], np.nan_to_num(self.rays))
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.valid, z_face * self.rays[..., 2] / q_z, np.nan)


def _sigma_min(jacobian: np.ndarray) -> np.ndarray:
    """Smallest singular value of (..., 2, 2) matrices (closed form)."""
    a, b, c, d = jacobian[..., 0, 0], jacobian[..., 0, 1], jacobian[..., 1, 0], jacobian[..., 1, 1]
    frobenius = a * a + b * b + c * c + d * d
    det = a * d - b * c
    root = np.sqrt(np.maximum(frobenius * frobenius - 4 * det * det, 0.0))
    return np.sqrt(np.maximum((frobenius - root) / 2, 0.0))


def _plane_jacobian(rays: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """(H, W, 2, 2) ∂(q_x/q_z, q_y/q_z)/∂(u, v) of q = R r across the pixel grid (central
    differences; NaN where a neighbour is invalid)."""
    q = rays @ rotation.T if rotation.ndim == 2 else np.einsum("...ij,...j->...i", rotation, rays)
    dq = []
    for axis in (1, 0):  # d/du (columns), d/dv (rows)
        forward = np.full_like(rays, np.nan)
        backward = np.full_like(rays, np.nan)
        sl = [slice(None)] * 3
        sl_a, sl_b = list(sl), list(sl)
        sl_a[axis], sl_b[axis] = slice(1, -1), slice(2, None)
        sl_c = list(sl)
        sl_c[axis] = slice(None, -2)
        forward[tuple(sl_a)] = rays[tuple(sl_b)]
        backward[tuple(sl_a)] = rays[tuple(sl_c)]
        dr = (forward - backward) / 2
        dq.append(dr @ rotation.T if rotation.ndim == 2 else np.einsum("...ij,...j->...i", rotation, dr))
    z = q[..., 2]
    jac = np.empty((*rays.shape[:2], 2, 2))
    for column, d in enumerate(dq):
        jac[..., 0, column] = (d[..., 0] * z - q[..., 0] * d[..., 2]) / (z * z)
        jac[..., 1, column] = (d[..., 1] * z - q[..., 1] * d[..., 2]) / (z * z)
    return jac


def _border_pixels(width: int, height: int) -> np.ndarray:
    """Points along the image's outer edge (pixel-centre offsets ±0.5), 4 per pixel of border."""
    u = np.linspace(-0.5, width - 0.5, 4 * width + 1)
    v = np.linspace(-0.5, height - 0.5, 4 * height + 1)
    return np.concatenate(
        [
            np.stack([u, np.full_like(u, -0.5)], -1),
            np.stack([u, np.full_like(u, height - 0.5)], -1),
            np.stack([np.full_like(v, -0.5), v], -1),
            np.stack([np.full_like(v, width - 0.5), v], -1),
        ]
    )


def _checked_size(value: float, what: str) -> int:
    if not value <= MAX_RENDER_SIZE:
        raise CamcalError(
            f"the {what} would be {value:.0f} pixels wide, more than {MAX_RENDER_SIZE}; lower oversample "
            "(or render a cubemap, cubemap=True)"
        )
    return int(value)


def _pinhole_plan(
    lens: Lens, rays: np.ndarray, valid: np.ndarray, edge_rays: np.ndarray, oversample: float
) -> tuple[Intrinsics, float] | None:
    """The single pinhole render's intrinsics and pixel count, or None when it cannot exist."""
    every = np.concatenate([rays[valid], edge_rays])
    if not np.all(every[:, 2] > math.cos(math.radians(CUBEMAP_ANGLE_DEG))):
        return None
    sigma = _sigma_min(np.diag([lens.fx, lens.fy]) @ _plane_jacobian(rays, np.eye(3)))
    sigma = sigma[valid & np.isfinite(sigma)]
    scale = oversample / float(sigma.min())
    fx, fy = scale * lens.fx, scale * lens.fy
    x, y = every[:, 0] / every[:, 2], every[:, 1] / every[:, 2]
    width = math.ceil((x.max() - x.min()) * fx + 2 * MARGIN_PX + 1)
    height = math.ceil((y.max() - y.min()) * fy + 2 * MARGIN_PX + 1)
    if max(width, height) > 4 * MAX_RENDER_SIZE:
        return None
    K = Intrinsics(fx, fy, MARGIN_PX - x.min() * fx, MARGIN_PX - y.min() * fy, width, height)
    return K, float(width) * height


def _cube_plan(
    rays: np.ndarray, valid: np.ndarray, edge_rays: np.ndarray, oversample: float
) -> tuple[Intrinsics, list[str], np.ndarray, float]:
    names = list(CUBE_FACES)
    rotations = np.stack([CUBE_FACES[n] for n in names])
    face = np.argmax(np.nan_to_num(rays, nan=-2.0) @ rotations[:, 2, :].T, axis=-1)
    edge_faces = np.argmax(edge_rays @ rotations[:, 2, :].T, axis=-1)
    used = sorted(set(face[valid].tolist()) | set(edge_faces.tolist()), key=lambda i: i)
    sigma = _sigma_min(_plane_jacobian(rays, rotations[face]))
    sigma = sigma[valid & np.isfinite(sigma)]
    focal = oversample / float(sigma.min())
    size = math.ceil(2 * (focal + MARGIN_PX) + 1)
    focal = (size - 1) / 2 - MARGIN_PX
    K = Intrinsics(focal, focal, (size - 1) / 2, (size - 1) / 2, size, size)
    remap = np.full(len(names), -1)
    remap[used] = np.arange(len(used))
    return K, [names[i] for i in used], remap[face], float(size) * size * len(used)


def distorted_render(
    camera: Camera,
    near: float,
    far: float,
    *,
    api: str | ClipSpace = "opengl",
    oversample: float = 1.0,
    cubemap: bool | None = None,
) -> DistortedRender:
    """The pinhole render (or cubemap) and the exact warp that give ``camera``'s distorted image.

    Module docstring for the method. Render the scene with ``result.projection`` at
    ``result.render_size`` (with ``face_projection(k)`` per cube face), then
    ``result.warp(render)`` or ``cv2.remap(render, result.map_x, result.map_y, ...)`` is the
    image the real lens sees; ``result.metric_depth(depth_buffer)`` its depth along each ray.

    Args:
        camera: a camera with one of the :data:`camcal.lens.LENS_MODELS` (or none).
        near, far: the render's clip planes, 0 < near < far <= inf.
        api: the API preset or :class:`~camcal.ClipSpace` of ``projection``.
        oversample: ≥ 1 render pixels per distorted pixel step, in every direction, at
            every pixel; the render's pixel count grows as its square.
        cubemap: force the cubemap (True) or a single pinhole (False); None chooses.

    >>> from camcal import Intrinsics
    >>> from camcal.formats import Distortion
    >>> camera = Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), Distortion("plumb_bob", (-0.3, 0.1, 0, 0, 0)))
    >>> r = distorted_render(camera, 0.1, 100.0)
    >>> r.is_cubemap, r.render_size, bool(r.valid.all())
    (False, (806, 606), True)
    >>> w, h = r.render_size
    >>> columns = np.tile(np.arange(w, dtype=np.float64), (h, 1))   # each render pixel holds its column
    >>> bool(np.allclose(r.warp(columns)[r.valid], r.map_x[r.valid], atol=1e-4))
    True
    """
    lens = lens_from_camera(camera)
    near, far = check_planes(near, far)
    cubemap = None if cubemap is None else check_flag(cubemap, "cubemap")
    oversample = check_scalar(oversample, "oversample", "be in (0, 16]", lambda v: 0 < v <= 16)
    space = clip_space(api)
    projection_from_intrinsics(camera.intrinsics, near, far, pixel_convention="opencv", api=space)  # K checked first
    rows, columns = np.mgrid[0 : lens.height, 0 : lens.width].astype(np.float64)
    rays, valid = rays_from_pixels(lens, np.stack([columns, rows], axis=-1))
    if not valid.any():
        raise CamcalError("the lens images no ray onto any pixel of the image")
    edge_rays, edge_valid = rays_from_pixels(lens, _border_pixels(lens.width, lens.height))
    edge_rays = edge_rays[edge_valid]
    plan = None if cubemap is True else _pinhole_plan(lens, rays, valid, edge_rays, oversample)
    cube = None
    wide = float(np.nanmax(np.arccos(np.clip(np.r_[rays[valid][:, 2], edge_rays[:, 2]], -1, 1))))
    if cubemap is True or (cubemap is None and wide > math.radians(CUBE_WORTH_DEG)):
        cube = _cube_plan(rays, valid, edge_rays, oversample)
        if plan is not None and cubemap is None and plan[1] <= cube[3]:
            cube = None
    if cube is None:
        if plan is None:
            raise CamcalError(
                f"a single pinhole render cannot hold this lens's field of view (rays more than "
                f"{CUBEMAP_ANGLE_DEG:g} degrees off the axis); use cubemap=True"
            )
        K = plan[0]
        _checked_size(max(int(K.width), int(K.height)), "pinhole render")
        names, face, rotations = ["pinhole"], np.where(valid, 0, -1), np.eye(3)[None]
    else:
        K, names, face, _ = cube
        _checked_size(int(K.width), "cube face")
        face = np.where(valid, face, -1)
        rotations = np.stack([CUBE_FACES[n] for n in names])
    height = int(K.height)
    E = np.diag([*eye_from_opencv(api=space), 1.0])
    faces = []
    for index, (name, R) in enumerate(zip(names, rotations, strict=True)):
        view = np.eye(4)
        view[:3, :3] = R
        faces.append(RenderFace(name, R, E @ view @ E, index * height))
    q = np.einsum("...ij,...j->...i", rotations[np.maximum(face, 0)], np.nan_to_num(rays))
    fx, fy, cx, cy = (float(getattr(K, n)) for n in ("fx", "fy", "cx", "cy"))
    with np.errstate(invalid="ignore", divide="ignore"):
        first_row = np.maximum(face, 0).astype(np.int64) * height
        mapped = np.stack([fx * q[..., 0] / q[..., 2] + cx, fy * q[..., 1] / q[..., 2] + cy + first_row], axis=-1)
    from .undistort import INVALID_MAP_VALUE

    mapped[~valid] = INVALID_MAP_VALUE
    projection = np.asarray(
        projection_from_intrinsics(K, near, far, pixel_convention="opencv", api=space), dtype=np.float64
    )
    return DistortedRender(
        camera=camera,
        near=near,
        far=far,
        clip_space=space,
        oversample=oversample,
        render_intrinsics=K,
        projection=projection,
        faces=tuple(faces),
        map_x=mapped[..., 0].astype(np.float32),
        map_y=mapped[..., 1].astype(np.float32),
        face=face.astype(np.int8),
        valid=valid,
        rays=rays,
        _map=mapped,
    )
