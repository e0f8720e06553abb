"""Depth: eye distance ⇄ NDC depth ⇄ depth-buffer value, and depth-buffer resolution.

NDC depth is affine in 1/d (d: the eye distance, a positive number in front of the eye)::

    z_ndc(d) = z_n + (z_f - z_n) (1/n - 1/d) / (1/n - 1/f)

so z_ndc(n) = z_n and z_ndc(f) = z_f (``ClipSpace.ndc_depth_near_far``; 1/f = 0 for an
infinite far plane). For OpenGL (z_n, z_f = -1, 1) this is the second seed's
z' = (f+n)/(f-n) - 2fn/(d(f-n)). The depth-buffer (window) value follows glDepthRange's
defaults [0, 1]: w = (z_ndc + 1)/2 for the [-1, 1] range, w = z_ndc for [0, 1]
(docs/conventions.md, "Depth").
"""

from __future__ import annotations

from typing import Any

from ._backend import Array, as_python, coerce
from ._perspective import check_near_far
from .conventions import ClipSpace, clip_space

__all__ = [
    "distance_from_depth_buffer",
    "distance_from_ndc_depth",
    "depth_buffer_from_distance",
    "ndc_depth_from_distance",
]


def _planes(distance: Any, near: Any, far: Any, name: str) -> tuple[Any, Array, Array, Array]:
    xp, (d, n, f) = coerce([distance, near, far], [name, "near", "far"])
    check_near_far(xp, n, f)
    return xp, d, n, f


def ndc_depth_from_distance(distance: Any, near: Any, far: Any, api: str | ClipSpace = "opengl") -> Array:
    """NDC z of points at eye ``distance`` (any shape, broadcast with near, far).

    For ``api="opengl"`` the near and far clip planes correspond to NDC z of -1 and +1
    respectively (OpenGL clip volume definition).

    >>> ndc_depth_from_distance([1.0, 2.0, 4.0], near=1.0, far=4.0)
    array([-1.        ,  0.33333333,  1.        ])
    """
    xp, d, n, f = _planes(distance, near, far, "distance")
    z_near, z_far = clip_space(api).ndc_depth_near_far
    fraction = (1 / n - 1 / d) / (1 / n - 1 / f)
    return as_python(z_near + (z_far - z_near) * fraction)


def distance_from_ndc_depth(ndc_depth: Any, near: Any, far: Any, api: str | ClipSpace = "opengl") -> Array:
    """Eye distance of NDC z ``ndc_depth``: the inverse of :func:`ndc_depth_from_distance`.

    1/d = 1/n - (z - z_n)/(z_f - z_n) (1/n - 1/f); a value at the infinite far plane gives inf.

    >>> distance_from_ndc_depth([-1.0, 1.0], near=0.5, far=float("inf"))
    array([0.5, inf])
    """
    xp, z, n, f = _planes(ndc_depth, near, far, "ndc_depth")
    z_near, z_far = clip_space(api).ndc_depth_near_far
    inverse = 1 / n - (z - z_near) / (z_far - z_near) * (1 / n - 1 / f)
    zero = inverse == 0
    return as_python(xp.where(zero, float("inf"), 1 / xp.where(zero, 1.0, inverse)))


def _window_from_ndc(z: Array, space: ClipSpace) -> Array:
    return (z + 1) / 2 if space.depth_range == "negative_one_to_one" else z


def _ndc_from_window(w: Array, space: ClipSpace) -> Array:
    return 2 * w - 1 if space.depth_range == "negative_one_to_one" else w


def depth_buffer_from_distance(distance: Any, near: Any, far: Any, api: str | ClipSpace = "opengl") -> Array:
    """Depth-buffer value in [0, 1] (glDepthRange(0, 1), the default everywhere) at ``distance``.

    >>> depth_buffer_from_distance(1.0, near=1.0, far=10.0, api="vulkan")
    0.0
    """
    space = clip_space(api)
    _, (z,) = coerce([ndc_depth_from_distance(distance, near, far, space)], ["ndc_depth"])
    return as_python(_window_from_ndc(z, space))


def distance_from_depth_buffer(value: Any, near: Any, far: Any, api: str | ClipSpace = "opengl") -> Array:
    """Metric eye distance of depth-buffer values (e.g. a whole read-back depth image).

    >>> distance_from_depth_buffer(0.5, near=1.0, far=float("inf"), api=clip_space("vulkan", reversed_z=True))
    2.0
    """
    space = clip_space(api)
    _, (w,) = coerce([value], ["value"])
    return distance_from_ndc_depth(_ndc_from_window(w, space), near, far, space)
