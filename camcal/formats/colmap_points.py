"""COLMAP sparse points: ``points3D.txt`` and ``points3D.bin`` (read only).

points3D.txt has one line per point, ``POINT3D_ID X Y Z R G B ERROR TRACK[]`` with TRACK[]
pairs ``IMAGE_ID POINT2D_IDX``; ``#`` starts a comment. points3D.bin is little-endian: a
uint64 count, then per point uint64 id, 3 float64 X Y Z, 3 uint8 R G B, float64 ERROR, uint64
track length and that many (int32 IMAGE_ID, int32 POINT2D_IDX) pairs (COLMAP's
scripts/python/read_write_model.py, ``read_points3D_text`` and ``read_points3d_binary``).
X Y Z are world coordinates, the frame of the images.txt poses beside it. The tracks are
read past, not kept.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._checks import check_integer, check_path, check_rule, check_shape, host, real_array
from ..errors import CamcalError
from ._io import MAX_FILE_BYTES, Source, read_text

__all__ = ["SparsePoints", "load_colmap_points", "points_beside"]

_POINT = struct.Struct("<QdddBBBdQ")  # id, X Y Z, R G B, error, track length: 51 bytes
_TRACK_ENTRY_BYTES = 8  # int32 IMAGE_ID + int32 POINT2D_IDX


@dataclass(frozen=True, eq=False)
class SparsePoints:
    """3-D points of a reconstruction: ``xyz`` (N, 3) float64 world coordinates, ``rgb``
    (N, 3) uint8 colours, ``error`` (N,) mean reprojection error in pixels, ``ids`` (N,)
    COLMAP POINT3D_IDs.

    >>> points = SparsePoints(np.zeros((2, 3)), np.zeros((2, 3), np.uint8), np.zeros(2), np.arange(2))
    >>> len(points), len(points.subsample(1))
    (2, 1)
    """

    xyz: np.ndarray
    rgb: np.ndarray
    error: np.ndarray
    ids: np.ndarray

    def __post_init__(self) -> None:
        xyz = real_array(self.xyz, "xyz", (None, 3), batched=False, finite=True)
        n = len(xyz)
        error = real_array(self.error, "error", (n,), batched=False)
        rgb, ids = host(self.rgb), host(self.ids)
        for array, name, tail in ((rgb, "rgb", (n, 3)), (ids, "ids", (n,))):
            if not np.issubdtype(array.dtype, np.integer):
                raise CamcalError(f"{name} must be integers; got dtype {array.dtype}")
            check_shape(array, tail, name, batched=False)
        check_rule(np, (rgb >= 0) & (rgb <= 255), rgb, "rgb", "be 8-bit colours in [0, 255]")
        for name, value in (("xyz", xyz), ("rgb", rgb.astype(np.uint8)), ("error", error), ("ids", ids)):
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    def subsample(self, count: int, seed: int = 0) -> SparsePoints:
        """At most ``count`` of the points, drawn without replacement (the same for a seed),
        in their original order; all of them when there are no more than ``count``."""
        count = check_integer(count, "count", 0)
        seed = check_integer(seed, "seed", 0)
        if len(self) <= count:
            return self
        keep = np.sort(np.random.default_rng(seed).choice(len(self), size=count, replace=False))
        return SparsePoints(self.xyz[keep], self.rgb[keep], self.error[keep], self.ids[keep])


def _read_text_points(path: Path) -> SparsePoints:
    source = Source(path)
    rows: list[tuple[float, ...]] = []
    ids: list[int] = []
    for number, line in enumerate(read_text(path).splitlines(), 1):
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        where = f"line {number}"
        if len(tokens) < 8 or (len(tokens) - 8) % 2:
            source.fail(where, "expected POINT3D_ID X Y Z R G B ERROR TRACK[] (IMAGE_ID POINT2D_IDX pairs)")
        if not tokens[0].isdigit():
            source.fail(where, f"expected an integer POINT3D_ID, got {tokens[0]!r}")
        values = [
            source.number(v, f"{where}: {label}")
            for v, label in zip(tokens[1:8], ("X", "Y", "Z", "R", "G", "B", "ERROR"), strict=True)
        ]
        for value, label in zip(values[3:6], "RGB", strict=True):
            if not (0 <= value <= 255 and value == int(value)):
                source.fail(where, f"{label} must be an integer 0…255, got {value!r}")
        ids.append(int(tokens[0]))
        rows.append(tuple(values))
    if not rows:  # a model of known poses: COLMAP writes an empty points3D
        return SparsePoints(
            np.empty((0, 3)), np.empty((0, 3), dtype=np.uint8), np.empty(0), np.empty(0, dtype=np.int64)
        )
    table = np.array(rows, dtype=np.float64)
    return SparsePoints(table[:, :3], table[:, 3:6].astype(np.uint8), table[:, 6], np.array(ids, dtype=np.int64))


def _read_binary_points(path: Path) -> SparsePoints:
    source = Source(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            source.fail(None, f"is {size} bytes, larger than the {MAX_FILE_BYTES}-byte limit")
        data = path.read_bytes()
    except OSError as error:
        source.fail(None, f"cannot be read: {error.strerror or error}")
    if len(data) < 8:
        source.fail(None, "is too short for a points3D.bin (no point count)")
    (count,) = struct.unpack_from("<Q", data, 0)
    if count * _POINT.size > len(data):
        source.fail(None, f"says it holds {count} points, which its {len(data)} bytes cannot")
    xyz = np.empty((count, 3))
    rgb = np.empty((count, 3), dtype=np.uint8)
    errors = np.empty(count)
    ids = np.empty(count, dtype=np.int64)
    offset = 8
    for index in range(count):
        if offset + _POINT.size > len(data):
            source.fail(None, f"ends inside point {index} of {count} (byte {offset})")
        point_id, x, y, z, r, g, b, e, track = _POINT.unpack_from(data, offset)
        ids[index], xyz[index], rgb[index], errors[index] = point_id, (x, y, z), (r, g, b), e
        offset += _POINT.size + track * _TRACK_ENTRY_BYTES
    if offset != len(data):
        source.fail(
            None,
            f"has {len(data) - offset} bytes after its {count} points"
            if offset < len(data)
            else f"ends inside the track of point {count - 1}",
        )
    if not np.all(np.isfinite(xyz)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(xyz), axis=1))[0])
        source.fail(None, f"point {bad} (POINT3D_ID {int(ids[bad])}) has a non-finite coordinate")
    return SparsePoints(xyz, rgb, errors, ids)


def load_colmap_points(path: str | os.PathLike[str]) -> SparsePoints:
    """The sparse points of a COLMAP ``points3D.txt`` or ``points3D.bin`` (by suffix).

    Args:
        path: the file; ``.bin`` is read as COLMAP's binary model, anything else as text.

    Returns:
        :class:`SparsePoints` (world coordinates, the frame of the images.txt poses);
        :class:`CamcalError` naming the file and line for malformed content.

    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp(), "points3D.txt")
    >>> _ = path.write_text("# 3D point list\\n7 1.5 -2 3 255 128 0 0.4 1 12 2 40\\n")
    >>> points = load_colmap_points(path)
    >>> points.xyz.tolist(), points.rgb.tolist(), points.ids.tolist()
    ([[1.5, -2.0, 3.0]], [[255, 128, 0]], [7])
    """
    p = check_path(path)
    if not p.is_file():
        Source(p).fail(None, "no such file" if not p.exists() else "is not a file")
    return _read_binary_points(p) if p.suffix.lower() == ".bin" else _read_text_points(p)


def points_beside(path: str | os.PathLike[str]) -> Path | None:
    """The COLMAP points3D file next to an ``images.txt`` / ``images.bin``, or None.

    ``points3D`` with the same suffix as ``path`` is preferred, then the other one; any other
    file name (a NeRF transforms.json, a cameras.txt) gives None.

    >>> points_beside("sparse/0/transforms.json") is None
    True
    """
    p = Path(path)
    if p.stem != "images" or p.suffix.lower() not in (".txt", ".bin"):
        return None
    for suffix in dict.fromkeys((p.suffix.lower(), ".txt", ".bin")):
        candidate = p.with_name(f"points3D{suffix}")
        if candidate.is_file():
            return candidate
    return None
