"""Undistorted cameras and the remap tables that undistort their images (docs/distortion.md).

Pixels in the OpenCV convention ((0, 0) is the centre of the top-left pixel).

:func:`undistort_camera` chooses the pinhole camera of the undistorted images as OpenCV
does (``cv2.getOptimalNewCameraMatrix``; ``cv2.fisheye.estimateNewCameraMatrixForUndistortRectify``
for the equidistant model), so its result is the one users of those functions already have.
:func:`undistort_maps` builds the ``cv2.remap`` tables for it from camcal's exact lens model
(:mod:`camcal.lens`); they equal ``cv2.initUndistortRectifyMap`` to float32 rounding.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._checks import check_image_size, check_instance, check_scalar
from .errors import CamcalError
from .formats._record import Camera
from .intrinsics import Intrinsics
from .lens import lens_from_camera, pixels_from_points

__all__ = ["INVALID_MAP_VALUE", "undistort_camera", "undistort_maps"]

INVALID_MAP_VALUE = -1.0e4
"""What a remap table holds where the lens puts no ray: far outside any image, so
``cv2.remap(..., borderMode=cv2.BORDER_CONSTANT)`` fills the pixel with ``borderValue``."""


def _size(size: Any, camera: Camera) -> tuple[int, int]:
    if size is None:
        return int(camera.intrinsics.width), int(camera.intrinsics.height)
    return check_image_size(size, "size")


def undistort_camera(camera: Camera, *, alpha: float = 0.0, size: tuple[int, int] | None = None) -> Camera:
    """The pinhole camera (``distortion=None``) of ``camera``'s undistorted images.

    Follows ``cv2.getOptimalNewCameraMatrix(K, D, (W, H), alpha, size)``: with ``alpha=0``
    every pixel of the undistorted image sees the scene (no black border), with ``alpha=1``
    every source pixel is kept (black borders appear). For the equidistant model
    ``cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(K, D, (W, H), I, balance=alpha,
    new_size=size)``. ``size`` is the undistorted image's (width, height), default the
    camera's. Pose and name are kept. A camera without distortion comes back as a pinhole
    of the same intrinsics (scaled to ``size``).

    >>> from camcal import Intrinsics
    >>> from camcal.formats import Distortion
    >>> camera = Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), Distortion("plumb_bob", (-0.3, 0.1, 0, 0, 0)))
    >>> new = undistort_camera(camera)
    >>> new.distortion is None, new.intrinsics.width, float(new.intrinsics.fx) < 500.0
    (True, 640, True)
    """
    import cv2

    lens = lens_from_camera(camera)
    alpha = check_scalar(alpha, "alpha", "be a number in [0, 1]", lambda a: 0 <= a <= 1)
    width, height = _size(size, camera)
    K = np.asarray(camera.intrinsics.matrix())
    if not camera.is_distorted and lens.model != "equidistant":
        sx, sy = width / lens.width, height / lens.height
        new = Intrinsics(
            lens.fx * sx,
            lens.fy * sy,
            (lens.cx + 0.5) * sx - 0.5,
            (lens.cy + 0.5) * sy - 0.5,
            width,
            height,
            lens.skew * sx,
        )
    else:
        D = np.array(camera.distortion.coefficients, dtype=np.float64)  # type: ignore[union-attr]
        if lens.model == "equidistant":
            matrix = cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(
                K, D, (lens.width, lens.height), np.eye(3), balance=float(alpha), new_size=(width, height)
            )
        else:
            matrix, _ = cv2.getOptimalNewCameraMatrix(K, D, (lens.width, lens.height), float(alpha), (width, height))
        matrix = np.asarray(matrix, dtype=np.float64)
        if not (np.all(np.isfinite(matrix)) and matrix[0, 0] > 0 and matrix[1, 1] > 0):
            raise CamcalError(
                f"OpenCV found no undistorted camera for this {lens.model} lens (new camera matrix "
                f"{matrix.tolist()}): the distortion folds inside the image; use camcal.distorted_render "
                "(camcal distort-map), which marks the pixels the lens cannot invert"
            )
        new = Intrinsics.from_matrix(matrix, width, height)
    return Camera(new, None, camera.rotation, camera.translation, camera.name, camera.source_format)


def undistort_maps(camera: Camera, new_camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """``(map_x, map_y)``: float32 (H', W') tables for ``cv2.remap(distorted, map_x, map_y, ...)``
    that turn ``camera``'s images into ``new_camera``'s (a pinhole, e.g. from :func:`undistort_camera`).

    For each pixel (u', v') of the new image, the ray K'⁻¹ [u', v', 1] goes through
    ``camera``'s lens (:func:`camcal.lens.pixels_from_points`): map_x = u, map_y = v, the
    pixel of the distorted image it samples. This is ``cv2.initUndistortRectifyMap`` with
    R = I (``cv2.fisheye.initUndistortRectifyMap`` for the equidistant model) to float32
    rounding. Where the ray lies outside the lens's monotone domain (the lens does not see
    it) both maps hold :data:`INVALID_MAP_VALUE`.

    >>> from camcal import Intrinsics
    >>> from camcal.formats import Distortion
    >>> camera = Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), Distortion("plumb_bob", (-0.3, 0.1, 0, 0, 0)))
    >>> map_x, map_y = undistort_maps(camera, undistort_camera(camera))
    >>> map_x.shape, map_x.dtype
    ((480, 640), dtype('float32'))
    """
    lens = lens_from_camera(camera)
    check_instance(new_camera, Camera, "new_camera")
    if new_camera.is_distorted or (new_camera.distortion is not None and new_camera.distortion.model == "equidistant"):
        raise CamcalError("new_camera must be a pinhole (no distortion): it describes the undistorted images")
    K = new_camera.intrinsics
    fx, fy, cx, cy, skew = (float(np.asarray(getattr(K, n))) for n in ("fx", "fy", "cx", "cy", "skew"))
    rows, columns = np.mgrid[0 : int(K.height), 0 : int(K.width)].astype(np.float64)
    y = (rows - cy) / fy
    x = (columns - cx - skew * y) / fx
    rays = np.stack([x, y, np.ones_like(x)], axis=-1)
    pixels = pixels_from_points(lens, rays)
    if lens.model != "pinhole":
        radius = np.arccos(1 / np.sqrt(x * x + y * y + 1)) if lens.is_fisheye else np.hypot(x, y)
        pixels[radius >= lens.limit] = INVALID_MAP_VALUE
    pixels[~np.isfinite(pixels).all(axis=-1)] = INVALID_MAP_VALUE
    return pixels[..., 0].astype(np.float32), pixels[..., 1].astype(np.float32)
