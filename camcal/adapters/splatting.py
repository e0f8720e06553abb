"""Gaussian splatting renderers: graphdeco-inria/gaussian-splatting and gsplat.

graphdeco (``scene/cameras.py``, ``utils/graphics_utils.py``) works in COLMAP's camera axes
(x right, y down, z forwards) with row vectors: ``world_view_transform`` is
``getWorld2View2(R, T).T`` (the world → camera matrix [R_w2c | t], transposed),
``projection_matrix`` is ``getProjectionMatrix(znear, zfar, FoVx, FoVy).T`` and
``full_proj_transform = world_view_transform @ projection_matrix`` (= (P · V)ᵀ). Its clip
space: clip w = z, NDC z = f/(f - n) - f n / ((f - n) z) in [0, 1] (near → 0), NDC y down,
and diff-gaussian-rasterization maps NDC to pixels with ``ndc2Pix(v, S) = ((v + 1) S - 1) / 2``
(``cuda_rasterizer/auxiliary.h``): the pixel-centre (OpenCV) convention. That is camcal's
``"vulkan"`` preset applied to OpenGL eye coordinates, so P = P_vulkan · diag(1, -1, -1, 1).
``getProjectionMatrix`` ignores cx, cy (issue #144: its P[0, 2] = P[1, 2] = 0 puts the
principal point at the centre); :func:`graphdeco` keeps them:
P[0, 2] = (2 cx + 1)/W - 1, P[1, 2] = (2 cy + 1)/H - 1. For code that cannot take a
principal point, :func:`centring_crop` gives the crop (or pad) that centres it.

gsplat (``gsplat/cuda/_torch_impl.py``) takes ``viewmats`` (world → camera, OpenCV axes) and
``Ks`` and projects means with ``K @ (x / z)`` (``_persp_proj``), then evaluates every pixel at
its index + 0.5 (``_rasterize_to_pixels``: ``pixel_coords = ... + 0.5``): the **corner**
convention. So gsplat's K is OpenCV's with cx + 0.5, cy + 0.5 (COLMAP's K unchanged).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import check_choice, check_instance, check_planes
from ..conventions import clip_space
from ..errors import CamcalError
from ..formats import Camera
from ..intrinsics import Intrinsics
from ..projection import projection_from_intrinsics
from ..regions import crop_intrinsics
from ._camera import single_camera, world_to_camera

__all__ = ["CentringCrop", "GraphdecoCamera", "GsplatCamera", "centring_crop", "graphdeco", "gsplat"]

_EYE_FROM_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True, eq=False)
class GraphdecoCamera:
    """graphdeco's camera fields, in its layouts (numpy float64; ``torch.tensor(...)`` them).

    Attributes:
        FoVx, FoVy: full fields of view in radians, ``focal2fov(f, size) = 2 atan(size / (2 f))``.
        world_view_transform: (4, 4) world → camera [R | t] transposed (row vectors).
        projection_matrix: (4, 4) graphdeco's projection **with the principal point**, transposed.
        full_proj_transform: (4, 4) ``world_view_transform @ projection_matrix``.
        camera_center: (3,) the camera centre in world coordinates.
        centred_projection_matrix: (4, 4) what graphdeco's own ``getProjectionMatrix`` builds
            (principal point at the centre), transposed: right only after :func:`centring_crop`.
    """

    FoVx: float
    FoVy: float
    width: int
    height: int
    znear: float
    zfar: float
    world_view_transform: np.ndarray
    projection_matrix: np.ndarray
    full_proj_transform: np.ndarray
    camera_center: np.ndarray
    centred_projection_matrix: np.ndarray


def graphdeco(
    camera: Intrinsics | Camera, near: float, far: float, *, rotation: Any = None, translation: Any = None
) -> GraphdecoCamera:
    """graphdeco gaussian-splatting camera matrices that keep the principal point.

    ``projection_matrix`` (before the transpose) is
    ``[[2fx/W, 2s/W, (2cx+1)/W - 1, 0], [0, 2fy/H, (2cy+1)/H - 1, 0], [0, 0, f/(f-n), -fn/(f-n)], [0, 0, 1, 0]]``
    acting on COLMAP camera coordinates; for a centred camera it equals ``getProjectionMatrix``.
    Without a pose the world is the camera frame.

    >>> from camcal import Intrinsics
    >>> cam = graphdeco(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.01, 100.0)
    >>> round(math.degrees(cam.FoVx), 6), cam.projection_matrix[2, 0].item(), cam.projection_matrix[2, 3].item()
    (65.238486, 0.0, 1.0)
    """
    K, R, t = single_camera(camera, rotation, translation, "graphdeco's rasterizer")
    near, far = check_planes(near, far)
    width, height = int(K.width), int(K.height)
    P_vulkan = np.asarray(
        projection_from_intrinsics(K, near, far, pixel_convention="opencv", api=clip_space("vulkan")), dtype=np.float64
    )
    projection = (P_vulkan @ _EYE_FROM_OPENCV).T  # graphdeco's row-vector layouts: transposed
    world_view = world_to_camera(R, t).T
    fovx = 2 * math.atan(width / (2 * float(K.fx)))
    fovy = 2 * math.atan(height / (2 * float(K.fy)))
    centred = np.zeros((4, 4))
    centred[0, 0], centred[1, 1] = 1 / math.tan(fovx / 2), 1 / math.tan(fovy / 2)
    centred[3, 2], centred[2, 2], centred[2, 3] = 1.0, far / (far - near), -far * near / (far - near)
    return GraphdecoCamera(
        FoVx=fovx,
        FoVy=fovy,
        width=width,
        height=height,
        znear=near,
        zfar=far,
        world_view_transform=world_view,
        projection_matrix=projection,
        full_proj_transform=world_view @ projection,
        camera_center=np.linalg.inv(world_view)[3, :3],
        centred_projection_matrix=centred.T,
    )


@dataclass(frozen=True, eq=False)
class GsplatCamera:
    """gsplat's ``rasterization`` camera arguments (numpy float64; add the batch dimension).

    Attributes:
        viewmats: (4, 4) world → camera, OpenCV axes.
        Ks: (3, 3) gsplat's K: the corner convention, cx + 0.5 and cy + 0.5 of OpenCV's.
    """

    viewmats: np.ndarray
    Ks: np.ndarray
    width: int
    height: int
    near_plane: float
    far_plane: float


def gsplat(
    camera: Intrinsics | Camera, near: float = 0.01, far: float = 1e10, *, rotation: Any = None, translation: Any = None
) -> GsplatCamera:
    """The ``viewmats``, ``Ks``, ``width``, ``height``, ``near_plane``, ``far_plane`` of
    ``gsplat.rasterization`` for an OpenCV camera (gsplat's defaults for the planes).

    >>> from camcal import Intrinsics
    >>> gsplat(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)).Ks[:2, 2].tolist()
    [320.0, 240.0]
    """
    K, R, t = single_camera(camera, rotation, translation, "gsplat's rasterizer")
    near, far = check_planes(near, far)
    Ks = np.asarray(K.matrix(), dtype=np.float64).copy()
    Ks[0, 2] += 0.5
    Ks[1, 2] += 0.5
    return GsplatCamera(world_to_camera(R, t), Ks, int(K.width), int(K.height), near, far)


@dataclass(frozen=True)
class CentringCrop:
    """A crop (or pad) of the image that puts the principal point at its centre.

    The new image's top-left pixel is pixel (``left``, ``top``) of the old one (negative:
    padding); it has ``width`` x ``height`` pixels and camera ``intrinsics`` with
    cx = (width - 1) / 2, cy = (height - 1) / 2. In numpy, for a crop:
    ``image[top:top + height, left:left + width]``.
    """

    left: int
    top: int
    width: int
    height: int
    intrinsics: Intrinsics


def _centred_span(c: float, size: int, mode: str, axis: str) -> tuple[int, int]:
    start, end = c + 0.5, size - 0.5 - c  # distances from the principal point to the image edges
    if not float(2 * c).is_integer():
        raise CamcalError(
            f"c{axis} = {c!r} is not on the half-pixel grid, so no whole-pixel crop centres it "
            f"(a {c * 2 % 1 / 2:.6g}-pixel resampling would be needed); use the matrices of "
            "camcal.adapters.graphdeco, which keep the principal point"
        )
    half = min(start, end) if mode == "crop" else max(start, end)
    if half <= 0:
        raise CamcalError(f"c{axis} = {c!r} lies outside the image; no crop centres it (use mode='pad')")
    return round(c + 0.5 - half), round(2 * half)


def centring_crop(camera: Intrinsics | Camera, mode: str = "crop") -> CentringCrop:
    """The crop (``mode="crop"``, losing the fewest pixels) or pad (``"pad"``, losing none)
    that centres the principal point, for renderers that assume it (graphdeco's
    ``getProjectionMatrix``, LLFF, 3DGS cameras.json).

    Exact in whole pixels when 2 cx and 2 cy are whole numbers (else :class:`CamcalError`).

    >>> from camcal import Intrinsics
    >>> c = centring_crop(Intrinsics(500.0, 500.0, 300.0, 239.5, 640, 480))
    >>> (c.left, c.top, c.width, c.height), c.intrinsics.cx
    ((0, 0, 601, 480), 300.0)
    """
    check_instance(camera, (Intrinsics, Camera), "camera")
    K = camera.intrinsics if isinstance(camera, Camera) else camera
    mode = check_choice(mode, "mode", ("crop", "pad"))
    if K.skew != 0:
        raise CamcalError(f"a skewed camera (skew = {float(K.skew)!r}) has no centred crop")
    left, width = _centred_span(float(K.cx), int(K.width), mode, "x")
    top, height = _centred_span(float(K.cy), int(K.height), mode, "y")
    return CentringCrop(left, top, width, height, crop_intrinsics(K, left, top, width, height))
