"""camcal: camera calibration ⇄ render projection matrices, exactly.

Conventions are defined once, in docs/conventions.md; every function names the ones it uses.
"""

from .camera_matrix import camera_matrix_from_intrinsics, intrinsics_from_camera_matrix
from .conventions import API_PRESETS, ClipSpace, clip_space, detect_clip_space
from .depth import (
    DEPTH_FORMATS,
    depth_buffer_from_distance,
    depth_resolution,
    distance_from_depth_buffer,
    distance_from_ndc_depth,
    ndc_depth_from_distance,
)
from .errors import CamcalError
from .frustum import Frustum, Ortho, ortho
from .interop import from_kornia, to_kornia
from .intrinsics import Intrinsics, convert_pixel_convention, pixel_centre_offset
from .layout import flatten, matrix_for_layout, shader_literal
from .poses import (
    eye_from_opencv,
    extrinsics_from_pose,
    extrinsics_from_view,
    pose_from_extrinsics,
    quaternion_from_rotation,
    rotation_from_quaternion,
    rotation_from_rvec,
    rvec_from_rotation,
    view_from_extrinsics,
)
from .projection import (
    frustum_from_intrinsics,
    intrinsics_from_frustum,
    intrinsics_from_projection,
    projection_from_intrinsics,
)
from .regions import crop_intrinsics, scale_intrinsics, tile_intrinsics
from .verification import Verification, synthetic_points, verify
from .view_projection import view_projection_from_camera
from .viewport import ndc_from_pixel, pixel_from_ndc

_FORMATS_NAMES = ("Camera", "Distortion", "DistortionIgnoredWarning", "load", "load_all", "save")


def __getattr__(name: str) -> object:
    """The calibration-file API (``camcal.load`` …) loads camcal.formats on first use."""
    if name in _FORMATS_NAMES:
        from . import formats

        return getattr(formats, name)
    raise AttributeError(f"module 'camcal' has no attribute {name!r}")


__all__ = [
    "API_PRESETS",
    "CamcalError",
    "Camera",
    "ClipSpace",
    "DEPTH_FORMATS",
    "Distortion",
    "DistortionIgnoredWarning",
    "Frustum",
    "Intrinsics",
    "Ortho",
    "Verification",
    "camera_matrix_from_intrinsics",
    "clip_space",
    "convert_pixel_convention",
    "crop_intrinsics",
    "depth_buffer_from_distance",
    "depth_resolution",
    "detect_clip_space",
    "distance_from_depth_buffer",
    "distance_from_ndc_depth",
    "extrinsics_from_pose",
    "extrinsics_from_view",
    "eye_from_opencv",
    "flatten",
    "from_kornia",
    "frustum_from_intrinsics",
    "intrinsics_from_camera_matrix",
    "intrinsics_from_frustum",
    "intrinsics_from_projection",
    "load",
    "load_all",
    "matrix_for_layout",
    "ndc_depth_from_distance",
    "ndc_from_pixel",
    "ortho",
    "pixel_centre_offset",
    "pixel_from_ndc",
    "pose_from_extrinsics",
    "projection_from_intrinsics",
    "quaternion_from_rotation",
    "rotation_from_quaternion",
    "rotation_from_rvec",
    "rvec_from_rotation",
    "save",
    "scale_intrinsics",
    "shader_literal",
    "synthetic_points",
    "tile_intrinsics",
    "to_kornia",
    "verify",
    "view_from_extrinsics",
    "view_projection_from_camera",
]
