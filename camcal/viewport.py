"""The viewport transform: NDC x, y ⇄ image pixel coordinates, for every clip space.

NDC x = -1 is the left edge of the left-most pixel column and +1 the right edge of the
right-most one; NDC y = +1 is the top edge of the image when ``ndc_y="up"`` (OpenGL,
Direct3D, Metal, WebGPU) and the bottom edge when ``ndc_y="down"`` (Vulkan). Pixel (u, v)
counts from the top-left of the image in the given pixel convention (docs/conventions.md,
"Viewport"). Whatever the framebuffer origin, pixel row v is the image's row v from the top;
:func:`image_from_framebuffer` puts a read-back framebuffer into that order, using the clip
space's ``framebuffer_origin``.
"""

from __future__ import annotations

from typing import Any

from ._backend import Array, as_python, coerce, namespace
from ._checks import check_finite, check_positive, check_rank
from .conventions import ClipSpace, clip_space
from .intrinsics import pixel_centre_offset

__all__ = ["image_from_framebuffer", "ndc_from_pixel", "pixel_from_ndc"]


def _check_viewport(xp: Any, *coordinates: tuple[Array, str], width: Array, height: Array) -> None:
    """Finite coordinates and a positive finite viewport size (:mod:`camcal._checks`)."""
    for value, name in coordinates:
        check_finite(xp, value, name)
    check_positive(xp, width, "width")
    check_positive(xp, height, "height")


def pixel_from_ndc(
    x: Any, y: Any, width: Any, height: Any, *, pixel_convention: str = "opencv", api: str | ClipSpace = "opengl"
) -> tuple[Array, Array]:
    """Pixel coordinates ``(u, v)`` of NDC ``(x, y)``, broadcast.

    u = (x + 1) W/2 - 1/2 + o and v = (1 - y') H/2 - 1/2 + o, where y' = y_sign · y
    (``ClipSpace.y_sign``: +1 for NDC y up, -1 for NDC y down) and o is the pixel convention's
    offset (0 OpenCV, 1/2 corner).

    >>> pixel_from_ndc(-1.0, 1.0, 640, 480)
    (-0.5, -0.5)
    """
    space = clip_space(api)
    offset = pixel_centre_offset(pixel_convention) - 0.5
    xp, (x, y, w, h) = coerce([x, y, width, height], ["x", "y", "width", "height"])
    _check_viewport(xp, (x, "x"), (y, "y"), width=w, height=h)
    up = space.y_sign * y
    return as_python((x + 1) * w / 2 + offset), as_python((1 - up) * h / 2 + offset)


def ndc_from_pixel(
    u: Any, v: Any, width: Any, height: Any, *, pixel_convention: str = "opencv", api: str | ClipSpace = "opengl"
) -> tuple[Array, Array]:
    """NDC ``(x, y)`` of pixel coordinates ``(u, v)``: the inverse of :func:`pixel_from_ndc`.

    >>> ndc_from_pixel(319.5, 239.5, 640, 480)
    (0.0, 0.0)
    """
    space = clip_space(api)
    offset = 0.5 - pixel_centre_offset(pixel_convention)
    xp, (u, v, w, h) = coerce([u, v, width, height], ["u", "v", "width", "height"])
    _check_viewport(xp, (u, "u"), (v, "v"), width=w, height=h)
    x = 2 * (u + offset) / w - 1
    up = 1 - 2 * (v + offset) / h
    return as_python(x), as_python(space.y_sign * up)


def image_from_framebuffer(framebuffer: Array, *, api: str | ClipSpace = "opengl") -> Array:
    """A read-back framebuffer ``(H, W, ...)`` (row 0 = framebuffer row 0, as
    ``glReadPixels`` or a copy to a buffer returns it) in image order: row 0 the image's top.

    Framebuffer row 0 is the image's bottom row where ``api``'s ``framebuffer_origin`` is
    ``"bottom_left"`` (OpenGL: window y counts up from the bottom), so the rows are reversed;
    with ``"top_left"`` (Vulkan, Direct3D, Metal, WebGPU) they are returned as they are. The
    same call turns an image back into framebuffer order. numpy (a view) or torch.

    >>> import numpy as np
    >>> image_from_framebuffer(np.array([[0], [1], [2]]), api="opengl")[:, 0]
    array([2, 1, 0])
    >>> image_from_framebuffer(np.array([[0], [1], [2]]), api="vulkan")[:, 0]
    array([0, 1, 2])
    """
    space = clip_space(api)
    check_rank(framebuffer, 2, "framebuffer", "(H, W, ...)")
    xp = namespace(framebuffer)
    return xp.flip(framebuffer, axis=0) if space.flips_read_back else framebuffer
