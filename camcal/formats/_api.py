"""load / save / dumps over every format, with format detection."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from .._checks import check_choice, check_image_size, check_instance, check_path
from ..errors import CamcalError
from . import (
    blender,
    camcal_json,
    colmap,
    gaussian_splatting,
    intrinsics_table,
    kalibr,
    kitti,
    llff,
    metashape,
    middlebury,
    nerf,
    open3d,
    opencv,
    ros,
    ros_ini,
)
from ._io import MAX_PIXELS, Source, excerpt, read_text, sniffing, write_atomic
from ._record import Camera, camera_records

__all__ = ["FORMATS", "WRITABLE_FORMATS", "detect_format", "dumps", "load", "load_all", "save"]

_MODULES: dict[str, ModuleType] = {
    m.NAME: m for m in (opencv, ros, colmap, nerf, blender, kitti, middlebury, camcal_json)
}
_MODULES.update({m.NAME: m for m in (llff, kalibr, ros_ini, gaussian_splatting, open3d, metashape)})
_MODULES[intrinsics_table.NAME] = intrinsics_table
FORMATS: tuple[str, ...] = tuple(_MODULES)
"""Every format name camcal reads: opencv, ros, colmap, nerf, blender, kitti, middlebury, camcal,
llff, kalibr, ros_ini, gaussian_splatting, open3d, metashape, intrinsics_table."""
WRITABLE_FORMATS: tuple[str, ...] = tuple(
    name for name, m in _MODULES.items() if hasattr(m, "dumps") or hasattr(m, "write_file")
)
"""The formats camcal writes (all but the read-only kitti, middlebury, metashape and intrinsics_table)."""


def _listed(names: Sequence[str | None]) -> str:
    return ", ".join(repr(n) for n in names)


def detect_format(path: str | os.PathLike[str], text: str | None = None) -> str:
    """The format of a calibration file, from its extension and its content.

    Args:
        path: the file (its name and extension are used).
        text: its content; read from ``path`` when None.

    Returns:
        one of :data:`FORMATS`; :class:`CamcalError` listing them when no format or more
        than one fits.
    """
    p = check_path(path)
    check_instance(text, str, "text", optional=True)
    if text is None and colmap.claims(p):  # a model folder or a COLMAP model file name
        return "colmap"
    if text is None and (binary := _binary_module(p, None)) is not None:
        return str(binary.NAME)
    if text is None:
        text = read_text(p)
    suffix = p.suffix.lower()
    candidates = [name for name, module in _MODULES.items() if suffix in module.SUFFIXES] or list(_MODULES)
    with sniffing():
        matches = [name for name in candidates if _MODULES[name].sniff(p, text)]
    if len(matches) == 1:
        return matches[0]
    source = Source(p)
    if not matches:
        source.fail(None, "cannot tell the calibration format", remedy=("format", f"one of {_listed(FORMATS)}"))
    source.fail(
        None,
        f"ambiguous calibration format (it looks like {_listed(matches)})",
        remedy=("format", f"one of {_listed(FORMATS)}"),
    )


def _binary_module(path: Path, format: str | None) -> ModuleType | None:
    """The module of a binary format (llff) that reads ``path`` itself, or None for text."""
    name = format.lower() if isinstance(format, str) else None
    return next(
        (
            m
            for m in _MODULES.values()
            if hasattr(m, "read_file") and (name == m.NAME or (name is None and m.sniff_file(path)))
        ),
        None,
    )


def _image_size(image_size: Any) -> tuple[int, int] | None:
    return None if image_size is None else check_image_size(image_size, "image_size", largest=MAX_PIXELS)


def load_all(
    path: str | os.PathLike[str], format: str | None = None, *, image_size: tuple[int, int] | None = None
) -> list[Camera]:
    """Every camera a calibration file holds, in file order.

    One record for the single-camera formats (opencv, ros, blender, camcal), one per camera
    of a COLMAP cameras.txt, one per image of an images.txt (with the intrinsics of the
    cameras.txt beside it) or of a NeRF transforms.json, several for KITTI and Middlebury.
    Intrinsics are always converted to the OpenCV pixel convention.

    Args:
        path: the calibration file.
        format: one of :data:`FORMATS`, or None to detect it (extension and content).
        image_size: ``(width, height)`` for files that do not store the image size (KITTI
            odometry calib.txt, the original NeRF transforms.json, OpenCV files without
            image_width); not used when the file has its own.

    Returns:
        a non-empty list of :class:`Camera`; any problem with the file raises
        :class:`CamcalError` naming the file, the key or line, and the problem.

    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "cameras.txt")
    >>> with open(path, "w") as f:
    ...     _ = f.write("1 PINHOLE 640 480 500 500 320 240\\n2 SIMPLE_PINHOLE 320 240 250 160 120\\n")
    >>> [(c.name, c.intrinsics.cx) for c in load_all(path)]      # COLMAP's corner convention → OpenCV's
    [('camera 1', 319.5), ('camera 2', 159.5)]
    """
    size = _image_size(image_size)
    p = check_path(path)
    chosen = None if format is None else check_choice(format, "format", FORMATS)
    if chosen in (None, "colmap") and colmap.claims(p):  # streamed, folders and .bin included
        return colmap.load_batch(p).records()
    if (binary := _binary_module(p, chosen)) is not None:
        return binary.read_file(p, Source(p), size)
    text = read_text(p)
    name = detect_format(p, text) if chosen is None else chosen
    source = Source(p)
    if name == "colmap":
        return colmap.read(text, source, size, path=p)
    return _MODULES[name].read(text, source, size)


def load(
    path: str | os.PathLike[str],
    format: str | None = None,
    *,
    name: str | None = None,
    image_size: tuple[int, int] | None = None,
) -> Camera:
    """The one camera of a calibration file (or the one called ``name`` in a file of several).

    Like :func:`load_all`, but returns a single :class:`Camera`. A file holding several
    cameras needs ``name`` (a COLMAP image NAME or ``"camera <ID>"``, a NeRF ``file_path``,
    ``"P_rect_02"`` in KITTI, ``"cam1"`` in Middlebury); without it, :class:`CamcalError`
    lists the names.

    >>> import os, tempfile, camcal
    >>> path = os.path.join(tempfile.mkdtemp(), "ost.yaml")
    >>> save(Camera(camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)), path, "ros")
    >>> load(path).intrinsics.fx
    500.0
    """
    check_instance(name, str, "name", optional=True)
    cameras = load_all(path, format, image_size=image_size)
    names = [c.name for c in cameras][:10]
    remedy = ("name", f"one of {_listed(names)}" + (", ..." if len(cameras) > 10 else ""))
    if name is not None:
        chosen = [c for c in cameras if c.name == name]
        if not chosen:
            raise CamcalError(f"{path}: no camera named {excerpt(name)}", remedy=remedy)
        return chosen[0]
    if len(cameras) > 1:
        raise CamcalError(f"{path}: holds {len(cameras)} cameras; choose one by name", remedy=remedy)
    return cameras[0]


def _records(cameras: Camera | Sequence[Camera]) -> list[Camera]:
    return camera_records(cameras, "no cameras to write")


def _save_format(p: Path) -> str:
    if p.name in ("cameras.txt", "images.txt"):
        return "colmap"
    if p.suffix.lower() == ".xml":
        return "opencv"
    if p.suffix.lower() == ".json" and p.name.startswith("transforms"):
        return "nerf"
    if p.suffix.lower() in (".npy", ".ini") or p.name == "cameras.json":
        return {".npy": "llff", ".ini": "ros_ini"}.get(p.suffix.lower(), "gaussian_splatting")
    fits = [n for n in WRITABLE_FORMATS if p.suffix.lower() in _MODULES[n].SUFFIXES]
    Source(p).fail(
        None,
        f"cannot tell which format to write from the name (it may be {_listed(fits)})"
        if fits
        else "cannot tell which format to write from the name",
        remedy=("format", f"one of {_listed(WRITABLE_FORMATS)}"),
    )


def dumps(cameras: Camera | Sequence[Camera], format: str) -> str:
    """The text of ``cameras`` in ``format`` (for COLMAP: cameras.txt), as :func:`save` writes it."""
    name = check_choice(format, "format to write", WRITABLE_FORMATS)
    if not hasattr(_MODULES[name], "dumps"):
        raise CamcalError(
            f"{name} is a binary format with no text form: write it to a file (save(), or -o FILE on the command line)"
        )
    return _MODULES[name].dumps(_records(cameras), None)


def save(cameras: Camera | Sequence[Camera], path: str | os.PathLike[str], format: str | None = None) -> None:
    """Write ``cameras`` (one :class:`Camera` or a sequence) to ``path`` in ``format``.

    Without ``format`` the name decides: ``cameras.txt`` / ``images.txt`` → colmap, ``.xml``
    → opencv, ``transforms*.json`` → nerf; any other name needs ``format``. The text is
    produced and checked before anything is written, and each file is written atomically
    (temporary file + ``os.replace``), so an error leaves no partial file. COLMAP writes a
    model folder (cameras, images, points3D; ``.bin`` names the binary model) all or nothing,
    and a :class:`CameraBatch` read from COLMAP keeps its ids: :func:`camcal.formats.colmap.save`.
    Single-camera formats refuse a list of several.

    >>> import os, tempfile, camcal
    >>> path = os.path.join(tempfile.mkdtemp(), "calibration.xml")
    >>> save(Camera(camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)), path)   # .xml → opencv
    >>> detect_format(path)
    'opencv'
    """
    p = check_path(path)
    name = (
        ("colmap" if colmap.claims(p) or p.suffix.lower() == ".bin" else _save_format(p))
        if format is None
        else check_choice(format, "format to write", WRITABLE_FORMATS)
    )
    if name == "colmap":  # a CameraBatch keeps its COLMAP ids; several files, all or nothing
        colmap.save(cameras if hasattr(cameras, "group_ids") else _records(cameras), p)  # type: ignore[arg-type]
        return
    records = _records(list(cameras) if hasattr(cameras, "group_ids") else cameras)  # type: ignore[arg-type]
    if hasattr(_MODULES[name], "write_file"):
        _MODULES[name].write_file(records, p)
        return
    write_atomic(p, _MODULES[name].dumps(records, p))
