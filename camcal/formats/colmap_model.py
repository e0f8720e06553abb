"""COLMAP's camera models and the in-memory model that the text and binary readers fill.

A COLMAP model is a camera table (``CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]``) and an image
table (``IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME``). Both readers (colmap_text,
colmap_binary) parse straight into :class:`Model`, arrays for the images, and
:func:`batch_from_model` turns it into a :class:`~camcal.formats.CameraBatch`.

Conventions (docs/formats.md, "COLMAP"): the principal point is measured from the top-left
*corner* (the centre of the top-left pixel is (0.5, 0.5)), so camcal subtracts 0.5 from cx,
cy on reading and adds it on writing; the pose is world → camera in OpenCV camera axes,
``x_cam = R(q) x_world + t``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from ..errors import CamcalError
from ..intrinsics import Intrinsics
from ..rotations import rotation_from_quaternion
from ._io import Source
from ._record import DISTORTION_MODELS, Camera, Distortion

if TYPE_CHECKING:
    from ._batch import CameraBatch

NAME = "colmap"
OFFSET = 0.5  # COLMAP coordinate of the centre of the top-left pixel

# COLMAP model → its parameter names, as colmap/src/colmap/sensor/models.h lists them.
MODELS: dict[str, tuple[str, ...]] = {
    "SIMPLE_PINHOLE": ("f", "cx", "cy"),
    "PINHOLE": ("fx", "fy", "cx", "cy"),
    "SIMPLE_RADIAL": ("f", "cx", "cy", "k"),
    "RADIAL": ("f", "cx", "cy", "k1", "k2"),
    "OPENCV": ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"),
    "OPENCV_FISHEYE": ("fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"),
    "FULL_OPENCV": ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
    "FOV": ("fx", "fy", "cx", "cy", "omega"),
    "SIMPLE_RADIAL_FISHEYE": ("f", "cx", "cy", "k"),
    "RADIAL_FISHEYE": ("f", "cx", "cy", "k1", "k2"),
    "THIN_PRISM_FISHEYE": ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "sx1", "sy1"),
}
MODEL_IDS: dict[int, str] = dict(enumerate(MODELS))
"""The ``model_id`` of cameras.bin → model name (COLMAP's CameraModelId enum, 0..10)."""
UNSUPPORTED_MODELS: dict[int, str] = {
    11: "RAD_TAN_THIN_PRISM_FISHEYE",
    12: "SIMPLE_DIVISION",
    13: "DIVISION",
    14: "SIMPLE_FISHEYE",
    15: "FISHEYE",
    16: "EUCM",
    17: "EQUIRECTANGULAR",
}
"""COLMAP 3.12+ / 4.x models that have no OpenCV distortion equivalent in camcal."""

_DISTORTED_MODELS: dict[str, tuple[str, ...]] = {
    # camcal distortion model → the COLMAP models whose parameters after f (or fx, fy), cx,
    # cy are its leading coefficients in order, the rest 0 (SIMPLE_RADIAL's k is k1 of
    # plumb_bob, OPENCV's k1 k2 p1 p2 are plumb_bob with k3 = 0). SIMPLE_PINHOLE and PINHOLE
    # have no distortion.
    "plumb_bob": ("SIMPLE_RADIAL", "RADIAL", "OPENCV"),
    "rational_polynomial": ("FULL_OPENCV",),
    "equidistant": ("OPENCV_FISHEYE", "SIMPLE_RADIAL_FISHEYE", "RADIAL_FISHEYE"),
    "fov": ("FOV",),
    "thin_prism_fisheye": ("THIN_PRISM_FISHEYE",),
}
_DISTORTION = {model: kind for kind, models in _DISTORTED_MODELS.items() for model in models}

QUATERNION_TOLERANCE = 1e-3
"""Largest accepted | ||q|| - 1 | of an image quaternion. COLMAP writes unit quaternions with
17 digits (6 in versions before 3.9); a writer that rounds to 4 decimals moves the norm by at
most 1e-4. The real files we checked deviate by at most 3.4e-7. A dropped or mistyped digit
in a component moves it by far more (the norm-0.7 quaternion of issue 9)."""

MAX_ID = 2**32 - 2
"""Largest CAMERA_ID / IMAGE_ID: COLMAP's camera_t and image_t are uint32, and 2^32 - 1 is
its kInvalidCameraId / kInvalidImageId."""


def unsupported_model(name: str) -> str:
    """The refusal for a COLMAP model camcal does not read."""
    return (
        f"unsupported camera model {name!r}: it has no OpenCV distortion equivalent in camcal; "
        f"camcal reads {', '.join(MODELS)}"
    )


def camera_from_params(
    model: str, width: int, height: int, params: tuple[float, ...], camera_id: int, source: Source, where: str
) -> Camera:
    """The unposed record ``"camera <ID>"`` of one COLMAP camera (OpenCV pixel convention)."""
    names = MODELS[model]
    p = dict(zip(names, params, strict=True))
    fx, fy = (p["f"], p["f"]) if "f" in p else (p["fx"], p["fy"])
    intrinsics = source.guard(
        where, lambda: Intrinsics(fx=fx, fy=fy, cx=p["cx"] - OFFSET, cy=p["cy"] - OFFSET, width=width, height=height)
    )
    distortion = None
    kind = _DISTORTION.get(model)
    if kind is not None:
        rest = [p[n] for n in names if n not in ("f", "fx", "fy", "cx", "cy")]
        values = rest + [0.0] * (len(DISTORTION_MODELS[kind]) - len(rest))
        distortion = source.guard(where, lambda: Distortion(kind, tuple(values)))
    return Camera(intrinsics, distortion, name=f"camera {camera_id}", source_format=NAME)


def params_in_model(model: str, camera: Camera) -> list[float] | None:
    """The parameters of ``camera`` in COLMAP ``model`` (corner convention), or None when that
    model cannot hold it exactly (checked by reading the parameters back)."""
    K = camera.intrinsics
    if model not in MODELS or K.skew != 0:
        return None
    values = {
        "f": float(K.fx),
        "fx": float(K.fx),
        "fy": float(K.fy),
        "cx": float(K.cx) + OFFSET,
        "cy": float(K.cy) + OFFSET,
    }
    d = camera.distortion
    named = {} if d is None else d.named()
    values.update({"k": named.get("k1", 0.0), **named})
    try:
        params = [float(values.get(name, 0.0)) for name in MODELS[model]]
        back = camera_from_params(model, int(K.width), int(K.height), tuple(params), 0, Source("<check>"), "check")
    except CamcalError:
        return None
    same = all(getattr(back.intrinsics, f) == getattr(K, f) for f in ("fx", "fy", "cx", "cy"))
    if not same or back.distortion != d:
        return None
    return params


def model_and_params(camera: Camera, source: Source, where: str | None = None) -> tuple[str, list[float]]:
    """The simplest COLMAP model that holds ``camera`` exactly, and its parameters (corner
    convention)."""
    K = camera.intrinsics
    if K.skew != 0:
        source.fail(where, f"COLMAP cameras have no skew; got skew = {K.skew!r}")
    fx, fy, cx, cy = float(K.fx), float(K.fy), float(K.cx) + OFFSET, float(K.cy) + OFFSET
    d = camera.distortion
    one_f = fx == fy
    if d is None or d.is_zero:
        return ("SIMPLE_PINHOLE", [fx, cx, cy]) if one_f else ("PINHOLE", [fx, fy, cx, cy])
    c = list(d.coefficients)
    if d.model == "plumb_bob":
        k1, k2, p1, p2, k3 = c
        if k3 != 0:
            return "FULL_OPENCV", [fx, fy, cx, cy, k1, k2, p1, p2, k3, 0.0, 0.0, 0.0]
        if one_f and p1 == 0 and p2 == 0:
            return ("SIMPLE_RADIAL", [fx, cx, cy, k1]) if k2 == 0 else ("RADIAL", [fx, cx, cy, k1, k2])
        return "OPENCV", [fx, fy, cx, cy, k1, k2, p1, p2]
    if d.model == "rational_polynomial":
        return "FULL_OPENCV", [fx, fy, cx, cy, *c]
    if d.model == "equidistant":
        if one_f and c[2] == 0 and c[3] == 0:
            return (
                ("SIMPLE_RADIAL_FISHEYE", [fx, cx, cy, c[0]])
                if c[1] == 0
                else ("RADIAL_FISHEYE", [fx, cx, cy, c[0], c[1]])
            )
        return "OPENCV_FISHEYE", [fx, fy, cx, cy, *c]
    if d.model == "fov":
        return "FOV", [fx, fy, cx, cy, *c]
    if d.model == "thin_prism_fisheye":
        return "THIN_PRISM_FISHEYE", [fx, fy, cx, cy, *c]
    source.fail(where, f"COLMAP has no camera model for {d.model!r} distortion")


class CameraTable(dict[int, Camera]):
    """CAMERA_ID → record, in file order, with ``models``: CAMERA_ID → the file's MODEL name."""

    def __init__(self) -> None:
        super().__init__()
        self.models: dict[int, str] = {}

    def add(
        self, camera_id: int, model: str, width: int, height: int, params: tuple[float, ...], source: Source, where: str
    ) -> None:
        """Add the camera of one cameras.txt line or cameras.bin record; a repeated CAMERA_ID is
        refused naming ``where``."""
        if camera_id in self:
            source.fail(where, f"CAMERA_ID {camera_id} appears twice")
        self[camera_id] = camera_from_params(model, width, height, params, camera_id, source, where)
        self.models[camera_id] = model


@dataclass(frozen=True, eq=False)
class Model:
    """A COLMAP model as parsed: the camera table and (optionally) the image table.

    ``cameras`` maps CAMERA_ID → unposed record (file order). Images are arrays: ``image_ids``
    (N,), ``quaternions`` (N, 4) QW QX QY QZ, ``translations`` (N, 3), ``camera_ids`` (N,),
    ``names`` (N), and ``where`` (N,): the line (text) or record (binary) of each image, for
    errors.
    """

    cameras: dict[int, Camera]
    image_ids: np.ndarray | None = None
    quaternions: np.ndarray | None = None
    translations: np.ndarray | None = None
    camera_ids: np.ndarray | None = None
    names: list[str] | None = None
    where: np.ndarray | None = None


def first_repeat(image_ids: np.ndarray) -> tuple[int, int] | None:
    """The positions ``(first, second)`` of the smallest IMAGE_ID that appears twice, or None
    when every id is unique (O(N log N), for tables of 100,000 images).

    >>> first_repeat(np.array([7, 3, 9, 3, 7]))
    (1, 3)
    """
    order = np.argsort(image_ids, kind="stable")
    repeated = np.flatnonzero(image_ids[order][1:] == image_ids[order][:-1])
    if not repeated.size:
        return None
    first, second = sorted((int(order[repeated[0]]), int(order[repeated[0] + 1])))
    return first, second


def check_quaternions(q: np.ndarray, where: np.ndarray, label: str, source: Source) -> None:
    """Refuse a quaternion whose norm is off 1 by more than :data:`QUATERNION_TOLERANCE`,
    naming the first such image's line or record (``label`` is ``"line"`` or ``"image record"``)."""
    norm = np.sqrt(np.einsum("ij,ij->i", q, q))
    bad = ~(np.abs(norm - 1) <= QUATERNION_TOLERANCE)
    if bad.any():
        i = int(np.argmax(bad))
        source.fail(
            f"{label} {int(where[i])}",
            f"QW QX QY QZ must be a unit quaternion (norm within "
            f"{QUATERNION_TOLERANCE:g} of 1); got norm {norm[i]:.9g}, a corrupt or mistyped value",
        )


def batch_from_model(model: Model, source: Source, label: str, cameras_file: str) -> CameraBatch:
    """The batch of a parsed model: one entry per image, or one per camera without images.

    Every group (camera) is kept with its CAMERA_ID, used or not, so writing the batch back
    gives the same camera table: both kinds of batch carry it (``with_camera_table``).
    """
    from ._batch import CameraBatch

    ids = np.fromiter(model.cameras, dtype=np.int64, count=len(model.cameras))
    records = tuple(model.cameras.values())
    kinds = getattr(model.cameras, "models", None)
    group_K = _stack_intrinsics(records)
    with_camera_table = partial(
        CameraBatch,
        distortions=tuple(c.distortion for c in records),
        group_ids=ids,
        group_intrinsics=group_K,
        group_models=tuple(kinds[i] for i in model.cameras) if kinds is not None else None,
        source_format=NAME,
    )
    if model.image_ids is None:
        return with_camera_table(group_K, names=tuple(c.name for c in records), groups=np.arange(len(records)), ids=ids)
    assert model.quaternions is not None
    assert model.translations is not None
    assert model.camera_ids is not None
    assert model.where is not None
    assert model.names is not None
    order = np.argsort(ids, kind="stable")
    position = np.searchsorted(ids, model.camera_ids, sorter=order)
    position = np.minimum(position, len(ids) - 1)
    groups = order[position]
    missing = ids[groups] != model.camera_ids
    if missing.any():
        i = int(np.argmax(missing))
        source.fail(f"{label} {int(model.where[i])}", f"CAMERA_ID {int(model.camera_ids[i])} is not in {cameras_file}")
    check_quaternions(model.quaternions, model.where, label, source)
    rotations = np.asarray(rotation_from_quaternion(model.quaternions))
    K = Intrinsics(*(getattr(group_K, f)[groups] for f in ("fx", "fy", "cx", "cy", "width", "height", "skew")))
    return with_camera_table(
        K,
        rotations,
        model.translations,
        tuple(model.names),
        groups=groups,
        ids=model.image_ids,
        quaternions=model.quaternions,
    )


def _stack_intrinsics(records: tuple[Camera, ...]) -> Intrinsics:
    def column(name: str, dtype: type) -> np.ndarray:
        return np.array([getattr(c.intrinsics, name) for c in records], dtype=dtype)

    return Intrinsics(
        column("fx", np.float64),
        column("fy", np.float64),
        column("cx", np.float64),
        column("cy", np.float64),
        column("width", np.int64),
        column("height", np.int64),
        column("skew", np.float64),
    )
