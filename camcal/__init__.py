"""camcal: camera calibration ⇄ render projection matrices, exactly.

Conventions are defined once, in docs/conventions.md; every function names the ones it uses.

The public API is listed once, in ``__all__`` below, and each name's module once, in the
``TYPE_CHECKING`` imports (which linters and type checkers read). At run time the imports
are not executed: ``__getattr__`` loads a module on first use of one of its names (PEP 562,
:mod:`camcal._lazy`, shared with :mod:`camcal.formats`), so ``import camcal`` costs almost
nothing beyond numpy, and the CLI starts fast. The name → module table is read from those
import lines, once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import _lazy

__all__ = [
    "API_PRESETS",
    "DEPTH_FORMATS",
    "CamcalError",
    "Camera",
    "CameraBatch",
    "ClipSpace",
    "DatasetReport",
    "DistortedRender",
    "DistortedRenderCheck",
    "Distortion",
    "DistortionIgnoredWarning",
    "Frustum",
    "Intrinsics",
    "Ortho",
    "PrincipalPointIgnoredWarning",
    "SparsePoints",
    "UnreadDataWarning",
    "Verification",
    "camera_projection_from_intrinsics",
    "check_dataset",
    "check_distorted_render",
    "clip_space",
    "convert_pixel_convention",
    "crop_intrinsics",
    "depth_buffer_from_distance",
    "depth_resolution",
    "detect_clip_space",
    "distance_from_depth_buffer",
    "distance_from_ndc_depth",
    "distorted_render",
    "distortion_shader",
    "extrinsics_from_pose",
    "extrinsics_from_view",
    "eye_from_opencv",
    "flatten_matrix",
    "from_kornia",
    "frustum_from_intrinsics",
    "get_num_threads",
    "image_from_framebuffer",
    "intrinsics_from_camera_projection",
    "intrinsics_from_frustum",
    "intrinsics_from_projection",
    "load",
    "load_all",
    "load_batch",
    "load_colmap_points",
    "matrix_for_layout",
    "matrix_from_memory",
    "ndc_depth_from_distance",
    "ndc_from_pixel",
    "ortho",
    "pixel_centre_offset",
    "pixel_from_ndc",
    "pixels_from_points",
    "plot_cameras",
    "pose_from_extrinsics",
    "projection_from_intrinsics",
    "quaternion_from_rotation",
    "rays_from_pixels",
    "rotation_from_quaternion",
    "rotation_from_rvec",
    "rvec_from_rotation",
    "save",
    "scale_intrinsics",
    "set_num_threads",
    "shader_literal",
    "synthetic_points",
    "tile_intrinsics",
    "to_kornia",
    "undistort_camera",
    "undistort_maps",
    "verify",
    "view_from_extrinsics",
    "view_projection_from_camera",
    "write_st_map",
]

if TYPE_CHECKING:
    from .camera_projection import camera_projection_from_intrinsics, intrinsics_from_camera_projection
    from .conventions import API_PRESETS, ClipSpace, clip_space, detect_clip_space
    from .dataset_check import DatasetReport, check_dataset
    from .depth import (
        DEPTH_FORMATS,
        depth_buffer_from_distance,
        depth_resolution,
        distance_from_depth_buffer,
        distance_from_ndc_depth,
        ndc_depth_from_distance,
    )
    from .errors import CamcalError
    from .formats import (
        Camera,
        CameraBatch,
        Distortion,
        DistortionIgnoredWarning,
        PrincipalPointIgnoredWarning,
        UnreadDataWarning,
        load,
        load_all,
        load_batch,
        save,
    )
    from .formats.colmap_points import SparsePoints, load_colmap_points
    from .frustum import Frustum, Ortho, ortho
    from .interop import from_kornia, to_kornia
    from .intrinsics import Intrinsics, convert_pixel_convention, pixel_centre_offset
    from .layout import flatten_matrix, matrix_for_layout, matrix_from_memory, shader_literal
    from .lens import pixels_from_points, rays_from_pixels
    from .lens_check import DistortedRenderCheck, check_distorted_render
    from .lens_render import DistortedRender, distorted_render
    from .lens_shader import distortion_shader, write_st_map
    from .poses import (
        extrinsics_from_pose,
        extrinsics_from_view,
        eye_from_opencv,
        pose_from_extrinsics,
        view_from_extrinsics,
    )
    from .projection import (
        frustum_from_intrinsics,
        intrinsics_from_frustum,
        intrinsics_from_projection,
        projection_from_intrinsics,
    )
    from .regions import crop_intrinsics, scale_intrinsics, tile_intrinsics
    from .rotations import quaternion_from_rotation, rotation_from_quaternion, rotation_from_rvec, rvec_from_rotation
    from .show import plot_cameras
    from .threads import get_num_threads, set_num_threads
    from .undistort import undistort_camera, undistort_maps
    from .verification import Verification, synthetic_points, verify
    from .view_projection import view_projection_from_camera
    from .viewport import image_from_framebuffer, ndc_from_pixel, pixel_from_ndc


_LOCATIONS, __getattr__, __dir__ = _lazy.lazy_package(__name__, __file__, globals(), __all__)
