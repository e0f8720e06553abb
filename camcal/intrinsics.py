"""Pinhole intrinsics (OpenCV's K) and the pixel-centre conventions.

Conventions: docs/conventions.md, sections "Camera frames" and "Pixel coordinates".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Literal

from ._backend import SCALAR_TYPES, Array, as_python, assemble, coerce, is_dask
from ._checks import check_choice, check_finite, check_intrinsics, check_positive, check_rule, check_shape, check_whole

__all__ = [
    "PIXEL_CONVENTIONS",
    "Intrinsics",
    "PixelConvention",
    "convert_pixel_convention",
    "pixel_centre_offset",
]

PixelConvention = Literal["opencv", "corner"]
PIXEL_CONVENTIONS: tuple[str, ...] = ("opencv", "corner")
_INF = math.inf
_EXACT = 2**53  # the largest int pixel count that float64 holds together with all below it
_isfinite = math.isfinite


def pixel_centre_offset(pixel_convention: str) -> float:
    """Where the centre of the top-left pixel lies in ``pixel_convention``: 0.0 or 0.5.

    ``"opencv"``: (0, 0) is the centre of the top-left pixel, the image spans
    [-0.5, W - 0.5] x [-0.5, H - 0.5]. ``"corner"`` (COLMAP, pyrender, NeRF files): (0, 0) is
    the top-left corner of the image, pixel centres sit at half-integers, the image spans
    [0, W] x [0, H]. A coordinate in ``pixel_convention`` is the OpenCV one plus this offset.

    >>> pixel_centre_offset("corner")
    0.5
    """
    return 0.5 if check_choice(pixel_convention, "pixel_convention", PIXEL_CONVENTIONS) == "corner" else 0.0


@dataclass(frozen=True, eq=False, init=False)
class Intrinsics:
    """Pinhole intrinsics of one camera or a batch of cameras.

    For a point (x, y, z) of the OpenCV camera frame (x right, y down, z forward, z > 0)

    .. math:: u = f_x x/z + s\\,y/z + c_x, \\qquad v = f_y y/z + c_y

    where (u, v) are pixel coordinates of the image of ``width`` x ``height`` pixels. Whether
    (cx, cy) is measured from the centre of the top-left pixel (OpenCV) or from its corner is
    not stored here: the functions that interpret an ``Intrinsics`` take
    ``pixel_convention="opencv" | "corner"``.

    Every field is a Python number, a numpy array or a torch tensor; arrays broadcast against
    each other to :attr:`batch_shape`. Validated on construction: fx, fy positive and finite;
    width, height positive integers; cx, cy, skew finite. With dask array fields the
    validation runs chunk by chunk when a conversion is computed
    (:func:`camcal.projection_from_intrinsics`).

    >>> K = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
    >>> K.matrix()
    array([[500. ,   0. , 319.5],
           [  0. , 500. , 239.5],
           [  0. ,   0. ,   1. ]])
    """

    fx: Any
    fy: Any
    cx: Any
    cy: Any
    width: Any
    height: Any
    skew: Any = 0.0

    _scalars: ClassVar[tuple[float, ...] | None] = None
    """``(fx, fy, cx, cy, width, height, skew)`` as Python floats when this is one camera of
    valid Python (or numpy scalar) numbers: the input of the scalar fast path of the
    projections (set on construction); ``None`` otherwise."""

    def __init__(self, fx: Any, fy: Any, cx: Any, cy: Any, width: Any, height: Any, skew: Any = 0.0) -> None:
        if (
            type(fx) is float
            and type(fy) is float
            and type(cx) is float
            and type(cy) is float
            and type(skew) is float
            and type(width) is int
            and type(height) is int
        ):
            # the common camera, floats and int pixels: the rules below without conversions
            if (
                0 < fx < _INF
                and 0 < fy < _INF
                and 0 < width <= _EXACT
                and 0 < height <= _EXACT
                and _isfinite(cx + cy + skew)
            ):
                stored = self.__dict__
                stored["fx"], stored["fy"], stored["cx"], stored["cy"] = fx, fy, cx, cy
                stored["width"], stored["height"], stored["skew"] = width, height, skew
                stored["_scalars"] = (fx, fy, cx, cy, float(width), float(height), skew)
                return
        elif SCALAR_TYPES.issuperset((type(fx), type(fy), type(cx), type(cy), type(width), type(height), type(skew))):
            values: tuple[float, ...]
            try:
                values = (float(fx), float(fy), float(cx), float(cy), float(width), float(height), float(skew))
            except OverflowError:  # an int beyond float64: the array path names it
                values = ()
            if values:
                f_x, f_y, c_x, c_y, w, h, s = values
                if (
                    0 < f_x < _INF
                    and 0 < f_y < _INF
                    and 0 < w < _INF
                    and 0 < h < _INF
                    and w.is_integer()
                    and h.is_integer()
                    and _isfinite(c_x + c_y + s)
                ):
                    # one camera of Python or numpy numbers: stored as floats (int pixels)
                    stored = self.__dict__
                    stored["fx"], stored["fy"], stored["cx"], stored["cy"] = f_x, f_y, c_x, c_y
                    stored["width"], stored["height"], stored["skew"] = int(w), int(h), s
                    stored["_scalars"] = values
                    return
        for name, value in (
            ("fx", fx),
            ("fy", fy),
            ("cx", cx),
            ("cy", cy),
            ("width", width),
            ("height", height),
            ("skew", skew),
        ):
            object.__setattr__(self, name, value)
        self._validate()

    def _validate(self) -> None:
        names = [f.name for f in fields(self)]
        given = [getattr(self, name) for name in names]
        if any(map(is_dask, given)):  # lazy: each chunk is validated when it is converted
            return
        xp, arrays = coerce(given, names)
        values = dict(zip(names, arrays, strict=True))
        for name in ("fx", "fy"):
            check_positive(xp, values[name], name)
        for name in ("width", "height"):
            check_whole(xp, values[name], name, positive=True)
        for name in ("cx", "cy", "skew"):
            check_finite(xp, values[name], name)
        for name, original in zip(names, given, strict=True):
            value = as_python(values[name], given=original)
            object.__setattr__(
                self, name, int(value) if name in ("width", "height") and isinstance(value, float) else value
            )

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of all fields (``()`` for one camera)."""
        xp, arrays = coerce([getattr(self, f.name) for f in fields(self)], [f.name for f in fields(self)])
        return tuple(xp.broadcast_arrays(*arrays)[0].shape)

    def matrix(self) -> Array:
        """The camera matrix K, shape ``(*batch_shape, 3, 3)``.

        K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]], in this camera's own pixel convention.
        """
        xp, (fx, fy, cx, cy, skew) = coerce(
            [self.fx, self.fy, self.cx, self.cy, self.skew], ["fx", "fy", "cx", "cy", "skew"]
        )
        entries = {(0, 0): fx, (0, 1): skew, (0, 2): cx, (1, 1): fy, (1, 2): cy, (2, 2): 1.0}
        return assemble(xp, entries, (3, 3), like=fx)

    @classmethod
    def from_matrix(cls, K: Array, width: Any, height: Any) -> Intrinsics:
        """Intrinsics from a camera matrix K of shape ``(*, 3, 3)``.

        K may carry any non-zero homogeneous scale (it is divided by K[2, 2]); its entries
        K[1, 0], K[2, 0], K[2, 1] must be zero.

        >>> import numpy as np
        >>> Intrinsics.from_matrix(np.array([[800, 0, 320], [0, 810, 240], [0, 0, 1]]), 640, 480).fy
        810.0
        """
        xp, (K,) = coerce([K], ["K"])
        check_shape(K, (3, 3), "K")
        scale = K[..., 2, 2]
        check_rule(xp, xp.isfinite(scale) & (scale != 0), scale, "K{}[2, 2]", "be finite and non-zero")
        K = K / scale[..., None, None]
        for i, j in ((1, 0), (2, 0), (2, 1)):
            entry = K[..., i, j]
            check_rule(xp, entry == 0, entry, f"K{{}}[{i}, {j}]", "be zero in a pinhole camera matrix")
        return cls(
            fx=K[..., 0, 0],
            fy=K[..., 1, 1],
            cx=K[..., 0, 2],
            cy=K[..., 1, 2],
            width=width,
            height=height,
            skew=K[..., 0, 1],
        )


def convert_pixel_convention(K: Intrinsics, *, source: str, target: str) -> Intrinsics:
    """The same camera with its principal point expressed in ``target``'s pixel convention.

    cx_target = cx_source - offset(source) + offset(target), likewise cy, where offset is
    :func:`pixel_centre_offset`; focal lengths, skew and size are unchanged.

    >>> K = Intrinsics(fx=500.0, fy=500.0, cx=320.0, cy=240.0, width=640, height=480)
    >>> convert_pixel_convention(K, source="corner", target="opencv").cx
    319.5
    """
    check_intrinsics(K)
    source = check_choice(source, "source", PIXEL_CONVENTIONS)
    target = check_choice(target, "target", PIXEL_CONVENTIONS)
    shift = pixel_centre_offset(target) - pixel_centre_offset(source)
    return Intrinsics(fx=K.fx, fy=K.fy, cx=K.cx + shift, cy=K.cy + shift, width=K.width, height=K.height, skew=K.skew)
