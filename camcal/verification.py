"""Verification by reprojection: synthetic points through OpenCV, kornia and the 4x4 matrix.

Points are made from pixels: a seeded uniform spread of (u, v) over the whole image and of
eye distance over the whole depth range (log-uniform; up to 1e6 · near for an infinite far
plane), plus the eight frustum corners pulled inside by 1e-3 px and a relative depth of
min(1e-6, a quarter of the log depth range). Each point is unprojected through K (OpenCV
camera frame) and projected back three independent ways, each compared with the pixel it
came from (the references are :mod:`camcal.reference`):

- ``opencv``: ``cv2.projectPoints``, skew folded into the points
  (:func:`camcal.reference.opencv_pixels`);
- ``kornia``: ``kornia.geometry.camera.PinholeCamera.project`` (needs the torch extra);
- ``matrix``: clip = P @ [eye, 1] with the eye-frame point ``eye_from_opencv(api) * X``,
  NDC = clip / w, then the viewport transform (:func:`camcal.reference.matrix_projection`);
  its NDC depth is compared with :func:`camcal.depth.ndc_depth_from_distance`, and every
  point must lie inside the clip volume.

A camera of torch tensors is checked as given (the matrix and kornia paths run in its dtype
and on its device); the references read it detached, as float64 numbers.
"""

from __future__ import annotations

import importlib.util
import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ._checks import check_integer, check_planes, check_tolerance
from .conventions import ClipSpace, clip_space
from .depth import ndc_depth_from_distance
from .errors import CamcalError
from .intrinsics import Intrinsics
from .projection import projection_from_intrinsics
from .reference import ScalarCamera, as_float64, camera_points, matrix_projection, opencv_pixels, scalar_camera

__all__ = ["KORNIA_MIN_DEPTH", "MAX_POINTS", "MIN_DEPTH_SPAN", "Verification", "synthetic_points", "verify"]

INFINITE_FAR_SPAN = 1e6
"""For an infinite far plane, points reach out to this multiple of near."""

MAX_POINTS = 1_000_000
"""The most random points :func:`verify` and :func:`synthetic_points` take. Each costs about
0.6 KB of working memory: 0.6 GB and about 2 s at this bound (measured on 2 CPU cores)."""

MIN_DEPTH_SPAN = 1e-5
""":func:`verify` needs (far - near)/far of at least this: NDC depth in float64 is good to
about 1e-16 · far/(far - near), so nearer planes cannot meet an NDC depth tolerance of 1e-9."""


@dataclass(frozen=True)
class Verification:
    """What :func:`verify` measured. Errors are the largest over all points."""

    ok: bool
    points: int
    max_pixel_error: float
    pixel_errors: dict[str, float]
    max_ndc_depth_error: float
    inside_clip_volume: bool
    tolerance_px: float
    tolerance_ndc_depth: float
    skipped: dict[str, str] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict of every field."""
        return asdict(self)


def synthetic_points(
    K: Intrinsics, near: float, far: float, count: int = 1000, seed: int = 0, *, pixel_convention: str = "opencv"
) -> tuple[np.ndarray, np.ndarray]:
    """``(points (N, 3), pixels (N, 2))``: OpenCV-frame points inside the frustum (strictly,
    unless near and far are a few ulps apart) and the pixels (in ``pixel_convention``) that
    they image to; N = count + 8 corners.

    ``count`` is at most :data:`MAX_POINTS`; ``seed`` a non-negative integer.

    >>> points, pixels = synthetic_points(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.1, 10.0, count=4)
    >>> points.shape, pixels.shape, bool((points[:, 2] > 0.1).all() and (points[:, 2] < 10.0).all())
    ((12, 3), (12, 2), True)
    """
    cam = scalar_camera(K, pixel_convention=pixel_convention, purpose="verify")
    near, far = check_planes(near, far)
    count = check_integer(count, "count", 0, MAX_POINTS)
    rng = np.random.default_rng(check_integer(seed, "seed", 0, None))
    lo = cam.offset - 0.5
    w, h = cam.width, cam.height
    deepest = far if math.isfinite(far) else near * INFINITE_FAR_SPAN
    if not math.isfinite(deepest):
        raise CamcalError(
            f"near = {near!r} is too large for an infinite far plane: the points reach "
            f"{INFINITE_FAR_SPAN:g} x near, past float64's range"
        )
    log_near, log_far = math.log(near), math.log(deepest)
    inset = min(1e-6, (log_far - log_near) / 4)  # relative depth inset of the corners
    log_near, log_far = log_near + inset, log_far - inset
    corner_u = np.array([lo + 1e-3, lo + w - 1e-3])
    corner_v = np.array([lo + 1e-3, lo + h - 1e-3])
    corner_d = np.exp([log_near, log_far])
    cu, cv, cd = (a.reshape(-1) for a in np.meshgrid(corner_u, corner_v, corner_d, indexing="ij"))
    u = np.concatenate([rng.uniform(lo, lo + w, count), cu])
    v = np.concatenate([rng.uniform(lo, lo + h, count), cv])
    # exp(log(x)) may round past the planes themselves when they are a few ulps apart
    d = np.clip(np.concatenate([np.exp(rng.uniform(log_near, log_far, count)), cd]), near, deepest)
    return camera_points(cam, u, v, d), np.stack([u, v], axis=-1)


def _project_kornia(points: np.ndarray, K: Intrinsics) -> np.ndarray:
    import torch

    from .interop import to_kornia

    camera = to_kornia(K)
    like = camera.intrinsics
    projected = camera.project(torch.as_tensor(points, dtype=like.dtype, device=like.device)[None])
    return as_float64(projected[0])


KORNIA_MIN_DEPTH = 1e-6
"""The kornia path is skipped below this near plane: ``PinholeCamera.project`` leaves a point
with z <= 1e-8 undivided (``kornia.geometry.conversions.convert_points_from_homogeneous``,
``eps=1e-8``)."""


def _kornia_skipped(near: float) -> str | None:
    """Why the kornia path cannot run, or None."""
    if importlib.util.find_spec("kornia") is None or importlib.util.find_spec("torch") is None:
        return "kornia is not installed: pip install 'camcal[torch]'"
    if near < KORNIA_MIN_DEPTH:
        return f"kornia leaves points with z <= 1e-8 undivided; near = {near:g} is below {KORNIA_MIN_DEPTH:g}"
    return None


def verify(
    K: Intrinsics,
    near: float,
    far: float,
    *,
    points: int = 1000,
    seed: int = 0,
    pixel_convention: str = "opencv",
    api: str | ClipSpace = "opengl",
    tolerance_px: float = 1e-6,
    tolerance_ndc_depth: float = 1e-9,
) -> Verification:
    """Reproject synthetic points through OpenCV, kornia and the projection matrix of ``K``.

    ``ok`` holds when every available path lands within ``tolerance_px`` of the true pixel,
    the matrix path's NDC depth within ``tolerance_ndc_depth`` of the analytic value, and
    every point inside the clip volume. kornia is skipped (and named in ``skipped``) when the
    torch extra is not installed or near is below :data:`KORNIA_MIN_DEPTH`. In float64 the
    paths agree to ~1e-9 px up to 16384 px; a float32 camera (torch tensors) reaches about
    1e-4 px, so pass a matching tolerance. A camera whose rays are too wide for float64
    projection (|x/z| beyond about 1e77, e.g. fx = 1e-100) is refused, not reported as NaN.

    Refused with :class:`CamcalError`: a batch of cameras, ``points`` outside
    [0, :data:`MAX_POINTS`], a negative ``seed``, near and far closer than
    :data:`MIN_DEPTH_SPAN` (relative) and a negative or non-finite tolerance.

    >>> report = verify(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.1, 100.0)
    >>> report.ok, report.max_pixel_error < 1e-6
    (True, True)
    """
    space = clip_space(api)
    cam: ScalarCamera = scalar_camera(K, pixel_convention=pixel_convention, purpose="verify")
    near, far = check_planes(near, far)
    if math.isfinite(far) and (far - near) / far < MIN_DEPTH_SPAN:
        raise CamcalError(
            f"verify needs (far - near)/far >= {MIN_DEPTH_SPAN:g}: for nearer planes NDC depth is ill-conditioned "
            f"in float64 (far/(far - near) = {far / (far - near):.3g}); got near = {near!r}, far = {far!r}"
        )
    tolerance_px = check_tolerance(tolerance_px, "tolerance_px")
    tolerance_ndc_depth = check_tolerance(tolerance_ndc_depth, "tolerance_ndc_depth")
    points, seed = check_integer(points, "points", 0, MAX_POINTS), check_integer(seed, "seed", 0, None)
    pts, truth = synthetic_points(K, near, far, points, seed, pixel_convention=pixel_convention)
    errors: dict[str, float] = {}
    skipped: dict[str, str] = {}

    def error(projected: np.ndarray, path: str) -> float:
        worst = float(np.max(np.abs(projected - truth))) if len(truth) else 0.0
        if not math.isfinite(worst):
            slope = float(np.max(np.abs(pts[:, :2] / pts[:, 2:])))
            raise CamcalError(
                f"verify cannot check this camera: the {path} path gives non-finite pixels for rays "
                f"up to |x/z| = {slope:.3g} (fx = {cam.fx!r}, fy = {cam.fy!r}); its field of view is "
                "beyond what float64 projection handles"
            )
        return worst

    errors["opencv"] = error(opencv_pixels(pts, cam), "opencv")
    why = _kornia_skipped(near)
    if why is not None:
        skipped["kornia"] = why
    else:
        errors["kornia"] = error(_project_kornia(pts, K), "kornia")
    P = projection_from_intrinsics(K, near, far, pixel_convention=pixel_convention, api=space)
    hit = matrix_projection(P, pts, cam, api=space)
    errors["matrix"] = error(hit.pixels, "matrix")
    inside = bool(hit.inside.all())
    expected_z = as_float64(ndc_depth_from_distance(pts[:, 2], near, far, api=space))
    depth_error = float(np.max(np.abs(hit.ndc_depth - expected_z)))
    worst = max(errors.values())
    ok = worst <= tolerance_px and depth_error <= tolerance_ndc_depth and inside
    return Verification(
        ok=ok,
        points=len(pts),
        max_pixel_error=worst,
        pixel_errors=errors,
        max_ndc_depth_error=depth_error,
        inside_clip_volume=inside,
        tolerance_px=tolerance_px,
        tolerance_ndc_depth=tolerance_ndc_depth,
        skipped=skipped,
    )
