"""Calibration file formats ⇄ :class:`Camera` records (OpenCV pixel convention).

Formats (docs/formats.md): ``opencv`` (cv::FileStorage YAML/XML/JSON), ``ros``
(CameraInfo YAML), ``colmap`` (cameras.txt, images.txt), ``nerf`` (transforms.json),
``blender`` (camera parameters as JSON), ``kitti`` and ``middlebury`` (read only),
``camcal`` (camcal's own JSON), ``llff`` (poses_bounds.npy), ``kalibr`` (camchain.yaml),
``ros_ini`` (ROS INI), ``gaussian_splatting`` (3DGS cameras.json), ``open3d`` (Open3D camera
JSON), ``metashape`` (Agisoft Metashape XML, read only) and ``intrinsics_table`` (bare
intrinsics, cameras.csv or an (N, 6) / (N, 7) cameras.npy, read only).

>>> import camcal.formats as formats
>>> formats.FORMATS  # doctest: +NORMALIZE_WHITESPACE
('opencv', 'ros', 'colmap', 'nerf', 'blender', 'kitti', 'middlebury', 'camcal',
 'llff', 'kalibr', 'ros_ini', 'gaussian_splatting', 'open3d', 'metashape',
 'intrinsics_table')

A file may hold several cameras: :func:`load_all` always returns a list, :func:`load`
returns the single camera (or the one named ``name=``), :func:`load_batch` every camera
as one :class:`CameraBatch` of arrays. Every reading problem raises
:class:`camcal.CamcalError` naming the file, key or line, and the problem.

cv2 and PyYAML are imported only by the functions that need them, and each format's module
on first use: the names below load lazily (PEP 562, :mod:`camcal._lazy`, as :mod:`camcal`'s),
so ``import camcal.formats.camcal_json`` does not import every other format.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .. import _lazy

__all__ = [
    "DISTORTION_MODELS",
    "FORMATS",
    "MAX_FILE_BYTES",
    "WRITABLE_FORMATS",
    "BlenderCamera",
    "Camera",
    "CameraBatch",
    "Distortion",
    "DistortionIgnoredWarning",
    "PrincipalPointIgnoredWarning",
    "UnreadDataWarning",
    "blender_from_intrinsics",
    "describe",
    "detect_format",
    "dumps",
    "intrinsics_from_blender",
    "load",
    "load_all",
    "load_batch",
    "save",
    "warn_distortion_ignored",
]

if TYPE_CHECKING:
    from ._api import FORMATS, WRITABLE_FORMATS, detect_format, dumps, load, load_all, save
    from ._batch import CameraBatch, load_batch
    from ._describe import describe
    from ._io import MAX_FILE_BYTES
    from ._pinhole import PrincipalPointIgnoredWarning
    from ._record import (
        DISTORTION_MODELS,
        Camera,
        Distortion,
        DistortionIgnoredWarning,
        UnreadDataWarning,
        warn_distortion_ignored,
    )
    from .blender import BlenderCamera, blender_from_intrinsics, intrinsics_from_blender


_LOCATIONS, __getattr__, __dir__ = _lazy.lazy_package(__name__, __file__, globals(), __all__)
