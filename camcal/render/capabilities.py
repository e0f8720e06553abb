"""Which backend can draw which clip space, into which depth buffer.

The rules (docs/rendering.md, "Which backend runs which API"):

- **opengl** draws every clip space: ``glClipControl`` gives both NDC depth ranges and
  both window-y directions, and the read-back is flipped when the clip space's
  framebuffer origin is bottom-left.
- **vulkan** draws NDC depth [0, 1] with NDC y down (its viewport transform puts NDC
  y = -1 on the first framebuffer row, the image top).
- **webgpu** draws NDC depth [0, 1] with NDC y up (NDC y = +1 on the first row).

Handedness changes only the eye frame the scene is built in and reversed Z only the depth
clear value and comparison, so both run everywhere. A preset drawn on another API's
backend (direct3d or metal on webgpu, vulkan on opengl) is verified *by convention*.

Depth buffers, by :data:`camcal.DEPTH_FORMATS` name: every backend attaches ``"unorm16"``
and ``"float32"``; ``"unorm24"`` is attached by opengl (``GL_DEPTH_COMPONENT24``) and
vulkan (``X8_D24_UNORM_PACK32`` or ``D24_UNORM_S8_UINT``, where the device has one), not
by webgpu, whose ``depth24plus`` cannot be copied out of a texture (WebGPU spec,
"Depth-stencil formats").
"""

from __future__ import annotations

from .._checks import check_choice
from ..conventions import API_PRESETS, ClipSpace, clip_space
from ..depth import DEPTH_FORMATS
from ..errors import CamcalError
from ._common import BACKENDS

__all__ = [
    "DEPTH_FORMATS_OF",
    "backends_for",
    "by_convention",
    "check_backend",
    "check_depth_format",
    "clip_space_refusal",
    "depth_format_refusal",
]

# The fixed clip conventions of each backend's pipeline: NDC depth range and NDC y.
_PIPELINE_CLIP = {"vulkan": ("zero_to_one", "down"), "webgpu": ("zero_to_one", "up")}

DEPTH_FORMATS_OF: dict[str, tuple[str, ...]] = {
    "opengl": DEPTH_FORMATS,
    "vulkan": DEPTH_FORMATS,
    "webgpu": ("unorm16", "float32"),
}
"""The depth formats each backend can attach (a Vulkan device may lack a 24-bit one; it
is then refused when the backend starts)."""

_DEPTH_FORMAT_WHY = {("webgpu", "unorm24"): "WebGPU's 24-bit depth24plus cannot be copied out of a texture"}


def clip_space_refusal(backend: str, space: ClipSpace) -> str | None:
    """Why ``backend`` cannot draw ``space``; None when it can."""
    if backend not in _PIPELINE_CLIP:  # opengl: glClipControl gives both ranges, both origins
        return None
    depth_range, ndc_y = _PIPELINE_CLIP[backend]
    if space.depth_range != depth_range:
        return f"the {backend} backend's NDC depth range is [0, 1] only; got depth_range = {space.depth_range!r}"
    if space.ndc_y != ndc_y:
        return (
            f"the {backend} backend's NDC y points {ndc_y} the image (its API's clip space); "
            f"got ndc_y = {space.ndc_y!r}"
        )
    return None


def depth_format_refusal(backend: str, depth_format: str, attachable: tuple[str, ...] | None = None) -> str | None:
    """Why ``backend`` cannot attach a ``depth_format`` buffer; None when it can.

    ``attachable``: what the started backend reported (default :data:`DEPTH_FORMATS_OF`).
    """
    able = DEPTH_FORMATS_OF[backend] if attachable is None else attachable
    if depth_format in able:
        return None
    why = _DEPTH_FORMAT_WHY.get((backend, depth_format), "the device has no such depth attachment")
    return (
        f"the {backend} backend cannot attach a {depth_format!r} depth buffer ({why}); "
        f"it can attach {' or '.join(map(repr, able))}"
    )


def check_depth_format(backend: str, depth_format: str, attachable: tuple[str, ...] | None = None) -> str:
    """The lower-cased ``depth_format`` if ``backend`` can attach it, else a
    :class:`CamcalError` naming the formats it can.

    >>> check_depth_format("webgpu", "unorm24")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: depth_format 'unorm24': the webgpu backend cannot attach ... 'unorm16' or 'float32'
    """
    depth_format = check_choice(depth_format, "depth_format", DEPTH_FORMATS)
    refusal = depth_format_refusal(backend, depth_format, attachable)
    if refusal is not None:
        raise CamcalError(f"depth_format {depth_format!r}: {refusal}")
    return depth_format


def _preset_name(api: str | ClipSpace) -> str | None:
    return None if isinstance(api, ClipSpace) else check_choice(api, "api", tuple(API_PRESETS))


def backends_for(api: str | ClipSpace = "opengl", depth_format: str | None = None) -> tuple[str, ...]:
    """The backends that can draw clip space ``api`` (and attach ``depth_format``, when
    given): its own API's backend first, OpenGL last.

    >>> backends_for("vulkan"), backends_for("direct3d"), backends_for("opengl")
    (('vulkan', 'opengl'), ('webgpu', 'opengl'), ('opengl',))
    >>> backends_for("webgpu", depth_format="unorm24")
    ('opengl',)
    """
    name, space = _preset_name(api), clip_space(api)
    if depth_format is not None:
        depth_format = check_choice(depth_format, "depth_format", DEPTH_FORMATS)
    able = [
        b
        for b in BACKENDS
        if clip_space_refusal(b, space) is None
        and (depth_format is None or depth_format_refusal(b, depth_format) is None)
    ]
    return tuple(sorted(able, key=lambda b: (b != name, b == "opengl", BACKENDS.index(b))))


def check_backend(backend: str, *, api: str | ClipSpace = "opengl", action: str = "check") -> str:
    """The lower-cased ``backend`` if it can draw clip space ``api``, else a
    :class:`CamcalError` saying why and naming the backends that can (``action``: the verb
    of the message, ``"check"`` or ``"draw"``).

    >>> check_backend("vulkan", api="opengl")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: cannot check api 'opengl' (...) on the vulkan backend: ...; backends that can: opengl
    """
    backend = check_choice(backend, "backend", BACKENDS)
    space = clip_space(api)
    refusal = clip_space_refusal(backend, space)
    if refusal is not None:
        name = _preset_name(api)
        label = f"api {name!r} ({space.name})" if name else f"clip space {space.name}"
        raise CamcalError(
            f"cannot {action} {label} on the {backend} backend: {refusal}; "
            f"backends that can: {' or '.join(backends_for(space))}"
        )
    return backend


def by_convention(api_name: str | None, backend: str) -> bool:
    """True when preset ``api_name`` runs on another API's backend (e.g. direct3d on webgpu).

    >>> by_convention("direct3d", "webgpu"), by_convention("vulkan", "vulkan"), by_convention(None, "opengl")
    (True, False, False)
    """
    return api_name is not None and api_name != backend
