"""COLMAP text models: ``cameras.txt``, ``images.txt`` (streamed) and ``points3D.txt``.

Layouts as COLMAP writes them (colmap/src/colmap/scene/reconstruction_io_text.cc,
``WriteCamerasText`` / ``WriteImagesText``; scripts/python/read_write_model.py,
``read_cameras_text`` / ``read_images_text``)::

    cameras.txt   CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]              one line per camera
    images.txt    IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME       two lines per image:
                  POINTS2D[] as (X, Y, POINT3D_ID)                   (possibly empty)

Lines starting with ``#`` are comments. images.txt is read line by line from the file: the
POINTS2D lines are checked (number characters only, a multiple of 3 fields) and dropped, so
memory does not grow with them and no size cap applies.

Numbers are plain ASCII decimal or scientific notation (``-1.5``, ``2e-3``): the token may
hold only ``0-9 + - . e E`` and must parse as a finite float; ids are ASCII digits up to
:data:`~camcal.formats.colmap_model.MAX_ID`. This rule is linear in the token length.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import math
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO

import numpy as np

from ._io import Source, format_float, open_regular, read_text
from ._record import Camera
from .colmap_model import MAX_ID, MODELS, CameraTable, Model, first_repeat, unsupported_model

__all__ = ["cameras_text", "images_text", "parse_cameras", "parse_images", "points3d_text", "read_images_file"]

CAMERAS_HEADER = "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
IMAGES_HEADER = (
    "# Image list with two lines of data per image:\n"
    "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
    "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
)
POINTS3D_HEADER = (
    "# 3D point list with one line of data per point:\n"
    "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
    "# Number of points: 0, mean track length: 0\n"
)
TOKEN_PREFIX = "# camcal model "
"""The comment line camcal writes into cameras.txt and images.txt of one model, with the same
token (:func:`model_token`) in both; a reader that finds two different tokens refuses the pair."""

_NUMBER_CHARS = b"0123456789+-.eE"
_POINT_CHARS = _NUMBER_CHARS + b" \t\r\n"
_SPACE = np.uint8(ord(" "))
_LABELS = ("QW", "QX", "QY", "QZ", "TX", "TY", "TZ")


def number(token: str | bytes, source: Source, where: str) -> float:
    """A finite float from a plain ASCII decimal token, or an error naming ``where``."""
    raw = token.encode("utf-8", "replace") if isinstance(token, str) else token
    value = None
    if raw and not raw.translate(None, _NUMBER_CHARS):
        with contextlib.suppress(ValueError):
            value = float(raw)
    if value is None or not math.isfinite(value):
        shown = raw.decode("utf-8", "replace")
        shown = shown if len(shown) <= 40 else shown[:37] + "..."
        kind = "a number" if value is None else "a finite number"
        source.fail(where, f"expected {kind} (plain ASCII decimal), got {shown!r}")
    return value


def identifier(token: str | bytes, source: Source, where: str, label: str) -> int:
    """A COLMAP id: ASCII digits, at most :data:`MAX_ID`."""
    raw = token.encode("utf-8", "replace") if isinstance(token, str) else token
    if not (raw.isdigit() and len(raw) <= 10 and int(raw) <= MAX_ID):
        shown = raw.decode("utf-8", "replace")[:40]
        source.fail(where, f"expected an integer {label} from 0 to {MAX_ID} (ASCII digits), got {shown!r}")
    return int(raw)


def _pixels(token: str, source: Source, where: str) -> int:
    value = number(token, source, where)
    if value <= 0 or value != int(value) or value > 2**31:
        source.fail(where, f"expected a positive whole number of pixels, got {token!r}")
    return int(value)


def write_token(lines: Iterable[str]) -> str | None:
    """The camcal write token among leading comment lines, or None."""
    for line in lines:
        if not line.startswith("#"):
            break
        if line.startswith(TOKEN_PREFIX):
            return line[len(TOKEN_PREFIX) :].strip()
    return None


def parse_cameras(text: str, source: Source) -> dict[int, Camera]:
    """CAMERA_ID → unposed record ``"camera <ID>"`` for every camera line of cameras.txt."""
    cameras = CameraTable()
    for line, content in enumerate(text.splitlines(), 1):
        if content.startswith("#"):
            continue
        tokens = content.split()
        if not tokens:
            continue
        where = f"line {line}"
        if len(tokens) < 4:
            source.fail(where, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]")
        camera_id = identifier(tokens[0], source, where, "CAMERA_ID")
        model = tokens[1]
        if model not in MODELS:
            source.fail(where, unsupported_model(model))
        names = MODELS[model]
        width = _pixels(tokens[2], source, f"{where}: WIDTH")
        height = _pixels(tokens[3], source, f"{where}: HEIGHT")
        if len(tokens) - 4 != len(names):
            source.fail(where, f"{model} has {len(names)} parameters ({' '.join(names)}), got {len(tokens) - 4}")
        params = tuple(number(v, source, f"{where}: {n}") for n, v in zip(names, tokens[4:], strict=True))
        cameras.add(camera_id, model, width, height, params, source, where)
    if not cameras:
        source.fail(None, "has no camera lines")
    return cameras


def _points_exact(line: str) -> bool:
    """The full POINTS2D check: number characters only, a multiple of 3 fields."""
    if not line.isascii():
        return False
    raw = line.encode("ascii")
    return not raw.translate(None, _POINT_CHARS) and len(raw.split()) % 3 == 0


def _points_line_ok(line: str) -> bool:
    """A POINTS2D line: number characters, a multiple of 3 fields (an empty line is fine).

    Lines under 4 KiB (every image line, so every misplaced one) get the full check. Longer
    ones, which only 2D points make, are checked in one fast pass: ASCII, and with single
    spaces between fields (as COLMAP writes them) a field count of spaces + 1; tabs, leading
    spaces and counts that are not a multiple of 3 fall back to the full check. A long
    line's characters are not checked one by one: camcal does not use the 2D points.
    """
    if len(line) < 4096:
        return _points_exact(line)
    if not line.isascii() or "\t" in line or line[0] == " ":
        return _points_exact(line)
    end = len(line)
    while end and line[end - 1] in "\r\n ":  # COLMAP ends each POINTS2D line with a space
        end -= 1
    spaces = int(np.count_nonzero(np.frombuffer(line.encode("ascii"), np.uint8)[:end] == _SPACE))
    return (spaces + 1) % 3 == 0 or _points_exact(line)


def parse_images(lines: Iterable[str], source: Source, allow_empty: bool = False) -> tuple[Model | None, str | None]:
    """The image table of images.txt lines (as read from the file), and its write token.

    The structure is checked line by line: an image line has 10 fields (IMAGE_ID, seven
    numbers, CAMERA_ID, NAME); the line after it is its POINTS2D line. Errors name the line.
    A file without image lines is an error, or (``allow_empty``) gives no model.
    """
    ids: list[int] = []
    camera_ids: list[int] = []
    values: list[float] = []
    names: list[str] = []
    where: list[int] = []
    header: list[str] = []
    expect_points = False
    blank_at: int | None = None
    in_header = True
    for number_, line in enumerate(lines, 1):
        if number_ == 1 and line.startswith("\ufeff"):
            line = line[1:]
        if line.startswith("#"):
            if in_header:
                header.append(line)
            continue
        in_header = False
        if expect_points:
            if not _points_line_ok(line):
                _points_error(line, number_, source)
            expect_points = False
            continue
        parts = line.split(None, 9)
        if not parts:
            if blank_at is None:
                blank_at = number_
            continue
        if blank_at is not None:
            source.fail(
                f"line {blank_at}",
                "blank line where an image line (IMAGE_ID QW QX QY QZ TX TY TZ "
                "CAMERA_ID NAME) belongs; every image has two lines",
            )
        if len(parts) < 10:
            _image_error(parts, number_, source)
        head = "".join(parts[:9])
        if (
            not head.isascii()
            or head.encode("ascii").translate(None, _NUMBER_CHARS)
            or not (parts[0].isdigit() and parts[8].isdigit() and len(parts[0]) <= 10 and len(parts[8]) <= 10)
        ):
            _image_error(parts, number_, source)
        try:
            values.extend(map(float, parts[1:8]))
        except ValueError:
            _image_error(parts, number_, source)
        ids.append(int(parts[0]))
        camera_ids.append(int(parts[8]))
        names.append(parts[9].strip())
        where.append(number_)
        expect_points = True
    if not ids:
        if allow_empty:
            return None, write_token(header)
        source.fail(None, "has no image lines")
    pose = np.array(values, dtype=np.float64).reshape(-1, 7)
    line_of = np.array(where, dtype=np.int64)
    image_ids = np.array(ids, dtype=np.int64)
    cams = np.array(camera_ids, dtype=np.int64)
    _check_values(pose, image_ids, cams, names, line_of, source)
    return Model({}, image_ids, pose[:, :4], pose[:, 4:], cams, names, line_of), write_token(header)


def _check_values(
    pose: np.ndarray,
    image_ids: np.ndarray,
    camera_ids: np.ndarray,
    names: list[str],
    line_of: np.ndarray,
    source: Source,
) -> None:
    """Whole-table checks, each naming the first line that fails."""
    finite = np.isfinite(pose).all(axis=1)
    if not finite.all():
        i = int(np.argmax(~finite))
        column = int(np.argmax(~np.isfinite(pose[i])))
        source.fail(f"line {int(line_of[i])}: {_LABELS[column]}", f"expected a finite number, got {pose[i, column]}")
    for array, label in ((image_ids, "IMAGE_ID"), (camera_ids, "CAMERA_ID")):
        big = array > MAX_ID
        if big.any():
            i = int(np.argmax(big))
            source.fail(f"line {int(line_of[i])}", f"{label} {int(array[i])} is larger than COLMAP's {MAX_ID}")
    repeat = first_repeat(image_ids)
    if repeat is not None:
        first, second = repeat
        source.fail(
            f"line {int(line_of[second])}",
            f"IMAGE_ID {int(image_ids[second])} appears twice (also on line {int(line_of[first])})",
        )
    for i, name in enumerate(names):
        if not name.isprintable():
            source.fail(f"line {int(line_of[i])}", f"image NAME {name[:60]!r} has control characters")


def _image_error(parts: list[str], line: int, source: Source) -> None:
    where = f"line {line}"
    if len(parts) < 10:
        source.fail(
            where,
            f"expected an image line IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME (10 fields), "
            f"got {len(parts)} fields; is a POINTS2D line missing or an image line cut short?",
        )
    identifier(parts[0], source, where, "IMAGE_ID")
    for token, label in zip(parts[1:8], _LABELS, strict=True):
        number(token, source, f"{where}: {label}")
    identifier(parts[8], source, where, "CAMERA_ID")
    source.fail(where, "not a valid image line")  # pragma: no cover - one of the checks above fails


def _points_error(line: str, number_: int, source: Source) -> None:
    fields = line.split()
    if not line.isascii() or line.encode("ascii").translate(None, _POINT_CHARS):
        source.fail(
            f"line {number_}",
            f"expected the POINTS2D line (X Y POINT3D_ID triples) of the image above, "
            f"got text that is not numbers ({len(fields)} fields); is a POINTS2D line missing?",
        )
    source.fail(
        f"line {number_}",
        f"expected POINTS2D[] as triples X Y POINT3D_ID, got {len(fields)} numbers (not a multiple of 3)",
    )


def _lines(stream: IO[bytes], source: Source) -> Iterator[str]:
    count = 0
    with io.TextIOWrapper(stream, encoding="utf-8") as text:
        try:
            for line in text:
                count += 1
                yield line
        except UnicodeDecodeError:
            source.fail(f"line {count + 1}", "is not UTF-8 text")


def read_images_file(path: Path, allow_empty: bool = False) -> tuple[Model | None, str | None]:
    """Stream images.txt from ``path`` (a regular file, :func:`~camcal.formats._io.open_regular`;
    no size cap)."""
    source = Source(path)
    stream = open_regular(path)
    try:
        return parse_images(_lines(stream, source), source, allow_empty)
    except OSError as error:
        source.fail(None, f"cannot be read: {error.strerror or error}")
    finally:
        stream.close()


def read_cameras_file(path: Path) -> tuple[dict[int, Camera], str | None]:
    """The camera table of a cameras.txt and its write token."""
    text = read_text(path)
    return parse_cameras(text, Source(path)), write_token(text.splitlines())


# -- writing -----------------------------------------------------------------------------------


def camera_rows(table: list[tuple[int, str, int, int, list[float]]]) -> str:
    """The data lines of cameras.txt for rows ``(CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS)``."""
    return "".join(
        f"{camera_id} {model} {width} {height} {' '.join(format_float(v) for v in params)}\n"
        for camera_id, model, width, height, params in table
    )


def image_rows(
    image_ids: np.ndarray, quaternions: np.ndarray, translations: np.ndarray, camera_ids: np.ndarray, names: list[str]
) -> str:
    """The data lines of images.txt, each image followed by an empty POINTS2D line."""
    pose = np.concatenate([quaternions, translations], axis=1).tolist()
    return "".join(
        f"{image_id} {' '.join(map(repr, values))} {camera_id} {name}\n\n"
        for image_id, values, camera_id, name in zip(image_ids.tolist(), pose, camera_ids.tolist(), names, strict=True)
    )


def model_token(cameras: str, images: str) -> str:
    """The write token of one model: a hash of its camera and image lines, so the two files of
    one write carry the same token and files of different writes (almost surely) do not."""
    return hashlib.sha256(cameras.encode("utf-8") + b"\0" + images.encode("utf-8")).hexdigest()[:16]


def cameras_text(rows: str, count: int, token: str) -> bytes:
    """cameras.txt: COLMAP's header, the write token, the camera lines."""
    return (CAMERAS_HEADER + f"# Number of cameras: {count}\n{TOKEN_PREFIX}{token}\n" + rows).encode("utf-8")


def images_text(rows: str, count: int, token: str) -> bytes:
    """images.txt: COLMAP's header, the write token, the image lines (empty POINTS2D lines:
    camcal keeps no 2D points)."""
    return (
        IMAGES_HEADER + f"# Number of images: {count}, mean observations per image: 0\n{TOKEN_PREFIX}{token}\n" + rows
    ).encode("utf-8")


def points3d_text() -> bytes:
    """An empty points3D.txt: COLMAP needs the file; known poses have no 3D points."""
    return POINTS3D_HEADER.encode("utf-8")
