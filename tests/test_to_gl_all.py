"""``camcal to-gl --input FILE --all``: every camera of a file in one run, equal camera by camera
to ``to-gl --json --input FILE --name NAME``; JSON Lines, .json and .npz; refusals; progress."""

from __future__ import annotations

import contextlib
import io
import json
import os
import select
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camcal
from cli import to_gl_cmd
from cli.main import main

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "formats" / "fixtures"
PLANES = ["--near", "0.1", "--far", "100"]


def run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(list(argv))
    return status, out.getvalue(), err.getvalue()


def strict(text: str):
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def single(path: Path, name: str | None, *flags: str) -> dict:
    status, out, err = run("to-gl", "--input", str(path), *(["--name", name] if name is not None else []), *flags,
                           "--json")
    assert status == 0, err
    return strict(out)


CASES = [
    ("colmap_model_text", PLANES),
    ("colmap_model_bin", ["--near", "0.1", "--far", "inf", "--api", "vulkan", "--layout", "row_vector"]),
    ("nerfstudio_transforms.json", ["--near", "0.5", "--far", "50", "--layout", "column_major"]),
    ("llff_poses_bounds.npy", []),  # each image's own bounds
    ("intrinsics_table.csv", ["--near", "1", "--far", "2", "--api", "direct3d", "--reversed-z"]),  # a skewed row
    ("intrinsics_table.npy", ["--near", "1", "--far", "2", "--api", "metal"]),
    ("kitti_calib_cam_to_cam.txt", ["--near", "1", "--far", "1e6", "--api", "webgpu"]),
    ("ost.yaml", PLANES),  # one unnamed camera
]


@pytest.mark.parametrize(("fixture", "flags"), CASES, ids=[c[0] for c in CASES])
def test_line_i_is_the_single_camera_json_of_camera_i(fixture, flags):
    path = FIXTURES / fixture
    status, out, _ = run("to-gl", "--input", str(path), "--all", *flags)
    assert status == 0
    lines = out.splitlines()
    batch = camcal.load_batch(path)
    assert len(lines) == len(batch)
    for i, line in enumerate(lines):
        document = strict(line)
        assert document.get("name") == batch.names[i]
        assert document == single(path, batch.names[i], *flags)


def test_the_distortion_warning_appears_once_with_the_count(tmp_path):
    status, out, err = run("to-gl", "--input", str(FIXTURES / "colmap_model_text"), "--all", *PLANES)
    assert status == 0
    assert len(out.splitlines()) == 3
    assert err.count("camcal: warning:") == 1
    assert "3 of 3 cameras have lens distortion (plumb_bob)" in err
    status, _, err = run("to-gl", "--input", str(FIXTURES / "colmap_model_text"), "--all", *PLANES, "-o",
                         str(tmp_path / "out.npz"))
    assert status == 0
    assert err.count("camcal: warning:") == 1
    status, _, err = run("to-gl", "--input", str(FIXTURES / "intrinsics_table.csv"), "--all", *PLANES)
    assert status == 0
    assert err == ""


def test_npz_holds_the_documented_arrays_with_the_json_values(tmp_path):
    path = FIXTURES / "colmap_model_text"
    out = tmp_path / "matrices.npz"
    flags = ["--near", "0.25", "--far", "inf", "--api", "vulkan"]
    assert run("to-gl", "--input", str(path), "--all", *flags, "-o", str(out))[0] == 0
    documents = [strict(line) for line in run("to-gl", "--input", str(path), "--all", *flags)[1].splitlines()]
    with np.load(out, allow_pickle=False) as data:
        arrays = dict(data)
    from cli.to_gl_all import NPZ_KEYS

    assert sorted(arrays) == sorted(NPZ_KEYS)
    n = len(documents)
    for key in ("projection", "view", "view_projection"):
        assert arrays[key].shape == (n, 4, 4)
        assert arrays[key].dtype == np.float64
        assert arrays[key].tolist() == [d["view" if key == "view" else "matrix" if key == "projection" else key]
                                        for d in documents]
    assert arrays["rotation"].tolist() == [d["pose"]["rotation"] for d in documents]
    assert arrays["translation"].tolist() == [d["pose"]["translation"] for d in documents]
    assert arrays["names"].tolist() == [d["name"] for d in documents]
    for key in ("fx", "fy", "cx", "cy", "skew", "width", "height"):
        assert arrays[key].tolist() == [d["intrinsics"][key] for d in documents]
    assert arrays["width"].dtype == np.int64
    assert arrays["near"].tolist() == [0.25] * n
    assert arrays["far"].tolist() == [np.inf] * n
    assert arrays["distorted"].tolist() == [True] * n
    assert str(arrays["api"]) == "vulkan"
    assert str(arrays["clip_space"]) == documents[0]["clip_space"]["name"]
    assert str(arrays["depth_range"]) == "zero_to_one"
    assert str(arrays["pixel_convention"]) == "opencv"
    assert not bool(arrays["reversed_z"])
    # the matrices are the library's, camera by camera
    record = camcal.load(path, name=documents[1]["name"])
    P = camcal.projection_from_intrinsics(record.intrinsics, 0.25, np.inf, api="vulkan")
    assert np.array_equal(arrays["projection"][1], P)


def test_an_unposed_file_has_no_view_arrays_or_keys(tmp_path):
    out = tmp_path / "table.npz"
    assert run("to-gl", "--input", str(FIXTURES / "intrinsics_table.csv"), "--all", *PLANES, "-o", str(out))[0] == 0
    with np.load(out, allow_pickle=False) as data:
        assert {"view", "view_projection", "rotation", "translation"}.isdisjoint(data.files)
        assert data["projection"].shape == (3, 4, 4)
        assert data["names"].tolist() == ["row 0", "row 1", "row 2"]
    line = strict(run("to-gl", "--input", str(FIXTURES / "intrinsics_table.csv"), "--all", *PLANES)[1].splitlines()[1])
    assert line["pose"] is None
    assert "view" not in line
    assert line["frustum"] is None  # row 1 is skewed: no glFrustum


def test_json_output_is_one_document_of_the_lines(tmp_path):
    out = tmp_path / "cameras.json"
    path = FIXTURES / "nerfstudio_transforms.json"
    assert run("to-gl", "--input", str(path), "--all", *PLANES, "-o", str(out))[0] == 0
    lines = [strict(line) for line in run("to-gl", "--input", str(path), "--all", *PLANES)[1].splitlines()]
    assert strict(out.read_text()) == lines


@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (["--name", "frames/img_0005.jpg"], ["--name"]),
        (["--format", "glsl"], ["--format glsl"]),
        (["--format", "threejs"], ["--format threejs"]),
        (["--format", "text"], ["--format text"]),
        (["--rvec", "0 0 0", "--tvec", "0 0 1"], ["--rvec", "--tvec"]),
        (["--R", "1 0 0 0 1 0 0 0 1", "--t", "0 0 0"], ["--R", "--t"]),
        (["--name", "x", "--format", "hlsl"], ["--name", "--format hlsl"]),
        (["--fx", "500"], ["--fx"]),
        (["--skew", "1"], ["--skew"]),
        (["--pixel-convention", "corner"], ["--pixel-convention corner"]),
        (["-o", "out.npz", "--layout", "column_major"], ["--layout column_major with -o .npz"]),
    ],
)
def test_flags_that_make_no_sense_with_all_are_named_in_one_error(tmp_path, flags, named):
    flags = [str(tmp_path / f) if f.endswith(".npz") else f for f in flags]
    status, out, err = run("to-gl", "--input", str(FIXTURES / "colmap_model_text"), "--all", *PLANES, *flags)
    assert status == 2
    assert out == ""
    assert err.count("\n") == 1
    assert err.startswith("camcal: error: ")
    assert "--all" in err
    for flag in named:
        assert flag in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["to-gl", "--all", *PLANES], "--all needs --input FILE"),
        (["to-gl", "--input", str(FIXTURES / "ost.yaml"), "--all", *PLANES, "-o", "OUT.txt"],
         "unknown output type '.txt'; give a file name ending in .npz or .json"),
        (["to-gl", "--input", str(FIXTURES / "ost.yaml"), "--all", *PLANES, "-o", "OUT"], "'(no suffix)'"),
        (["to-gl", "--input", str(FIXTURES / "ost.yaml"), *PLANES, "-o", "OUT.npz"], "-o/--output writes the cameras"),
        (["to-gl", "--input", str(FIXTURES / "colmap_model_text"), "--all"], "required: --near, --far"),
        (["to-gl", "--input", str(FIXTURES / "colmap_model_text"), "--all", "--near", "1"], "required: --far"),
        (["to-gl", "--input", str(FIXTURES / "llff_poses_bounds.npy"), "--all", "--near", "1e9"], "near"),
        (["to-gl", "--input", "/nonexistent/cameras.csv", "--all", *PLANES], "/nonexistent/cameras.csv"),
        (["to-gl", "--input", str(FIXTURES / "metashape_cameras.xml"), "--all", *PLANES],
         "--all needs every camera posed or none, and this file mixes them (cameras[0] is posed and cameras[2] is not"),
        (["to-gl", "--input", str(FIXTURES / "ost.yaml"), "--all", *PLANES, "-o", "/nonexistent/folder/out.npz"],
         "-o /nonexistent/folder/out.npz: folder '/nonexistent/folder' does not exist"),
    ],
)
def test_other_mistakes_are_one_error_line(argv, message):
    status, out, err = run(*argv)
    assert status == 2
    assert out == ""
    assert err.count("\n") == 1
    assert err.startswith("camcal: error: ")
    assert message in err
    assert "Traceback" not in err


def test_a_result_out_of_range_names_the_camera_and_writes_nothing(tmp_path):
    table = tmp_path / "cameras.csv"
    table.write_text("fx,fy,cx,cy,width,height\n500,500,319.5,239.5,640,480\n1e308,1e308,1e308,1,64,48\n")
    for output in ([], ["-o", str(tmp_path / "out.npz")], ["-o", str(tmp_path / "out.json")]):
        status, out, err = run("to-gl", "--input", str(table), "--all", *PLANES, *output)
        assert status == 2
        assert out == ""
        assert "camera 1 ('row 1')" in err
        assert err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cameras.csv"]


def test_an_existing_output_is_replaced_whole(tmp_path):
    out = tmp_path / "out.json"
    out.write_text("old")
    assert run("to-gl", "--input", str(FIXTURES / "intrinsics_table.npy"), "--all", *PLANES, "-o", str(out))[0] == 0
    assert len(strict(out.read_text())) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_llff_bounds_are_each_images_own_and_flags_override_them():
    path = FIXTURES / "llff_poses_bounds.npy"
    records = camcal.load_all(path)
    lines = [strict(line) for line in run("to-gl", "--input", str(path), "--all")[1].splitlines()]
    assert [(d["near"], d["far"]) for d in lines] == [(r.near, r.far) for r in records]
    lines = [strict(line) for line in run("to-gl", "--input", str(path), "--all", "--far", "500")[1].splitlines()]
    assert [(d["near"], d["far"]) for d in lines] == [(r.near, 500.0) for r in records]
    batch = camcal.load_batch(path)
    assert batch[1:].near.tolist() == [r.near for r in records[1:]]
    assert batch[2].far == records[2].far
    with pytest.raises(camcal.CamcalError, match=r"far must be greater than near .*; got far\[1\] = 1\.0"):
        camcal.CameraBatch(batch.intrinsics, near=np.array([1.0, 2, 3]), far=np.array([2.0, 1, 4]))


finite = st.floats(-1e6, 1e6, allow_nan=False)
positive = st.floats(1e-3, 1e6, allow_nan=False)
camera = st.tuples(positive, positive, finite, finite, st.integers(1, 100_000), st.integers(1, 100_000),
                   st.sampled_from([0.0, 0.0, 1.5, -0.25]))


@settings(max_examples=40, deadline=None)
@given(
    cameras=st.lists(camera, min_size=1, max_size=12),
    near=st.floats(1e-4, 10),
    depth=st.one_of(st.floats(1.001, 1e5), st.just(float("inf"))),
    api=st.sampled_from(sorted(camcal.conventions.API_PRESETS)),
    layout=st.sampled_from(["row_major", "column_major", "row_vector"]),
)
def test_every_line_is_the_document_of_its_camera(tmp_path_factory, cameras, near, depth, api, layout):
    """For every table of cameras, planes, API preset and layout, line i parses to the
    ``to-gl --json`` document (cli/to_gl_cmd.py ``document``) of camera i."""
    table = tmp_path_factory.mktemp("all") / "cameras.csv"
    table.write_text("fx,fy,cx,cy,width,height,skew\n" + "".join(",".join(map(repr, c)) + "\n" for c in cameras))
    far = near * depth
    status, out, err = run("to-gl", "--input", str(table), "--all", "--near", repr(near), "--far", repr(far),
                           "--api", api, "--layout", layout)
    if status == 2:  # only an overflow, named and refused
        assert "would be" in err
        return
    assert status == 0, err
    space = camcal.clip_space(api)
    for line, record in zip(out.splitlines(), camcal.load_all(table), strict=True):
        expected = to_gl_cmd.document(record.intrinsics, near, far, "opencv", space, api, layout, None, record)
        assert strict(line) == json.loads(json.dumps(expected))


# -- progress ---------------------------------------------------------------------------------

def _big_table(folder: Path, n: int = 12_000) -> Path:
    path = folder / "cameras.npy"
    rows = np.column_stack([np.full(n, 500.0), np.full(n, 510.0), np.full(n, 319.5), np.full(n, 239.5),
                            np.full(n, 640.0), np.full(n, 480.0)])
    np.save(path, rows)
    return path


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "TERM": "dumb", "COLUMNS": "100"}


def test_no_progress_in_a_pipe(tmp_path):
    table = _big_table(tmp_path)
    for output in (["-o", str(tmp_path / "out.json")], []):
        result = subprocess.run([sys.executable, "-m", "cli", "to-gl", "--input", str(table), "--all", *PLANES,
                                 *output], capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=120)
        assert result.returncode == 0
        assert result.stderr == ""
    assert len((tmp_path / "out.json").read_text().splitlines()) == 12_000 + 2


def _stderr_on_a_terminal(argv: list[str]) -> tuple[int, bytes]:
    """Run the CLI with stderr on a pseudo-terminal (stdout to /dev/null); its exit status and
    everything it wrote to the terminal."""
    import fcntl
    import pty
    import struct
    import termios

    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a 100-column terminal
    try:
        with open(os.devnull, "wb") as sink:
            process = subprocess.Popen([sys.executable, "-m", "cli", *argv], stdout=sink, stderr=follower,
                                       stdin=subprocess.DEVNULL, env=_env(), cwd=ROOT)
        os.close(follower)
        follower = -1
        seen = b""
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            ready, _, _ = select.select([leader], [], [], 0.5)
            if ready:
                try:
                    data = os.read(leader, 65536)
                except OSError:  # the terminal closed: the process ended
                    break
                if not data:
                    break
                seen += data
            elif process.poll() is not None:
                break
        status = process.wait(timeout=60)
    finally:
        os.close(leader)
        if follower >= 0:
            os.close(follower)
    return status, seen


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal")
def test_progress_on_a_terminal_and_none_with_quiet(tmp_path):
    table = _big_table(tmp_path)
    argv = ["to-gl", "--input", str(table), "--all", *PLANES]
    status, seen = _stderr_on_a_terminal([*argv, "-o", str(tmp_path / "out.json")])
    assert status == 0
    assert b"camcal: writing 12000 cameras" in seen
    assert b"Traceback" not in seen
    status, seen = _stderr_on_a_terminal(argv)  # JSON Lines to stdout, the bar on the terminal
    assert status == 0
    assert b"camcal: writing 12000 cameras" in seen
    status, seen = _stderr_on_a_terminal([*argv, "--quiet", "-o", str(tmp_path / "quiet.json")])
    assert status == 0
    assert seen == b""
    small = tmp_path / "small.csv"
    small.write_text("fx,fy,cx,cy,width,height\n500,500,319.5,239.5,640,480\n")
    status, seen = _stderr_on_a_terminal(["to-gl", "--input", str(small), "--all", *PLANES])
    assert status == 0
    assert seen == b""  # a small file: no bar


class Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("with_tqdm", [True, False])
def test_counter_draws_on_a_terminal_only_from_its_threshold(monkeypatch, with_tqdm):
    from cli import progress

    if not with_tqdm:
        monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm raises ImportError: the plain line
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    with progress.counter(20_000, what="writing 20000 cameras", quiet=False, unit="camera") as advance:
        advance(4096)
        advance(15_904)
    assert "camcal: writing 20000 cameras" in terminal.getvalue()
    if not with_tqdm:
        assert "20000/20000 cameras" in terminal.getvalue()
        assert terminal.getvalue().endswith("\r")  # the line is wiped at the end
    for total, quiet in ((9_999, False), (20_000, True)):
        quiet_terminal = Terminal()
        monkeypatch.setattr(sys, "stderr", quiet_terminal)
        with progress.counter(total, what="writing", quiet=quiet) as advance:
            advance(total)
        assert quiet_terminal.getvalue() == ""
    pipe = io.StringIO()
    monkeypatch.setattr(sys, "stderr", pipe)
    with progress.counter(20_000, what="writing", quiet=False) as advance:
        advance(20_000)
    assert pipe.getvalue() == ""


def _quaternions(draw_values: list[list[float]]) -> np.ndarray:
    q = np.array(draw_values, dtype=np.float64)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


quaternion = st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(
    lambda q: sum(v * v for v in q) > 1e-2
)
translation = st.lists(st.floats(-1e4, 1e4, allow_nan=False), min_size=3, max_size=3)


@settings(max_examples=25, deadline=None)
@given(
    poses=st.lists(st.tuples(quaternion, translation, st.integers(1, 2)), min_size=1, max_size=10),
    api=st.sampled_from(sorted(camcal.conventions.API_PRESETS)),
    reversed_z=st.booleans(),
)
def test_posed_lines_are_the_documents_of_their_images(tmp_path_factory, poses, api, reversed_z):
    """For every COLMAP model of random poses, each line's view and view-projection matrices
    are those of ``to-gl --json`` for that image (cli/to_gl_cmd.py ``document`` with its pose)."""
    folder = tmp_path_factory.mktemp("model")
    (folder / "cameras.txt").write_text("1 PINHOLE 1920 1080 1500 1490 960 540\n2 SIMPLE_PINHOLE 640 480 500 320 240\n")
    q = _quaternions([p[0] for p in poses])
    lines = [f"{i + 1} {' '.join(map(repr, q[i].tolist()))} {' '.join(map(repr, p[1]))} {p[2]} img_{i}.png\n\n"
             for i, p in enumerate(poses)]
    (folder / "images.txt").write_text("".join(lines))
    flags = ["--near", "0.05", "--far", "500", "--api", api, *(["--reversed-z"] if reversed_z else [])]
    status, out, err = run("to-gl", "--input", str(folder), "--all", *flags)
    assert status == 0, err
    space = camcal.clip_space(api, reversed_z=reversed_z or None)
    for line, record in zip(out.splitlines(), camcal.load_all(folder), strict=True):
        pose = (np.asarray(record.rotation), np.asarray(record.translation))
        expected = to_gl_cmd.document(record.intrinsics, 0.05, 500.0, "opencv", space, api, "row_major", pose, record)
        assert strict(line) == json.loads(json.dumps(expected))
