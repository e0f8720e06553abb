"""The record every format reads into and writes from: :class:`Camera` and :class:`Distortion`."""

from __future__ import annotations

import math
import unicodedata
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._backend import Array
from .._checks import (
    check_choice,
    check_instance,
    check_rotation,
    check_scene_bounds,
    excerpt,
    real_array,
)
from ..conventions import ClipSpace
from ..errors import CamcalError
from ..intrinsics import Intrinsics
from ..projection import projection_from_intrinsics
from ..view_projection import view_projection_from_camera

__all__ = [
    "DISTORTION_MODELS",
    "MAX_NAME_CHARS",
    "Camera",
    "Distortion",
    "DistortionIgnoredWarning",
    "UnreadDataWarning",
    "camera_records",
    "check_name",
    "read_only",
    "warn_distortion_ignored",
]

DISTORTION_MODELS: dict[str, tuple[str, ...]] = {
    # OpenCV's cv::calibrateCamera models; the ROS names where ROS has one.
    "plumb_bob": ("k1", "k2", "p1", "p2", "k3"),
    "rational_polynomial": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
    "thin_prism": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4"),
    "tilted": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "tau_x", "tau_y"),
    # OpenCV's cv::fisheye model (ROS "equidistant", COLMAP OPENCV_FISHEYE).
    "equidistant": ("k1", "k2", "k3", "k4"),
    # COLMAP models that OpenCV does not have.
    "fov": ("omega",),
    "thin_prism_fisheye": ("k1", "k2", "p1", "p2", "k3", "k4", "sx1", "sy1"),
}
"""Distortion model name → coefficient names, in the order the coefficients are stored."""

_FISHEYE_MODELS = ("equidistant", "fov", "thin_prism_fisheye")

_UNPRINTABLE = frozenset({"Cc", "Cs", "Zl", "Zp"})
MAX_NAME_CHARS = 1024
"""The longest camera or image name camcal reads or writes (characters)."""


class UnreadDataWarning(UserWarning):
    """A calibration file holds numeric data under a key camcal does not read.

    Raised for matrices and number lists under unknown keys (an OpenCV file's
    ``lens_params``, a KITTI raw file's appended ``P2``): if the key holds part of the
    camera, the record is missing it. Keys the calibration tools write that are not camera
    parameters (per-view reprojection errors, image points, stereo rectification) do not
    warn.
    """


def check_name(name: object, what: str = "name") -> str:
    """``name`` if it is a string every format can store and read back unchanged.

    A name must be non-empty text of at most :data:`MAX_NAME_CHARS` characters with no
    control characters (C0 such as a newline or tab, ``\\x7f``, C1 such as ``\\x85``), no
    line or paragraph separators (U+2028, U+2029) and no lone surrogates, so that it encodes
    as UTF-8 and every format stores it on one line and reads it back unchanged.

    >>> check_name("cam0")
    'cam0'
    >>> check_name("a\\x85b")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: name must be printable text; got 'a\\x85b' (character U+0085 at index 1)
    """
    if not isinstance(name, str):
        raise CamcalError(f"{what} must be a string or None; got {excerpt(name)}")
    if not name:
        raise CamcalError(f"{what} must not be empty")
    if len(name) > MAX_NAME_CHARS:
        raise CamcalError(f"{what} must be at most {MAX_NAME_CHARS} characters; got {excerpt(name)}")
    odd_at = next((i for i, c in enumerate(name) if unicodedata.category(c) in _UNPRINTABLE), None)
    if odd_at is not None:
        index, odd = odd_at, name[odd_at]
        raise CamcalError(
            f"{what} must be printable text; got {excerpt(name)} (character U+{ord(odd):04X} at index {index})"
        )
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:  # pragma: no cover - surrogates are refused above
        raise CamcalError(f"{what} must be encodable as UTF-8; got {excerpt(name)}") from None
    return name


class DistortionIgnoredWarning(UserWarning):
    """A calibration's lens distortion was dropped because the target cannot express it.

    A projection matrix (and a Blender camera) is a pure pinhole: it is exact only for
    undistorted images.
    """


@dataclass(frozen=True)
class Distortion:
    """A lens distortion model and its coefficients, in OpenCV's order.

    ``model`` is one of :data:`DISTORTION_MODELS` (as OpenCV and ROS spell them:
    ``"plumb_bob"`` k1 k2 p1 p2 k3, ``"rational_polynomial"`` k1 k2 p1 p2 k3 k4 k5 k6,
    ``"thin_prism"`` + s1..s4, ``"tilted"`` + τx τy, ``"equidistant"`` k1..k4 of
    cv::fisheye; COLMAP's ``"fov"`` and ``"thin_prism_fisheye"``). A plumb_bob vector of
    4 coefficients (no k3) is padded with k3 = 0.

    >>> Distortion("plumb_bob", (-0.1, 0.01, 0.0, 0.0)).coefficients
    (-0.1, 0.01, 0.0, 0.0, 0.0)
    """

    model: str
    coefficients: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", check_choice(self.model, "distortion model", tuple(DISTORTION_MODELS)))
        names = DISTORTION_MODELS[self.model]
        try:
            values = None if isinstance(self.coefficients, str) else list(self.coefficients)
        except TypeError:  # None, a number, a 0-d array
            values = None
        if values is None:
            got = excerpt(self.coefficients)
            raise CamcalError(f"distortion coefficients must be a sequence of numbers; got {got}")
        if self.model == "plumb_bob" and len(values) == 4:
            values.append(0.0)
        if len(values) != len(names):
            raise CamcalError(
                f"distortion model {excerpt(self.model)} has {len(names)} coefficients "
                f"({' '.join(names)}); got {len(self.coefficients)}"
            )
        checked = []
        for name, value in zip(names, values, strict=True):
            if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
                raise CamcalError(f"distortion coefficient {name} must be a number; got {excerpt(value)}")
            if not math.isfinite(value):
                raise CamcalError(f"distortion coefficient {name} must be finite; got {excerpt(value)}")
            checked.append(float(value))
        object.__setattr__(self, "coefficients", tuple(checked))

    @property
    def is_zero(self) -> bool:
        """True when the model reduces to a pure pinhole: every coefficient is zero.

        Never true for ``"equidistant"``, ``"fov"`` and ``"thin_prism_fisheye"``: these are
        fisheye projections, not a pinhole, even with zero coefficients.
        """
        return self.model not in _FISHEYE_MODELS and not any(self.coefficients)

    def named(self) -> dict[str, float]:
        """The coefficients by name, e.g. ``{"k1": -0.1, "k2": 0.01, ...}``."""
        return dict(zip(DISTORTION_MODELS[self.model], self.coefficients, strict=True))


@dataclass(frozen=True, eq=False)
class Camera:
    """One calibrated camera as a file describes it.

    Attributes:
        intrinsics: one camera's :class:`~camcal.Intrinsics` in the OpenCV pixel convention
            ((0, 0) is the centre of the top-left pixel), whatever the file's convention was.
        distortion: the lens distortion, or None when the file has none. A file with an
            all-zero distortion vector keeps it (``distortion.is_zero``), so "no distortion
            in the file" (``distortion_state == "absent"``) and "all coefficients zero"
            (``"zero"``) stay apart and the file writes back the same.
        rotation: world-to-camera rotation of the OpenCV extrinsics, shape (3, 3), or None.
        translation: world-to-camera translation, shape (3,), or None; given together with
            ``rotation``: ``x_camera = rotation @ x_world + translation``.
        name: the camera's or image's name in the file (COLMAP image name, NeRF file_path,
            ROS camera_name), or None.
        source_format: the format the record was read from (one of
            :data:`camcal.formats.FORMATS`), or None for a record built in code.
        near, far: the scene depth bounds the file gives for this image (LLFF's
            poses_bounds.npy), camera-frame distances with 0 < near < far, or None.

    >>> from camcal import Intrinsics
    >>> Camera(Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)).has_pose
    False
    """

    intrinsics: Intrinsics
    distortion: Distortion | None = None
    rotation: np.ndarray | None = field(default=None)
    translation: np.ndarray | None = field(default=None)
    name: str | None = None
    source_format: str | None = None
    near: float | None = None
    far: float | None = None

    def __post_init__(self) -> None:
        check_instance(self.intrinsics, Intrinsics, "intrinsics")
        if self.intrinsics.batch_shape != ():
            raise CamcalError(f"a Camera holds one camera; got intrinsics of batch shape {self.intrinsics.batch_shape}")
        check_instance(self.distortion, Distortion, "distortion", optional=True)
        if (self.rotation is None) != (self.translation is None):
            raise CamcalError("rotation and translation must be given together (or neither)")
        if self.rotation is not None:
            rotation = _frozen_array(self.rotation, (3, 3), "rotation")
            check_rotation(np, rotation, "rotation")
            object.__setattr__(self, "rotation", rotation)
            object.__setattr__(self, "translation", _frozen_array(self.translation, (3,), "translation"))
        if self.name is not None:
            check_name(self.name)
        if self.source_format is not None:
            from ._api import FORMATS

            object.__setattr__(self, "source_format", check_choice(self.source_format, "source_format", FORMATS))
        if (self.near is None) != (self.far is None):
            raise CamcalError("near and far must be given together (or neither)")
        if self.near is not None:
            near, far = check_scene_bounds(self.near, self.far)
            for name, value in (("near", near), ("far", far)):
                if value.ndim:
                    raise CamcalError(f"a Camera's {name} is one number; got {name} = {excerpt(getattr(self, name))}")
            object.__setattr__(self, "near", float(near))
            object.__setattr__(self, "far", float(far))

    @property
    def has_pose(self) -> bool:
        """True when the record carries extrinsics (``rotation`` and ``translation``)."""
        return self.rotation is not None

    @property
    def distortion_state(self) -> str:
        """``"absent"`` (the file holds no distortion), ``"zero"`` (it holds a pinhole model
        whose coefficients are all zero) or ``"distorted"`` (a non-zero coefficient, or a
        fisheye model, which is never a pinhole).

        >>> from camcal import Intrinsics
        >>> K = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
        >>> Camera(K).distortion_state, Camera(K, Distortion("plumb_bob", (0.0,) * 5)).distortion_state
        ('absent', 'zero')
        """
        if self.distortion is None:
            return "absent"
        return "zero" if self.distortion.is_zero else "distorted"

    @property
    def is_distorted(self) -> bool:
        """True when the record has a distortion with a non-zero coefficient."""
        return self.distortion is not None and not self.distortion.is_zero

    def projection(self, near: Any, far: Any, *, api: str | ClipSpace = "opengl") -> Array:
        """The render projection matrix of this camera (:func:`camcal.projection_from_intrinsics`);
        warns :class:`DistortionIgnoredWarning` when the lens is distorted.

        >>> from camcal import Intrinsics
        >>> Camera(Intrinsics(100.0, 100.0, 49.5, 49.5, 100, 100)).projection(1.0, 3.0)[2].tolist()
        [0.0, 0.0, -2.0, -3.0]
        """
        warn_distortion_ignored(self)
        return projection_from_intrinsics(self.intrinsics, near, far, pixel_convention="opencv", api=api)

    def view_projection(self, near: Any, far: Any, *, api: str | ClipSpace = "opengl") -> Array:
        """P · V of this posed camera (:func:`camcal.view_projection_from_camera`); warns as
        :meth:`projection` does, raises :class:`CamcalError` for a record without a pose.

        >>> from camcal import Intrinsics
        >>> K = Intrinsics(100.0, 100.0, 49.5, 49.5, 100, 100)
        >>> Camera(K, rotation=np.eye(3), translation=np.zeros(3)).view_projection(1.0, 3.0).shape
        (4, 4)
        """
        if self.rotation is None or self.translation is None:  # not self.has_pose
            raise CamcalError(f"{self.name or 'the camera'} has no pose (rotation, translation) for a view matrix")
        warn_distortion_ignored(self)
        return view_projection_from_camera(
            self.intrinsics, self.rotation, self.translation, near, far, pixel_convention="opencv", api=api
        )


def read_only(array: np.ndarray) -> np.ndarray:
    """``array``, made read-only: the arrays a frozen record or batch holds are its own copies
    and cannot change under it.

    >>> read_only(np.zeros(2)).flags.writeable
    False
    """
    array.setflags(write=False)
    return array


def _frozen_array(value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    return read_only(real_array(value, name, shape, batched=False, finite=True))


def camera_records(cameras: Camera | Sequence[Camera], empty: str) -> list[Camera]:
    """``cameras`` (one :class:`Camera` or a sequence of them) as a non-empty list, refused
    with ``empty`` when there are none or naming the first item that is not a Camera.

    >>> camera_records([], "no cameras to write")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: no cameras to write
    """
    try:
        records = [cameras] if isinstance(cameras, Camera) else list(cameras)
    except TypeError:  # not iterable
        raise CamcalError(
            f"cameras must be a camcal.Camera or a sequence of them; got {type(cameras).__name__}"
        ) from None
    if not records:
        raise CamcalError(empty)
    for index, record in enumerate(records):
        check_instance(record, Camera, f"cameras[{index}]")
    return records


def warn_distortion_ignored(camera: Camera, target: str = "a projection matrix", stacklevel: int = 2) -> None:
    """Warn :class:`DistortionIgnoredWarning` when ``camera`` has non-zero lens distortion.

    Call it wherever a record becomes something that cannot express distortion (a render
    projection matrix, a Blender camera). Nothing happens for an undistorted camera.

    >>> import warnings
    >>> from camcal import Intrinsics
    >>> K = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warn_distortion_ignored(Camera(K, Distortion("plumb_bob", (-0.2, 0.05, 0, 0, 0))))
    >>> caught[0].category.__name__
    'DistortionIgnoredWarning'
    """
    check_instance(camera, Camera, "camera")
    check_instance(target, str, "target")
    if not camera.is_distorted:
        return
    assert camera.distortion is not None
    named = ", ".join(f"{k}={v:.6g}" for k, v in camera.distortion.named().items() if v)
    who = f"camera {excerpt(camera.name)}" if camera.name else "the camera"
    warnings.warn(
        f"{who} has {camera.distortion.model} lens distortion ({named}) that {target} cannot "
        "express; the result is exact only for undistorted images. Undistort the images first "
        "(cv2.undistort, or cv2.initUndistortRectifyMap + cv2.remap) with a new camera matrix, "
        "e.g. from cv2.getOptimalNewCameraMatrix: camcal.undistort_camera and undistort_maps (or "
        "`camcal undistort`) give both; or render into the real lens with camcal.distorted_render "
        "(docs/distortion.md).",
        DistortionIgnoredWarning,
        stacklevel=stacklevel + 1,
    )
