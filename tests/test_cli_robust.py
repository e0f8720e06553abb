"""The command line at the edges: every printed number finite or the input refused by its
flag; one bounded stderr line, in the CLI's own terms, never a numpy warning; one JSON layout
that camcal reads back; ambiguous matrix orders refused; shader output with every matrix."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import camcal
from camcal.errors import CamcalError
from cli import messages
from cli.main import main

ROOT = Path(__file__).resolve().parents[1]
CAMERA = ["--fx", "520.5", "--fy", "515.25", "--cx", "300.75", "--cy", "250.5", "--width", "640", "--height", "480"]
PLANES = ["--near", "0.1", "--far", "100"]
K = camcal.Intrinsics(520.5, 515.25, 300.75, 250.5, 640, 480)


def run(*args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONWARNINGS": "always"}
    return subprocess.run([sys.executable, "-m", "cli", *args], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=120)


def strict_json(text: str):
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def one_error_line(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 2, result.stderr
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("camcal: error: ")
    assert "Warning" not in result.stderr
    assert "Traceback" not in result.stderr
    return lines[0]


def fields(K: camcal.Intrinsics) -> tuple[float, ...]:
    return (K.fx, K.fy, K.cx, K.cy, K.skew, K.width, K.height)


def matrix_text(M) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(M).reshape(16))


# --- overflow: every printed number finite, or the input refused by its flag ----------------

@pytest.mark.parametrize("fmt", ["text", "json", "glsl", "c"])
def test_an_overflowing_focal_length_is_refused_by_its_flag(fmt):
    argv = ["to-gl", "--fx", "1e308", *CAMERA[2:], *PLANES, "--format", fmt]
    line = one_error_line(run(*argv))
    assert "--fx 1e+308" in line
    assert "inf" in line


def test_an_overflowing_camera_from_a_file_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "huge.json"
    intrinsics = {"fx": 1e308, "fy": 500.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}
    path.write_text(json.dumps({"intrinsics": intrinsics}))
    line = one_error_line(run("to-gl", "--input", str(path), *PLANES, "--json"))
    assert f"the camera of --input {path}" in line


def test_extreme_but_representable_inputs_print_finite_numbers():
    result = run("to-gl", "--fx", "1e200", *CAMERA[2:], "--near", "1e-50", "--far", "1e50", "--json")
    assert result.returncode == 0
    assert result.stderr == ""
    doc = strict_json(result.stdout)
    assert all(math.isfinite(v) for row in doc["matrix"] for v in row)


@pytest.mark.parametrize("fx", ["1e-320", "1e-300", "1e300"])
def test_info_fields_of_view_are_finite_for_extreme_focal_lengths(tmp_path, fx):
    path = tmp_path / "camera.json"
    intrinsics = {"fx": float(fx), "fy": 500.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}
    path.write_text(json.dumps({"intrinsics": intrinsics}))
    result = run("info", str(path), "--json")
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    summary = strict_json(result.stdout)["cameras"][0]
    expected = 180.0 if float(fx) < 1 else math.degrees(640 / float(fx))
    assert summary["fov_horizontal_deg"] == pytest.approx(expected, rel=1e-9)
    assert summary["fov_vertical_deg"] == pytest.approx(math.degrees(2 * math.atan(240 / 500)), rel=1e-12)
    text = run("info", str(path))
    assert text.returncode == 0
    assert "nan" not in text.stdout
    assert text.stderr == ""


def test_no_numpy_warning_reaches_stderr_on_success_or_error():
    for argv in (["depth", "--near", "1e-300", "--far", "inf", "--buffer", "5e-324", "1"],
                 ["from-gl", "--matrix", matrix_text(np.diag([1e308, 1e308, -1.0, 0.0]) + np.eye(4, k=-1)[::-1] * 0),
                  "--width", "640", "--height", "480"],
                 ["to-gl", "--fx", "1e308", *CAMERA[2:], *PLANES, "--json"]):
        result = run(*argv)
        assert "RuntimeWarning" not in result.stderr, result.stderr
        assert "overflow" not in result.stderr, result.stderr
        assert len(result.stderr.splitlines()) <= 1


def test_the_output_check_names_the_first_non_finite_number():
    from cli import output

    with pytest.raises(output.NonFiniteResult, match=r"matrix\[1\]\[2\] would be nan"):
        output.check_finite({"near": 0.1, "far": None, "matrix": [[1.0, 2.0], [3.0, 4.0, math.nan]]})
    with pytest.raises(output.NonFiniteResult, match=r"a\[0\]\[1\] would be -inf"):
        output.check_finite({"a": np.array([[1.0, -np.inf]])})
    with pytest.raises(output.NonFiniteResult):
        output.number(math.nan)
    assert output.number(math.inf) is None


# --- number syntax: plain ASCII decimal, as every tool writes it --------------------------

@pytest.mark.parametrize("value", ["５", "٥", "1_000", "0x10", "nan", "inf", "infinity", "1e999", "²", "1,5"])
def test_numeric_flags_take_plain_ascii_decimals_only(value):
    line = one_error_line(run("to-gl", "--fx", value, *CAMERA[2:], *PLANES))
    assert "argument --fx: " in line


@pytest.mark.parametrize("value", ["６４０", "640.0", "6_40", "1" * 19])
def test_whole_number_flags_take_ascii_digits_only(value):
    line = one_error_line(run("from-gl", "--matrix", " ".join(["1"] * 16), "--width", value, "--height", "4"))
    assert "argument --width: " in line


def test_far_takes_inf_and_matrices_take_plain_numbers(capsys):
    assert main(["to-gl", *CAMERA, "--near", "0.1", "--far", "INF", "--json"]) == 0
    assert strict_json(capsys.readouterr().out)["far"] is None
    assert main(["to-gl", *CAMERA, *PLANES, "--rvec", "0.1 -2e-1 +.3", "--tvec", "0 0 1", "--json"]) == 0
    capsys.readouterr()
    line = one_error_line(run("to-gl", *CAMERA, *PLANES, "--rvec", "0.1 0.2 ３", "--tvec", "0 0 1"))
    assert "--rvec: '３' is not a number" in line


# --- depth ------------------------------------------------------------------------------

def test_depth_refuses_a_distance_outside_the_planes_by_name():
    line = one_error_line(run("depth", "--near", "0.1", "--far", "10", "--distance", "0.01"))
    assert "--distance" in line
    assert "[--near, --far]" in line
    assert "0.01" in line
    assert "-9.09" not in line
    line = one_error_line(run("depth", "--near", "0.1", "--far", "10", "--buffer", "-0.5"))
    assert "--buffer" in line


# --- messages ---------------------------------------------------------------------------

@pytest.mark.parametrize(("typo", "suggestion"), [("--aip", "--api"), ("--reverse-z", "--reversed-z"),
                                              ("--pixel-conventon", "--pixel-convention")])
def test_an_unknown_option_suggests_the_closest(typo, suggestion):
    line = one_error_line(run("to-gl", *CAMERA, typo, "x"))
    assert f"unrecognized option {typo} (did you mean {suggestion}?)" in line


def test_abbreviations_argparse_accepts_stay_valid(capsys):
    assert main(["to-gl", *CAMERA, *PLANES, "--reversed", "--api", "vulkan", "--js"]) == 0
    assert strict_json(capsys.readouterr().out)["clip_space"]["reversed_z"] is True


def test_error_lines_are_bounded_for_a_megabyte_value(capsys):
    huge = "7" * 1_000_000 + "x"
    assert main(["from-gl", "--matrix", "1 " * 15 + huge, "--width", "4", "--height", "4"]) == 2
    assert main(["to-gl", "--fx", "y" * 1_000_000, *CAMERA[2:], *PLANES]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2
    assert all(len(line) <= messages.MAX_LINE + 40 for line in err)
    assert "(1000001 characters)" in err[0]
    assert "--matrix" in err[0]


@pytest.mark.parametrize(("command", "parameter", "what", "expected"), [
    ("convert", "image_size", "(width, height)", "; pass --image-size WIDTH HEIGHT"),
    ("info", "format", "one of 'opencv', 'ros'", "; pass --format-in one of 'opencv', 'ros'"),
    ("to-gl", "format", "one of 'opencv'", "; pass --format-in one of 'opencv'"),
    ("convert", "name", "one of 'cam0', 'cam1'", "; pass --name one of 'cam0', 'cam1'"),
    ("from-gl", "image_size", "(width, height)", "; pass --width/--height WIDTH, HEIGHT"),
    ("depth", "far", "a value > near", "; pass --far a value > near"),
])
def test_a_remedy_is_printed_with_the_commands_flag(command, parameter, what, expected):
    error = CamcalError("the file holds no image size", remedy=(parameter, what))
    assert str(error).endswith(f"; pass {parameter}={what}")
    assert messages.render(error, command) == "the file holds no image size" + expected


@pytest.mark.parametrize(("argv", "expected"), [
    (["to-gl", "--fx", "0", *CAMERA[2:], *PLANES], "--fx must be positive and finite; got --fx = 0.0"),
    (["to-gl", *CAMERA, "--near", "1", "--far", "0.5"], "--far must be greater than near"),
    (["depth", "--near", "0", "--far", "1", "--buffer", "0.5"], "--near must be positive"),
])
def test_a_library_value_that_is_a_flag_is_named_as_the_flag(argv, expected):
    assert expected in one_error_line(run(*argv))


def test_a_value_that_is_no_flag_of_the_command_keeps_its_name():
    line = one_error_line(run("from-gl", "--matrix", "1 0 0 0 0 1 0 0 0 0 1 1 0 0 -1 0", "--width", "4",
                              "--height", "4", "--row-major"))
    assert "error: near must be positive (recovered from P[2, 2]" in line  # from-gl has no --near


def test_a_remedy_without_a_flag_keeps_the_library_wording():
    error = CamcalError("bad", remedy=("something_else", "42"))
    assert messages.render(error, "to-gl") == "bad; pass something_else=42"


# --- from-gl: the order of 16 numbers and the clip space -----------------------------------

def three_js_projection_elements(fov_deg: float, aspect: float, near: float, far: float) -> list[float]:
    """PerspectiveCamera.projectionMatrix.elements, as three.js src/math/Matrix4.js
    makePerspective fills it (te[0] = x, te[8] = a, te[10] = c, te[11] = -1, te[14] = d: the
    column-major `elements` array)."""
    top = near * math.tan(math.radians(0.5 * fov_deg))
    height = 2 * top
    width = aspect * height
    left, right, bottom = -0.5 * width, -0.5 * width + width, top - height
    x, y = 2 * near / (right - left), 2 * near / (top - bottom)
    a, b = (right + left) / (right - left), (top + bottom) / (top - bottom)
    c, d = -(far + near) / (far - near), -2 * far * near / (far - near)
    te = [0.0] * 16
    te[0], te[4], te[8], te[12] = x, 0, a, 0
    te[1], te[5], te[9], te[13] = 0, y, b, 0
    te[2], te[6], te[10], te[14] = 0, 0, c, d
    te[3], te[7], te[11], te[15] = 0, 0, -1, 0
    return te


def test_a_three_js_matrix_read_without_its_order_is_refused_naming_both_readings(capsys):
    elements = " ".join(repr(v) for v in three_js_projection_elements(50.0, 640 / 480, 0.1, 10.0))
    line = one_error_line(run("from-gl", "--matrix", elements, "--width", "640", "--height", "480"))
    assert "valid camera in both orders" in line
    assert "--row-major or --column-major" in line
    assert "near = 0.1, far = 10" in line
    assert line.count("fx = ") == 2
    assert main(["from-gl", "--matrix", elements, "--width", "640", "--height", "480", "--column-major",
                 "--json"]) == 0
    doc = strict_json(capsys.readouterr().out)
    assert doc["fx"] == pytest.approx(240 / math.tan(math.radians(25)), rel=1e-12)
    assert doc["near"] == pytest.approx(0.1, rel=1e-12)
    assert doc["far"] == pytest.approx(10.0, rel=1e-9)
    assert main(["from-gl", "--matrix", elements, "--width", "640", "--height", "480", "--row-major",
                 "--json"]) == 0
    wrong = strict_json(capsys.readouterr().out)
    _, near, far = camcal.intrinsics_from_projection(np.reshape([float(v) for v in elements.split()], (4, 4)), 640, 480)
    assert (wrong["near"], wrong["far"]) == (near, far)
    assert not 0.09 < near < 0.11


def test_an_unambiguous_matrix_needs_no_order_and_a_transposed_one_is_pointed_at(capsys):
    P = camcal.projection_from_intrinsics(K, 0.1, 100.0)
    assert main(["from-gl", "--matrix", matrix_text(P), "--width", "640", "--height", "480", "--json"]) == 0
    assert strict_json(capsys.readouterr().out)["cx"] == pytest.approx(300.75, rel=1e-12)
    line = one_error_line(run("from-gl", "--matrix", matrix_text(P.T), "--width", "640", "--height", "480"))
    assert "read column-major it is" in line
    assert "pass --column-major" in line
    line = one_error_line(run("from-gl", "--matrix", matrix_text(P), "--width", "640", "--height", "480",
                              "--row-major", "--column-major"))
    assert "not allowed with argument" in line


def test_a_matrix_that_fails_its_clip_space_says_which_one_it_fits():
    vulkan = camcal.clip_space("vulkan", reversed_z=True)
    P = camcal.projection_from_intrinsics(K, 0.1, 100.0, api=vulkan)
    line = one_error_line(run("from-gl", "--matrix", matrix_text(P), "--width", "640", "--height", "480",
                              "--row-major", "--api", "vulkan"))
    assert "RH_ZO_reversed_ydown (--api vulkan --reversed-z" in line
    assert "near = 0.1, far = 100" in line
    D = camcal.projection_from_intrinsics(K, 0.1, 100.0, api="direct3d")
    line = one_error_line(run("from-gl", "--matrix", matrix_text(D), "--width", "640", "--height", "480",
                              "--row-major"))
    assert "--api direct3d" in line


def test_the_python_path_for_16_numbers_takes_its_order():
    P = camcal.projection_from_intrinsics(K, 0.1, 100.0)
    assert np.array_equal(camcal.matrix_from_memory(P.T.reshape(16), layout="column_major"), P)
    assert np.array_equal(camcal.matrix_from_memory(camcal.flatten_matrix(P, layout="row_vector"), layout="row_vector"), P)
    assert np.array_equal(camcal.matrix_from_memory(P.reshape(16), layout="row_major"), P)
    with pytest.raises(TypeError):
        camcal.matrix_from_memory(P.reshape(16))  # the order is never guessed
    with pytest.raises(CamcalError, match=r"shape \(\*, 16\)"):
        camcal.matrix_from_memory(np.zeros(12), layout="row_major")
    with pytest.raises(CamcalError, match="layout must be one of"):
        camcal.matrix_from_memory(np.zeros(16), layout="rows")
    with pytest.raises(CamcalError, match="^values must be a real number or an array of real numbers"):
        camcal.matrix_from_memory("abc", layout="row_major")


# --- one JSON layout ----------------------------------------------------------------------

def test_a_posed_to_gl_document_loads_back_with_its_camera_and_pose(tmp_path):
    R = camcal.rotation_from_rvec(np.array([0.1, -0.2, 0.3]))
    t = np.array([0.5, 0.0, 2.0])
    result = run("to-gl", *CAMERA, *PLANES, "--R", " ".join(repr(float(v)) for v in R.reshape(9)),
                 "--t", "0.5 0 2", "--json")
    assert result.returncode == 0, result.stderr
    doc = strict_json(result.stdout)
    assert "rotation" not in doc
    assert doc["pose"]["translation"] == t.tolist()
    path = tmp_path / "to_gl.json"
    path.write_text(result.stdout)
    camera = camcal.load(path)
    assert fields(camera.intrinsics) == fields(K)
    assert np.array_equal(camera.rotation, R)
    assert np.array_equal(camera.translation, t)
    assert json.loads(camcal.formats.dumps([camera], "camcal")) == {
        key: doc[key] for key in ("intrinsics", "pixel_convention", "distortion", "pose")}


def test_a_camcal_json_file_gives_the_same_camera_through_to_gl(tmp_path, capsys):
    R = camcal.rotation_from_rvec(np.array([-0.3, 0.2, 0.1]))
    source = camcal.Camera(K, camcal.Distortion("plumb_bob", (0.1, -0.01, 0.0, 0.0, 0.0)), R,
                           np.array([1.0, 2.0, 3.0]), "cam0")
    path = tmp_path / "camera.json"
    camcal.save(source, path, "camcal")
    assert main(["to-gl", "--input", str(path), *PLANES, "--json"]) == 0
    captured = capsys.readouterr()
    assert "distortion" in captured.err  # the matrix is a pinhole: one warning line
    doc = strict_json(captured.out)
    again = tmp_path / "again.json"
    again.write_text(captured.out)
    back = camcal.load(again)
    assert fields(back.intrinsics) == fields(source.intrinsics)
    assert back.distortion == source.distortion
    assert back.name == "cam0"
    assert np.array_equal(back.rotation, R)
    assert np.array_equal(back.translation, source.translation)
    np.testing.assert_array_equal(doc["view_projection"],
                                  camcal.view_projection_from_camera(K, R, source.translation, 0.1, 100.0))


def test_a_corner_convention_document_keeps_its_convention_and_loads_as_opencv(tmp_path, capsys):
    assert main(["to-gl", *CAMERA, *PLANES, "--pixel-convention", "corner", "--json"]) == 0
    out = capsys.readouterr().out
    doc = strict_json(out)
    assert doc["pixel_convention"] == "corner"
    assert doc["intrinsics"]["cx"] == 300.75
    path = tmp_path / "corner.json"
    path.write_text(out)
    assert camcal.load(path).intrinsics.cx == 300.25


def test_the_layout_writer_refuses_wrong_types():
    from camcal.formats import camcal_json

    with pytest.raises(CamcalError, match="must be a camcal.Intrinsics; got ndarray"):
        camcal_json.layout(np.eye(3))
    with pytest.raises(CamcalError, match="both rotation and translation"):
        camcal_json.layout(K, rotation=np.eye(3))
    with pytest.raises(CamcalError, match="camera must be a camcal.Camera; got Intrinsics"):
        camcal_json.document(K)


# --- shader formats with a pose -------------------------------------------------------------

@pytest.mark.parametrize("language", ["glsl", "hlsl", "wgsl", "c"])
def test_shader_formats_with_a_pose_print_all_three_matrices(language, capsys):
    assert main(["to-gl", *CAMERA, *PLANES, "--rvec", "0.1 -0.2 0.3", "--tvec", "0.5 0 2", "--format", language,
                 "--layout", "column_major"]) == 0
    lines = capsys.readouterr().out.splitlines()
    R = camcal.rotation_from_rvec(np.array([0.1, -0.2, 0.3]))
    t = np.array([0.5, 0.0, 2.0])
    expected = [camcal.projection_from_intrinsics(K, 0.1, 100.0), camcal.view_from_extrinsics(R, t),
                camcal.view_projection_from_camera(K, R, t, 0.1, 100.0)]
    assert [line for line in lines if line.startswith("//")] == [
        "// projection (eye → clip)", "// view (world → eye)", "// view-projection (world → clip)"]
    literals = [line for line in lines if not line.startswith("//")]
    assert literals == [camcal.shader_literal(M, language, layout="column_major") for M in expected]


def test_shader_format_without_a_pose_is_the_projection_alone(capsys):
    assert main(["to-gl", *CAMERA, *PLANES, "--format", "glsl"]) == 0
    assert capsys.readouterr().out.strip() == camcal.shader_literal(camcal.projection_from_intrinsics(K, 0.1, 100.0),
                                                                   "glsl")


# --- info: no distortion in the file versus all coefficients zero --------------------------

def test_info_tells_no_distortion_from_all_zero(tmp_path, capsys):
    none = tmp_path / "none.json"
    zero = tmp_path / "zero.json"
    camcal.save(camcal.Camera(K), none, "camcal")
    camcal.save(camcal.Camera(K, camcal.Distortion("plumb_bob", (0.0,) * 5)), zero, "camcal")
    assert main(["info", str(none)]) == 0
    assert "none in the file" in capsys.readouterr().out
    assert main(["info", str(zero)]) == 0
    assert "plumb_bob, every coefficient zero" in capsys.readouterr().out
    assert main(["info", str(zero), "--json"]) == 0
    summary = strict_json(capsys.readouterr().out)["cameras"][0]
    assert summary["distortion_in_file"] is True
    assert summary["distortion_all_zero"] is True
    assert main(["info", str(none), "--json"]) == 0
    summary = strict_json(capsys.readouterr().out)["cameras"][0]
    assert summary["distortion_in_file"] is False
    assert summary["distortion_all_zero"] is False
