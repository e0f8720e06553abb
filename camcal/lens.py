"""OpenCV's lens distortion models, forward and exactly inverted (docs/distortion.md).

Conventions: pixels in the OpenCV convention ((0, 0) is the centre of the top-left pixel,
docs/conventions.md "Pixel coordinates"), points and rays in the OpenCV camera frame (x
right, y down, z forward).

**The standard model** (``cv::projectPoints``; ``plumb_bob``, ``rational_polynomial``,
``thin_prism``, ``tilted``). For a point with z > 0, x = X/Z, y = Y/Z, r² = x² + y²::

    a  = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)
    x' = x a + 2 p1 x y + p2 (r² + 2 x²) + s1 r² + s2 r⁴
    y' = y a + p1 (r² + 2 y²) + 2 p2 x y + s3 r² + s4 r⁴
    (x'', y'') = the tilt homography T(τx, τy) applied to (x', y')
    u = fx x'' + cx,   v = fy y'' + cy

with T as OpenCV's ``computeTiltProjectionMatrix`` builds it (identity for τ = 0). OpenCV
ignores the skew K[0, 1] in this model, so camcal refuses a distorted standard-model camera
with skew rather than guess.

**The equidistant model** (``cv::fisheye``). For any direction, θ = atan2(√(X² + Y²), Z) ∈
[0, π], φ its azimuth::

    θd = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸)
    x' = θd cos φ,   y' = θd sin φ,   u = fx x' + s y' + cx,   v = fy y' + cy

``cv2.fisheye.projectPoints`` computes θ = atan(r) of x = X/Z, which is wrong for rays
more than 90° off the axis (Z < 0); :func:`pixels_from_points` uses atan2, right for every
direction.

**The inverse** (:func:`rays_from_pixels`) is solved to float64 rounding, not with
``cv2.undistortPoints``' early-stopping iteration: the tilt is undone exactly (a
homography); the radial part is inverted on a monotone table; Newton's method with the
analytic Jacobian then solves the full model (the equidistant model: θ from θd in one
dimension). A pixel is valid when the lens maps some ray onto it inside the lens's
*monotone domain*: the radius up to which the radial profile keeps growing (beyond it,
the polynomial folds back and one pixel would have two rays).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._checks import check_instance, real_array
from .errors import CamcalError
from .formats._record import DISTORTION_MODELS, Camera
from .reference import ScalarCamera, scalar_camera

__all__ = ["LENS_MODELS", "Lens", "lens_from_camera", "pixels_from_points", "rays_from_pixels"]

LENS_MODELS: tuple[str, ...] = ("plumb_bob", "rational_polynomial", "thin_prism", "tilted", "equidistant")
"""The distortion models of :data:`camcal.formats.DISTORTION_MODELS` that OpenCV projects."""

_SCAN_RADIUS = 100.0  # normalized radius 100 is 89.4° off the axis: as far as a pinhole lens can see
_SCAN_STEPS = 20000
_NEWTON_STEPS = 30
_CONVERGED = 1e-12  # Newton step small enough that the next one is below float64 rounding


@dataclass(frozen=True, eq=False, kw_only=True)
class Lens(ScalarCamera):
    """One camera's lens, ready to project and invert (built by :func:`lens_from_camera`):
    its intrinsics (the fields of :class:`~camcal.reference.ScalarCamera`, OpenCV pixel
    convention) and its distortion.

    ``model`` is one of :data:`LENS_MODELS` or ``"pinhole"`` (no distortion);
    ``coefficients`` maps every coefficient name of the model (absent ones 0);
    ``limit`` is the edge of the monotone domain: the normalized radius r = √(x² + y²)
    (standard model) or the angle θ in radians (equidistant) up to which the lens is
    one-to-one; ``image_limit`` the distorted radius (or θd) it maps to.
    """

    model: str
    coefficients: dict[str, float]
    limit: float
    image_limit: float
    tilt: np.ndarray  # (3, 3) OpenCV's tilt homography; identity without tau_x, tau_y

    __eq__ = object.__eq__  # lenses compare by identity (not by the intrinsics alone)
    __hash__ = object.__hash__

    @property
    def is_fisheye(self) -> bool:
        """True for the equidistant model (rays, not a normalized image plane)."""
        return self.model == "equidistant"

    def pixels_from_distorted(self, xd: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (u, v) of distorted normalized coordinates: u = fx x' + s y' + cx, v = fy y' + cy."""
        return self.fx * xd + self.skew * yd + self.cx, self.fy * yd + self.cy

    def distorted_from_pixels(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The inverse of :meth:`pixels_from_distorted`."""
        yd = (v - self.cy) / self.fy
        return (u - self.cx - self.skew * yd) / self.fx, yd

    # -- the standard model ---------------------------------------------------------------

    def _radial(self, r2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """a(r²) = N/D, da/d(r²) and D."""
        c = self.coefficients
        n = 1 + r2 * (c["k1"] + r2 * (c["k2"] + r2 * c["k3"]))
        d = 1 + r2 * (c["k4"] + r2 * (c["k5"] + r2 * c["k6"]))
        dn = c["k1"] + r2 * (2 * c["k2"] + 3 * r2 * c["k3"])
        dd = c["k4"] + r2 * (2 * c["k5"] + 3 * r2 * c["k6"])
        return n / d, (dn * d - n * dd) / (d * d), d

    def distort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Standard model: (x, y) = (X/Z, Y/Z) → (x'', y''), as ``cv::projectPoints``."""
        xd, yd = self._distort_untilted(x, y)
        return self._apply_tilt(xd, yd)

    def _distort_untilted(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self.coefficients
        r2 = x * x + y * y
        a, _, _ = self._radial(r2)
        xd = x * a + 2 * c["p1"] * x * y + c["p2"] * (r2 + 2 * x * x) + r2 * (c["s1"] + c["s2"] * r2)
        yd = y * a + c["p1"] * (r2 + 2 * y * y) + 2 * c["p2"] * x * y + r2 * (c["s3"] + c["s4"] * r2)
        return xd, yd

    def _distort_with_jacobian(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """The untilted standard model and its Jacobian ∂(x', y')/∂(x, y), sharing the radial
        terms: (x', y', j00, j01, j10, j11)."""
        c = self.coefficients
        xx, yy, xy = x * x, y * y, x * y
        r2 = xx + yy
        a, da, _ = self._radial(r2)
        p1, p2 = c["p1"], c["p2"]
        prism_x = r2 * (c["s1"] + c["s2"] * r2)
        prism_y = r2 * (c["s3"] + c["s4"] * r2)
        xd = x * a + 2 * p1 * xy + p2 * (r2 + 2 * xx) + prism_x
        yd = y * a + p1 * (r2 + 2 * yy) + 2 * p2 * xy + prism_y
        px = 2 * (c["s1"] + 2 * c["s2"] * r2)  # 2 d(s1 r² + s2 r⁴)/d(r²)
        py = 2 * (c["s3"] + 2 * c["s4"] * r2)
        cross = 2 * xy * da + 2 * p1 * x + 2 * p2 * y
        j00 = a + 2 * xx * da + 2 * p1 * y + 6 * p2 * x + x * px
        j11 = a + 2 * yy * da + 6 * p1 * y + 2 * p2 * x + y * py
        return xd, yd, j00, cross + y * px, cross + x * py, j11

    def _apply_tilt(self, xd: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        T = self.tilt
        w = T[2, 0] * xd + T[2, 1] * yd + T[2, 2]
        return (T[0, 0] * xd + T[0, 1] * yd + T[0, 2]) / w, (T[1, 0] * xd + T[1, 1] * yd + T[1, 2]) / w

    def undistort(self, xd: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Standard model: (x'', y'') → ((x, y), valid), the exact inverse of :meth:`distort`."""
        shape = np.shape(xd)
        T = np.linalg.inv(self.tilt)
        w = T[2, 0] * xd + T[2, 1] * yd + T[2, 2]
        tx = (T[0, 0] * xd + T[0, 1] * yd + T[0, 2]) / w
        ty = (T[1, 0] * xd + T[1, 1] * yd + T[1, 2]) / w
        rho_d = np.hypot(tx, ty)
        table_r = np.linspace(0.0, self.limit, 4097)
        table_rd = table_r * self._radial(table_r**2)[0]
        rho = np.interp(rho_d, table_rd, table_r)
        scale = np.divide(rho, rho_d, out=np.ones_like(rho_d), where=rho_d > 0)
        x, y = tx * scale, ty * scale
        active = np.flatnonzero(np.ones(x.shape, bool))
        x, y, tx, ty = x.ravel(), y.ravel(), tx.ravel(), ty.ravel()
        for _ in range(_NEWTON_STEPS):  # Newton on the pixels not yet converged
            ax, ay = x[active], y[active]
            fx, fy, j00, j01, j10, j11 = self._distort_with_jacobian(ax, ay)
            ex, ey = fx - tx[active], fy - ty[active]
            det = j00 * j11 - j01 * j10
            safe = np.where(det == 0, 1.0, det)
            dx = (j11 * ex - j01 * ey) / safe
            dy = (j00 * ey - j10 * ex) / safe
            ax, ay = ax - dx, ay - dy
            radius = np.hypot(ax, ay)
            pull = np.where(radius > self.limit, self.limit / np.maximum(radius, 1e-300), 1.0)  # stay in the domain
            x[active], y[active] = ax * pull, ay * pull
            active = active[(np.abs(dx) + np.abs(dy) > _CONVERGED * np.maximum(1.0, radius)) & np.isfinite(dx + dy)]
            if not active.size:
                break
        x, y, tx, ty = x.reshape(shape), y.reshape(shape), tx.reshape(shape), ty.reshape(shape)
        fx, fy, j00, j01, j10, j11 = self._distort_with_jacobian(x, y)
        valid = (
            (np.hypot(fx - tx, fy - ty) <= 1e-11 * np.maximum(1.0, rho_d))
            & (np.hypot(x, y) < self.limit)
            & (j00 * j11 - j01 * j10 > 0)
            & np.isfinite(x)
            & (w > 0)
        )
        return x, y, valid

    # -- the equidistant model ------------------------------------------------------------

    def theta_d(self, theta: np.ndarray) -> np.ndarray:
        """θd = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸)."""
        c = self.coefficients
        t2 = theta * theta
        return theta * (1 + t2 * (c["k1"] + t2 * (c["k2"] + t2 * (c["k3"] + t2 * c["k4"]))))

    def _theta_d_slope(self, theta: np.ndarray) -> np.ndarray:
        c = self.coefficients
        t2 = theta * theta
        return 1 + t2 * (3 * c["k1"] + t2 * (5 * c["k2"] + t2 * (7 * c["k3"] + t2 * 9 * c["k4"])))

    def theta(self, theta_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(θ, valid): the exact inverse of :meth:`theta_d` on the monotone domain."""
        table = np.linspace(0.0, self.limit, 4097)
        theta = np.interp(theta_d, self.theta_d(table), table)
        for _ in range(_NEWTON_STEPS):
            step = (self.theta_d(theta) - theta_d) / self._theta_d_slope(theta)
            theta = np.clip(theta - step, 0.0, self.limit)
            if np.all(np.abs(step) <= _CONVERGED):
                break
        valid = (np.abs(self.theta_d(theta) - theta_d) <= 1e-11 * np.maximum(1.0, theta_d)) & (
            theta_d <= self.image_limit
        )
        return theta, valid


def _tilt_matrix(tau_x: float, tau_y: float) -> np.ndarray:
    """OpenCV's ``computeTiltProjectionMatrix`` (modules/calib3d/src/distortion_model.hpp)."""
    cx, sx, cy, sy = math.cos(tau_x), math.sin(tau_x), math.cos(tau_y), math.sin(tau_y)
    rot_x = np.array([[1.0, 0.0, 0.0], [0.0, cx, sx], [0.0, -sx, cx]])
    rot_y = np.array([[cy, 0.0, -sy], [0.0, 1.0, 0.0], [sy, 0.0, cy]])
    rot = rot_y @ rot_x
    proj_z = np.array([[rot[2, 2], 0.0, -rot[0, 2]], [0.0, rot[2, 2], -rot[1, 2]], [0.0, 0.0, 1.0]])
    return proj_z @ rot


def _monotone_limit(profile: Any, slope: Any, upper: float) -> float:
    """The first radius in (0, upper] where ``profile`` stops growing (slope ≤ 0 or not finite)."""
    grid = np.linspace(0.0, upper, _SCAN_STEPS + 1)[1:]
    bad = ~(np.isfinite(profile(grid)) & (slope(grid) > 0))
    if not bad.any():
        return upper
    first = int(np.argmax(bad))
    if first == 0:
        return 0.0
    lo, hi = grid[first - 1], grid[first]
    for _ in range(60):  # bisect to float64 precision
        mid = 0.5 * (lo + hi)
        if np.isfinite(profile(np.array(mid))) and slope(np.array(mid)) > 0:
            lo = mid
        else:
            hi = mid
    return float(lo)


def lens_from_camera(camera: Camera) -> Lens:
    """The :class:`Lens` of a camera record (a camera without distortion is a plain pinhole).

    Raises :class:`CamcalError` for a model OpenCV cannot project (``fov``,
    ``thin_prism_fisheye``), and for skew with a standard-model distortion (OpenCV ignores
    K[0, 1] there).

    >>> from camcal import Intrinsics
    >>> from camcal.formats import Camera, Distortion
    >>> lens = lens_from_camera(Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480),
    ...                                Distortion("plumb_bob", (-0.5, 0.0, 0.0, 0.0, 0.0))))
    >>> round(lens.limit, 6)   # r (1 - 0.5 r²) grows up to r = 1/√1.5
    0.816497
    """
    check_instance(camera, Camera, "camera")
    intrinsics = scalar_camera(camera.intrinsics, purpose="a lens")
    model = "pinhole" if camera.distortion is None else camera.distortion.model
    if model not in (*LENS_MODELS, "pinhole"):
        raise CamcalError(
            f"distortion model {model!r} is not one OpenCV projects; camcal's lens functions take "
            f"{', '.join(repr(m) for m in LENS_MODELS)}"
        )
    if model == "equidistant":
        coefficients = dict(zip(("k1", "k2", "k3", "k4"), camera.distortion.coefficients, strict=True))  # type: ignore[union-attr]
    else:
        coefficients = dict.fromkeys(DISTORTION_MODELS["tilted"], 0.0)
        if camera.distortion is not None:
            coefficients.update(camera.distortion.named())
        if camera.is_distorted and intrinsics.skew != 0:
            raise CamcalError(
                f"skew must be 0 for a camera with {model} distortion: OpenCV's standard distortion "
                f"model has no skew (cv2.projectPoints ignores K[0, 1]); got skew = {intrinsics.skew!r}"
            )
    tilt = _tilt_matrix(coefficients.get("tau_x", 0.0), coefficients.get("tau_y", 0.0))
    lens = Lens(**vars(intrinsics), model=model, coefficients=coefficients, limit=0.0, image_limit=0.0, tilt=tilt)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        limit, image_limit = _limits(lens)
    if not limit > 0:
        raise CamcalError(
            f"the {model} distortion {camera.distortion.coefficients} is not one-to-one even near "  # type: ignore[union-attr]
            "the optical axis (the radial profile does not grow there)"
        )
    object.__setattr__(lens, "limit", float(limit))
    object.__setattr__(lens, "image_limit", image_limit)
    return lens


def _limits(lens: Lens) -> tuple[float, float]:
    """The monotone domain's edge and its image (module docstring)."""
    if lens.model == "equidistant":
        limit = _monotone_limit(lens.theta_d, lens._theta_d_slope, math.pi)
        image_limit = float(lens.theta_d(np.array(limit)))
    else:

        def radius(r: np.ndarray) -> np.ndarray:
            a, _, d = lens._radial(r * r)
            return np.where(d > 0, r * a, np.nan)

        def slope(r: np.ndarray) -> np.ndarray:
            a, da, d = lens._radial(r * r)
            return np.where(d > 0, a + 2 * r * r * da, np.nan)

        limit = _monotone_limit(radius, slope, _SCAN_RADIUS)
        image_limit = float(radius(np.array(limit)))
    return limit, image_limit


def _coordinates(value: Any, width: int, name: str) -> np.ndarray:
    """``value`` as a finite float64 array of shape (*, ``width``) (:mod:`camcal._checks`)."""
    return real_array(value, name, (width,), finite=True)


def pixels_from_points(camera: Camera | Lens, points: Any) -> np.ndarray:
    """Pixels (OpenCV convention) of camera-frame points through the camera's lens.

    ``points`` (*, 3) in the OpenCV camera frame → (*, 2) pixels (u, v). The standard
    model equals ``cv2.projectPoints`` (rvec = tvec = 0); a point with Z ≤ 0 gives NaN.
    The equidistant model equals ``cv2.fisheye.projectPoints`` for Z > 0 and follows the
    model's formula (θ = atan2(ρ, Z)) for every other direction, where cv2 is wrong; the
    origin gives NaN. Module docstring for the formulas.

    >>> from camcal import Intrinsics
    >>> from camcal.formats import Camera, Distortion
    >>> fisheye = Camera(Intrinsics(300.0, 300.0, 511.5, 511.5, 1024, 1024),
    ...                  Distortion("equidistant", (0.0, 0.0, 0.0, 0.0)))
    >>> pixels_from_points(fisheye, [[1.0, 0.0, -1.0]]).round(3)   # 135° off the axis: r = f θ
    array([[1218.358,  511.5  ]])
    """
    lens = camera if isinstance(camera, Lens) else lens_from_camera(camera)
    p = _coordinates(points, 3, "points")
    X, Y, Z = p[..., 0], p[..., 1], p[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        if lens.is_fisheye:
            rho = np.hypot(X, Y)
            theta = np.arctan2(rho, Z)
            scale = np.where(rho > 0, lens.theta_d(theta) / np.where(rho > 0, rho, 1.0), 1.0 / np.where(Z > 0, Z, 1.0))
            xd, yd = X * scale, Y * scale
            bad = (rho == 0) & (Z <= 0)
        else:
            x, y = X / Z, Y / Z
            xd, yd = lens.distort(x, y) if lens.model != "pinhole" else (x, y)
            bad = Z <= 0
        u, v = lens.pixels_from_distorted(xd, yd)
    return np.where(bad[..., None], np.nan, np.stack([u, v], axis=-1))


def rays_from_pixels(camera: Camera | Lens, pixels: Any) -> tuple[np.ndarray, np.ndarray]:
    """Unit rays (OpenCV camera frame) that the lens images on ``pixels``, and which are valid.

    ``pixels`` (*, 2) OpenCV-convention (u, v) → ``(rays (*, 3), valid (*,))``. The exact
    inverse of :func:`pixels_from_points`: for a valid pixel,
    ``pixels_from_points(camera, ray)`` is the pixel again to float64 rounding (about 1e-12
    px; module docstring for the method). A pixel is invalid (its ray NaN) where the
    lens puts no ray, i.e. beyond the image of its monotone domain.

    >>> from camcal import Intrinsics
    >>> from camcal.formats import Camera, Distortion
    >>> camera = Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480),
    ...                 Distortion("plumb_bob", (-0.3, 0.1, 0.001, -0.002, 0.0)))
    >>> rays, valid = rays_from_pixels(camera, [[0.0, 0.0], [639.0, 479.0]])
    >>> bool(valid.all()), float(abs(pixels_from_points(camera, rays) - [[0, 0], [639, 479]]).max()) < 1e-9
    (True, True)
    """
    lens = camera if isinstance(camera, Lens) else lens_from_camera(camera)
    array = _coordinates(pixels, 2, "pixels")
    xd, yd = lens.distorted_from_pixels(array[..., 0], array[..., 1])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if lens.is_fisheye:
            theta_d = np.hypot(xd, yd)
            theta, valid = lens.theta(theta_d)
            s = np.where(theta_d > 0, np.sin(theta) / np.where(theta_d > 0, theta_d, 1.0), 1.0)
            rays = np.stack([xd * s, yd * s, np.cos(theta)], axis=-1)
        else:
            if lens.model == "pinhole":
                x, y, valid = xd, yd, np.ones(xd.shape, bool)
            else:
                x, y, valid = lens.undistort(xd, yd)
            rays = np.stack([x, y, np.ones_like(x)], axis=-1)
            rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    return np.where(valid[..., None], rays, np.nan), valid
