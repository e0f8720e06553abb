"""Blender perspective cameras ⇄ intrinsics, and a small JSON file of Blender's parameters.

Blender describes a camera by its focal length ``lens`` (mm), a sensor ``sensor_width`` x
``sensor_height`` (mm) with a ``sensor_fit`` (AUTO, HORIZONTAL, VERTICAL), a lens shift
``shift_x`` / ``shift_y`` and the render settings ``resolution_x`` / ``resolution_y``,
``resolution_percentage`` and ``pixel_aspect_x`` / ``pixel_aspect_y``. The mapping below is
Blender's own (``BKE_camera_params_compute_viewplane``):

- the rendered image is W = resolution_x * percentage // 100 by H = resolution_y * ... pixels;
- ``sensor_fit`` AUTO fits the sensor size to the larger of W * pixel_aspect_x and
  H * pixel_aspect_y; the sensor size is ``sensor_height`` for VERTICAL, else
  ``sensor_width`` (also for AUTO, whichever dimension it fits);
- with ycor = pixel_aspect_y / pixel_aspect_x and F = W (horizontal fit) or ycor * H
  (vertical fit): fx = lens * F / sensor, fy = fx / ycor;
- the shift is in units of F, the fitted dimension (for AUTO: the larger one), and y is up:
  cx = W / 2 - shift_x * F, cy = H / 2 + shift_y * F / ycor in the corner pixel convention,
  minus 0.5 for OpenCV's.

The JSON file holds these names as keys (what ``bpy`` calls them), plus an optional
``matrix_world`` (the camera object's camera-to-world 4x4 matrix, OpenGL camera axes: the
camera looks down its local -z with y up; no scale) and ``name``. Blender has no lens
distortion: writing a distorted record warns :class:`DistortionIgnoredWarning`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import check_instance, check_integer, check_intrinsics, check_positive_scalar, check_scalar
from ..errors import CamcalError
from ..intrinsics import Intrinsics
from ..poses import pose_from_extrinsics
from ._io import MAX_PIXELS, Source, excerpt, json_object, load_json_object
from ._record import Camera, warn_distortion_ignored

NAME = "blender"
SUFFIXES = (".json",)
SENSOR_FITS: tuple[str, ...] = ("AUTO", "HORIZONTAL", "VERTICAL")
_MAX_PERCENTAGE = 32767  # RenderData.size is a short in Blender's DNA
_OFFSET = 0.5  # Blender's raster: pixel centres at half-integers (corner convention)


@dataclass(frozen=True)
class BlenderCamera:
    """The Blender camera and render settings that determine the pinhole intrinsics.

    Field names are Blender's: ``camera.data.lens``, ``.sensor_width``, ``.sensor_height``,
    ``.sensor_fit``, ``.shift_x``, ``.shift_y`` and ``scene.render.resolution_x``,
    ``.resolution_y``, ``.resolution_percentage``, ``.pixel_aspect_x``, ``.pixel_aspect_y``.
    Defaults are Blender's defaults. Lengths are in millimetres, shifts in units of the
    fitted sensor dimension.

    >>> BlenderCamera(lens=50.0, resolution_x=1920, resolution_y=1080).sensor_width
    36.0
    """

    lens: float
    resolution_x: int
    resolution_y: int
    sensor_width: float = 36.0
    sensor_height: float = 24.0
    sensor_fit: str = "AUTO"
    shift_x: float = 0.0
    shift_y: float = 0.0
    resolution_percentage: int = 100
    pixel_aspect_x: float = 1.0
    pixel_aspect_y: float = 1.0

    def __post_init__(self) -> None:
        for name in ("lens", "sensor_width", "sensor_height", "pixel_aspect_x", "pixel_aspect_y"):
            object.__setattr__(self, name, check_positive_scalar(getattr(self, name), name))
        for name in ("shift_x", "shift_y"):
            object.__setattr__(self, name, check_scalar(getattr(self, name), name, "be a finite number", math.isfinite))
        for name, high in (
            ("resolution_x", MAX_PIXELS),
            ("resolution_y", MAX_PIXELS),
            ("resolution_percentage", _MAX_PERCENTAGE),
        ):
            object.__setattr__(self, name, check_integer(getattr(self, name), name, 1, high))
        if not isinstance(self.sensor_fit, str) or self.sensor_fit.upper() not in SENSOR_FITS:
            listed = ", ".join(repr(f) for f in SENSOR_FITS)
            raise CamcalError(f"sensor_fit must be one of {listed}; got {excerpt(self.sensor_fit)}")
        object.__setattr__(self, "sensor_fit", self.sensor_fit.upper())
        width, height = self.render_size
        if width < 1 or height < 1:
            raise CamcalError(f"resolution_percentage {self.resolution_percentage} leaves an empty image")
        if max(width, height) > MAX_PIXELS:
            raise CamcalError(
                f"resolution_percentage {self.resolution_percentage} makes a {width} x {height} image, "
                f"larger than {MAX_PIXELS} pixels a side"
            )

    @property
    def render_size(self) -> tuple[int, int]:
        """The rendered image size in pixels, (W, H), as Blender rounds it."""
        return (
            self.resolution_x * self.resolution_percentage // 100,
            self.resolution_y * self.resolution_percentage // 100,
        )


def _fitted(fit: str, width: float, height: float) -> str:
    if fit == "AUTO":
        return "HORIZONTAL" if width >= height else "VERTICAL"
    return fit


def intrinsics_from_blender(camera: BlenderCamera) -> Intrinsics:
    """The OpenCV-convention intrinsics of the image Blender renders with ``camera``.

    For every camera-frame point (OpenCV axes), the pixel it projects to through the result
    is where Blender renders it, (0, 0) being the centre of the top-left pixel.

    Args:
        camera: the Blender camera and render settings.

    Returns:
        :class:`~camcal.Intrinsics` of size ``camera.render_size``, skew 0.

    >>> K = intrinsics_from_blender(BlenderCamera(lens=50.0, resolution_x=1920, resolution_y=1080))
    >>> K.fx, K.cx, K.cy
    (2666.6666666666665, 959.5, 539.5)
    """
    check_instance(camera, BlenderCamera, "camera")
    width, height = camera.render_size
    ycor = camera.pixel_aspect_y / camera.pixel_aspect_x
    fit = _fitted(camera.sensor_fit, camera.pixel_aspect_x * width, camera.pixel_aspect_y * height)
    sensor = camera.sensor_height if camera.sensor_fit == "VERTICAL" else camera.sensor_width
    view = width if fit == "HORIZONTAL" else ycor * height
    fx = camera.lens * view / sensor
    return Intrinsics(
        fx=fx,
        fy=fx / ycor,
        cx=width / 2 - camera.shift_x * view - _OFFSET,
        cy=height / 2 + camera.shift_y * view / ycor - _OFFSET,
        width=width,
        height=height,
    )


def blender_from_intrinsics(
    K: Intrinsics, *, sensor_fit: str = "AUTO", sensor_width: float = 36.0, sensor_height: float = 24.0
) -> BlenderCamera:
    """The Blender camera that renders the image of intrinsics ``K`` (OpenCV convention).

    The inverse of :func:`intrinsics_from_blender` at ``resolution_percentage`` 100: the
    resolution is K's size, the lens follows from the chosen sensor, fx != fy becomes a pixel
    aspect ratio (the smaller of pixel_aspect_x, pixel_aspect_y is 1, as Blender requires).

    Args:
        K: one camera's intrinsics, skew 0 (Blender cannot skew).
        sensor_fit: ``"AUTO"``, ``"HORIZONTAL"`` or ``"VERTICAL"``.
        sensor_width: sensor width in mm (the fitted size for AUTO and HORIZONTAL).
        sensor_height: sensor height in mm (the fitted size for VERTICAL).

    Returns:
        a :class:`BlenderCamera`.

    >>> K = Intrinsics(fx=2666.6666666666665, fy=2666.6666666666665, cx=959.5, cy=539.5,
    ...                width=1920, height=1080)
    >>> round(blender_from_intrinsics(K).lens, 12)
    50.0
    """
    check_intrinsics(K)
    sensor_width = check_positive_scalar(sensor_width, "sensor_width", "be a positive finite number of millimetres")
    sensor_height = check_positive_scalar(sensor_height, "sensor_height", "be a positive finite number of millimetres")
    if K.batch_shape != ():
        raise CamcalError(f"blender_from_intrinsics takes one camera; got batch shape {K.batch_shape}")
    if K.skew != 0:
        raise CamcalError(f"a Blender camera has no skew; got skew = {K.skew!r}")
    fit = BlenderCamera(lens=1.0, resolution_x=1, resolution_y=1, sensor_fit=sensor_fit).sensor_fit
    width, height = int(K.width), int(K.height)
    fx, fy = float(K.fx), float(K.fy)
    aspect_x, aspect_y = (1.0, fx / fy) if fx >= fy else (fy / fx, 1.0)
    ycor = aspect_y / aspect_x
    fitted = _fitted(fit, aspect_x * width, aspect_y * height)
    view = width if fitted == "HORIZONTAL" else ycor * height
    sensor = sensor_height if fit == "VERTICAL" else sensor_width
    u0, v0 = float(K.cx) + _OFFSET, float(K.cy) + _OFFSET
    return BlenderCamera(
        lens=fx * sensor / view,
        resolution_x=width,
        resolution_y=height,
        sensor_width=sensor_width,
        sensor_height=sensor_height,
        sensor_fit=fit,
        shift_x=(width / 2 - u0) / view,
        shift_y=(v0 - height / 2) * ycor / view,
        pixel_aspect_x=aspect_x,
        pixel_aspect_y=aspect_y,
    )


def sniff(path: Path, text: str) -> bool:
    """True for a JSON object with Blender's ``lens`` and ``resolution_x``."""
    document = json_object(text)
    return document is not None and "lens" in document and "resolution_x" in document


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """The one camera of a Blender parameter JSON file."""
    document = load_json_object(text, source)
    if document.get("type", "PERSP") != "PERSP":
        source.fail("key 'type'", f"camcal reads perspective cameras ('PERSP'); got {excerpt(document['type'])}")
    fields: dict[str, Any] = {}
    for key in (
        "lens",
        "resolution_x",
        "resolution_y",
        "sensor_width",
        "sensor_height",
        "shift_x",
        "shift_y",
        "resolution_percentage",
        "pixel_aspect_x",
        "pixel_aspect_y",
    ):
        if key in document:
            number = source.number(document[key], f"key {key!r}")
            fields[key] = int(number) if key.startswith("resolution") and number.is_integer() else number
        elif key in ("lens", "resolution_x", "resolution_y"):
            source.fail(f"key {key!r}", "missing")
    if "sensor_fit" in document:
        fields["sensor_fit"] = document["sensor_fit"]
    camera = source.guard(None, lambda: BlenderCamera(**fields))
    intrinsics = source.guard(None, lambda: intrinsics_from_blender(camera))
    R = t = None
    if document.get("matrix_world") is not None:
        matrix = document["matrix_world"]
        if not isinstance(matrix, list) or len(matrix) != 4:
            source.fail("key 'matrix_world'", "expected a 4 x 4 matrix (a list of 4 rows)")
        rows = [source.numbers(row, f"key 'matrix_world'[{i}]", 4) for i, row in enumerate(matrix)]
        R, t = source.pose(rows, "key 'matrix_world'")
    name = document.get("name")
    if name is not None and not isinstance(name, str):
        source.fail("key 'name'", f"expected text, got {excerpt(name)}")
    return [source.guard("key 'name'" if name is not None else None, Camera, intrinsics, None, R, t, name, NAME)]


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """A Blender parameter JSON document for one camera (36 mm sensor, AUTO fit)."""
    source = Source(path if path is not None else "the output")
    if len(cameras) != 1:
        source.fail(None, f"a Blender camera file holds one camera; got {len(cameras)}")
    camera = cameras[0]
    warn_distortion_ignored(camera, target="a Blender camera", stacklevel=4)
    blender = source.guard(None, lambda: blender_from_intrinsics(camera.intrinsics))
    document: dict[str, Any] = {"type": "PERSP", **asdict(blender)}
    if camera.rotation is not None and camera.translation is not None:  # camera.has_pose
        document["matrix_world"] = np.asarray(
            pose_from_extrinsics(camera.rotation, camera.translation, convention="opengl")
        ).tolist()
    if camera.name is not None:
        document["name"] = camera.name
    return json.dumps(document, indent=2, allow_nan=False) + "\n"
