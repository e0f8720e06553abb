"""The reference projection camcal's own checks measure against.

:func:`camcal.verify` and the real-rasterizer checks of :mod:`camcal.render` compare
camcal's 4x4 matrix with the same three things, written once here:

- one camera as plain float64 numbers (:func:`scalar_camera`; torch tensors are detached,
  so a camera that requires grad can be checked);
- OpenCV's projection, ``cv2.projectPoints``, of OpenCV camera-frame points
  (:func:`opencv_pixels`). It reads only f_x, f_y, c_x, c_y from K and ignores the skew
  K[0, 1], so the skew is folded into the points: x' = x + s y / f_x gives
  u = f_x x'/z + c_x = f_x x/z + s y/z + c_x;
- the matrix path (:func:`matrix_projection`): the eye-frame point
  ``eye_from_opencv(api) * [x, y, z]``, clip = P @ [eye, 1], NDC = clip / w and the
  viewport transform :func:`camcal.pixel_from_ndc` (docs/conventions.md, "The mapping").

Only numpy is imported here; cv2 loads when :func:`opencv_pixels` first runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ._checks import check_intrinsics, check_whole, host
from .conventions import ClipSpace, clip_space
from .errors import CamcalError
from .intrinsics import Intrinsics, pixel_centre_offset
from .poses import eye_from_opencv
from .viewport import pixel_from_ndc

__all__ = [
    "MatrixProjection",
    "ScalarCamera",
    "as_float64",
    "camera_points",
    "matrix_projection",
    "opencv_pixels",
    "scalar_camera",
]


# Points per cv2.projectPoints call: its Jacobian output (240 bytes a point) stays in cache,
# which is 3x faster on a 1920x1080 image than one call, and memory stays bounded.
_PROJECT_CHUNK = 16384


def as_float64(value: Any) -> np.ndarray:
    """``value`` as a float64 numpy array; a torch tensor is detached and moved to the CPU
    first (so one that requires grad converts instead of raising).

    >>> as_float64([1, 2]).dtype
    dtype('float64')
    """
    return np.asarray(host(value), dtype=np.float64)


@dataclass(frozen=True)
class ScalarCamera:
    """One camera's intrinsics as Python numbers, in ``pixel_convention``.

    ``offset`` is where the centre of the top-left pixel lies: 0 for ``"opencv"``, 1/2
    for ``"corner"`` (:func:`camcal.pixel_centre_offset`).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    skew: float
    width: int
    height: int
    pixel_convention: str = "opencv"

    @property
    def offset(self) -> float:
        return pixel_centre_offset(self.pixel_convention)

    def pixel_grid(self) -> tuple[np.ndarray, np.ndarray]:
        """(H, W) coordinates ``u, v`` of every pixel centre: u = j + offset, v = i + offset
        for row i, column j (row 0 the top of the image)."""
        rows, columns = np.mgrid[0 : self.height, 0 : self.width]
        return columns + self.offset, rows + self.offset


def scalar_camera(K: Intrinsics, *, pixel_convention: str = "opencv", purpose: str = "this check") -> ScalarCamera:
    """The one camera of ``K`` as float64 numbers; a batch is refused, naming ``purpose``.

    >>> scalar_camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)).width
    640
    """
    check_intrinsics(K)
    values: dict[str, float] = {}
    for name in ("fx", "fy", "cx", "cy", "skew", "width", "height"):
        array = as_float64(getattr(K, name))
        if array.size != 1:
            raise CamcalError(
                f"{purpose} takes one camera; got {name} with shape {tuple(array.shape)}: "
                "pass each camera of the batch on its own"
            )
        values[name] = float(array.reshape(()))
    for name in ("width", "height"):
        check_whole(np, values[name], name, positive=True)
    pixel_centre_offset(pixel_convention)  # validates the name
    return ScalarCamera(
        values["fx"],
        values["fy"],
        values["cx"],
        values["cy"],
        values["skew"],
        int(values["width"]),
        int(values["height"]),
        pixel_convention.lower(),
    )


def camera_points(cam: ScalarCamera, u: Any, v: Any, depth: Any) -> np.ndarray:
    """(..., 3) OpenCV camera-frame points at ``depth`` z on the rays through pixels (u, v):
    y = z (v - c_y)/f_y and x = z (u - c_x - s y/z)/f_x, the inverse of
    u = f_x x/z + s y/z + c_x, v = f_y y/z + c_y.

    >>> cam = scalar_camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480))
    >>> camera_points(cam, 319.5, 239.5, 2.0).tolist()
    [0.0, 0.0, 2.0]
    """
    u, v, depth = np.broadcast_arrays(as_float64(u), as_float64(v), as_float64(depth))
    y = (v - cam.cy) / cam.fy
    x = (u - cam.cx - cam.skew * y) / cam.fx
    return np.stack([x * depth, y * depth, depth], axis=-1)


def opencv_pixels(points: Any, cam: ScalarCamera) -> np.ndarray:
    """(N, 2) pixels (u, v), in the camera's pixel convention, of (N, 3) OpenCV-frame points
    by ``cv2.projectPoints`` with the skew folded into the points (module docstring).

    >>> cam = scalar_camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480, skew=2.0))
    >>> opencv_pixels([[0.1, 0.2, 1.0]], cam).tolist()
    [[369.9, 339.5]]
    """
    import cv2

    K = np.array([[cam.fx, 0.0, cam.cx], [0.0, cam.fy, cam.cy], [0.0, 0.0, 1.0]])
    original = as_float64(points).reshape(-1, 3)
    folded = original.copy()
    folded[:, 0] += cam.skew * original[:, 1] / cam.fx
    pixels = np.empty((len(folded), 2))
    zero = np.zeros(3)
    for start in range(0, len(folded), _PROJECT_CHUNK):  # cv2 also returns a (2N, 15) Jacobian
        chunk = folded[start : start + _PROJECT_CHUNK]
        pixels[start : start + len(chunk)] = cv2.projectPoints(chunk, zero, zero, K, None)[0].reshape(-1, 2)
    return pixels


@dataclass(frozen=True)
class MatrixProjection:
    """Where a 4x4 matrix puts N OpenCV-frame points.

    Attributes:
        pixels: (N, 2) pixel coordinates (u, v) after the perspective divide and the
            viewport transform, in the camera's pixel convention.
        ndc_depth: (N,) NDC z = clip z / clip w.
        inside: (N,) bool, the point lies in the clip volume: w > 0, |x|, |y| <= w and
            -w <= z <= w (NDC depth [-1, 1]) or 0 <= z <= w ([0, 1]).
    """

    pixels: np.ndarray
    ndc_depth: np.ndarray
    inside: np.ndarray


def matrix_projection(P: Any, points: Any, cam: ScalarCamera, api: str | ClipSpace = "opengl") -> MatrixProjection:
    """The matrix path of (N, 3) OpenCV-frame ``points`` through the (4, 4) matrix ``P`` of
    clip space ``api``, in float64 (module docstring).

    >>> import camcal
    >>> K = Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    >>> P = camcal.projection_from_intrinsics(K, 0.1, 10.0, api="vulkan")
    >>> hit = matrix_projection(P, [[0.0, 0.0, 1.0]], scalar_camera(K), api="vulkan")
    >>> hit.pixels.round(9).tolist(), bool(hit.inside[0])
    ([[319.5, 239.5]], True)
    """
    space = clip_space(api)
    opencv = as_float64(points).reshape(-1, 3)
    eye = opencv * np.asarray(eye_from_opencv(api=space))
    clip = np.c_[eye, np.ones(len(eye))] @ as_float64(P).T
    x, y, z, w = clip.T
    z_low = min(space.ndc_depth_near_far) * w  # -w for NDC depth [-1, 1], 0 for [0, 1]
    inside = (w > 0) & (np.abs(x) <= w) & (np.abs(y) <= w) & (z >= z_low) & (z <= w)
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = clip[:, :3] / w[:, None]
    pixels = np.full((len(ndc), 2), np.nan)  # NaN where the divide by w gave no point (w = 0)
    seen = np.isfinite(ndc[:, :2]).all(axis=1)
    u, v = pixel_from_ndc(
        ndc[seen, 0], ndc[seen, 1], cam.width, cam.height, pixel_convention=cam.pixel_convention, api=space
    )
    pixels[seen] = np.stack([as_float64(u), as_float64(v)], axis=-1)
    return MatrixProjection(pixels, ndc[:, 2], inside)
