"""The command line at the edges a sweep of hostile flag values found: each case gives one
``camcal: error:`` line in the CLI's terms (its flags, not Python names), exit status 2, no
partial file, and every number printed finite."""

from __future__ import annotations

import json
import re

import pytest

import camcal
from camcal.formats import Camera, Distortion
from cli.main import main

CAMERA = ["--fx", "517.3", "--fy", "516.5", "--cx", "318.6", "--cy", "255.3", "--width", "640", "--height", "480"]
PLANES = ["--near", "0.1", "--far", "100"]
LONG = "x" * 300 + ".yaml"


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    lens = Distortion("plumb_bob", (-0.36, 0.11, 0.001, 0.0005, 0.0))
    camcal.save(Camera(camcal.Intrinsics(219.39, 217.7, 152.55, 121.6, 320, 240), lens), "ros_dist.yaml", "ros")
    camcal.save(Camera(camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)), "ros_nodist.yaml", "ros")
    identity = [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
    (tmp_path / "transforms.json").write_text(
        json.dumps({"camera_angle_x": 0.69, "frames": [{"file_path": "a", "transform_matrix": identity}]})
    )
    return tmp_path


CASES = {  # argv -> the start of the one error line
    "map that overflows": (["distort-map", "ros_dist.yaml", "--near", "0.1", "--far", "1e308", "-o", "m.npz"],
                           "--far must keep the depth row within float64's range"),
    "shader literal past float32": (["to-gl", *CAMERA, *PLANES, "--R", "1 0 0 0 1 0 0 0 1", "--t", "1e308 0 0",
                                     "--format", "hlsl"], "the view matrix must fit a float32 shader literal"),
    "file name too long": (["info", LONG], "'xxxxxxxxxxxxxxxxxxxxxxxxxx…"),
    "plot suffix": (["verify", *CAMERA, *PLANES, "--plot", "p.txt"],
                    "verify: argument --plot: expected a file name ending in .png, .pdf or .svg"),
    "huge near": (["verify", *CAMERA, "--near", "1e308", "--far", "inf", "--points", "10"],
                  "--near = 1e+308 is too large for an infinite far plane|near = 1e\\+308 is too large"),
    "unicode digits": (["undistort", "ros_dist.yaml", "--size", "١٢", "1000", "-o", "u.yaml"],
                       "undistort: argument --size: '١٢' is not a whole number"),
    "underscore": (["from-camera-projection", "--P", "1 0 0 0 0 1 0 0 0 0 1 0", "--width", "1_000", "--height", "12",
                    *PLANES], "from-camera-projection: argument --width: '1_000' is not a whole number"),
    "unicode tolerance": (["verify", *CAMERA, *PLANES, "--tolerance", "١٢"], "verify: argument --tolerance: must be"),
    "format-in of to-gl": (["to-gl", "--input", "ros_nodist.yaml", "--format-in", "", *PLANES], "--format-in must be one of"),
    "image size flag": (["info", "transforms.json", "--image-size", "0", "480"],
                        r"--image-size must be \(width, height\), whole numbers of pixels"),
    "empty output": (["convert", "ros_nodist.yaml", "--to", "ros", "-o", ""], "convert: argument -o/--output: expected a file name"),
    "blank maps": (["undistort", "ros_dist.yaml", "-o", "u.yaml", "--maps", " "], "undistort: argument --maps: expected a file name"),
    "check overwrites": (["check", "transforms.json", "--fix", "-o", "ros_nodist.yaml", "--to", "nerf"],
                         "ros_nodist.yaml: exists; pass --force to replace it"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_hostile_flag_value_gives_one_line_in_the_clis_terms(case, folder, capsys):
    argv, message = CASES[case]
    before = sorted(p.name for p in folder.iterdir())
    before_text = (folder / "ros_nodist.yaml").read_text()
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("camcal: error: ")
    assert re.match(message, lines[0][len("camcal: error: "):]), lines[0]
    assert sorted(p.name for p in folder.iterdir()) == before  # nothing written, not even part of a file
    assert (folder / "ros_nodist.yaml").read_text() == before_text


def test_a_near_singular_camera_projection_is_the_same_camera_at_any_scale(folder, capsys):
    """P and c P are one camera: a P of 1e-300 entries was a LinAlgError."""
    args = ["from-camera-projection", "--width", "1242", "--height", "375", *PLANES, "--json"]
    assert main([*args[:1], "--P", "721.5377 0 609.5593 44.85728 0 721.5377 172.854 0.2163791 0 0 1 0.002745884",
                 *args[1:]]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main([*args[:1], "--P", "7.215377e-298 0 6.095593e-298 4.485728e-299 0 7.215377e-298 1.72854e-298 "
                 "2.163791e-301 0 0 1e-300 2.745884e-303", *args[1:]]) == 0
    tiny = json.loads(capsys.readouterr().out)
    assert tiny["intrinsics"]["fx"] == pytest.approx(plain["intrinsics"]["fx"], rel=1e-12)
    assert tiny["intrinsics"]["cx"] == pytest.approx(plain["intrinsics"]["cx"], rel=1e-12)


def test_check_replaces_its_output_only_with_force(folder, capsys):
    (folder / "out.json").write_text("{}")
    argv = ["check", "transforms.json", "--image-size", "640", "480", "--fix", "-o", "out.json", "--to", "nerf"]
    assert main(argv) == 2
    assert "out.json: exists; pass --force to replace it" in capsys.readouterr().err
    assert main([*argv, "--force"]) in (0, 1)  # clean or findings: either way not refused
    assert "exists" not in capsys.readouterr().err
