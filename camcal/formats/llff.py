"""LLFF ``poses_bounds.npy``: the camera file of the LLFF / NeRF forward-facing scenes.

Layout (Fyusion/LLFF ``llff/poses/pose_utils.py``, ``load_colmap_data`` and ``save_poses``):
a float64 ``.npy`` array of shape (N, 17), one row per image in sorted image-name order.
Row ``i`` is a 3 x 5 matrix flattened row by row, then two depth bounds::

    [ d_x r_x b_x c_x h ]
    [ d_y r_y b_y c_y w ]   near  far
    [ d_z r_z b_z c_z f ]

The first three columns are the camera's axes in world coordinates in LLFF's order
[down, right, backwards] (``pose_utils.py`` permutes COLMAP's [right, down, forwards] to
``[-u, r, -t]``), ``c`` is the camera centre, and ``(h, w, f)`` are the image height, width
and focal length in pixels (COLMAP's first camera parameter). ``near`` and ``far`` are the
0.1 and 99.9 percentiles of the depths of the points the image sees; camcal keeps them on
the record (:attr:`Camera.near`, :attr:`Camera.far`), and ``camcal to-gl --input`` uses them
when ``--near`` / ``--far`` are not given.

Pixel convention: the file has no principal point; LLFF's cameras are COLMAP's centred
SIMPLE_PINHOLE/PINHOLE cameras, principal point at the image centre, which is
``cx = W / 2 - 0.5``, ``cy = H / 2 - 0.5`` in the OpenCV convention. (The original NeRF's
``get_rays`` casts the ray of pixel (i, j) through ``(i - W / 2) / f``, that is through the
integer pixel index, half a pixel off this centre: docs/formats.md.) No lens distortion:
records read with ``distortion=None``; writing a distorted or off-centre camera warns.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from functools import partial
from pathlib import Path

import numpy as np

from ..intrinsics import Intrinsics
from . import intrinsics_table
from ._io import Source, read_bytes, write_atomic
from ._pinhole import centre, check_pinhole
from ._record import Camera

NAME = "llff"
SUFFIXES = (".npy",)
_MAGIC = b"\x93NUMPY"
_TARGET = "LLFF's poses_bounds.npy"


def sniff(path: Path, text: str) -> bool:
    """Never true for text: a poses_bounds.npy is binary (see :func:`sniff_file`)."""
    return False


def sniff_file(path: Path) -> bool:
    """True for a ``.npy`` path, but for an (N, 6) or (N, 7) intrinsics table (its header's shape)."""
    return path.suffix.lower() == ".npy" and not intrinsics_table.sniff_file(path)


def _load(path: Path, source: Source) -> np.ndarray:
    data = read_bytes(path)
    if not data.startswith(_MAGIC):
        source.fail(None, "is not a NumPy .npy file (no \\x93NUMPY header)")
    try:
        array = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as error:  # numpy's header parser raises ValueError, SyntaxError, tokenize.TokenError, ...
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        source.fail(None, f"is not a readable .npy array: {reason}")
    if not isinstance(array, np.ndarray) or array.dtype.kind not in "fiu" or array.dtype.hasobject:
        kind = getattr(array, "dtype", type(array).__name__)
        source.fail(None, f"expected an array of real numbers, got dtype {kind}")
    if array.ndim != 2 or array.shape[1] != 17 or array.shape[0] == 0:
        source.fail(
            None,
            f"expected an N x 17 array (3 x 5 [R | t | hwf] and near, far per image), got shape {array.shape} "
            "(a .npy intrinsics table is N x 6 or N x 7: fx, fy, cx, cy, width, height[, skew])",
        )
    return np.asarray(array, dtype=np.float64)


def read_file(path: Path, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """One posed record per row, named ``"image <row>"`` (the file stores no names), with its
    near/far bounds. ``image_size`` is not used: every row has its own height and width."""
    rows = _load(path, source)
    cameras = []
    for index, row in enumerate(rows):
        where = f"row {index}"
        if not np.all(np.isfinite(row)):
            column = int(np.flatnonzero(~np.isfinite(row))[0])
            source.fail(where, f"column {column} must be finite; got {row[column]!r}")
        matrix = row[:15].reshape(3, 5)
        height, width, focal = (float(v) for v in matrix[:, 4])
        for value, name in ((height, "height"), (width, "width")):
            if value <= 0 or not value.is_integer():
                source.fail(where, f"hwf {name} must be a positive whole number of pixels; got {value!r}")
        if focal <= 0:
            source.fail(where, f"hwf focal must be positive; got {focal!r}")
        near, far = float(row[15]), float(row[16])
        if not 0 < near < far:
            source.fail(where, f"bounds must satisfy 0 < near < far; got near={near!r}, far={far!r}")
        down, right, backwards, centre_ = matrix[:, 0], matrix[:, 1], matrix[:, 2], matrix[:, 3]
        camera_to_world = np.stack([right, down, -backwards], axis=1)  # OpenCV [right, down, forwards]
        R = camera_to_world.T
        t = -R @ centre_
        cx, cy = centre(int(width), int(height))
        intrinsics = source.guard(
            where, partial(Intrinsics, fx=focal, fy=focal, cx=cx, cy=cy, width=int(width), height=int(height))
        )
        cameras.append(
            source.guard(
                f"{where}: rotation",
                partial(Camera, intrinsics, None, R, t, f"image {index}", NAME, near=near, far=far),
            )
        )
    return cameras


def dump_bytes(cameras: Sequence[Camera], path: Path | None) -> bytes:
    """The ``.npy`` bytes of ``cameras`` (each posed, fx = fy, no skew; bounds default to
    0.1 and 1000 scene units when a record has none)."""
    source = Source(path if path is not None else "the output")
    rows = []
    for index, camera in enumerate(cameras):
        check_pinhole(camera, index, source, _TARGET, square=True)
        K = camera.intrinsics
        assert camera.rotation is not None
        assert camera.translation is not None
        camera_to_world = camera.rotation.T
        centre_ = -camera.rotation.T @ camera.translation
        right, down, forwards = camera_to_world[:, 0], camera_to_world[:, 1], camera_to_world[:, 2]
        hwf = np.array([float(K.height), float(K.width), float(K.fx)])
        matrix = np.stack([down, right, -forwards, centre_, hwf], axis=1)
        near, far = (camera.near, camera.far) if camera.near is not None else (0.1, 1000.0)
        rows.append(np.concatenate([matrix.ravel(), [near, far]]))
    buffer = io.BytesIO()
    np.save(buffer, np.array(rows, dtype=np.float64), allow_pickle=False)
    return buffer.getvalue()


def write_file(cameras: Sequence[Camera], path: Path) -> None:
    """Write :func:`dump_bytes` to ``path`` atomically (:func:`~camcal.formats._io.write_atomic`)."""
    write_atomic(path, dump_bytes(cameras, path))
