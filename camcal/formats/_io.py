"""File access and value parsing shared by the format modules.

Every problem becomes a :class:`CamcalError` whose message starts with the file name and,
where there is one, the key or line: ``"ost.yaml: key 'camera_matrix.data': expected 9
numbers, got 8"``. Values quoted in messages are excerpts (:func:`excerpt`), so a message
stays short whatever the file holds.

Numbers (:func:`parse_number`, :func:`parse_integer`) are plain ASCII decimal or scientific
notation, the one syntax every calibration tool writes and reads the same way: no unicode
digits, no ``_`` separators, no ``inf`` / ``nan`` words, no hexadecimal, octal or
sexagesimal forms.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import re
import stat
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any, NoReturn, TypeVar

from .._checks import excerpt
from ..errors import CamcalError

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_PIXELS",
    "Source",
    "excerpt",
    "keyed_lines",
    "only_camera",
    "open_regular",
    "parse_integer",
    "parse_number",
    "read_bytes",
    "read_text",
    "write_atomic",
]

MAX_FILE_BYTES = 256 * 2**20
"""Calibration files that must be held whole (every format but COLMAP's images.txt, which is
streamed) are refused over this size (256 MiB), before they are read."""

MAX_PIXELS = 2**31 - 1
"""The largest image width or height: a 32-bit signed int, as OpenCV (``int``), ROS
CameraInfo (``uint32``) and COLMAP (``int``) store it."""

_MAX_MESSAGE = 400
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
# Unambiguous: each character can be consumed by only one part of the pattern, so a failed
# match backtracks at most once per character (linear time, unlike [0-9]+\.?[0-9]*).
_INTEGER = re.compile(r"[+-]?[0-9]+")
_EXACT_INTEGER = 2**53


def _syntax_problem(text: str) -> str:
    """Why ``text`` is not a plain decimal number (for the error message)."""
    stripped = text.strip()
    if not stripped:
        return "expected a number, got an empty value"
    if not stripped.isascii():
        odd = next(c for c in stripped if not c.isascii())
        return (
            f"expected a plain ASCII decimal number, got {excerpt(text)} (the character {odd!r}, "
            f"U+{ord(odd):04X}, is not an ASCII digit)"
        )
    if "_" in stripped and _DECIMAL.fullmatch(stripped.replace("_", "")):
        return f"expected a plain decimal number, got {excerpt(text)} (no '_' digit separators)"
    if stripped.lstrip("+-.").lower() in ("inf", "infinity", "nan"):
        return f"expected a number, got {excerpt(text)} (a finite value is required)"
    return f"expected a number, got {excerpt(text)}"


def parse_number(text: str, *, leading_zeros: bool = True) -> float:
    """The finite float a plain decimal token spells, or a :class:`CamcalError` saying why not.

    Accepted: ``[+-]`` digits with an optional ``.`` fraction (or ``.`` digits), then an
    optional exponent ``e[+-]digits``; ASCII only; surrounding whitespace is ignored.
    Refused: unicode digits (``５``, ``٥``, ``²``), ``_`` separators, ``inf`` / ``nan``,
    hexadecimal, ``10:40``, and values beyond the float64 range (``1e400``, or an integer
    of 310 digits). With ``leading_zeros=False`` an integer token with a leading zero
    (``0311``) is refused too: YAML 1.1 (PyYAML) and yaml-cpp's integer conversion read it
    as octal, a person as decimal. Linear time in the token's length.

    >>> parse_number("-1.5e3"), parse_number(" 42 ")
    (-1500.0, 42.0)
    >>> parse_number("1_000")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: expected a plain decimal number, got '1_000' (no '_' digit separators)
    """
    stripped = text.strip()
    if not _DECIMAL.fullmatch(stripped):
        raise CamcalError(_syntax_problem(text))
    if (
        not leading_zeros
        and _INTEGER.fullmatch(stripped)
        and len(stripped.lstrip("+-")) > 1
        and stripped.lstrip("+-").startswith("0")
    ):
        raise CamcalError(
            f"expected a decimal number, got {excerpt(text)} (an integer with a leading zero is "
            "octal in YAML 1.1 and yaml-cpp; write it without the zero)"
        )
    value = float(stripped)
    if not math.isfinite(value):
        raise CamcalError(f"expected a finite number (within the float64 range), got {excerpt(text)}")
    return value


def parse_integer(text: str, *, low: int | None = None, high: int | None = None) -> int:
    """The integer a plain decimal token spells (``[+-]digits``, ASCII), within ``[low, high]``.

    For ids and counts (a COLMAP CAMERA_ID, a point count). Refused like
    :func:`parse_number`, and also a fraction or exponent (``1.0``, ``1e3``) and anything
    outside the bounds; at most 19 digits are read (no int conversion of a huge token).

    >>> parse_integer("0017", low=0)
    17
    >>> parse_integer("²")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: expected a plain ASCII decimal number, got '²' (the character '²', ...
    """
    stripped = text.strip()
    if not _INTEGER.fullmatch(stripped):
        if _DECIMAL.fullmatch(stripped):
            raise CamcalError(f"expected a whole number, got {excerpt(text)}")
        raise CamcalError(_syntax_problem(text))
    digits = stripped.lstrip("+-").lstrip("0")
    if len(digits) > 19:
        raise CamcalError(f"expected an integer of at most 19 digits, got {excerpt(text)}")
    value = int(stripped)
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = f"[{low if low is not None else '-inf'}, {high if high is not None else 'inf'}]"
        raise CamcalError(f"expected an integer in {bounds}, got {excerpt(text)}")
    return value


class Source:
    """A named input (a file path or ``"<string>"``) that raises errors naming itself."""

    def __init__(self, name: str | os.PathLike[str]) -> None:
        self.name = str(name)

    def fail(self, where: str | None, problem: str, *, remedy: tuple[str, str] | None = None) -> NoReturn:
        """Raise ``CamcalError("<file>: <where>: <problem>", remedy=remedy)``, at most a few
        hundred characters (a longer ``where`` or ``problem`` is cut to an excerpt)."""
        parts = [self.name] + ([where] if where else []) + [problem]
        message = ": ".join(parts)
        if len(message) > _MAX_MESSAGE:
            message = message[: _MAX_MESSAGE - 40] + f"… ({len(message)} characters)"
        raise CamcalError(message, remedy=remedy)

    def number(self, value: Any, where: str, *, leading_zeros: bool = True) -> float:
        """A finite float from a parsed value: an int, a float or a token :func:`parse_number` reads."""
        if isinstance(value, bool):
            self.fail(where, f"expected a number, got {value!r}")
        if isinstance(value, str):
            try:
                return parse_number(value, leading_zeros=leading_zeros)
            except CamcalError as error:
                self.fail(where, error.problem)
        if not isinstance(value, int | float):
            self.fail(where, f"expected a number, got {excerpt(value)}")
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            self.fail(where, f"expected a finite number within the float64 range, got {excerpt(value)}")
        return number

    def numbers(
        self, values: Any, where: str, count: int | Sequence[int] | None = None, *, leading_zeros: bool = True
    ) -> list[float]:
        """A list of finite floats, optionally of an allowed length."""
        if isinstance(values, str) or not isinstance(values, Sequence):
            self.fail(where, f"expected a list of numbers, got {excerpt(values)}")
        counts = (count,) if isinstance(count, int) else count
        if counts is not None and len(values) not in counts:
            wanted = " or ".join(map(str, counts))
            self.fail(where, f"expected {wanted} numbers, got {len(values)}")
        return [self.number(v, f"{where}[{i}]", leading_zeros=leading_zeros) for i, v in enumerate(values)]

    def pixels(self, value: Any, where: str, *, leading_zeros: bool = True) -> int:
        """A whole number of pixels in [1, :data:`MAX_PIXELS`] (``1920`` or ``1920.0``)."""
        number = self.number(value, where, leading_zeros=leading_zeros)
        if not 1 <= number <= MAX_PIXELS or number != int(number):
            self.fail(where, f"expected a positive whole number of pixels (at most {MAX_PIXELS}), got {excerpt(value)}")
        return int(number)

    def camera_matrix(self, values: Any, where: str) -> list[list[float]]:
        """A 3 x 3 pinhole camera matrix whose last row is exactly [0, 0, 1].

        A file's K is stored normalised; any other last row (``K[2][2] = 4``, a perspective
        row) is not a camera matrix, and dividing it through would invent a camera.
        """
        rows = [[float(v) for v in row] for row in values]
        if len(rows) != 3 or any(len(row) != 3 for row in rows):
            self.fail(where, "expected a 3 x 3 camera matrix")
        if rows[2] != [0.0, 0.0, 1.0]:
            self.fail(where, f"not a camera matrix: its last row must be [0, 0, 1], got {excerpt(rows[2])}")
        return rows

    def pose(self, rows: Any, where: str, convention: str = "opengl") -> tuple[Any, Any]:
        """OpenCV extrinsics (R, t) of a 4 x 4 camera-to-world matrix (NeRF, Blender).

        An entry of the rotation part beyond ±1 (1 + 1e-6) is refused before any arithmetic:
        it is not a rotation, and squaring 1e308 would overflow on the way to saying so.
        """
        import numpy as np

        from ..poses import extrinsics_from_pose

        T = np.array(rows, dtype=np.float64)
        if T.shape != (4, 4):
            self.fail(where, "expected a 4 x 4 matrix")
        worst = float(np.abs(T[:3, :3]).max())
        if worst > 1 + 1e-6:
            self.fail(
                where,
                f"not a rotation (not a rigid transform): its rotation part has an entry of "
                f"magnitude {excerpt(worst)}, beyond 1",
            )
        try:
            with np.errstate(over="raise", invalid="raise"):
                return self.guard(where, extrinsics_from_pose, T, convention=convention)
        except FloatingPointError:
            self.fail(where, "values beyond the float64 range")

    def guard(self, where: str | None, build: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        """``build(*args, **kwargs)``, with a :class:`CamcalError` it raises prefixed by this
        file and ``where``."""
        try:
            return build(*args, **kwargs)
        except CamcalError as error:
            self.fail(where, error.problem, remedy=error.remedy)


def tokens_are_numbers(tokens: Sequence[str]) -> bool:
    """True when every token is a plain decimal number (:func:`parse_number`'s syntax)."""
    return all(_DECIMAL.fullmatch(t) for t in tokens)


_KINDS = (
    (stat.S_ISDIR, "is a directory, not a calibration file"),
    (stat.S_ISFIFO, "is a FIFO (named pipe)"),
    (stat.S_ISCHR, "is a character device"),
    (stat.S_ISBLK, "is a block device"),
    (stat.S_ISSOCK, "is a socket"),
)


_Record = TypeVar("_Record")


def only_camera(cameras: Sequence[_Record], path: str | os.PathLike[str] | None, file: str) -> tuple[Source, _Record]:
    """The output :class:`Source` (``path``, or ``"the output"``) and the one camera of a
    writer whose ``file`` (e.g. ``"a ROS INI file"``) holds one camera; else refused.

    >>> only_camera([1, 2], None, "a ROS INI file")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: the output: a ROS INI file holds one camera; got 2
    """
    source = Source(path if path is not None else "the output")
    if len(cameras) != 1:
        source.fail(None, f"{file} holds one camera; got {len(cameras)}")
    return source, cameras[0]


def keyed_lines(
    text: str, source: Source, separator: str, expected: str, bare_keys: bool = False
) -> dict[str, tuple[int, str]]:
    """KEY → (line number, value stripped) for the non-blank ``KEY<separator>value`` lines
    of a line-per-key calibration file (KITTI ``KEY: values``, Middlebury ``key=value``).

    A line without ``separator`` is refused with ``expected`` (what the line should look
    like); with ``bare_keys``, so is an empty key or one holding a space. A key that appears
    twice is refused naming both lines.

    >>> keyed_lines("a=1\\n\\nb = 2 3\\n", Source("calib.txt"), "=", "expected 'key=value'")
    {'a': (1, '1'), 'b': (3, '2 3')}
    """
    entries: dict[str, tuple[int, str]] = {}
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        key, found, value = line.partition(separator)
        key = key.strip()
        if not found or (bare_keys and (not key or " " in key)):
            source.fail(f"line {number}", expected)
        if key in entries:
            source.fail(f"line {number} ({excerpt(key)})", f"the key appears twice (first on line {entries[key][0]})")
        entries[key] = (number, value.strip())
    return entries


def _kind_problem(mode: int) -> str | None:
    for test, problem in _KINDS:
        if test(mode):
            return problem if "directory" in problem else f"{problem}, not a regular file"
    return None if stat.S_ISREG(mode) else "is not a regular file"


def open_regular(path: str | os.PathLike[str], limit: int | None = None) -> IO[bytes]:
    """A binary stream of a regular file, checked before anything is read.

    The path is examined with ``stat`` first (no open that could block): a missing path, a
    symlink loop, a directory, a FIFO, a device or a socket is refused with a
    :class:`CamcalError` saying which; the file is then opened non-blocking and checked
    again on the open descriptor (no race with a swap). With ``limit``, a file larger than
    ``limit`` bytes is refused unread. Streaming readers (COLMAP images.txt) use this with
    no limit; :func:`read_text` with :data:`MAX_FILE_BYTES`.
    """
    source = Source(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        source.fail(
            None, "no such file" if not os.path.islink(path) else "a broken symbolic link (its target does not exist)"
        )
    except OSError as error:
        if error.errno == errno.ELOOP:
            source.fail(None, "cannot be read: a loop of symbolic links")
        source.fail(None, f"cannot be read: {error.strerror or error}")
    problem = _kind_problem(info.st_mode)
    if problem:
        source.fail(None, problem)
    try:
        descriptor = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except OSError as error:
        source.fail(None, f"cannot be read: {error.strerror or error}")
    try:
        info = os.fstat(descriptor)
        problem = _kind_problem(info.st_mode)
        if problem:
            source.fail(None, problem)
        if limit is not None and info.st_size > limit:
            source.fail(
                None,
                f"is {info.st_size} bytes, larger than the {limit}-byte limit for a calibration file held in memory",
            )
        if hasattr(os, "set_blocking"):
            os.set_blocking(descriptor, True)
        return os.fdopen(descriptor, "rb")
    except BaseException:
        os.close(descriptor)
        raise


def read_bytes(path: str | os.PathLike[str], limit: int | None = None) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (:data:`MAX_FILE_BYTES` by
    default), or a :class:`CamcalError` saying why not (:func:`open_regular`); at most
    ``limit`` + 1 bytes are ever read."""
    source = Source(path)
    limit = MAX_FILE_BYTES if limit is None else limit
    stream = open_regular(path, limit)
    try:
        with stream:
            # Read what fstat promises plus one byte, then the rest only if the file grew: a
            # read(limit + 1) would allocate the whole limit (256 MiB) for any small file.
            want = min(os.fstat(stream.fileno()).st_size, limit) + 1
            data = stream.read(want)
            if len(data) == want:  # it grew since fstat
                data += stream.read(limit + 1 - len(data))
    except OSError as error:
        source.fail(None, f"cannot be read: {error.strerror or error}")
    if len(data) > limit:  # grew while we read it
        source.fail(None, f"is larger than the {limit}-byte limit for a calibration file held in memory")
    return data


def decode_text(data: bytes, source: Source, problem: str = "is not UTF-8 text") -> str:
    """``data`` as UTF-8 (a leading byte-order mark dropped), or ``source.fail`` with
    ``problem`` and the offset of the first undecodable byte."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        source.fail(None, f"{problem} (undecodable byte at offset {error.start})")


def read_text(path: str | os.PathLike[str], limit: int | None = None) -> str:
    """The UTF-8 text of a calibration file, or a :class:`CamcalError` saying why not.

    Refused before reading (see :func:`open_regular`): a path that does not exist, a symlink
    loop, anything but a regular file (directory, FIFO, device, socket) and a file over
    ``limit`` bytes. Refused after: binary content (a NUL byte), text that is not UTF-8,
    an empty file. A leading byte-order mark is dropped; at most ``limit`` + 1 bytes are
    ever read. ``limit`` defaults to :data:`MAX_FILE_BYTES`.
    """
    source = Source(path)
    data = read_bytes(path, limit)
    nul = data.find(b"\0")
    if nul >= 0:
        source.fail(None, f"is a binary file (NUL byte at offset {nul}), not a text calibration file")
    text = decode_text(data, source)
    if not text.strip():
        source.fail(None, "is empty")
    return text


def write_atomic(path: str | os.PathLike[str], text: str | bytes) -> None:
    """Write ``text`` (UTF-8; ``bytes`` as they are) to ``path`` atomically: a temporary file in the same folder,
    then ``os.replace``. On any error nothing is left behind and ``path`` is untouched, and
    every OS error (a read-only or full folder, a name too long) is a :class:`CamcalError`.

    The new file gets the mode of the file it replaces, or 0o666 minus the umask. A symbolic
    link is followed (its target is replaced); a FIFO, device or socket is refused.
    """
    source = Source(path)
    p = Path(os.path.realpath(path)) if os.path.islink(path) else Path(path)  # a link: write its target
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        source.fail(None, "is a directory; give a file name to write")
    with contextlib.suppress(OSError):
        problem = _kind_problem(os.stat(p).st_mode)
        if problem:  # a FIFO or device would be replaced by a plain file
            source.fail(None, f"{problem}; camcal writes calibration files only over regular files")
    if not folder.is_dir():
        source.fail(None, f"cannot be written: folder {excerpt(str(folder))} does not exist")
    try:
        data = text if isinstance(text, bytes) else text.encode("utf-8")
    except UnicodeEncodeError as error:
        source.fail(
            None,
            f"cannot be written: the text holds {excerpt(error.object[error.start : error.end])}, "
            "which is not encodable as UTF-8",
        )
    try:
        mode = p.stat().st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    temporary: str | None = None
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{p.name[:64]}.", suffix=".tmp", dir=folder)
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, mode)
        os.replace(temporary, p)
    except BaseException as error:
        if temporary is not None:
            with contextlib.suppress(OSError):
                os.unlink(temporary)
        if isinstance(error, OSError):
            source.fail(None, f"cannot be written: {error.strerror or error}")
        raise


def format_float(value: float) -> str:
    """The shortest text that reads back as exactly ``value`` (``repr``), e.g. ``"0.1"``."""
    return repr(float(value))


def _json_integer(text: str) -> int | str:
    """JSON integers as ints, except tokens too long for an exact float (kept as text, so
    :meth:`Source.number` refuses them by name instead of int() raising on 4300 digits)."""
    return int(text) if len(text) <= 300 else text


def load_json(text: str, source: Source) -> Any:
    """Parse JSON text strictly (no NaN / Infinity, no duplicate keys), errors naming the line."""

    def refuse(constant: str) -> None:
        source.fail(None, f"not valid JSON: {constant} is not a number")

    def unique(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        document: dict[str, Any] = {}
        for key, value in pairs:
            if key in document:
                source.fail(f"key {excerpt(key)}", "appears twice in one JSON object")
            document[key] = value
        return document

    try:
        return json.loads(text, parse_constant=refuse, parse_int=_json_integer, object_pairs_hook=unique)
    except json.JSONDecodeError as error:
        source.fail(f"line {error.lineno}", f"not valid JSON: {error.msg} (column {error.colno})")
    except RecursionError:
        source.fail(None, "not valid JSON: nested too deeply")


_Document = TypeVar("_Document", dict[str, Any], list[Any])


def check_document(document: Any, kind: type[_Document], expected: str, source: Source) -> _Document:
    """``document``, the parsed content of a whole JSON or YAML file, if it is a ``kind``
    (``dict`` for an object or mapping, ``list``); else refused naming the type found.

    >>> check_document([], dict, "a JSON object", Source("a.json"))
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: a.json: expected a JSON object, got list
    """
    if not isinstance(document, kind):
        source.fail(None, f"expected {expected}, got {type(document).__name__}")
    return document


def require_keys(node: Any, keys: Sequence[str], source: Source, where: str | None, expected: str) -> dict[str, Any]:
    """``node`` if it is a mapping that holds every key of ``keys``; else refused at ``where``
    with ``expected`` (what the node should be), or naming the first missing key.

    >>> require_keys({"width": 640}, ("width", "height"), Source("a.json"), "[0]", "expected a JSON object")
    Traceback (most recent call last):
    ...
    camcal.errors.CamcalError: a.json: [0]: key 'height': missing
    """
    if not isinstance(node, dict):
        source.fail(where, expected)
    for key in keys:
        if key not in node:
            source.fail(f"{where}: key {key!r}" if where else f"key {key!r}", "missing")
    return node


def load_json_object(text: str, source: Source) -> dict[str, Any]:
    """:func:`load_json` of a file whose document must be one JSON object."""
    return check_document(load_json(text, source), dict, "a JSON object", source)


_SNIFFED: list[tuple[str, dict[str, Any] | None]] = []  # inside sniffing(): the last text and its object


@contextlib.contextmanager
def sniffing() -> Iterator[None]:
    """While format detection runs, :func:`json_object` parses a text once for all the
    sniffers that ask (a 100,000-frame transforms.json is 60 MB); forgotten afterwards."""
    _SNIFFED.append(("", None))
    try:
        yield
    finally:
        _SNIFFED.clear()


def json_object(text: str) -> dict[str, Any] | None:
    """The JSON object that ``text`` holds, or ``None`` when it holds something else (sniffing)."""
    if _SNIFFED and _SNIFFED[-1][0] is text:
        return _SNIFFED[-1][1]
    document: Any = None
    if text.lstrip().startswith("{"):
        try:
            document = json.loads(text, parse_int=_json_integer)
        except (ValueError, RecursionError):
            document = None
    result = document if isinstance(document, dict) else None
    if _SNIFFED:
        _SNIFFED[-1] = (text, result)
    return result


# -- a set of files, all or nothing (COLMAP models) ---------------------------------------------


def write_files_atomic(files: dict[Path, bytes]) -> None:
    """Write every ``path → content`` of ``files`` (the files of one folder) all or nothing.

    Each content goes to a temporary file beside its target, which is flushed and fsynced;
    only when all are written are they renamed over their targets (``os.replace``, in the
    order given), and then the folder is fsynced. Any error before the first rename (a full
    disk, a read-only folder, an unwritable name) removes the temporary files and leaves every
    target untouched. The renames themselves cannot fail on a checked, writable folder; a
    crash (power loss, kill -9) between two renames leaves the targets renamed so far new
    and the rest old, which the reader detects from the write token in the files (COLMAP
    text) or the ids (binary). New files get 0o666 minus the umask, replaced ones keep their
    mode.
    """
    import contextlib

    paths = list(files)
    for p in paths:
        if p.is_dir():
            Source(p).fail(None, "is a directory; give a file name to write")
        folder = p.parent if str(p.parent) else Path(".")
        if not folder.is_dir():
            Source(p).fail(None, f"cannot be written: folder {str(folder)!r} does not exist")
    umask = os.umask(0)
    os.umask(umask)
    temporaries: list[str] = []
    current = paths[0]
    try:
        for p in paths:
            current = p
            folder = p.parent if str(p.parent) else Path(".")
            try:
                mode = p.stat().st_mode & 0o777
            except OSError:
                mode = 0o666 & ~umask
            handle, temporary = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=folder)
            temporaries.append(temporary)
            with os.fdopen(handle, "wb") as stream:
                stream.write(files[p])
                stream.flush()
                os.fsync(stream.fileno())
            os.chmod(temporary, mode)
        for p, temporary in zip(paths, temporaries, strict=True):
            current = p
            os.replace(temporary, p)
        temporaries = []
        for folder in {p.parent if str(p.parent) else Path(".") for p in paths}:
            _fsync_folder(folder)
    except BaseException as error:
        for temporary in temporaries:
            with contextlib.suppress(OSError):
                os.unlink(temporary)
        if isinstance(error, OSError):
            Source(current).fail(None, f"cannot be written: {error.strerror or error}")
        raise


def _fsync_folder(folder: Path) -> None:
    """Make the renames in ``folder`` durable (where the platform can open a directory)."""
    import contextlib

    try:
        handle = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        with contextlib.suppress(OSError):
            os.fsync(handle)
    finally:
        os.close(handle)
