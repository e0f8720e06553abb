"""``camcal distort-map``: the render camera, its matrix and the map, as text, JSON, npz and EXR."""

from __future__ import annotations

import json

import numpy as np
import pytest

import camcal
from camcal import Intrinsics
from camcal.formats import Camera, Distortion
from cli.main import main

USB = Camera(Intrinsics(219.39, 217.7, 152.55, 121.6, 320, 240),
             Distortion("plumb_bob", (-0.361976, 0.11051, 0.001014, 0.000505, 0.0)))
WIDE = Camera(Intrinsics(61.94, 61.94, 101.5, 101.5, 204, 204),
              Distortion("equidistant", (0.024943, 0.004998, -0.017542, 0.004552)))


@pytest.fixture
def files(tmp_path):
    camcal.save(USB, tmp_path / "usb.yaml", "ros")
    camcal.save(WIDE, tmp_path / "wide.yaml", "ros")
    return tmp_path


def test_npz_holds_the_library_result(files, capsys):
    out = files / "map.npz"
    assert main(["distort-map", str(files / "usb.yaml"), "--near", "0.1", "--far", "100", "--api", "vulkan",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    expected = camcal.distorted_render(camcal.load(files / "usb.yaml"), 0.1, 100.0, api="vulkan")
    assert f"{expected.render_size[0]}x{expected.render_size[1]}" in text
    assert "RH_ZO_ydown" in text
    with np.load(out) as stored:
        np.testing.assert_array_equal(stored["map_x"], expected.map_x)
        np.testing.assert_array_equal(stored["map_y"], expected.map_y)
        np.testing.assert_array_equal(stored["projection"], expected.projection)
        assert stored["valid"].all()


def test_json_and_cubemap(files, capsys):
    out = files / "wide.npz"
    assert main(["distort-map", str(files / "wide.yaml"), "--near", "0.1", "--far", "100", "-o", str(out),
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["render"]["kind"] == "cubemap"
    assert [f["name"] for f in doc["render"]["faces"]] == ["+z", "+x", "-x", "+y", "-y"]
    assert len(doc["projection"]) == 4
    with np.load(out) as stored:
        assert stored["face_views"].shape == (5, 4, 4)


def test_st_map_exr(files, capsys):
    pytest.importorskip("OpenEXR")
    from camcal.lens_shader import read_st_map

    out = files / "stmap.exr"
    assert main(["distort-map", str(files / "usb.yaml"), "--near", "0.1", "--far", "100", "-o", str(out)]) == 0
    assert "ST map" in capsys.readouterr().out
    assert read_st_map(out).shape == (240, 320, 4)


@pytest.mark.parametrize(("argv", "message"), [
    (["--oversample", "0", "-o", "m.npz"], "--oversample must be in (0, 16]"),
    (["-o", "m.png"], "-o must name a .npz or .exr file"),
    (["--no-cubemap", "-o", "m.npz"], "use --cubemap"),
])
def test_errors_are_one_line(files, capsys, argv, message):
    source = files / ("wide.yaml" if "--no-cubemap" in argv else "usb.yaml")
    argv = [str(files / a) if a.startswith("m.") else a for a in argv]
    assert main(["distort-map", str(source), "--near", "0.1", "--far", "100", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("camcal: error: ")
    assert message in err
    assert err.count("\n") == 1
    assert not list(files.glob("m.*"))


def test_exr_of_a_cubemap_is_refused(files, capsys):
    assert main(["distort-map", str(files / "wide.yaml"), "--near", "0.1", "--far", "100", "-o",
                 str(files / "s.exr")]) == 2
    assert "cubemap" in capsys.readouterr().err
    assert not (files / "s.exr").exists()


def test_a_pinhole_camera_gets_the_identity_map_and_one_warning(files, capsys):
    camcal.save(Camera(USB.intrinsics), files / "pinhole.yaml", "ros")
    out = files / "map.npz"
    assert main(["distort-map", str(files / "pinhole.yaml"), "--near", "0.1", "--far", "100", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert err == (f"camcal: warning: {files / 'pinhole.yaml'} has no lens distortion: "
                   "the map is the identity of a plain pinhole render\n")
    with np.load(out) as stored:  # each pixel steps one render pixel: a plain pinhole render's
        steps_x, steps_y = np.diff(stored["map_x"], axis=1), np.diff(stored["map_y"], axis=0)
    np.testing.assert_allclose(steps_x, 1.0, atol=1e-4)
    np.testing.assert_allclose(steps_y, 1.0, atol=1e-4)
