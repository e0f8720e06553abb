"""The reference scene: a slanted plane filling the view, each vertex carrying its OpenCV
camera-frame point.

The plane's inverse depth is affine in the pixel coordinates (u, v) of K (as any plane's
is), from the farthest depth at the top-left corner of the scene to the nearest at its
bottom-right, both strictly between near and far (:func:`scene_depths`). It reaches
:data:`SCENE_MARGIN_PX` pixels past every image border, so every pixel is covered. The
mesh vertices are given in the clip space's eye frame (``camcal.poses.eye_from_opencv``:
``(x, -y, -z)`` of the OpenCV point (x, y, z) for a right-handed eye, ``(x, -y, z)`` for
a left-handed one) and their attribute is the OpenCV point itself, so a rasterizer that
interpolates it perspective-correctly writes, at each pixel, the camera-frame point of the
plane seen there. :meth:`ReferencePlane.points` gives the exact value to compare with.
"""

from __future__ import annotations

import math
from typing import Any, TypedDict

import numpy as np

from .._checks import (
    check_broadcast,
    check_instance,
    check_integer,
    check_near_far,
    check_planes,
    check_rule,
    real_array,
)
from ..conventions import ClipSpace, clip_space
from ..intrinsics import Intrinsics
from ..poses import eye_from_opencv
from ..reference import ScalarCamera, camera_points, scalar_camera

__all__ = ["SCENE_MARGIN_PX", "ReferencePlane", "Scene", "reference_plane", "scene_depths"]

SCENE_MARGIN_PX = 16.0
"""How far past every image border the reference plane reaches, in pixels."""

_MAX_SUBDIVISIONS = 1024


class Scene(TypedDict):
    """A mesh as :func:`camcal.render.rasterize` keyword arguments."""

    positions: np.ndarray  # (N, 3) eye-frame vertex positions
    triangles: np.ndarray  # (M, 3) vertex indices
    attributes: np.ndarray  # (N, 3) OpenCV camera-frame points of the vertices


def scene_depths(near: float, far: float) -> tuple[float, float]:
    """``(nearest, farthest)`` depth of the reference plane, strictly inside (near, far).

    Log-spaced a quarter and three quarters of the way from near to far; for an infinite far
    plane 4 · near and 100 · near.

    >>> scene_depths(0.1, 1000.0)
    (1.0, 100.0)
    """
    check_near_far(np, near, far)
    if math.isinf(far):
        return 4.0 * near, 100.0 * near
    ratio = far / near
    return near * ratio**0.25, near * ratio**0.75


class ReferencePlane:
    """The reference plane of one camera between near and far (module docstring)."""

    def __init__(self, cam: ScalarCamera, near: float, far: float):
        check_instance(cam, ScalarCamera, "cam")
        self.cam = cam
        self.near, self.far = check_planes(near, far)
        nearest, farthest = scene_depths(self.near, self.far)
        self.q_far, self.q_near = 1.0 / farthest, 1.0 / nearest
        m, lo = SCENE_MARGIN_PX, cam.offset - 0.5
        self.u0, self.u1 = lo - m, lo + cam.width + m
        self.v0, self.v1 = lo - m, lo + cam.height + m

    def inverse_depth(self, u: Any, v: Any) -> np.ndarray:
        """1/z of the plane on the ray through pixel (u, v), affine in u and v; (u, v) lie
        on the plane's extent, :data:`SCENE_MARGIN_PX` past every image border."""
        return self._inverse_depth(*self._pixels(u, v))

    def _inverse_depth(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:meth:`inverse_depth` of pixels already checked by :meth:`_pixels`."""
        s = (u - self.u0) / (self.u1 - self.u0)
        t = (v - self.v0) / (self.v1 - self.v0)
        return self.q_far + (self.q_near - self.q_far) * (0.35 * s + 0.65 * t)

    def _pixels(self, u: Any, v: Any) -> tuple[np.ndarray, np.ndarray]:
        """``u``, ``v`` as float64 arrays that broadcast, within the plane's extent."""
        u, v = real_array(u, "u"), real_array(v, "v")
        check_broadcast([u, v], ["u", "v"])
        for value, name, low, high in ((u, "u", self.u0, self.u1), (v, "v", self.v0, self.v1)):
            ok = (value >= low) & (value <= high)  # False for NaN
            check_rule(np, ok, value, name, f"lie on the reference plane, [{low:g}, {high:g}]")
        return u, v

    def depth(self, u: Any, v: Any) -> np.ndarray:
        """z of the plane on the ray through pixel (u, v)."""
        return 1.0 / self.inverse_depth(u, v)

    def points(self, u: Any, v: Any) -> np.ndarray:
        """(..., 3) OpenCV camera-frame points of the plane on the rays through pixels (u, v)."""
        u, v = self._pixels(u, v)
        return camera_points(self.cam, u, v, 1.0 / self._inverse_depth(u, v))

    def mesh(self, subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """``(points (N, 3), triangles (M, 3))``: the plane as a grid of ``subdivisions`` x
        ``subdivisions`` quads, two triangles each, N = (subdivisions + 1)², M = 2 ·
        subdivisions². The points are OpenCV camera-frame points; the triangles' vertex order
        is the same for every quad (no culling is assumed)."""
        n = check_integer(subdivisions, "subdivisions", 1, _MAX_SUBDIVISIONS)
        grid_v, grid_u = np.meshgrid(
            np.linspace(self.v0, self.v1, n + 1), np.linspace(self.u0, self.u1, n + 1), indexing="ij"
        )
        index = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
        a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
        c, d = index[1:, 1:].ravel(), index[1:, :-1].ravel()
        triangles = np.concatenate([np.stack([a, b, c], axis=-1), np.stack([a, c, d], axis=-1)])
        return self.points(grid_u.ravel(), grid_v.ravel()), triangles

    def scene(self, subdivisions: int = 1, *, api: str | ClipSpace = "opengl") -> Scene:
        """:meth:`mesh` as :func:`camcal.render.rasterize` keyword arguments: ``positions``
        (N, 3) in the eye frame of ``api``'s clip space, ``triangles`` (M, 3), ``attributes``
        (N, 3) the OpenCV camera-frame points. A plane interpolates the same at any
        subdivision; a finer mesh serves a caller that moves its vertices.

        >>> from camcal import Intrinsics
        >>> scene = reference_plane(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.1, 1000.0).scene()
        >>> scene["positions"].shape, scene["triangles"].shape, bool((scene["attributes"][:, 2] > 0.1).all())
        ((4, 3), (2, 3), True)
        """
        opencv, triangles = self.mesh(subdivisions)
        eye = opencv * np.asarray(eye_from_opencv(api=clip_space(api)))
        return Scene(positions=eye, triangles=triangles, attributes=opencv)


def reference_plane(K: Intrinsics, near: float, far: float, *, pixel_convention: str = "opencv") -> ReferencePlane:
    """The reference plane of the one camera ``K`` between ``near`` and ``far``.

    >>> plane = reference_plane(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.1, 1000.0)
    >>> u, v = plane.cam.pixel_grid()
    >>> plane.points(u, v).shape
    (480, 640, 3)
    """
    return ReferencePlane(scalar_camera(K, pixel_convention=pixel_convention, purpose="the reference scene"), near, far)
