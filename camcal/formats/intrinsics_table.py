"""A table of bare pinhole intrinsics: ``cameras.csv`` or ``cameras.npy``, one camera a row.

The layout camcal reads for a batch of cameras that have no pose and no lens distortion
(a synthetic-data generator's camera list, a spreadsheet export, ``np.save`` of an array):

- ``.csv``: a header line naming the columns ``fx, fy, cx, cy, width, height`` and optionally
  ``skew``, in any order (case-insensitive, optionally double-quoted), then one comma-separated
  row of plain ASCII numbers per camera. Blank lines are skipped. Missing, unknown (a pandas
  index column included) and duplicate column names are refused, and so is any cell that is
  not a number, naming its line, row and column::

      fx,fy,cx,cy,width,height
      500,500,319.5,239.5,640,480

- ``.npy``: a float array of shape (N, 6) or (N, 7), columns in the order
  ``fx, fy, cx, cy, width, height[, skew]`` (``np.save("cameras.npy", table)``). LLFF's
  ``poses_bounds.npy`` is also ``.npy``, with shape (N, 17): the shape alone tells them apart
  (:func:`sniff_file`), and any other shape is refused by the LLFF reader's message.

Values are in the OpenCV pixel convention (``(0, 0)`` is the centre of the top-left pixel,
docs/conventions.md), the convention of :class:`camcal.Intrinsics`: ``K = [[fx, skew, cx],
[0, fy, cy], [0, 0, 1]]``. fx, fy must be positive and finite, width and height positive whole
numbers of pixels (at most :data:`~camcal.formats._io.MAX_PIXELS`), cx, cy and skew finite
(a principal point outside the image is legal: a crop). Row ``i`` (0-based, blank lines not
counted) becomes the record named ``"row i"``, with no pose and no distortion.

The table is parsed straight into (N,) arrays (:func:`read_batch`, ``numpy.loadtxt`` on the
CSV body after a character check), with no per-row Python object; only a table that fails
that fast path is walked row by row, to name the cell that is wrong. The format is read-only.
"""

from __future__ import annotations

import io
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import CamcalError
from ..intrinsics import Intrinsics
from ._batch import CameraBatch
from ._io import MAX_PIXELS, Source, decode_text, open_regular, parse_number, read_bytes
from ._record import Camera

__all__ = ["COLUMNS", "OPTIONAL_COLUMNS", "read", "read_batch", "read_batch_file", "read_file", "sniff", "sniff_file"]

NAME = "intrinsics_table"
SUFFIXES = (".csv", ".npy")
COLUMNS = ("fx", "fy", "cx", "cy", "width", "height")
"""The columns every table has (a ``.npy`` table in this order)."""
OPTIONAL_COLUMNS = ("skew",)
"""The column a table may add (a ``.npy`` table as its seventh); 0 when absent."""
_ALL = COLUMNS + OPTIONAL_COLUMNS
_MAGIC = b"\x93NUMPY"
_CSV_CHARACTERS = re.compile(r"[^0-9eE+\-., \t\r\n]")
_HEADER_HINT = ",".join(COLUMNS) + "[,skew]"


def _header_cells(line: str) -> list[str]:
    return [cell.strip(" \t\r").strip('"').strip(" \t").lower() for cell in line.split(",")]


def _first_line(text: str) -> tuple[int, str, int]:
    """(0-based line index, text, offset of the next line) of the first non-blank line (lines
    end at ``\n``, as ``numpy.loadtxt`` reads them); (-1, "", len(text)) when there is none."""
    start, index = 0, 0
    while start < len(text):
        end = text.find("\n", start)
        end = len(text) if end < 0 else end
        if text[start:end].strip():
            return index, text[start:end], end + 1
        start, index = end + 1, index + 1
    return -1, "", len(text)


def sniff(path: Path, text: str) -> bool:
    """True for a ``.csv`` whose first line has a comma (the header; its names are checked when
    read, so a typo is named), or for any file whose first line is exactly a header of the
    table's column names."""
    _, header, _ = _first_line(text)
    if path.suffix.lower() == ".csv":
        return "," in header
    cells = _header_cells(header)
    return set(COLUMNS) <= set(cells) <= set(_ALL) and len(cells) == len(set(cells))


def _npy_header(path: Path) -> tuple[tuple[int, ...], np.dtype] | None:
    """The (shape, dtype) of a ``.npy`` file from its header alone, or None when it has none."""
    try:
        with open_regular(path) as stream:
            version = np.lib.format.read_magic(stream)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(stream)
            else:
                shape, _, dtype = np.lib.format.read_array_header_2_0(stream)
    except Exception:  # not a file, not .npy, a header numpy cannot parse: not this format's
        return None
    return tuple(shape), dtype


def sniff_file(path: Path) -> bool:
    """True for a ``.npy`` file whose header gives a 2-D array of 6 or 7 columns (and never
    for LLFF's (N, 17) ``poses_bounds.npy``)."""
    if path.suffix.lower() != ".npy":
        return False
    header = _npy_header(path)
    return header is not None and len(header[0]) == 2 and header[0][1] in (6, 7)


def _header(text: str, source: Source) -> tuple[int, list[str], int]:
    """(line index of the header, its column names, offset of the body), checked."""
    index, line, body = _first_line(text)
    if index < 0:
        source.fail(None, "is empty")
    cells = _header_cells(line)
    where = f"line {index + 1} (the header)"
    if all(_is_number(cell) for cell in cells):
        source.fail(where, f"the first line must name the columns, e.g. {_HEADER_HINT}; got numbers")
    for position, cell in enumerate(cells):
        if cell == "":
            source.fail(where, f"column {position + 1} has no name (an index column? write the table without it)")
        if cell not in _ALL:
            source.fail(where, f"unknown column {cell!r}; the columns are {', '.join(_ALL)} (skew optional)")
        if cells.index(cell) != position:
            source.fail(where, f"column {cell!r} appears twice (columns {cells.index(cell) + 1} and {position + 1})")
    missing = [name for name in COLUMNS if name not in cells]
    if missing:
        source.fail(where, f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} ({_HEADER_HINT})")
    return index, cells, body


def _is_number(cell: str) -> bool:
    try:
        parse_number(cell)
    except CamcalError:
        return False
    return True


def _rows_slowly(lines: list[str], first: int, names: list[str], source: Source) -> np.ndarray:
    """The table walked row by row, naming the first cell that is not a number (the fast
    path refused the body; this finds where)."""
    rows: list[list[float]] = []
    for offset, line in enumerate(lines):
        if not line.strip():
            continue
        where = f"line {first + offset + 1} (row {len(rows)})"
        cells = line.split(",")
        if len(cells) != len(names):
            source.fail(where, f"expected {len(names)} comma-separated values ({', '.join(names)}), got {len(cells)}")
        row = []
        for name, cell in zip(names, cells, strict=True):
            try:
                row.append(parse_number(cell.strip(" \t\r")))
            except CamcalError as error:
                source.fail(f"{where}, column {name}", error.problem)
        rows.append(row)
    if not rows:
        source.fail(None, "has a header but no camera rows")
    return np.array(rows, dtype=np.float64)


def _csv_table(text: str, source: Source) -> tuple[np.ndarray, list[str], Callable[[], list[int]]]:
    """(values (N, k), column names, the function giving the 0-based line of each row)."""
    index, names, offset = _header(text, source)
    first = index + 1
    body = text[offset:]

    def line_of() -> list[int]:  # needed only for an error message
        return [first + i for i, line in enumerate(body.split("\n")) if line.strip()]

    values: np.ndarray | None = None
    if body.strip() and not _CSV_CHARACTERS.search(body):
        try:
            values = np.loadtxt(io.StringIO(body), delimiter=",", comments=None, ndmin=2, dtype=np.float64)
        except ValueError:
            values = None
    if values is None or values.shape[1] != len(names):
        values = _rows_slowly(body.split("\n"), first, names, source)  # names the bad cell
    return values, names, line_of


def _check(values: np.ndarray, names: list[str], source: Source, line_of: Callable[[], list[int]] | None) -> Intrinsics:
    """The (N,) :class:`Intrinsics` of a checked (N, k) table, naming the row and column of
    the first value out of range (``line_of()[i]``: the 0-based CSV line of row ``i``)."""

    def fail(row: int, name: str, problem: str) -> None:
        where = f"row {row}" if line_of is None else f"line {line_of()[row] + 1} (row {row})"
        source.fail(f"{where}, column {name}", f"{problem}; got {float(values[row, names.index(name)])!r}")

    columns = {name: values[:, names.index(name)] for name in names}
    for name in names:
        bad = ~np.isfinite(columns[name])
        if bad.any():
            fail(int(np.argmax(bad)), name, "must be a finite number")
    for name in ("fx", "fy"):
        bad = ~(columns[name] > 0)
        if bad.any():
            fail(int(np.argmax(bad)), name, "must be positive")
    for name in ("width", "height"):
        column = columns[name]
        bad = ~((column >= 1) & (column <= MAX_PIXELS) & (column == np.floor(column)))
        if bad.any():
            fail(int(np.argmax(bad)), name, f"must be a positive whole number of pixels (at most {MAX_PIXELS})")
    skew = columns.get("skew", np.zeros(len(values)))
    return Intrinsics(
        fx=columns["fx"].copy(),
        fy=columns["fy"].copy(),
        cx=columns["cx"].copy(),
        cy=columns["cy"].copy(),
        width=columns["width"].astype(np.int64),
        height=columns["height"].astype(np.int64),
        skew=np.array(skew, dtype=np.float64),
    )


def _batch(K: Intrinsics, n: int) -> CameraBatch:
    return CameraBatch(K, names=tuple(f"row {i}" for i in range(n)), source_format=NAME)


def read_batch(text: str, source: Source, image_size: tuple[int, int] | None = None) -> CameraBatch:
    """The :class:`~camcal.formats.CameraBatch` of a CSV table (``image_size`` is not used:
    every row has its own width and height).

    >>> batch = read_batch("fx,fy,cx,cy,width,height\\n500,500,319.5,239.5,640,480\\n", Source("cameras.csv"))
    >>> batch.names, batch.intrinsics.cx.tolist(), batch.has_poses
    (('row 0',), [319.5], False)
    """
    values, names, line_of = _csv_table(text, source)
    return _batch(_check(values, names, source, line_of), len(values))


def _npy_table(data: bytes, source: Source) -> np.ndarray:
    try:
        array = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as error:  # numpy's header parser raises ValueError, SyntaxError, ...
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        source.fail(None, f"is not a readable .npy array: {reason}")
    if not isinstance(array, np.ndarray) or array.dtype.kind != "f":
        kind = getattr(array, "dtype", type(array).__name__)
        source.fail(None, f"expected a float array of intrinsics, got dtype {kind} (save it with .astype(np.float64))")
    if array.ndim != 2 or array.shape[1] not in (6, 7) or array.shape[0] == 0:
        source.fail(None, f"expected an N x 6 or N x 7 array ({', '.join(_ALL)} per camera), got shape {array.shape}")
    return np.asarray(array, dtype=np.float64)


def read_batch_file(path: Path, source: Source, image_size: tuple[int, int] | None = None) -> CameraBatch:
    """The :class:`~camcal.formats.CameraBatch` of a ``.npy`` table, or of a CSV table
    (``read_batch``) when the file is not ``.npy``."""
    data = read_bytes(path)
    if not data.startswith(_MAGIC):
        text = decode_text(data, source, "is neither a .npy array nor UTF-8 CSV text")
        return read_batch(text, source, image_size)
    values = _npy_table(data, source)
    names = list(_ALL[: values.shape[1]])
    return _batch(_check(values, names, source, None), len(values))


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """The records of a CSV table: ``read_batch(...).records()``."""
    return read_batch(text, source, image_size).records()


def read_file(path: Path, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """The records of a ``.npy`` (or CSV) table: ``read_batch_file(...).records()``."""
    return read_batch_file(path, source, image_size).records()
