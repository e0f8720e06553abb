"""``camcal depth --input IMAGE -o OUT``: whole depth-buffer images, every input and output
format, the buffer format from the dtype, refusals and masks, read back with cv2 / OpenEXR."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camcal
from cli.main import main

ROOT = Path(__file__).resolve().parents[1]
NEAR, FAR = 0.1, 100.0


def cv2():
    os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
    import cv2 as module

    return module


def distances(height=9, width=13):
    return np.geomspace(0.2, 60.0, height * width).reshape(height, width)


def buffer(d, api="opengl"):
    return np.asarray(camcal.depth_buffer_from_distance(d, NEAR, FAR, api=api), dtype=np.float64)


def write_exr(path, data, channel="Z"):
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {channel: np.ascontiguousarray(data, dtype=np.float32)}) as exr:
        exr.write(str(path))


def read_any(path):
    if path.suffix == ".npy":
        return np.load(path)
    if path.suffix == ".exr":
        import OpenEXR

        with OpenEXR.File(str(path)) as exr:
            return exr.channels()["Z"].pixels
    return cv2().imread(str(path), cv2().IMREAD_UNCHANGED)


def run(capsys, *argv):
    code = main(["depth", "--near", str(NEAR), "--far", str(FAR), *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("source", ["npy", "tiff", "pfm", "exr"])
@pytest.mark.parametrize("target", ["npy", "tiff", "pfm", "exr"])
def test_float_buffers_linearise_in_every_format(tmp_path, capsys, source, target):
    d = distances()
    w = buffer(d).astype(np.float32)
    path = tmp_path / f"depth.{source}"
    if source == "npy":
        np.save(path, w)
    elif source == "exr":
        write_exr(path, w)
    else:
        assert cv2().imwrite(str(path), w)
    out_path = tmp_path / f"metric.{target}"
    code, out, err = run(capsys, "--input", path, "-o", out_path)
    assert (code, err) == (0, "")
    assert "float32 buffer" in out
    assert "float32 distances" in out
    result = read_any(out_path)
    assert result.dtype == np.float32
    assert result.shape == d.shape
    expected = np.asarray(camcal.distance_from_depth_buffer(w.astype(np.float64), NEAR, FAR), dtype=np.float64)
    np.testing.assert_allclose(result, expected, rtol=1e-6)  # float32 output of the exact linearisation
    np.testing.assert_allclose(result, d, rtol=5e-3)  # and the float32 buffer's own precision


def test_unorm16_png_to_millimetre_png(tmp_path, capsys):
    d = distances()
    values = np.rint(buffer(d) * 65535).astype(np.uint16)
    assert cv2().imwrite(str(tmp_path / "depth.png"), values)
    code, out, _ = run(capsys, "--input", tmp_path / "depth.png", "-o", tmp_path / "metric.png")
    assert code == 0
    assert "unorm16 buffer" in out
    assert "uint16 millimetres: distance = value / 1000" in out
    mm = cv2().imread(str(tmp_path / "metric.png"), cv2().IMREAD_UNCHANGED)
    assert mm.dtype == np.uint16
    expected = np.asarray(camcal.distance_from_depth_buffer(values / 65535, NEAR, FAR), dtype=np.float64)
    np.testing.assert_array_equal(mm, np.rint(expected * 1000).astype(np.uint16))


def test_uint32_is_unorm24_and_depth_format_overrides(tmp_path, capsys):
    d = distances()
    for api, extra in (("opengl", []), ("vulkan", ["--api", "vulkan"])):
        values = np.rint(buffer(d, api) * (2**24 - 1)).astype(np.uint32)
        np.save(tmp_path / "depth.npy", values)
        code, out, _ = run(capsys, "--input", tmp_path / "depth.npy", "-o", tmp_path / "metric.npy", *extra)
        assert code == 0
        assert "unorm24 buffer" in out
        np.testing.assert_allclose(np.load(tmp_path / "metric.npy"), d, rtol=2e-3)
    # a uint16 image read as unorm24 (a 24-bit buffer stored in 16 bits would be clipped: refused)
    np.save(tmp_path / "small.npy", np.array([[0, 65535]], dtype=np.uint16))
    code, out, _ = run(capsys, "--input", tmp_path / "small.npy", "-o", tmp_path / "m.npy", "--depth-format", "unorm24")
    assert code == 0
    assert "unorm24 buffer" in out


def command(*argv):
    """The depth command run in-process, its CamcalError raised (main() would turn it into exit 2)."""
    import argparse
    import contextlib
    import io

    from cli import depth_cmd

    parser = argparse.ArgumentParser()
    depth_cmd.register(parser.add_subparsers())
    args = parser.parse_args(["depth", "--near", str(NEAR), "--far", str(FAR), *map(str, argv)])
    with contextlib.redirect_stdout(io.StringIO()) as out:
        args.run(args)
    return out.getvalue()


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-2.0, 3.0) | st.sampled_from([0.0, 1.0, float("nan"), float("inf")]),
                min_size=4, max_size=40))
def test_out_of_range_values_are_refused_or_masked(tmp_path_factory, values):
    folder = tmp_path_factory.mktemp("mask")
    image = np.array(values, dtype=np.float32).reshape(1, -1)
    np.save(folder / "depth.npy", image)
    invalid = ~(np.isfinite(image) & (image >= 0) & (image <= 1))
    if invalid.any():
        message = f"{int(invalid.sum())} of {image.size} float32 values lie outside"
        with pytest.raises(camcal.CamcalError, match=message):
            command("--input", folder / "depth.npy", "-o", folder / "metric.npy")
        assert not (folder / "metric.npy").exists()
        out = command("--input", folder / "depth.npy", "-o", folder / "metric.npy", "--mask-invalid")
        assert f"{int(invalid.sum())} invalid values masked" in out
    else:
        command("--input", folder / "depth.npy", "-o", folder / "metric.npy")
    result = np.load(folder / "metric.npy")
    assert np.array_equal(np.isnan(result), invalid)
    good = ~invalid
    expected = np.asarray(camcal.distance_from_depth_buffer(image[good].astype(np.float64), NEAR, FAR))
    np.testing.assert_allclose(result[good], expected, rtol=1e-6)


@pytest.mark.parametrize(("setup", "argv", "message"), [
    (lambda p: np.save(p / "d.npy", np.zeros((4, 4), np.uint8)), ["--input", "{p}/d.npy", "-o", "{p}/m.npy"],
     "a uint8 image is not a depth buffer"),
    (lambda p: np.save(p / "d.npy", np.zeros((4, 4, 2), np.float32)), ["--input", "{p}/d.npy", "-o", "{p}/m.npy"],
     "expected a 2-D depth image"),
    (lambda p: np.save(p / "d.npy", np.zeros((4, 4), np.float32)), ["--input", "{p}/d.npy", "-o", "{p}/m.jpg"],
     "cannot write .jpg"),
    (lambda p: np.save(p / "d.npy", np.zeros((4, 4), np.float32)), ["--input", "{p}/d.npy"], "--input needs -o"),
    (lambda p: (p / "d.png").write_bytes(b"\x89PNG not really"), ["--input", "{p}/d.png", "-o", "{p}/m.npy"],
     "cv2 cannot read it"),
    (lambda p: None, ["--input", "{p}/missing.exr", "-o", "{p}/m.npy"], "no such file"),
    (lambda p: np.save(p / "d.npy", np.ones((4, 4), np.float32)), ["--input", "{p}/d.npy", "-o", "{p}/m.png",
                                                                   "--far", "1000"], "holds distances up to 65.535"),
    (lambda p: np.save(p / "d.npy", np.ones((2, 2), np.float32)), ["--input", "{p}/d.npy", "-o", "{p}/m.npy",
                                                                   "--buffer", "0.5"], "not allowed with argument"),
    (lambda p: None, ["--buffer", "0.5", "-o", "{p}/m.npy"], "-o and --mask-invalid go with --input"),
])
def test_bad_depth_images_exit_2_with_one_line(tmp_path, setup, argv, message):
    setup(tmp_path)
    argv = [a.replace("{p}", str(tmp_path)) for a in argv]
    done = subprocess.run([sys.executable, "-m", "cli", "depth", "--near", "0.1", "--far", "100", *argv], cwd=ROOT,
                          capture_output=True, text=True, check=False)
    lines = done.stderr.splitlines()
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("camcal: error: ")
    assert message in lines[0], done.stderr
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary file left


def test_exr_rgb_depth_and_infinite_far(tmp_path, capsys):
    d = distances()
    w = np.asarray(camcal.depth_buffer_from_distance(d, NEAR, float("inf")), dtype=np.float32)
    w[0, 0] = 1.0  # the clear value at an infinite far plane
    write_exr(tmp_path / "depth.exr", np.stack([w, w, w], axis=-1), channel="RGB")
    code, _, _ = run(capsys, "--input", tmp_path / "depth.exr", "-o", tmp_path / "metric.npy", "--far", "inf")
    assert code == 0
    result = np.load(tmp_path / "metric.npy")
    assert np.isinf(result[0, 0])
    np.testing.assert_allclose(result.ravel()[1:], d.ravel()[1:], rtol=5e-3)
