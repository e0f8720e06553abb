"""Other render resolutions and sub-rectangles of the image (crops, tiles, regions of interest).

Both keep the pixel-centre convention exact (docs/conventions.md, "Pixel coordinates"):
scaling maps the image's *edges* onto the new image's edges, so in the OpenCV convention
c' = (c + 1/2) s - 1/2, not c s. A region is its own camera, whose frustum is an off-centre
piece of the full one; rendering every tile with its own matrix reassembles the full image
exactly.
"""

from __future__ import annotations

from typing import Any

from ._backend import as_python, coerce
from ._checks import check_integer, check_intrinsics, check_whole
from .intrinsics import Intrinsics, pixel_centre_offset

__all__ = ["crop_intrinsics", "scale_intrinsics", "tile_intrinsics"]


def scale_intrinsics(K: Intrinsics, width: Any, height: Any, *, pixel_convention: str = "opencv") -> Intrinsics:
    """The camera ``K`` rendered at ``width`` x ``height`` pixels instead of its own size.

    With s_x = W'/W, s_y = H'/H and o the convention's offset (0 OpenCV, 1/2 corner):
    f_x' = s_x f_x, skew' = s_x skew, c_x' = (c_x + 1/2 - o) s_x - 1/2 + o; likewise y. The
    field of view is unchanged; non-uniform scaling changes the pixel aspect ratio.

    >>> K = Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    >>> half = scale_intrinsics(K, 320, 240)
    >>> half.fx, half.cx, half.cy
    (250.0, 159.5, 119.5)
    """
    check_intrinsics(K)
    edge = 0.5 - pixel_centre_offset(pixel_convention)
    xp, (w, h, w2, h2) = coerce([K.width, K.height, width, height], ["K.width", "K.height", "width", "height"])
    check_whole(xp, w2, "width", positive=True)
    check_whole(xp, h2, "height", positive=True)
    sx, sy = w2 / w, h2 / h
    return Intrinsics(
        fx=K.fx * sx,
        fy=K.fy * sy,
        cx=(K.cx + edge) * sx - edge,
        cy=(K.cy + edge) * sy - edge,
        width=width,
        height=height,
        skew=K.skew * sx,
    )


def crop_intrinsics(K: Intrinsics, x: Any, y: Any, width: Any, height: Any) -> Intrinsics:
    """The camera of the sub-rectangle whose top-left pixel is (x, y) of ``K``'s image.

    The region spans pixels x … x + width - 1 and y … y + height - 1 (whole pixels, which may
    lie outside the image); c_x' = c_x - x, c_y' = c_y - y in either pixel convention, the
    focal lengths and skew are unchanged.
    :func:`camcal.projection_from_intrinsics` of the result is the off-centre frustum of the
    region: the pixel (u, v) of the full image is (u - x, v - y) of the region.

    >>> crop_intrinsics(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 320, 0, 320, 240).cx
    -0.5
    """
    check_intrinsics(K)
    xp, (x_, y_) = coerce([x, y], ["x", "y"])
    check_whole(xp, x_, "x")
    check_whole(xp, y_, "y")
    x, y = as_python(x_), as_python(y_)
    return Intrinsics(fx=K.fx, fy=K.fy, cx=K.cx - x, cy=K.cy - y, width=width, height=height, skew=K.skew)


def tile_intrinsics(K: Intrinsics, columns: int, rows: int) -> list[list[Intrinsics]]:
    """``rows`` x ``columns`` cameras whose regions tile ``K``'s image, row by row from the top.

    Tile widths differ by at most one pixel when the image size is not a multiple.

    >>> tiles = tile_intrinsics(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 2, 2)
    >>> [(t.width, t.height, t.cx, t.cy) for row in tiles for t in row][-1]
    (320, 240, -0.5, -0.5)
    """
    check_intrinsics(K)
    width, height = int(K.width), int(K.height)
    columns, rows = check_integer(columns, "columns", 1, width), check_integer(rows, "rows", 1, height)
    xs = [width * i // columns for i in range(columns + 1)]
    ys = [height * j // rows for j in range(rows + 1)]
    return [
        [crop_intrinsics(K, xs[i], ys[j], xs[i + 1] - xs[i], ys[j + 1] - ys[j]) for i in range(columns)]
        for j in range(rows)
    ]
