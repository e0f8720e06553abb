"""``camcal depth --input IMAGE -o OUT``: a whole depth-buffer image → eye distances.

The buffer format comes from the image's dtype unless ``--depth-format`` names it: uint16 →
unorm16 (w = value / 65535), uint32 → unorm24 (w = value / (2^24 - 1), the 24-bit value in
the low bits), float16/32/64 → float32 (w as stored). The window depth w is linearised with
:func:`camcal.distance_from_depth_buffer` for the clip space of ``--api`` and its overrides
(glDepthRange(0, 1)). A buffer value outside [0, 1] (or NaN) is refused, naming how many and
the first one; ``--mask-invalid`` writes them as "no depth" instead (NaN in float outputs,
0 in a PNG). A value at an infinite far plane gives inf (float outputs) or 0 (PNG).

Outputs by extension: ``.npy``, ``.exr``, ``.pfm``, ``.tif``/``.tiff`` hold float32
distances in the units of --near/--far; ``.png`` holds uint16 **millimetres** (distance ×
1000, rounded; 0 = no depth, so the range is 0.001 to 65.535 units), refused when a distance
does not fit. Files are written atomically (a temporary file, then ``os.replace``).
cv2 reads and writes the images (EXR through ``OPENCV_IO_ENABLE_OPENEXR=1``, set before cv2
is imported, or through the OpenEXR package where the cv2 build has no EXR codec; an EXR's
depth is its ``Z`` channel, else ``depth``, ``Y``, ``V``, or ``R`` when G and B equal it).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

import camcal
from camcal.errors import CamcalError

READABLE = (".png", ".npy", ".exr", ".pfm", ".tif", ".tiff")
WRITABLE = (".npy", ".exr", ".pfm", ".tif", ".tiff", ".png")
PNG_SCALE = 1000.0
"""A 16-bit PNG stores round(distance · PNG_SCALE): millimetres for distances in metres."""
_UNORM_MAX = {"unorm16": 2**16 - 1, "unorm24": 2**24 - 1}


def _cv2() -> Any:
    os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
    os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")  # cv2's own warnings would break the one-line error
    import cv2

    return cv2


_EXR_DEPTH_CHANNELS = ("Z", "depth", "Y", "V", "R")


def _read_exr(path: Path) -> np.ndarray:
    """An OpenEXR depth channel: cv2 when its build has the codec, else the OpenEXR package."""
    cv2 = _cv2()
    if cv2.haveImageReader(str(path)):
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is not None:
            return np.asarray(image)
    try:
        import OpenEXR
    except ImportError:
        raise CamcalError(f"--input {path}: this cv2 has no OpenEXR codec; pip install OpenEXR") from None
    try:
        with OpenEXR.File(str(path), separate_channels=True) as exr:
            channels = {name: np.asarray(channel.pixels) for name, channel in exr.channels().items()}
    except Exception as error:  # the OpenEXR bindings raise plain Exceptions
        raise CamcalError(f"--input {path}: not a readable OpenEXR file ({error})") from None
    name = next((n for n in _EXR_DEPTH_CHANNELS if n in channels), None)
    if name is None and len(channels) == 1:
        name = next(iter(channels))
    if name is None:
        raise CamcalError(
            f"--input {path}: no depth channel (one of {', '.join(_EXR_DEPTH_CHANNELS)}) among "
            f"{', '.join(sorted(channels))}"
        )
    if name == "R" and any(
        not np.array_equal(channels[c], channels["R"], equal_nan=True) for c in ("G", "B") if c in channels
    ):
        raise CamcalError(f"--input {path}: expected a single-channel depth image, got R, G, B channels that differ")
    return channels[name]


def _write_exr(path: str, data: np.ndarray) -> None:
    cv2 = _cv2()
    if cv2.haveImageWriter(path) and cv2.imwrite(path, data):
        return
    try:
        import OpenEXR
    except ImportError:
        raise CamcalError("-o: this cv2 has no OpenEXR codec; pip install OpenEXR (or write .npy, .tiff)") from None
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"Z": np.ascontiguousarray(data, dtype=np.float32)}) as exr:
        exr.write(path)


def read_image(path: Path) -> np.ndarray:
    """The single-channel depth image at ``path`` (2-D array, its own dtype)."""
    suffix = path.suffix.lower()
    if suffix not in READABLE:
        raise CamcalError(
            f"--input {path}: cannot read {suffix or 'a file without extension'}; give one of {', '.join(READABLE)}"
        )
    if not path.is_file():
        raise CamcalError(f"--input {path}: no such file")
    if suffix == ".npy":
        try:
            image = np.load(path, allow_pickle=False)
        except Exception as error:  # numpy's header parser raises ValueError, SyntaxError, tokenize.TokenError, ...
            why = "it holds Python objects, not numbers" if "pickle" in str(error) else str(error)
            raise CamcalError(f"--input {path}: not a readable .npy array of numbers ({why})") from None
    elif suffix == ".exr":
        image = _read_exr(path)
    else:
        cv2 = _cv2()
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise CamcalError(f"--input {path}: cv2 cannot read it as a {suffix[1:].upper()} image")
    if image.ndim == 3 and image.shape[2] in (1, 3, 4):
        channels = image[..., : min(image.shape[2], 3)]
        if not np.array_equal(channels, np.broadcast_to(channels[..., :1], channels.shape), equal_nan=True):
            raise CamcalError(
                f"--input {path}: expected a single-channel depth image, got {image.shape[2]} channels that differ"
            )
        image = channels[..., 0]
    if image.ndim != 2 or image.size == 0:
        raise CamcalError(f"--input {path}: expected a 2-D depth image, got shape {image.shape}")
    return image


def buffer_format(image: np.ndarray, requested: str | None, path: Path) -> str:
    """The depth-buffer format of ``image``: ``requested``, checked against the dtype, or the dtype's own."""
    kind = image.dtype
    if requested is None:
        if kind == np.uint16:
            return "unorm16"
        if kind == np.uint32:
            return "unorm24"
        if kind.kind == "f":
            return "float32"
        raise CamcalError(
            f"--input {path}: a {kind} image is not a depth buffer (uint16 = unorm16, uint32 = "
            "unorm24, float = float32; or give --depth-format)"
        )
    if requested == "float32" and kind.kind != "f":
        raise CamcalError(f"--depth-format float32 needs a floating-point image; {path} is {kind}")
    if requested in _UNORM_MAX and kind.kind not in "ui":
        raise CamcalError(f"--depth-format {requested} needs an integer image; {path} is {kind}")
    return requested


def window_depths(image: np.ndarray, depth_format: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(w, valid)``: window depths in float64 and where they lie in [0, 1]."""
    if depth_format in _UNORM_MAX:
        top = _UNORM_MAX[depth_format]
        values = image.astype(np.int64)
        valid = (values >= 0) & (values <= top)
        return values.astype(np.float64) / top, valid
    w = image.astype(np.float64)
    return w, np.isfinite(w) & (w >= 0) & (w <= 1)


def _first_bad(image: np.ndarray, valid: np.ndarray) -> str:
    row, column = (int(i) for i in np.argwhere(~valid)[0])
    return f"row {row}, column {column}: {image[row, column].item()!r}"


def _write_atomic(path: Path, write: Any) -> None:
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise CamcalError(f"-o {path}: folder {str(folder)!r} does not exist")
    handle, temporary = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=folder)
    os.close(handle)
    try:
        write(temporary)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def write_image(path: Path, distance: np.ndarray) -> str:
    """Write ``distance`` (float64, NaN = no depth) to ``path``; returns the scale statement."""
    suffix = path.suffix.lower()
    if suffix not in WRITABLE:
        raise CamcalError(
            f"-o {path}: cannot write {suffix or 'a file without extension'}; give one of {', '.join(WRITABLE)}"
        )
    if suffix == ".png":
        scaled = np.rint(np.where(np.isfinite(distance), distance, 0.0) * PNG_SCALE)
        too_far = scaled > 2**16 - 1
        if np.any(too_far):
            row, column = (int(i) for i in np.argwhere(too_far)[0])
            raise CamcalError(
                f"-o {path}: a 16-bit PNG in millimetres holds distances up to 65.535; the distance at "
                f"row {row}, column {column} is {float(distance[row, column])!r} "
                "(write .npy, .exr or .tiff)"
            )
        data = scaled.astype(np.uint16)
        statement = f"uint16 millimetres: distance = value / {PNG_SCALE:g} (0 = no depth)"
    else:
        data = distance.astype(np.float32)
        statement = "float32 distances in the units of --near/--far (NaN = no depth, inf = infinite far plane)"

    def write(temporary: str) -> None:
        if suffix == ".npy":
            with open(temporary, "wb") as stream:
                np.save(stream, data, allow_pickle=False)
            return
        if suffix == ".exr":
            _write_exr(temporary, data)
            return
        cv2 = _cv2()
        if not cv2.imwrite(temporary, data):
            raise CamcalError(f"-o {path}: cv2 could not write it")

    try:
        _write_atomic(path, write)
    except Exception as error:
        if isinstance(error, CamcalError):
            raise
        raise CamcalError(f"-o {path}: cannot be written: {error}") from None
    return statement


def run(args: argparse.Namespace, space: camcal.ClipSpace) -> int:
    """Linearise ``--input`` into ``-o``; prints what it wrote and how to read it."""
    if args.output is None:
        raise CamcalError("--input needs -o OUT (the distance image to write)")
    source, target = Path(args.input), Path(args.output)
    if target.suffix.lower() not in WRITABLE:
        raise CamcalError(
            f"-o {target}: cannot write {target.suffix or 'a file without extension'}; "
            f"give one of {', '.join(WRITABLE)}"
        )
    image = read_image(source)
    depth_format = buffer_format(image, args.depth_format, source)
    w, valid = window_depths(image, depth_format, source)
    bad = int(np.count_nonzero(~valid))
    if bad and not args.mask_invalid:
        raise CamcalError(
            f"--input {source}: {bad} of {image.size} {depth_format} values lie outside [0, 1] "
            f"(first at {_first_bad(image, valid)}); pass --mask-invalid to write them as no depth"
        )
    linear = camcal.distance_from_depth_buffer(np.where(valid, w, 0.0), args.near, args.far, api=space)
    distance = np.asarray(linear, dtype=np.float64)
    distance = np.where(valid, distance, np.nan)
    statement = write_image(target, distance)
    finite = distance[np.isfinite(distance)]
    extent = f"distances {float(finite.min())!r} to {float(finite.max())!r}" if finite.size else "no finite distance"
    print(
        f"wrote {target}: {image.shape[1]} x {image.shape[0]} {depth_format} buffer ({space.name}, near "
        f"{args.near!r}, far {args.far!r}) -> {statement}; {extent}" + (f"; {bad} invalid values masked" if bad else "")
    )
    return 0
