"""COLMAP binary models: ``cameras.bin``, ``images.bin`` (streamed) and ``points3D.bin``.

Byte layout, little-endian, as colmap/src/colmap/scene/reconstruction_io_binary.cc writes it
(``WriteCamerasBinary``, ``WriteImagesBinary``, ``WritePoints3DBinary``; read back by
``ReadCamerasBinary`` / ``ReadImagesBinary``) and scripts/python/read_write_model.py
(``read_cameras_binary``: ``"iiQQ"``, ``read_images_binary``: ``"idddddddi"``)::

    cameras.bin   uint64 count, then per camera: uint32 camera_id, int32 model_id,
                  uint64 width, uint64 height, float64 params[number of the model]
    images.bin    uint64 count, then per image: uint32 image_id, float64 qw qx qy qz tx ty tz,
                  uint32 camera_id, name (UTF-8, NUL-terminated), uint64 num_points2D,
                  num_points2D x (float64 x, float64 y, uint64 point3D_id)
    points3D.bin  uint64 count (camcal writes 0)

The 2D points of images.bin are skipped (seeked over), so memory does not grow with them.
Pixel and pose conventions are those of the text model (colmap_model).
"""

from __future__ import annotations

import contextlib
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from ._io import Source, open_regular
from ._record import Camera
from .colmap_model import (
    MODEL_IDS,
    MODELS,
    UNSUPPORTED_MODELS,
    CameraTable,
    Model,
    first_repeat,
    unsupported_model,
)

__all__ = ["cameras_binary", "images_binary", "points3d_binary", "read_cameras_file", "read_images_file"]

_COUNT = struct.Struct("<Q")
_POINT2D_BYTES = 24
_MAX_NAME = 65536


@dataclass(frozen=True)
class _Layout:
    """A table file: a uint64 record count, then records that start with ``head`` and hold at
    least ``tail`` bytes more (cameras: one float64 parameter; images: an empty name's NUL and
    the uint64 2D point count)."""

    noun: str
    file: str
    head: struct.Struct
    tail: int


_CAMERAS = _Layout("camera", "a cameras.bin", struct.Struct("<IiQQ"), 8)
_IMAGES = _Layout("image", "an images.bin", struct.Struct("<I7dI"), 9)


class _Table:
    """An open table file of ``layout``: its ``source``, ``stream``, byte ``size`` and record
    ``count``, refused when ``count`` records cannot fit in ``size`` bytes (0 is left for the
    caller to judge)."""

    def __init__(self, stream: IO[bytes], source: Source, layout: _Layout) -> None:
        self.stream, self.source, self.layout = stream, source, layout
        self.size = os.fstat(stream.fileno()).st_size
        noun = layout.noun
        (count,) = _COUNT.unpack(self.read(8, f"the {noun} count"))
        if count * (layout.head.size + layout.tail) > self.size:
            source.fail(None, f"says it holds {count} {noun}s, more than its {self.size} bytes can")
        self.count = int(count)

    def read(self, size: int, what: str) -> bytes:
        data = self.stream.read(size)
        if len(data) != size:
            self.source.fail(None, f"ends inside {what} (truncated file)")
        return data

    def records(self) -> Iterator[tuple[str, tuple[Any, ...]]]:
        """``(where, head fields)`` of each record, the caller reading the rest of it; bytes
        after the last record are refused."""
        head = self.layout.head
        for index in range(self.count):
            where = f"{self.layout.noun} record {index}"
            yield where, head.unpack(self.read(head.size, where))
        if self.stream.read(1):
            self.source.fail(
                None,
                f"has bytes after its {self.count} {self.layout.noun}s (not {self.layout.file}, or a corrupt one)",
            )


@contextlib.contextmanager
def _table(path: Path, layout: _Layout) -> Iterator[_Table]:
    with open_regular(path) as stream:
        yield _Table(stream, Source(path), layout)


def read_cameras_file(path: Path) -> dict[int, Camera]:
    """CAMERA_ID → unposed record for every camera of a cameras.bin."""
    with _table(path, _CAMERAS) as table:
        source = table.source
        if table.count == 0:
            source.fail(None, "has no cameras")
        cameras = CameraTable()
        for where, (camera_id, model_id, width, height) in table.records():
            if model_id in UNSUPPORTED_MODELS:
                source.fail(where, unsupported_model(UNSUPPORTED_MODELS[model_id]))
            if model_id not in MODEL_IDS:
                source.fail(where, f"unknown COLMAP model_id {model_id} (not a cameras.bin, or a corrupt one)")
            model = MODEL_IDS[model_id]
            n = len(MODELS[model])
            params = struct.unpack(f"<{n}d", table.read(8 * n, where))
            if not np.isfinite(params).all():
                source.fail(where, f"{model} parameters must be finite; got {list(params)}")
            for value, label in ((width, "width"), (height, "height")):
                if not 0 < value <= 2**31:
                    source.fail(where, f"{label} must be a positive number of pixels; got {value}")
            cameras.add(camera_id, model, width, height, params, source, where)
    return cameras


def _name(stream: IO[bytes], source: Source, where: str) -> str:
    chunks: list[bytes] = []
    total = 0
    while True:
        block = stream.peek(256)[:256] if hasattr(stream, "peek") else stream.read(1)
        if not block:
            source.fail(where, "ends inside the image name (truncated file)")
        end = block.find(b"\0")
        take = len(block) if end < 0 else end + 1
        chunks.append(stream.read(take) if hasattr(stream, "peek") else block)
        total += take
        if end >= 0:
            break
        if total > _MAX_NAME:
            source.fail(where, f"image name longer than {_MAX_NAME} bytes (no NUL terminator)")
    raw = b"".join(chunks)[:-1]
    try:
        name = raw.decode("utf-8")
    except UnicodeDecodeError:
        source.fail(where, "image name is not UTF-8 text")
    if not name or not name.isprintable():
        source.fail(where, f"image name {name[:60]!r} is empty or has control characters")
    return name


def read_images_file(path: Path, allow_empty: bool = False) -> Model | None:
    """The image table of an images.bin, its 2D points skipped (None for no images when
    ``allow_empty``)."""
    with _table(path, _IMAGES) as table:
        source, stream, count = table.source, table.stream, table.count
        if count == 0:
            if allow_empty:
                return None
            source.fail(None, "has no images")
        ids = np.empty(count, dtype=np.int64)
        camera_ids = np.empty(count, dtype=np.int64)
        pose = np.empty((count, 7), dtype=np.float64)
        names: list[str] = []
        for index, (where, record) in enumerate(table.records()):
            ids[index] = record[0]
            pose[index] = record[1:8]
            camera_ids[index] = record[8]
            names.append(_name(stream, source, where))
            (points,) = _COUNT.unpack(table.read(8, where))
            skip = points * _POINT2D_BYTES
            if stream.tell() + skip > table.size:
                source.fail(where, f"says it has {points} 2D points, past the end of the file (truncated or corrupt)")
            stream.seek(skip, os.SEEK_CUR)
    where_index = np.arange(count, dtype=np.int64)
    finite = np.isfinite(pose).all(axis=1)
    if not finite.all():
        i = int(np.argmax(~finite))
        source.fail(f"image record {i}", f"pose QW QX QY QZ TX TY TZ must be finite; got {pose[i].tolist()}")
    repeat = first_repeat(ids)
    if repeat is not None:
        second = repeat[1]
        source.fail(f"image record {second}", f"IMAGE_ID {int(ids[second])} appears twice")
    return Model({}, ids, pose[:, :4], pose[:, 4:], camera_ids, names, where_index)


# -- writing -----------------------------------------------------------------------------------


def cameras_binary(table: list[tuple[int, str, int, int, list[float]]]) -> bytes:
    """cameras.bin of rows ``(CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS)``."""
    ids = {name: model_id for model_id, name in MODEL_IDS.items()}
    out = [_COUNT.pack(len(table))]
    for camera_id, model, width, height, params in table:
        out.append(_CAMERAS.head.pack(camera_id, ids[model], width, height))
        out.append(struct.pack(f"<{len(params)}d", *params))
    return b"".join(out)


def images_binary(
    image_ids: np.ndarray, quaternions: np.ndarray, translations: np.ndarray, camera_ids: np.ndarray, names: list[str]
) -> bytes:
    """images.bin with no 2D points per image."""
    out = [_COUNT.pack(len(names))]
    pose = np.concatenate([quaternions, translations], axis=1).tolist()
    none = _COUNT.pack(0)
    for image_id, values, camera_id, name in zip(image_ids.tolist(), pose, camera_ids.tolist(), names, strict=True):
        out.append(_IMAGES.head.pack(image_id, *values, camera_id))
        out.append(name.encode("utf-8") + b"\0")
        out.append(none)
    return b"".join(out)


def points3d_binary() -> bytes:
    """An empty points3D.bin (count 0)."""
    return _COUNT.pack(0)
