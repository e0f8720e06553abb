"""Clip-space conventions of the graphics APIs, and the named presets.

Every matrix function of camcal takes ``api=`` (a preset name or a :class:`ClipSpace`) and
keyword overrides of its fields. The meaning of each field, the presets and the
specification each follows are in docs/conventions.md, section "Clip space".
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal

from ._backend import as_python, coerce
from ._checks import check_choice, check_flag, check_rule, check_shape
from .errors import CamcalError

__all__ = ["API_PRESETS", "ClipSpace", "clip_space", "detect_clip_space"]

DepthRange = Literal["negative_one_to_one", "zero_to_one"]
NdcY = Literal["up", "down"]
Handedness = Literal["right", "left"]
Origin = Literal["bottom_left", "top_left"]

DEPTH_RANGES: tuple[str, ...] = ("negative_one_to_one", "zero_to_one")
NDC_Y: tuple[str, ...] = ("up", "down")
HANDEDNESS: tuple[str, ...] = ("right", "left")
ORIGINS: tuple[str, ...] = ("bottom_left", "top_left")


def _in_range(value: Any, name: str, low: float, what: str) -> Any:
    """``value`` (a number or a numpy or torch array of real numbers) when it lies in
    [``low``, 1] everywhere; a Python number stays one."""
    xp, (array,) = coerce([value], [name])
    check_rule(xp, (array >= low) & (array <= 1), array, name, f"lie within [{low:g}, 1] ({what})")
    return as_python(array)


@dataclass(frozen=True)
class ClipSpace:
    """Where a projection matrix sends the camera's view volume.

    - ``depth_range``: NDC z of the visible volume, ``"negative_one_to_one"`` (OpenGL's
      default, glm's ``NO``) or ``"zero_to_one"`` (Vulkan, Direct3D, Metal, WebGPU, OpenGL
      with ``glClipControl(..., GL_ZERO_TO_ONE)``; glm's ``ZO``).
    - ``reversed_z``: near plane at the far end of the range (NDC z = 1) and far plane at the
      near end (-1 or 0); with ``"zero_to_one"`` and a float depth buffer this gives nearly
      uniform relative depth precision.
    - ``ndc_y``: ``"up"`` when NDC y = +1 is the top row of the image (OpenGL, Direct3D,
      Metal, WebGPU), ``"down"`` when it is the bottom row (Vulkan).
    - ``handedness``: of the eye (view) space, ``"right"`` = x right, y up, looking down -z
      (OpenGL, glm's ``RH``); ``"left"`` = x right, y up, looking down +z (D3DX ``…LH``,
      glm's ``LH``).
    - ``framebuffer_origin``: where row 0 of the framebuffer lies in window coordinates,
      ``"bottom_left"`` (OpenGL) or ``"top_left"`` (the others). It does not change the matrix
      (``ndc_y`` already says which NDC y is the image top); it says whether a read-back image
      must be flipped to put the top row first (:func:`camcal.image_from_framebuffer`).

    >>> clip_space("vulkan")  # doctest: +NORMALIZE_WHITESPACE
    ClipSpace(depth_range='zero_to_one', reversed_z=False, ndc_y='down', handedness='right',
              framebuffer_origin='top_left')
    """

    depth_range: DepthRange | str = "negative_one_to_one"
    reversed_z: bool = False
    ndc_y: NdcY | str = "up"
    handedness: Handedness | str = "right"
    framebuffer_origin: Origin | str = "bottom_left"

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth_range", check_choice(self.depth_range, "depth_range", DEPTH_RANGES))
        object.__setattr__(self, "ndc_y", check_choice(self.ndc_y, "ndc_y", NDC_Y))
        object.__setattr__(self, "handedness", check_choice(self.handedness, "handedness", HANDEDNESS))
        object.__setattr__(
            self, "framebuffer_origin", check_choice(self.framebuffer_origin, "framebuffer_origin", ORIGINS)
        )
        object.__setattr__(self, "reversed_z", check_flag(self.reversed_z, "reversed_z"))

    @property
    def ndc_depth_near_far(self) -> tuple[float, float]:
        """NDC z of the near and of the far plane, e.g. ``(-1.0, 1.0)`` for OpenGL."""
        low = -1.0 if self.depth_range == "negative_one_to_one" else 0.0
        return (1.0, low) if self.reversed_z else (low, 1.0)

    @property
    def forward_sign(self) -> float:
        """Eye-space z of the viewing direction: ``-1.0`` for a right-handed eye space
        (looking down -z), ``+1.0`` for a left-handed one (looking down +z). A point at eye
        distance d in front of the camera has eye z = forward_sign * d, and clip w = d."""
        return -1.0 if self.handedness == "right" else 1.0

    @property
    def y_sign(self) -> float:
        """``+1.0`` when NDC y = +1 is the image's top row (``ndc_y="up"``), ``-1.0`` when it
        is the bottom row (``ndc_y="down"``, Vulkan)."""
        return 1.0 if self.ndc_y == "up" else -1.0

    def window_depth_from_ndc(self, ndc_depth: Any) -> Any:
        """Window (depth-buffer) value of NDC z under glDepthRange's default [0, 1]:
        (z + 1)/2 for the [-1, 1] range, z itself for [0, 1]. Numbers and arrays (numpy or
        torch) within the NDC depth range; anything else is a :class:`CamcalError`.

        >>> clip_space("opengl").window_depth_from_ndc(0.0)
        0.5
        """
        low = min(self.ndc_depth_near_far)
        return self._window(_in_range(ndc_depth, "ndc_depth", low, f"the NDC depth range {self.depth_range}"))

    def ndc_depth_from_window(self, window_depth: Any) -> Any:
        """NDC z of a window (depth-buffer) value in [0, 1]: the inverse of
        :meth:`window_depth_from_ndc`.

        >>> clip_space("opengl").ndc_depth_from_window(0.5)
        0.0
        """
        return self._ndc(_in_range(window_depth, "window_depth", 0.0, "the depth buffer's range"))

    def _window(self, z: Any) -> Any:
        """:meth:`window_depth_from_ndc` of values already checked (camcal's depth kernels)."""
        return (z + 1.0) / 2.0 if self.depth_range == "negative_one_to_one" else z + 0.0

    def _ndc(self, w: Any) -> Any:
        """:meth:`ndc_depth_from_window` of values already checked (camcal's depth kernels)."""
        return 2.0 * w - 1.0 if self.depth_range == "negative_one_to_one" else w + 0.0

    @property
    def name(self) -> str:
        """A glm-style name that spells out every field, e.g. ``"RH_NO_yup"``: handedness,
        depth range, ``_reversed``, NDC y, and the framebuffer origin when it is not the usual
        one for that depth range and NDC y (bottom-left for ``NO`` with y up, as OpenGL;
        top-left otherwise, as the other APIs). Two clip spaces that differ have different names.

        >>> clip_space("opengl").name, clip_space("opengl", depth_range="zero_to_one").name
        ('RH_NO_yup', 'RH_ZO_yup_bottomleft')
        """
        hand = "RH" if self.handedness == "right" else "LH"
        depth = "NO" if self.depth_range == "negative_one_to_one" else "ZO"
        usual = _usual_origin(self.depth_range, self.ndc_y)
        origin = "" if self.framebuffer_origin == usual else "_" + self.framebuffer_origin.replace("_", "")
        return f"{hand}_{depth}{'_reversed' if self.reversed_z else ''}_y{self.ndc_y}{origin}"

    @property
    def flips_read_back(self) -> bool:
        """True when framebuffer row 0 is the image's bottom row (``framebuffer_origin=
        "bottom_left"``, OpenGL): a read-back image must be flipped to put its top row first."""
        return self.framebuffer_origin == "bottom_left"


def _usual_origin(depth_range: str, ndc_y: str) -> str:
    """Bottom-left for NDC y up with the [-1, 1] range (OpenGL), top-left otherwise."""
    return "bottom_left" if (ndc_y == "up" and depth_range == "negative_one_to_one") else "top_left"


API_PRESETS: dict[str, ClipSpace] = {
    "opengl": ClipSpace("negative_one_to_one", False, "up", "right", "bottom_left"),
    "vulkan": ClipSpace("zero_to_one", False, "down", "right", "top_left"),
    "direct3d": ClipSpace("zero_to_one", False, "up", "left", "top_left"),
    "metal": ClipSpace("zero_to_one", False, "up", "right", "top_left"),
    "webgpu": ClipSpace("zero_to_one", False, "up", "right", "top_left"),
}
"""The clip space of each API, as its specification defines it (docs/conventions.md)."""


def clip_space(
    api: str | ClipSpace = "opengl",
    *,
    depth_range: str | None = None,
    reversed_z: bool | None = None,
    ndc_y: str | None = None,
    handedness: str | None = None,
    framebuffer_origin: str | None = None,
) -> ClipSpace:
    """The :class:`ClipSpace` of preset ``api`` (or a given one), with explicit overrides.

    >>> clip_space("metal", reversed_z=True).name
    'RH_ZO_reversed_yup'
    """
    base = API_PRESETS.get(api) if type(api) is str else None
    if base is None:
        base = api if isinstance(api, ClipSpace) else API_PRESETS[check_choice(api, "api", tuple(API_PRESETS))]
    overridden = (depth_range, reversed_z, ndc_y, handedness, framebuffer_origin)
    if all(value is None for value in overridden):
        return base  # frozen: the preset (or the given space) itself, not a copy
    overrides = {
        "depth_range": depth_range,
        "reversed_z": reversed_z,
        "ndc_y": ndc_y,
        "handedness": handedness,
        "framebuffer_origin": framebuffer_origin,
    }
    return replace(base, **{k: v for k, v in overrides.items() if v is not None})  # type: ignore[arg-type]


def detect_clip_space(P: object, *, depth_range: str, framebuffer_origin: str | None = None) -> ClipSpace:
    """The :class:`ClipSpace` one perspective matrix ``P`` (4, 4) was built for (numpy or
    torch; a batch is refused: its matrices need not agree).

    Told apart from the matrix alone (given w > 0 in front of the camera and f_x, f_y > 0):
    the handedness (sign of P[3, 2]), NDC y up or down (sign of P[1, 1] relative to it) and
    forward or reversed depth (sign of P[2, 3] relative to it). The depth range cannot be:
    a forward [-1, 1] matrix is also a valid [0, 1] matrix with another near plane (and the
    reverse), so it must be given (docs/conventions.md, "Clip space"). ``framebuffer_origin``
    does not change a matrix; by default it is bottom-left for NDC y up with the [-1, 1]
    range (OpenGL) and top-left otherwise.

    >>> import camcal
    >>> K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    >>> P = camcal.projection_from_intrinsics(K, 0.1, 10.0, api=clip_space("vulkan", reversed_z=True))
    >>> detect_clip_space(P, depth_range="zero_to_one").name
    'RH_ZO_reversed_ydown'
    """
    from ._backend import coerce

    depth = check_choice(depth_range, "depth_range", DEPTH_RANGES)
    xp, (M,) = coerce([P], ["P"])
    check_shape(M, (4, 4), "P", batched=False)
    check_rule(xp, xp.isfinite(M), M, "P", "have finite entries")
    entries = {(i, j): float(M[i, j]) for i, j in ((0, 0), (1, 1), (2, 3), (3, 2))}
    w = entries[3, 2]
    if w == 0:
        raise CamcalError("P[3, 2] must be non-zero in a perspective matrix (a zero there is an orthographic matrix)")
    if entries[0, 0] == 0 or entries[1, 1] == 0 or entries[2, 3] == 0:
        raise CamcalError("P[0, 0], P[1, 1] and P[2, 3] must be non-zero in a perspective matrix")
    # scale so that w = +distance: the sign of P[0, 0] then fixes the overall sign
    scale = 1.0 if entries[0, 0] > 0 else -1.0
    handedness = "right" if scale * w < 0 else "left"
    ndc_y = "up" if scale * entries[1, 1] > 0 else "down"
    reversed_z = scale * entries[2, 3] > 0
    if framebuffer_origin is None:
        framebuffer_origin = _usual_origin(depth, ndc_y)
    return ClipSpace(depth, reversed_z, ndc_y, handedness, framebuffer_origin)
