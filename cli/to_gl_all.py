"""``camcal to-gl --input FILE --all``: the render matrices of every camera of a file, in one run.

The file is read once as a :class:`camcal.formats.CameraBatch` (``camcal.load_batch``) and the
matrices of all N cameras are three (N, 4, 4) batch-kernel calls; nothing is built per camera
but the output text. Outputs:

- JSON Lines on stdout (default): line ``i`` is the ``to-gl --json`` document of camera ``i``
  (the same keys and values as ``to-gl --json --input FILE --name NAME_i``), compact;
- ``-o OUT.json``: one JSON array of those documents;
- ``-o OUT.npz``: arrays (:data:`NPZ_KEYS`), written with ``numpy.savez`` (no pickled objects).

Every number is checked finite before anything is written; files are written atomically.
"""

from __future__ import annotations

import argparse
import io
import itertools
import json
import re
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

import camcal
from camcal.errors import CamcalError

from . import adapters_output, output, progress
from .to_gl_cmd import clip_space_fields

SUFFIXES = (".npz", ".json")
"""The ``-o`` file types: an ``.npz`` of arrays or one ``.json`` document."""

NPZ_KEYS = (
    "projection",
    "view",
    "view_projection",
    "rotation",
    "translation",
    "names",
    "fx",
    "fy",
    "cx",
    "cy",
    "skew",
    "width",
    "height",
    "near",
    "far",
    "distorted",
    "api",
    "clip_space",
    "depth_range",
    "reversed_z",
    "ndc_y",
    "handedness",
    "framebuffer_origin",
    "pixel_convention",
)
"""The arrays of ``-o OUT.npz`` (README "to-gl --all"); ``view``, ``view_projection``,
``rotation`` and ``translation`` only for a file with poses."""

CHUNK = 4096
"""Cameras formatted per step of the JSON output (and of its progress bar)."""

_MIXED = "a CameraBatch holds posed cameras or unposed ones"
_CAMERA_FLAGS = ("fx", "fy", "cx", "cy", "width", "height")
_POSE_FLAGS = (("rvec", "--rvec"), ("tvec", "--tvec"), ("rotation", "--R"), ("translation", "--t"))


def refused_flags(args: argparse.Namespace) -> list[str]:
    """The flags given with ``--all`` that cannot apply to every camera of a file."""
    refused = ["--name"] if args.name is not None else []
    refused += [f"--{name}" for name in _CAMERA_FLAGS if getattr(args, name) is not None]
    if args.skew != 0.0:
        refused.append("--skew")
    refused += [flag for dest, flag in _POSE_FLAGS if getattr(args, dest) is not None]
    if args.format not in (None, "json"):
        refused.append(f"--format {args.format}")
    if args.pixel_convention != "opencv":
        refused.append(f"--pixel-convention {args.pixel_convention}")
    if args.output is not None and Path(args.output).suffix.lower() == ".npz" and args.layout != "row_major":
        refused.append(f"--layout {args.layout} with -o .npz")
    return refused


def check_flags(args: argparse.Namespace) -> None:
    """One error naming every flag that ``--all`` cannot take, and an unknown ``-o`` type."""
    if args.input is None:
        raise CamcalError("--all needs --input FILE: the file whose cameras it converts")
    refused = refused_flags(args)
    if refused:
        note = " (--layout applies to JSON output; the .npz holds math matrices)" if "--layout" in refused[-1] else ""
        raise CamcalError(
            "--all gives every camera of --input FILE, each with its own intrinsics, pose and name; "
            f"it cannot take {', '.join(refused)}{note}"
        )
    if args.output is not None and Path(args.output).suffix.lower() not in SUFFIXES:
        raise CamcalError(
            f"-o {args.output}: unknown output type {Path(args.output).suffix or '(no suffix)'!r}; "
            f"give a file name ending in {' or '.join(SUFFIXES)} (or leave -o out for JSON Lines on stdout)"
        )
    folder = Path(args.output).parent if args.output is not None else None
    if folder is not None and not folder.is_dir():  # before reading a large file
        raise CamcalError(f"-o {args.output}: folder {str(folder)!r} does not exist")


def planes(args: argparse.Namespace, batch: camcal.CameraBatch) -> tuple[np.ndarray, np.ndarray]:
    """(N,) near and far: ``--near`` / ``--far``, each taken from the file's per-image bounds
    (LLFF) when not given (as ``to-gl --input`` takes one record's)."""
    bounds = None if batch.near is None or batch.far is None else (batch.near, batch.far)
    near, far = adapters_output.file_planes(args.near, args.far, bounds, from_file=True)
    n = len(batch)
    return np.broadcast_to(np.asarray(near, dtype=np.float64), (n,)), np.broadcast_to(
        np.asarray(far, dtype=np.float64), (n,)
    )


class Matrices:
    """The render matrices of a batch: ``projection`` (N, 4, 4) and, posed, ``view`` and
    ``view_projection`` (N, 4, 4), computed by the batch kernels with the single-camera
    functions' conventions (``to-gl --json``: OpenCV pixel convention, ``space``)."""

    def __init__(self, batch: camcal.CameraBatch, near: np.ndarray, far: np.ndarray, space: camcal.ClipSpace) -> None:
        with output.distortion_warnings():  # one warning, with the count of distorted cameras
            self.projection = np.asarray(batch.projection(near, far, api=space))
        self.view: np.ndarray | None = None
        self.view_projection: np.ndarray | None = None
        if batch.rotations is not None and batch.translations is not None:
            self.view = np.asarray(camcal.view_from_extrinsics(batch.rotations, batch.translations, api=space))
            self.view_projection = np.asarray(
                camcal.view_projection_from_camera(
                    batch.intrinsics,
                    batch.rotations,
                    batch.translations,
                    near,
                    far,
                    pixel_convention="opencv",
                    api=space,
                )
            )
        for key in ("projection", "view", "view_projection"):
            check_finite(getattr(self, key), key, batch)


def check_finite(array: np.ndarray | None, key: str, batch: camcal.CameraBatch, allow_inf: bool = False) -> None:
    """:class:`output.NonFiniteResult` naming the camera and entry of the first non-finite
    number of ``array`` (N, ...); ``allow_inf``: +inf is the infinite far plane (JSON null)."""
    if array is None:
        return
    bad = ~np.isfinite(array)
    if allow_inf:
        bad &= array != np.inf
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        assert batch.names is not None
        name = batch.names[index[0]]
        who = f"camera {index[0]}" + (f" ({name!r})" if name is not None else "")
        raise output.NonFiniteResult(f"{key}{list(index[1:])} of {who}", float(array[index]))


# -- JSON -------------------------------------------------------------------------------------

_CELL = re.compile(r'(?:,"name":)?"@@(\d+)@@"')  # the name cell holds ',"name":…' or '' (no name)


class _Lines:
    """JSON text of one object per camera: a template of literal JSON pieces and per-camera
    cells (numbers as their shortest round-trip text, ``repr``, as ``json`` writes them; +inf
    as ``null``), so N lines are N joins of strings, not N ``json.dumps`` of dicts."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.columns: list[list[str]] = []

    def numbers(self, array: Any, *, whole: bool = False) -> list[str]:
        """Sentinels for the (N, k) numbers of ``array`` (row-major), registered as k cells."""
        values = np.asarray(array).reshape(self.n, -1)
        flat = values.astype(np.int64).ravel().tolist() if whole else values.ravel().tolist()
        texts = list(map(str if whole else repr, flat))
        for index in np.flatnonzero(np.isposinf(values.ravel())) if not whole else ():
            texts[index] = "null"  # an infinite far plane: output.number gives None
        k = values.shape[1]
        return [self.cell(texts[j::k]) for j in range(k)]

    def cell(self, column: list[str]) -> str:
        """A sentinel for one per-camera text (JSON already)."""
        self.columns.append(column)
        return f"@@{len(self.columns) - 1}@@"

    def template(self, skeleton: dict[str, Any]) -> list[str | int]:
        """The compact JSON of ``skeleton`` as literal pieces and cell indices (where its
        sentinel strings were)."""
        text = json.dumps(skeleton, separators=(",", ":"), allow_nan=False)
        parts = _CELL.split(text)  # literal, index, literal, …
        return [int(p) if i % 2 else p for i, p in enumerate(parts) if i % 2 or p]

    def join(self, template: list[str | int], start: int, stop: int) -> list[str]:
        """The text of ``template`` for cameras ``start`` … ``stop - 1``."""
        count = stop - start
        columns = [itertools.repeat(p, count) if isinstance(p, str) else self.columns[p][start:stop] for p in template]
        return list(map("".join, zip(*columns, strict=True)))


def _nested(cells: list[str], order: list[int]) -> list[list[str]]:
    return [[cells[order[4 * r + c]] for c in range(4)] for r in range(4)]


_ROW_MAJOR = list(range(16))
_TRANSPOSED = [4 * c + r for r in range(4) for c in range(4)]


def _matrix_keys(lines: _Lines, M: np.ndarray, layout: str) -> dict[str, Any]:
    cells = lines.numbers(M)
    memory = _ROW_MAJOR if layout == "row_major" else _TRANSPOSED
    return {
        "matrix": _nested(cells, _ROW_MAJOR),
        "column_major": [cells[i] for i in _TRANSPOSED],
        "layout": layout,
        "layout_matrix": _nested(cells, _TRANSPOSED if layout == "row_vector" else _ROW_MAJOR),
        "memory": [cells[i] for i in memory],
    }


def json_lines(
    batch: camcal.CameraBatch,
    matrices: Matrices,
    near: np.ndarray,
    far: np.ndarray,
    space: camcal.ClipSpace,
    api: str,
    layout: str,
) -> tuple[int, Callable[[int, int], list[str]]]:
    """(N, lines(start, stop)): the ``to-gl --json`` document of each camera as one compact
    JSON line (cli/to_gl_cmd.py ``document``, key for key)."""
    from camcal.formats.camcal_json import layout as camera_layout

    n = len(batch)
    K = batch.intrinsics
    lines = _Lines(n)
    check_finite(np.asarray(far), "far", batch, allow_inf=True)
    skewed = np.asarray(K.skew) != 0
    unskewed = camcal.Intrinsics(K.fx, K.fy, K.cx, K.cy, K.width, K.height, np.zeros(n))
    f = camcal.frustum_from_intrinsics(unskewed, near, far, pixel_convention="opencv")  # null where skewed
    planes = {k: np.asarray(getattr(f, k), dtype=np.float64) for k in ("left", "right", "bottom", "top")}
    for key, value in planes.items():
        check_finite(np.where(skewed, 0.0, value), f"frustum.{key}", batch)
    skeleton = _matrix_keys(lines, matrices.projection, layout)
    frustum = dict(zip(planes, (lines.numbers(v)[0] for v in planes.values()), strict=True))
    near_cell, far_cell = lines.numbers(near)[0], lines.numbers(far)[0]
    skeleton["frustum"] = None  # set below, after near and far (the key keeps its place)
    intrinsics = {k: lines.numbers(getattr(K, k))[0] for k in ("fx", "fy", "cx", "cy", "skew")}
    intrinsics |= {k: lines.numbers(getattr(K, k), whole=True)[0] for k in ("width", "height")}
    assert batch.groups is not None
    first = batch[0].intrinsics  # the layout's distortion entry does not depend on the intrinsics
    group_texts = [
        json.dumps(camera_layout(first, distortion=d)["distortion"], separators=(",", ":")) for d in batch.distortions
    ]
    skeleton |= {
        "intrinsics": {k: intrinsics[k] for k in ("fx", "fy", "cx", "cy", "skew", "width", "height")},
        "pixel_convention": "opencv",
        "distortion": lines.cell([group_texts[g] for g in batch.groups.tolist()]),
        "pose": None,
    }
    if batch.rotations is not None and batch.translations is not None:
        R, t = lines.numbers(batch.rotations), lines.numbers(batch.translations)
        skeleton["pose"] = {"rotation": [R[0:3], R[3:6], R[6:9]], "translation": t}
    assert batch.names is not None
    skeleton["name"] = lines.cell(["" if v is None else ',"name":' + json.dumps(v) for v in batch.names])
    skeleton |= {
        "near": near_cell,
        "far": far_cell,
        "api": api,
        "clip_space": clip_space_fields(space),
    }
    if matrices.view is not None and matrices.view_projection is not None:
        V, VP = lines.numbers(matrices.view), lines.numbers(matrices.view_projection)
        skeleton |= {
            "view": _nested(V, _ROW_MAJOR),
            "view_column_major": [V[i] for i in _TRANSPOSED],
            "view_projection": _nested(VP, _ROW_MAJOR),
            "view_projection_column_major": [VP[i] for i in _TRANSPOSED],
        }
    frustums = lines.join(lines.template({**frustum, "near": near_cell, "far": far_cell}), 0, n)
    for i in np.flatnonzero(skewed).tolist():
        frustums[i] = "null"  # a skewed camera has no glFrustum
    skeleton["frustum"] = lines.cell(frustums)
    template = lines.template(skeleton)

    def render(start: int, stop: int) -> list[str]:
        return lines.join(template, start, stop)

    return n, render


def _chunks(n: int, render: Callable[[int, int], list[str]], args: argparse.Namespace) -> Iterator[list[str]]:
    with progress.counter(n, what=f"writing {n} cameras", quiet=args.quiet, unit="camera") as advance:
        for start in range(0, n, CHUNK):
            chunk = render(start, min(n, start + CHUNK))
            yield chunk
            advance(len(chunk))


# -- npz --------------------------------------------------------------------------------------


def npz_arrays(
    batch: camcal.CameraBatch, matrices: Matrices, near: np.ndarray, far: np.ndarray, space: camcal.ClipSpace, api: str
) -> dict[str, np.ndarray]:
    """The arrays of ``-o OUT.npz`` (:data:`NPZ_KEYS`): matrices (N, 4, 4) in math layout
    (clip = M · [x, y, z, 1], row-major as numpy holds them), intrinsics (N,) in the OpenCV
    pixel convention, names (a unicode array; ``""`` for a camera without one), the planes
    (N,) (``far`` may be ``inf``) and the conventions as 0-d arrays."""
    K = batch.intrinsics
    assert batch.names is not None
    arrays: dict[str, np.ndarray] = {"projection": matrices.projection}
    if matrices.view is not None and matrices.view_projection is not None:
        arrays |= {"view": matrices.view, "view_projection": matrices.view_projection}
        arrays |= {"rotation": np.asarray(batch.rotations), "translation": np.asarray(batch.translations)}
    arrays["names"] = np.array(["" if v is None else v for v in batch.names], dtype=str)
    arrays |= {k: np.asarray(getattr(K, k), dtype=np.float64) for k in ("fx", "fy", "cx", "cy", "skew")}
    arrays |= {k: np.asarray(getattr(K, k)).astype(np.int64) for k in ("width", "height")}
    arrays |= {"near": np.array(near, dtype=np.float64), "far": np.array(far, dtype=np.float64)}
    arrays["distorted"] = np.asarray(batch.is_distorted)
    arrays |= {
        "api": np.array(api),
        "clip_space": np.array(space.name),
        "depth_range": np.array(space.depth_range),
        "reversed_z": np.array(space.reversed_z),
        "ndc_y": np.array(space.ndc_y),
        "handedness": np.array(space.handedness),
        "framebuffer_origin": np.array(space.framebuffer_origin),
        "pixel_convention": np.array("opencv"),
    }
    return arrays


def _write_npz(path: str, arrays: dict[str, np.ndarray], quiet: bool) -> None:
    from camcal.formats._io import write_atomic

    with progress.status(f"writing {path}", quiet=quiet):
        buffer = io.BytesIO()
        np.savez(buffer, allow_pickle=False, **arrays)
        write_atomic(path, buffer.getvalue())


def run(args: argparse.Namespace) -> int:
    """``to-gl --all``: read the batch, compute its matrices, write JSON Lines, .json or .npz."""
    check_flags(args)
    size = tuple(args.image_size) if args.image_size else None
    with progress.status(f"reading {args.input}", quiet=args.quiet):
        try:
            batch = camcal.load_batch(args.input, args.format_in, image_size=size)
        except CamcalError as error:
            if not str(error).startswith(_MIXED):
                raise
            detail = str(error)[len(_MIXED) :].split("(")[0].strip(" ;")
            raise CamcalError(
                f"{args.input}: --all needs every camera posed or none, and this file mixes them ({detail}; "
                "e.g. Metashape's unaligned cameras); take them one at a time with --name"
            ) from None
    near, far = planes(args, batch)
    space = camcal.clip_space(
        args.api, depth_range=args.depth_range, reversed_z=args.reversed_z, ndc_y=args.ndc_y, handedness=args.handedness
    )
    matrices = Matrices(batch, near, far, space)
    if args.output is not None and Path(args.output).suffix.lower() == ".npz":
        _write_npz(args.output, npz_arrays(batch, matrices, near, far, space, args.api), args.quiet)
        return 0
    n, render = json_lines(batch, matrices, near, far, space, args.api, args.layout)
    if args.output is not None:
        from camcal.formats._io import write_atomic

        parts = [",\n".join(chunk).encode() for chunk in _chunks(n, render, args)]  # held as bytes, once
        write_atomic(args.output, b"[\n" + b",\n".join(parts) + b"\n]\n")
        return 0
    stream = sys.stdout
    for chunk in _chunks(n, render, args):
        stream.write("\n".join(chunk) + "\n")
    stream.flush()
    return 0
