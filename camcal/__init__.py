"""camcal: camera calibration ⇄ render projection matrices, exactly.

Conventions are defined once, in docs/conventions.md; every function names the ones it uses.
"""

from .conventions import API_PRESETS, ClipSpace, clip_space
from .depth import (
    depth_buffer_from_distance,
    distance_from_depth_buffer,
    distance_from_ndc_depth,
    ndc_depth_from_distance,
)
from .errors import CamcalError
from .frustum import Frustum, Ortho, ortho
from .interop import from_kornia, to_kornia
from .intrinsics import Intrinsics, convert_pixel_convention, pixel_centre_offset
from .layout import flatten, matrix_for_layout, shader_literal
from .projection import (
    frustum_from_intrinsics,
    intrinsics_from_frustum,
    intrinsics_from_projection,
    projection_from_intrinsics,
)
from .verification import Verification, synthetic_points, verify
from .viewport import ndc_from_pixel, pixel_from_ndc

__all__ = [
    "API_PRESETS",
    "CamcalError",
    "ClipSpace",
    "Frustum",
    "Intrinsics",
    "Ortho",
    "Verification",
    "clip_space",
    "convert_pixel_convention",
    "depth_buffer_from_distance",
    "distance_from_depth_buffer",
    "distance_from_ndc_depth",
    "flatten",
    "from_kornia",
    "frustum_from_intrinsics",
    "intrinsics_from_frustum",
    "intrinsics_from_projection",
    "matrix_for_layout",
    "ndc_depth_from_distance",
    "ndc_from_pixel",
    "ortho",
    "pixel_centre_offset",
    "pixel_from_ndc",
    "projection_from_intrinsics",
    "shader_literal",
    "synthetic_points",
    "to_kornia",
    "verify",
]
