"""Bounded, seeded fuzzing: hostile calibration files and hostile command lines.

Files: every fixture under tests/formats/fixtures (a glob, so new fixtures join
automatically) is mutated :data:`MUTATIONS` times — byte flips, truncation, duplicated
lines, a number replaced by a hostile one (YAML 1.1 forms, unicode digits, nan, 4300-digit
integers ...), injected unicode — and each mutant goes through ``load_all`` with the format
detected and forced to every format. Each attempt either returns records whose values are
what a file can hold (finite, sizes in range, rotations orthonormal; for a mutant equal to
its original, exactly the original's cameras) or raises :class:`CamcalError` with a short
message. Anything else (another exception, a numpy warning, a case over :data:`CASE_SECONDS`)
fails, naming the case so it can be replayed.

Command lines: every subcommand with hostile values (weird floats, huge integers, unicode,
empty strings, missing files, directories, FIFOs) run in-process through
``cli.main.main(argv)``: exit 2 with exactly one ``camcal: error:`` line and no traceback,
or success with only ``camcal: warning:`` lines on stderr and no ``nan`` on stdout.

The environment: hostile ``CAMCAL_NUM_THREADS`` values under a batch large enough for the
threaded kernels: one error line and no file written; valid counts write the same bytes.

The budget is a count of cases (no timing): :data:`TOTAL_MUTATIONS` mutants shared among the
fixture files, each through 1 + the number of formats readers, and the CLI list below; all
deterministic (``random.Random`` with fixed string seeds), the same locally as in CI. Replay one case with
``pytest tests/test_fuzz.py -k "<fixture> and <index>"``.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import random
import re
import shutil
import signal
import warnings
from pathlib import Path

import numpy as np
import pytest

from camcal import CamcalError, formats
from camcal.formats import Camera
from camcal.formats._io import MAX_PIXELS

FIXTURES = Path(__file__).parent / "formats" / "fixtures"
FILES = sorted(p for p in FIXTURES.rglob("*") if p.is_file())
SEED = "camcal-fuzz-2026"
TOTAL_MUTATIONS = 600
"""The fixed budget: this many mutants in all, shared among the fixture files (at least 4 each),
so fixtures added later do not grow the run; each goes through 1 + len(FORMATS) readers."""
MUTATIONS = max(4, TOTAL_MUTATIONS // max(1, len(FILES)))
CASE_SECONDS = 5
MAX_MESSAGE = 1000

HOSTILE_NUMBERS = ["0", "-0", "1e308", "-1e308", "1e-320", "nan", ".nan", "NaN", "inf", "-.inf", "Infinity", "1_000",
                   "0311", "10:40", "２", "٥", "³", "9" * 310, "1" * 4301, "0x1F", "1e", "", "2001-13-01", "true", "~",
                   "1e999", "-1", "3.0000000000000001", "00000000000000000000001", "1,5", "+", "."]
HOSTILE_TEXT = ["５", "٥", "²", "\u2028", "\x85", "\x7f", "\ufeff", "🙂", "\u0301", "\x00", "é", "\t", "\r", "&a ",
                "*a", "!!python/object:os.system ", "<<: ", "%", "\"", "'", "{", "[", "]", "}", "#", ":", "\\"]
_NUMBER = re.compile(rb"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")


def _mutate(data: bytes, rng: random.Random) -> bytes:
    """One seeded mutation of a file's bytes."""
    kind = rng.choice(["flip", "truncate", "duplicate", "number", "number", "huge", "unicode", "delete_line"])
    if not data:
        return data
    if kind == "flip":
        out = bytearray(data)
        for _ in range(rng.randint(1, 3)):
            position = rng.randrange(len(out))
            out[position] ^= 1 << rng.randrange(8)
        return bytes(out)
    if kind == "truncate":
        return data[: rng.randrange(len(data))]
    lines = data.splitlines(keepends=True)
    if kind in ("duplicate", "delete_line") and lines:
        start = rng.randrange(len(lines))
        chunk = lines[start: start + rng.randint(1, 3)]
        if kind == "delete_line":
            return b"".join(lines[:start] + lines[start + len(chunk):])
        at = rng.randrange(len(lines) + 1)
        return b"".join(lines[:at] + chunk + lines[at:])
    numbers = list(_NUMBER.finditer(data))
    if kind in ("number", "huge") and numbers:
        match = rng.choice(numbers)
        value = rng.choice(HOSTILE_NUMBERS) if kind == "number" else rng.choice(
            ["9" * 310, "1" * 4301, "1" * 30_000, "1e308", "-1e308", "4e-324", "9" * 20, "18446744073709551617"])
        return data[: match.start()] + value.encode("utf-8") + data[match.end():]
    text = rng.choice(HOSTILE_TEXT).encode("utf-8")
    position = rng.randrange(len(data) + 1)
    return data[:position] + text + data[position:]


class _CaseTimeout(Exception):
    pass


@contextlib.contextmanager
def _time_limit(seconds: int):
    """Raise :class:`_CaseTimeout` in a case that runs longer than ``seconds`` (a hang guard)."""
    def expire(signum, frame):
        raise _CaseTimeout(f"case ran over {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _check_record(camera: object) -> None:
    """What a record read from any file must satisfy."""
    assert isinstance(camera, Camera)
    K = camera.intrinsics
    values = [float(v) for v in (K.fx, K.fy, K.cx, K.cy, K.skew)]
    assert all(math.isfinite(v) for v in values), values
    assert K.fx > 0
    assert K.fy > 0
    assert 1 <= int(K.width) <= MAX_PIXELS
    assert 1 <= int(K.height) <= MAX_PIXELS
    if camera.distortion is not None:
        assert all(math.isfinite(c) for c in camera.distortion.coefficients)
    if camera.has_pose:
        assert np.all(np.isfinite(camera.rotation))
        assert np.all(np.isfinite(camera.translation))
        np.testing.assert_allclose(camera.rotation @ camera.rotation.T, np.eye(3), atol=1e-5)


def _spelled(data: bytes) -> set[float]:
    """Every number the bytes spell, read as decimal and (for cv::FileStorage, which reads C
    integer literals) as octal / hexadecimal too."""
    values = set()
    for match in re.finditer(rb"[-+]?(?:0[xX][0-9a-fA-F]+|(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)", data):
        token = match.group().decode()
        with contextlib.suppress(ValueError, OverflowError):
            values.add(float(int(token, 16)) if "x" in token.lower() else float(token))
            if re.fullmatch(r"[-+]?0[0-7]+", token):
                values.add(float(int(token, 8)))
    return values


def _check_values_from_file(cameras: list[Camera], data: bytes) -> None:
    """A focal length read straight from a file is a number the file spells (the oracle for
    "loads to values the file really holds"); derived ones (KITTI P decomposition, NeRF
    field-of-view angles, Blender lens) are checked by the invariants only."""
    spelled = _spelled(data)
    for camera in cameras:
        direct = camera.source_format in ("opencv", "ros", "middlebury", "camcal") or (
            camera.source_format == "colmap" and b"\0" not in data) or (  # binary models hold no spelled numbers
            camera.source_format == "kitti" and (camera.name or "").startswith("K_")) or (
            camera.source_format == "nerf" and b"fl_x" in data and b"camera_angle" not in data)
        if direct:
            K = camera.intrinsics
            assert float(K.fx) in spelled, f"fx = {float(K.fx)!r} is not a number of the file"
            assert float(K.fy) in spelled, f"fy = {float(K.fy)!r} is not a number of the file"


def _same(a: list[Camera], b: list[Camera]) -> bool:
    def key(c: Camera):
        K = c.intrinsics
        return (c.name, float(K.fx), float(K.fy), float(K.cx), float(K.cy), float(K.skew), int(K.width),
                int(K.height), c.distortion,
                None if not c.has_pose else (c.rotation.tobytes(), c.translation.tobytes()))
    return [key(c) for c in a] == [key(c) for c in b]


def _attempt(path: Path, fmt: str | None, size: tuple[int, int] | None) -> tuple[str, object]:
    """("ok", records) or ("refused", message); anything else propagates."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a numpy RuntimeWarning (or any other) is a failure ...
            warnings.simplefilter("ignore", formats.DistortionIgnoredWarning)  # ... camcal's own are not
            warnings.filterwarnings("ignore", category=UserWarning, module="camcal")
            warnings.filterwarnings("ignore", message=".*UnreadDataWarning.*")
            from camcal.formats._record import UnreadDataWarning
            warnings.simplefilter("ignore", UnreadDataWarning)
            return "ok", formats.load_all(path, fmt, image_size=size)
    except CamcalError as error:
        return "refused", str(error)


def _cases() -> list[tuple[Path, int]]:
    return [(path, index) for path in FILES for index in range(MUTATIONS)]


@pytest.mark.parametrize(("fixture", "index"), _cases(),
                         ids=[f"{p.relative_to(FIXTURES)}-{i}" for p, i in _cases()])
def test_mutated_fixture_loads_or_is_refused(tmp_path, fixture, index):
    rng = random.Random(f"{SEED}:{fixture.relative_to(FIXTURES)}:{index}")
    original = fixture.read_bytes()
    mutant = _mutate(original, rng)
    for sibling in fixture.parent.iterdir():  # cameras.txt beside images.txt, extrinsics.yml beside intrinsics.yml
        if sibling.is_file():
            shutil.copy(sibling, tmp_path / sibling.name)
    path = tmp_path / fixture.name
    path.write_bytes(mutant)
    size = (640, 480) if rng.random() < 0.5 else None
    baseline = None
    if mutant == original:
        with contextlib.suppress(CamcalError), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            baseline = formats.load_all(fixture, image_size=size)
    for fmt in (None, *formats.FORMATS):
        case = f"{fixture.relative_to(FIXTURES)} mutation {index}, format={fmt}, image_size={size}"
        try:
            with _time_limit(CASE_SECONDS):
                outcome, value = _attempt(path, fmt, size)
        except Exception as error:
            pytest.fail(f"{case}: {type(error).__name__}: {str(error)[:300]}")
        if outcome == "refused":
            assert value, case
            assert len(value) <= MAX_MESSAGE, f"{case}: a {len(value)}-character message"
            continue
        assert isinstance(value, list), case
        assert value, case
        for camera in value:
            _check_record(camera)
        _check_values_from_file(value, b"\n".join(f.read_bytes() for f in tmp_path.iterdir() if f.is_file()))
        if baseline is not None and fmt is None:
            assert _same(value, baseline), f"{case}: an unchanged file read differently"


# --- the command line ---

def _run_cli(argv: list[str]) -> tuple[int, str, str]:
    from cli.main import main

    out, err = io.StringIO(), io.StringIO()
    stdin = io.StringIO("")  # a '-' argument reads an empty standard input, never the terminal
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), _time_limit(CASE_SECONDS * 2), \
            _stdin(stdin), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = main(argv)
        except SystemExit as exit_:  # argparse's --help / --version only
            code = exit_.code if isinstance(exit_.code, int) else 2
    # what Python would print on stderr of a real `camcal` process (pytest captures it here)
    printed = "".join(f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}\n" for w in caught)
    return code, out.getvalue(), err.getvalue() + printed


@contextlib.contextmanager
def _stdin(stream):
    import sys

    saved, sys.stdin = sys.stdin, stream
    try:
        yield
    finally:
        sys.stdin = saved


WEIRD = ["nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "-0", "0", "1e999", "９", "٣", "1_0", "", " ", "0x10",
         "9" * 400, "1" * 5000, "--", "-1", "1e-300", "+1", "١٢", "NaN"]
TO_GL = ["to-gl", "--fx", "500", "--fy", "500", "--cx", "319.5", "--cy", "239.5", "--width", "640", "--height", "480",
         "--near", "0.1", "--far", "100"]
TO_GL_ALL = ["to-gl", "--input", str(FIXTURES / "intrinsics_table.csv"), "--all"]
FROM_GL = ["1.5625", "0", "0", "0", "0", "2.0833333", "0", "0", "0", "0", "-1.002002", "-0.2002002", "0", "0", "-1",
           "0"]
P = ["500", "0", "319.5", "0", "0", "500", "239.5", "0", "0", "0", "1", "0"]


def _cli_cases(tmp: Path) -> list[list[str]]:
    cases = []
    for value in WEIRD:
        cases += [_to_gl(flag, value) for flag in ("--fx", "--cx", "--width", "--near", "--far", "--skew")]
        cases.append(_from_gl(value))
        cases.append(["from-gl", "--matrix", " ".join(FROM_GL), "--width", value, "--height", "480"])
        cases.append(["from-camera-matrix", "--P", " ".join([value, *P[1:]]), "--width", "640", "--height", "480",
                      "--near", "0.1", "--far", "10"])
        cases.append(["depth", "--near", "0.1", "--far", "10", "--distance", value])
        cases.append(["depth", "--near", value, "--far", "10", "--buffer", "0.5"])
        cases.append(["info", "--image-size", value, "480", str(FIXTURES / "kitti_odometry_calib.txt")])
        cases.append(["verify", "--points", value, *TO_GL[1:]])
        cases += [[*TO_GL_ALL, "--near", value, "--far", "100"], [*TO_GL_ALL, "--near", "0.1", "--far", value]]
    fifo = tmp / "pipe.yml"
    os.mkfifo(fifo)
    loop = tmp / "loop.yml"
    os.symlink(loop, loop)
    empty = tmp / "empty.yml"
    empty.write_text("")
    for target in (str(tmp / "missing.yml"), str(tmp), str(fifo), str(loop), str(empty), "/dev/null", "",
                   str(tmp / "ünïcödé ５.yml"), "-"):
        cases.append(["info", target])
        cases.append(["info", "--json", target])
        cases.append(["convert", target, "--to", "ros"])
        cases.append([*TO_GL[:1], "--input", target, "--near", "0.1", "--far", "10"])
        cases.append([*TO_GL[:1], "--input", target, "--all", "--near", "0.1", "--far", "10"])
    source = str(FIXTURES / "ost.yaml")
    for output in ("/proc/calib.yml", str(tmp), str(tmp / "missing" / "x.yml"), str(fifo)):
        cases.append(["convert", source, "--to", "opencv", "-o", output])
        cases.append([*TO_GL_ALL, "--near", "0.1", "--far", "10", "-o", output.replace(".yml", ".npz")])
    for fmt in ("", "opencvv", "OPENCV", "ros\x00", "５"):
        cases.append(["convert", source, "--to", fmt])
        cases.append(["info", "--format-in", fmt, source])
    cases.append(["convert", str(FIXTURES / "middlebury_calib.txt"), "--to", "ros", "--name", "\ud800"])
    cases.append(["convert", str(FIXTURES / "middlebury_calib.txt"), "--to", "ros", "--name", "x" * 100_000])
    cases.append(["nosuchcommand"])
    cases.append([])
    return cases


def _to_gl(flag: str, value: str) -> list[str]:
    argv = list(TO_GL)
    if flag in argv:
        argv[argv.index(flag) + 1] = value
    else:
        argv += [flag, value]
    return argv


def _from_gl(value: str) -> list[str]:
    return ["from-gl", "--matrix", " ".join([value, *FROM_GL[1:]]), "--width", "640", "--height", "480"]


OVERFLOW_CASES = [
    # numbers at the edges of float64: each must be refused in one line or printed finite, with no
    # numpy warning on stderr
    *(_from_gl(v) for v in ("inf", "-inf", "1e308", "1e999", "9" * 400, "1" * 5000)),
    *(_to_gl(flag, v) for flag, v in (("--fx", "1e308"), ("--cx", "1e308"), ("--far", "1e308"),
                                      ("--skew", "1e308"), ("--fx", "1e-320"))),
    *(["depth", "--near", "0.1", "--far", "10", flag, v] if flag == "--distance" else
      ["depth", "--near", v, "--far", "10", "--buffer", "0.5"]
      for flag, v in (("--distance", "1e308"), ("--distance", "1e-320"), ("--distance", "1e-300"),
                      ("--near", "1e-320"))),
    ["verify", "--points", "9" * 400, *TO_GL[1:]],
]


def _cli_failures(cases: list[list[str]]) -> list[str]:
    failures = []
    for argv in cases:
        try:
            code, out, err = _run_cli(argv)
        except Exception as error:
            failures.append(f"{argv!r:.200}: raised {type(error).__name__}: {str(error)[:200]}")
            continue
        lines = err.splitlines()
        if "Traceback" in err:
            failures.append(f"{argv!r:.200}: a traceback on stderr")
        elif code == 2:
            if len(lines) != 1 or not lines[0].startswith("camcal: error: ") or len(lines[0]) > MAX_MESSAGE:
                failures.append(f"{argv!r:.200}: exit 2 with stderr {err[:300]!r}")
        elif code in (0, 1):
            if any(not line.startswith("camcal: warning: ") for line in lines):
                failures.append(f"{argv!r:.200}: exit {code} with stderr {err[:300]!r}")
            if re.search(r"\bnan\b", out, re.IGNORECASE):
                failures.append(f"{argv!r:.200}: exit {code} printed nan: {out[:200]!r}")
        else:
            failures.append(f"{argv!r:.200}: exit {code}")
    return failures


def test_hostile_command_lines(tmp_path):
    failures = _cli_failures([*_cli_cases(tmp_path), *OVERFLOW_CASES])
    assert not failures, f"{len(failures)} failing command lines:\n" + "\n".join(failures[:40])


# --- files this fuzzer once found mishandled: each must be refused in one clean error ---

REFUSED_FILES = {
    "colmap CAMERA_ID '³'": ({"cameras.txt": "³ PINHOLE 640 480 500 500 320 240\n"}, "cameras.txt"),
    "colmap quaternion 1e308": ({"cameras.txt": "1 PINHOLE 640 480 500 500 320 240\n",
                                 "images.txt": "1 0.85 -1e308 0.5 -0.14 -0.7 1.0 3.7 1 a.jpg\n\n"}, "images.txt"),
}


@pytest.mark.parametrize("name", sorted(REFUSED_FILES))
def test_found_files_are_refused(tmp_path, name):
    files, target = REFUSED_FILES[name]
    for filename, text in files.items():
        (tmp_path / filename).write_text(text, encoding="utf-8")
    outcome, value = _attempt(tmp_path / target, None, None)
    assert outcome == "refused", value


# --- the environment: a hostile CAMCAL_NUM_THREADS reaches the batch kernels of a large batch ---

HOSTILE_THREAD_COUNTS = ["0", "-1", "many", "1.5", "1e3", "٣", "２", "1025", "9" * 400, "0x2", "2 3"]


def test_hostile_thread_counts_are_one_error_line_and_write_nothing(tmp_path, monkeypatch):
    """A batch large enough for several threads, under every hostile CAMCAL_NUM_THREADS: one
    `camcal: error:` line naming the variable and no output file; any valid count gives the
    same file bytes."""
    n = 120_000
    rng = np.random.default_rng(5)
    table = np.column_stack([rng.uniform(100, 2000, (n, 2)), rng.uniform(0, 600, (n, 2)),
                             np.full(n, 640.0), np.full(n, 480.0)])
    source = tmp_path / "cameras.npy"
    np.save(source, table)
    out = tmp_path / "out.npz"
    argv = ["to-gl", "--input", str(source), "--all", "--near", "0.1", "--far", "100", "-o", str(out)]
    for value in HOSTILE_THREAD_COUNTS:
        monkeypatch.setenv("CAMCAL_NUM_THREADS", value)
        code, _, err = _run_cli(argv)
        assert code == 2, (value, err)
        assert err.startswith("camcal: error: CAMCAL_NUM_THREADS must be an integer in [1, 1024]"), (value, err)
        assert len(err.splitlines()) == 1, (value, err)
        assert not out.exists(), value
    written = {}
    for value in ("1", "2", "7"):
        monkeypatch.setenv("CAMCAL_NUM_THREADS", value)
        assert _run_cli(argv)[0] == 0, value
        written[value] = out.read_bytes()
        out.unlink()
    assert written["1"] == written["2"] == written["7"]


# --- the Python API: every argument of the main calls, replaced in turn by a hostile value ---

HOSTILE_ARGUMENTS = [
    None, "x", True, np.True_, [], [1.0], {}, float("nan"), float("inf"), -1, 0, 10**400,
    np.zeros((2, 3)), np.zeros((0, 4, 4)), np.ones((2, 2, 2)), 1 + 2j, object(), np.array(["1.0"]),
]


def _api_calls() -> dict[str, tuple[object, tuple, dict]]:
    import camcal
    from camcal.formats import Distortion

    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    P = camcal.projection_from_intrinsics(K, 0.1, 100.0)
    lens = Camera(camcal.Intrinsics(60.0, 60.0, 31.5, 23.5, 64, 48), Distortion("plumb_bob", (-0.2, 0, 0, 0, 0)))
    R, t = camcal.rotation_from_rvec(np.array([0.1, -0.2, 0.05])), np.array([0.0, 0.0, 2.0])
    return {
        "projection_from_intrinsics": (camcal.projection_from_intrinsics, (K, 0.1, 100.0), {"api": "vulkan"}),
        "intrinsics_from_projection": (camcal.intrinsics_from_projection, (P, 640, 480), {}),
        "frustum_from_intrinsics": (camcal.frustum_from_intrinsics, (K, 0.1, 100.0), {}),
        "view_projection_from_camera": (camcal.view_projection_from_camera, (K, R, t, 0.1, 100.0), {}),
        "camera_projection_from_intrinsics": (camcal.camera_projection_from_intrinsics, (K, R, t), {}),
        "ndc_from_pixel": (camcal.ndc_from_pixel, (319.5, 239.5, 640, 480), {}),
        "pixel_from_ndc": (camcal.pixel_from_ndc, (0.5, -0.5, 640, 480), {}),
        "ndc_depth_from_distance": (camcal.ndc_depth_from_distance, (np.array([1.0, 10.0]), 0.1, 100.0), {}),
        "distance_from_depth_buffer": (camcal.distance_from_depth_buffer, (np.array([0.2, 0.9]), 0.1, 100.0), {}),
        "matrix_from_memory": (camcal.matrix_from_memory, (P.reshape(16),), {"layout": "row_major"}),
        "shader_literal": (camcal.shader_literal, (P, "glsl"), {}),
        "quaternion_from_rotation": (camcal.quaternion_from_rotation, (R,), {"scalar_first": True}),
        "crop_intrinsics": (camcal.crop_intrinsics, (K, 10, 20, 320, 240), {}),
        "verify": (camcal.verify, (K, 0.1, 100.0), {"points": 10}),
        "pixels_from_points": (camcal.pixels_from_points, (lens, np.array([[0.1, 0.0, 1.0]])), {}),
        "distorted_render": (camcal.distorted_render, (lens, 0.5, 50.0), {"oversample": 1.0}),
        "Intrinsics": (camcal.Intrinsics, (500.0, 500.0, 319.5, 239.5, 640, 480), {}),
        "Camera": (Camera, (K, None, R, t), {"name": "a"}),
        "clip_space": (camcal.clip_space, ("opengl",), {"reversed_z": True}),
    }


API_CALLS = sorted(_api_calls())


@pytest.mark.parametrize("name", API_CALLS)
def test_every_argument_of_the_main_calls_is_answered_or_refused_by_name(name):
    """Each argument of each call replaced in turn by each hostile value: the call returns,
    or raises CamcalError; never another exception, never a warning."""
    function, args, kwargs = _api_calls()[name]
    slots = [("arg", i) for i in range(len(args))] + [("kw", k) for k in kwargs]
    for kind, slot in slots:
        for value in HOSTILE_ARGUMENTS:
            call_args, call_kwargs = list(args), dict(kwargs)
            if kind == "arg":
                call_args[slot] = value
            else:
                call_kwargs[slot] = value
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                try:
                    with _time_limit(CASE_SECONDS):
                        function(*call_args, **call_kwargs)
                except CamcalError:
                    pass
                except Exception as error:
                    pytest.fail(f"{name} {kind} {slot} = {value!r:.60}: {type(error).__name__}: {str(error)[:200]}")
