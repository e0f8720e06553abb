"""``camcal verify --input FILE --renderer …`` for a distorted camera: the lens path end to end."""

from __future__ import annotations

import json

import pytest
from renderers import require_backend

import camcal
from camcal import Intrinsics
from camcal.formats import Camera, Distortion
from cli.main import main

USB = Camera(Intrinsics(219.39, 217.7, 152.55, 121.6, 320, 240),
             Distortion("plumb_bob", (-0.361976, 0.11051, 0.001014, 0.000505, 0.0)))


@pytest.fixture
def opengl():
    require_backend("opengl")


def test_distorted_camera_is_checked_through_the_lens_and_plotted(tmp_path, capsys, opengl):
    pytest.importorskip("matplotlib")
    source, plot = tmp_path / "usb.yaml", tmp_path / "lens.png"
    camcal.save(USB, source, "ros")
    assert main(["verify", "--input", str(source), "--near", "0.5", "--far", "50", "--renderer", "opengl",
                 "--plot", str(plot), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    (check,) = doc["lens"]
    assert doc["ok"]
    assert check["max_residual"] <= 0.02
    assert check["control_max_residual"] > 10  # the plain pinhole render shows the distortion
    assert plot.stat().st_size > 10_000


def test_text_output(tmp_path, capsys, opengl):
    source = tmp_path / "usb.yaml"
    camcal.save(USB, source, "ros")
    assert main(["verify", "--input", str(source), "--near", "0.5", "--far", "50", "--renderer", "opengl"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("PASS: plumb_bob 320x240 on opengl")
    assert "without the warp" in text
