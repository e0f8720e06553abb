"""Never silently wrong: every calibration file gives the values it holds or a CamcalError.

Each test is one class of input that used to load to a wrong camera, crash or hang: unknown
distortion keys, YAML 1.1 number syntax, a K that is not a camera matrix, names that no
format can store, alias bombs, special files, numbers too large for a float, and the files
people have that camcal refused (OpenCV's tutorial, stereo_calib, KITTI raw with extras).
"""

from __future__ import annotations

import os
import shutil
import warnings

import cv2
import numpy as np
import pytest
import yaml

from camcal import CamcalError, Intrinsics, formats
from camcal.formats import Camera, Distortion
from camcal.formats._io import MAX_PIXELS, excerpt, parse_integer, parse_number, read_text, write_atomic
from camcal.formats._record import MAX_NAME_CHARS, UnreadDataWarning

K = np.array([[500.0, 0.0, 319.5], [0.0, 510.0, 239.5], [0.0, 0.0, 1.0]])
D = np.array([[-0.25, 0.07, 0.001, -0.002, 0.01]])


def _opencv_file(path, entries):
    """Write ``entries`` with cv2.FileStorage, as an OpenCV program would."""
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for key, value in entries.items():
        storage.write(key, value)
    storage.release()
    return path


def _load_quietly(path, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return formats.load_all(path, **kwargs)


# --- distortion: every key tools write is read; unknown numeric keys are reported ---

@pytest.mark.parametrize("key", ["distortion_coefficients", "Distortion_Coefficients", "dist_coeffs", "distCoeffs",
                                 "dist_coeff", "dist_coefs", "dist", "distortion", "D", "DistCoeffs",
                                 "Distortion_Coeffiecients"])
@pytest.mark.parametrize("suffix", [".yml", ".xml", ".json"])
def test_distortion_under_any_spelling_is_read(tmp_path, key, suffix):
    path = _opencv_file(tmp_path / f"calib{suffix}", {"image_width": 640, "image_height": 480,
                                                       "camera_matrix": K, key: D})
    (camera,) = _load_quietly(path, format="opencv")
    assert camera.distortion.model == "plumb_bob"
    assert camera.distortion.coefficients == tuple(D.ravel())
    assert camera.distortion_state == "distorted"


def test_unknown_numeric_key_is_reported_by_name(tmp_path):
    path = _opencv_file(tmp_path / "calib.yml", {"image_width": 640, "image_height": 480, "camera_matrix": K,
                                                 "lens_params": D, "comment": "made by hand", "rms": 0.3})
    with pytest.warns(UnreadDataWarning, match="'lens_params'") as caught:
        (camera,) = formats.load_all(path)
    assert camera.distortion is None
    assert camera.distortion_state == "absent"
    assert len(caught) == 1
    assert "comment" not in str(caught[0].message)
    assert "rms" not in str(caught[0].message)


def test_two_disagreeing_distortion_keys_are_refused(tmp_path):
    path = _opencv_file(tmp_path / "calib.yml", {"image_width": 640, "image_height": 480, "camera_matrix": K,
                                                 "D": D, "dist_coeffs": D * 2})
    with pytest.raises(CamcalError, match="'D', 'dist_coeffs' hold different distortion coefficients"):
        formats.load(path)


def test_absent_distortion_and_zero_distortion_stay_apart(tmp_path):
    absent = _opencv_file(tmp_path / "absent.yml", {"image_width": 640, "image_height": 480, "camera_matrix": K})
    zeros = _opencv_file(tmp_path / "zeros.yml", {"image_width": 640, "image_height": 480, "camera_matrix": K,
                                                  "distortion_coefficients": np.zeros((1, 5))})
    assert formats.load(absent).distortion_state == "absent"
    assert formats.load(zeros).distortion_state == "zero"
    assert formats.describe(formats.load(absent))["distortion_state"] == "absent"
    assert formats.describe(formats.load(zeros))["distortion_state"] == "zero"
    fisheye = Camera(Intrinsics.from_matrix(K, 640, 480), Distortion("equidistant", (0.0,) * 4))
    assert fisheye.distortion_state == "distorted"  # a fisheye projection is never a pinhole


ROS = ("image_width: {w}\nimage_height: 480\ncamera_name: cam\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
       "  data: [500, 0, 319.5, 0, 510, 239.5, 0, 0, {k22}]\n")
ROS_D = "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [-0.25, 0.07, 0, 0, 0]\n"


def _ros(tmp_path, text, name="ost.yaml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_ros_file_truncated_after_distortion_model_is_an_error(tmp_path):
    full = ROS.format(w=640, k22=1) + ROS_D
    assert formats.load(_ros(tmp_path, full)).distortion.coefficients[0] == -0.25
    truncated = full[: full.index("distortion_model:") + len("distortion_model:")] + "\n"
    with pytest.raises(CamcalError, match="key 'distortion_model': present but empty"):
        formats.load(_ros(tmp_path, truncated))
    model_only = full[: full.index("distortion_coefficients")]
    with pytest.raises(CamcalError, match="key 'distortion_coefficients': missing, though distortion_model"):
        formats.load(_ros(tmp_path, model_only))
    empty = ROS.format(w=640, k22=1) + "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n" \
        "  cols: 0\n  data: []\n"
    assert formats.load(_ros(tmp_path, empty)).distortion_state == "absent"  # ROS: an empty D is no distortion


# --- numbers: plain ASCII decimal, as the writing tool reads them, or refused ---

@pytest.mark.parametrize(("token", "why"), [
    ("0311", "leading zero"), ("1_000", "no '_'"), ("10:40", "expected a number"), ("2001-13-01", "expected a number"),
    ("６４０", "U\\+FF16"), ("٦٤٠", "U\\+0666"), ("64²", "U\\+00B2"), (".inf", "expected a"), ("0x280", "expected a"),
    ("1" * 310, "finite"), ("1" * 4300, "finite"), ("true", "expected a"),
])
def test_ros_numbers_are_read_as_ros_reads_them_or_refused(tmp_path, token, why):
    path = _ros(tmp_path, ROS.format(w=token, k22=1) + ROS_D)
    with pytest.raises(CamcalError, match=f"key 'image_width': .*{why}") as caught:
        formats.load(path)
    assert len(str(caught.value)) < 400


def test_ros_plain_numbers_read_exactly(tmp_path):
    camera = formats.load(_ros(tmp_path, ROS.format(w="640", k22="1.0e0") + ROS_D))
    assert camera.intrinsics.width == 640
    assert camera.intrinsics.fy == 510.0


@pytest.mark.parametrize(("text", "value"), [("1", 1.0), ("-1.5e-3", -0.0015), ("+.5", 0.5), ("5.", 5.0),
                                         (" 42\t", 42.0), ("1E+2", 100.0), ("0311", 311.0)])
def test_parse_number_accepts_plain_decimal(text, value):
    assert parse_number(text) == value


@pytest.mark.parametrize("text", ["", " ", "５", "٥", "²", "1_000", "inf", "-Infinity", "nan", "NaN", ".nan", "1e400",
                                  "0x10", "1e", "e5", "--1", "1.2.3", "1,5", "10:40", "1" * 400])
def test_parse_number_refuses_everything_else(text):
    with pytest.raises(CamcalError):
        parse_number(text)


def test_parse_number_is_linear_on_long_tokens():
    # the old pattern backtracked quadratically: 30,000 characters took 19 s; these return at once
    for token in ("1" * 300_000 + "x", "1" * 150_000 + "." + "1" * 150_000 + "e", "1." * 100_000):
        with pytest.raises(CamcalError) as caught:
            parse_number(token)
        assert len(str(caught.value)) < 200
    assert parse_number("0." + "0" * 100_000 + "1") == 0.0  # underflows to zero: a valid finite value


def test_parse_integer():
    assert parse_integer("17") == 17
    assert parse_integer("-3") == -3
    for bad in ("1.0", "1e3", "²", "1_0", "9" * 30, ""):
        with pytest.raises(CamcalError):
            parse_integer(bad)
    with pytest.raises(CamcalError, match=r"in \[1, 10\]"):
        parse_integer("0", low=1, high=10)


@pytest.mark.parametrize("digits", [310, 4300, 5000])
def test_huge_integers_are_refused_in_every_text_format(tmp_path, digits):
    big = "1" * digits
    cases = {
        "transforms.json": '{"w": 640, "h": 480, "fl_x": ' + big + ', "frames": []}',
        "blender.json": '{"lens": 50, "resolution_x": ' + big + ', "resolution_y": 480}',
        "calib.txt": f"cam0=[{big} 0 1; 0 1 1; 0 0 1]\nwidth=640\nheight=480\n",
        "ost.yaml": ROS.format(w=640, k22=1).replace("500", big),
        "calib.yml": f"%YAML:1.0\n---\nimage_width: {big}\nimage_height: 480\n"
                     "camera_matrix: [1, 0, 1, 0, 1, 1, 0, 0, 1]\n",
    }
    for name, text in cases.items():
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(CamcalError) as caught:
            formats.load_all(path)
        assert len(str(caught.value)) < 500, name


def test_blender_resolution_percentage_1e308_is_refused(tmp_path):
    path = tmp_path / "camera.json"
    path.write_text('{"lens": 50, "resolution_x": 1920, "resolution_y": 1080, "resolution_percentage": 1e308}')
    with pytest.raises(CamcalError, match=r"resolution_percentage must be an integer in \[1, 32767\]; got resolution_percentage = "):
        formats.load(path)
    path.write_text('{"lens": 50, "resolution_x": 2000000000, "resolution_y": 1080, "resolution_percentage": 300}')
    with pytest.raises(CamcalError, match=f"larger than {MAX_PIXELS} pixels"):
        formats.load(path)


def test_opencv_clamped_integers_and_empty_rows_are_refused(tmp_path):
    path = tmp_path / "calib.yml"
    path.write_text("%YAML:1.0\n---\nimage_width: " + "9" * 25 + "\nimage_height: 480\ncamera_matrix: [500, 0, 319.5, "
                    "0, 500, 239.5, 0, 0, 1]\n")
    with pytest.raises(CamcalError, match="beyond ±2\\^53"):  # cv::FileStorage clamps it to int64 silently
        formats.load(path)
    path.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
                    "   rows: []\n   cols: 3\n   dt: d\n   data: [500, 0, 319.5, 0, 500, 239.5, 0, 0, 1]\n")
    with pytest.raises(CamcalError, match=r"key 'camera_matrix.rows': expected a positive whole number"):
        formats.load(path)


# --- a K whose last row is not [0, 0, 1] is not a camera matrix ---

def test_camera_matrix_last_row_is_checked_in_every_format(tmp_path):
    bad = K.copy()
    bad[2, 2] = 4.0
    opencv = _opencv_file(tmp_path / "calib.yml", {"image_width": 640, "image_height": 480, "camera_matrix": bad})
    ros = _ros(tmp_path, ROS.format(w=640, k22=4) + ROS_D)
    middlebury = tmp_path / "calib.txt"
    middlebury.write_text("cam0=[500 0 319.5; 0 500 239.5; 0 0 4]\nwidth=640\nheight=480\nbaseline=100\n")
    kitti = tmp_path / "calib_cam_to_cam.txt"
    kitti.write_text("S_00: 640 480\nK_00: 500 0 319.5 0 500 239.5 0 0.5 1\n")
    for path, where in ((opencv, "key 'camera_matrix'"), (ros, "key 'camera_matrix'"),
                        (middlebury, r"line 1 \(cam0\)"), (kitti, r"line 2 \(K_00\)")):
        with pytest.raises(CamcalError, match=f"{where}: not a camera matrix: its last row must be \\[0, 0, 1\\]"):
            formats.load_all(path)


# --- names: validated once, on the record ---

@pytest.mark.parametrize("name", ["\ud800", "a\udfffb", "tab\there", "line\nbreak", "\x7f", "nel\x85", "\u2028",
                                  "x" * (MAX_NAME_CHARS + 1), ""])
def test_names_no_format_can_store_are_refused(name):
    with pytest.raises(CamcalError, match="name must"):
        Camera(Intrinsics.from_matrix(K, 640, 480), name=name)


@pytest.mark.parametrize("fmt", ["opencv", "ros", "nerf", "blender", "camcal"])
def test_valid_unusual_names_round_trip(tmp_path, fmt):
    name = "καμερα 0 — ö/字 " + "x" * 200
    pose = {"rotation": np.eye(3), "translation": np.zeros(3)} if fmt == "nerf" else {}
    camera = Camera(Intrinsics.from_matrix(K, 640, 480), name=name, **pose)
    path = tmp_path / {"opencv": "c.yml", "ros": "c.yaml", "nerf": "transforms.json", "blender": "b.json",
                       "camcal": "c.json"}[fmt]
    formats.save(camera, path, fmt)
    assert formats.load(path, fmt).name == name


# --- YAML: no aliases, anchors or duplicate keys ---

def test_yaml_alias_bomb_is_refused_before_expansion(tmp_path):
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    text = ROS.format(w=640, k22=1) + "\n".join(lines) + "\ncamera_name_2: *a9\n"
    with pytest.raises(CamcalError, match=r"anchors .* are not allowed"):
        formats.load(_ros(tmp_path, text), format="ros")
    with pytest.raises(CamcalError, match="aliases"):
        formats.load(_ros(tmp_path, "image_width: 640\n" + "camera_name: *x\n" + ROS.format(w=640, k22=1)[17:]),
                     format="ros")


def test_yaml_duplicate_keys_and_tags_are_refused(tmp_path):
    with pytest.raises(CamcalError, match=r"line 2: .*'image_width' appears twice"):
        formats.load(_ros(tmp_path, "image_width: 640\nimage_width: 320\n" + ROS.format(w=640, k22=1)[16:]))
    with pytest.raises(CamcalError, match="tag"):
        formats.load(_ros(tmp_path, ROS.format(w="!!python/object:os.system x", k22=1)), format="ros")


# --- special files: checked before they are opened ---

def test_special_files_are_refused_before_reading(tmp_path):
    fifo = tmp_path / "pipe.yml"
    os.mkfifo(fifo)
    with pytest.raises(CamcalError, match="is a FIFO"):
        formats.load(fifo)
    with pytest.raises(CamcalError, match="is a character device"):
        read_text("/dev/zero")
    loop = tmp_path / "loop.yml"
    os.symlink(loop, loop)
    with pytest.raises(CamcalError, match="a loop of symbolic links"):
        formats.load(loop)
    broken = tmp_path / "broken.yml"
    os.symlink(tmp_path / "nowhere", broken)
    with pytest.raises(CamcalError, match="broken symbolic link"):
        formats.load(broken)
    with pytest.raises(CamcalError, match="no such file"):
        formats.load(tmp_path / "missing.yml")
    with pytest.raises(CamcalError, match="is a directory"):
        formats.load(tmp_path)


def test_write_into_an_unwritable_folder_is_an_error(tmp_path):
    with pytest.raises(CamcalError, match="cannot be written"):
        write_atomic("/proc/calib.yml", "x")  # /proc refuses new files, even for root
    if os.geteuid() != 0:
        folder = tmp_path / "read-only"
        folder.mkdir()
        folder.chmod(0o500)
        try:
            with pytest.raises(CamcalError, match="cannot be written"):
                write_atomic(folder / "calib.yml", "x")
        finally:
            folder.chmod(0o700)


# --- messages: bounded, with remedies the CLI can turn into its flags ---

def test_a_megabyte_value_gives_a_short_message(tmp_path):
    for name, text in (("calib.txt", "cam0=[" + "7" * 1_000_000 + "x 0 1; 0 1 1; 0 0 1]\nwidth=6\nheight=4\n"),
                       ("ost.yaml", ROS.format(w="x" * 1_000_000, k22=1)),
                       ("t.json", '{"w": 6, "h": 4, "fl_x": "' + "y" * 1_000_000 + '", "frames": []}')):
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(CamcalError) as caught:
            formats.load_all(path)
        assert len(str(caught.value)) < 500, name
    assert excerpt("z" * 10**6).endswith("(1000000 characters)")
    assert len(excerpt("z" * 10**6)) < 100


def test_remedies_name_the_parameter(tmp_path, fixtures):
    no_size = _opencv_file(tmp_path / "calib.yml", {"camera_matrix": K})
    with pytest.raises(CamcalError) as caught:
        formats.load(no_size)
    assert caught.value.remedy == ("image_size", "(width, height)")
    assert formats.load(no_size, image_size=(640, 480)).intrinsics.width == 640
    for path in (fixtures / "kitti_odometry_calib.txt", _ros(tmp_path, ROS.format(w=640, k22=1)[16:] + ROS_D)):
        with pytest.raises(CamcalError) as caught:
            formats.load_all(path)
        assert caught.value.remedy == ("image_size", "(width, height)")
    unknown = tmp_path / "data.dat"
    unknown.write_text("hello")
    with pytest.raises(CamcalError) as caught:
        formats.load(unknown)
    assert caught.value.remedy[0] == "format"
    assert "'opencv'" in caught.value.remedy[1]
    with pytest.raises(CamcalError) as caught:
        formats.load(fixtures / "middlebury_calib.txt")
    assert caught.value.remedy == ("name", "one of 'cam0', 'cam1'")
    with pytest.raises(CamcalError) as caught:
        formats.load(fixtures / "middlebury_calib.txt", name="cam7")
    assert caught.value.remedy == ("name", "one of 'cam0', 'cam1'")


# --- files people have ---

def test_opencv_tutorial_capitalised_keys(fixtures):
    storage = cv2.FileStorage(str(fixtures / "tutorial_out_camera_data.yml"), cv2.FILE_STORAGE_READ)
    (camera,) = _load_quietly(fixtures / "tutorial_out_camera_data.yml")  # its other keys are known: no warning
    assert (camera.intrinsics.width, camera.intrinsics.height) == (storage.getNode("image_Width").real(),
                                                                   storage.getNode("image_Height").real())
    np.testing.assert_array_equal(camera.intrinsics.matrix(), storage.getNode("Camera_Matrix").mat())
    assert camera.distortion.coefficients == tuple(storage.getNode("Distortion_Coefficients").mat().ravel())


def test_python_fs_write_of_an_image_size_tuple(fixtures):
    storage = cv2.FileStorage(str(fixtures / "python_calibration.yaml"), cv2.FILE_STORAGE_READ)
    assert storage.getNode("image_size").isMap()  # cv2 writes (w, h) as a 2 x 1 opencv-matrix
    (camera,) = _load_quietly(fixtures / "python_calibration.yaml")
    assert (camera.intrinsics.width, camera.intrinsics.height) == tuple(storage.getNode("image_size").mat().ravel())
    assert camera.distortion.coefficients == tuple(storage.getNode("dist_coeff").mat().ravel())


def test_stereo_calib_intrinsics_and_extrinsics_read_as_a_posed_pair(fixtures):
    folder = fixtures / "stereo_calib"
    extrinsics = cv2.FileStorage(str(folder / "extrinsics.yml"), cv2.FILE_STORAGE_READ)
    intrinsics = cv2.FileStorage(str(folder / "intrinsics.yml"), cv2.FILE_STORAGE_READ)
    left, right = _load_quietly(folder / "intrinsics.yml", image_size=(640, 480))
    assert (left.name, right.name) == ("left", "right")
    np.testing.assert_array_equal(left.intrinsics.matrix(), intrinsics.getNode("M1").mat())
    np.testing.assert_array_equal(right.intrinsics.matrix(), intrinsics.getNode("M2").mat())
    assert right.distortion.coefficients == tuple(intrinsics.getNode("D2").mat().ravel())
    np.testing.assert_array_equal(left.rotation, np.eye(3))
    np.testing.assert_array_equal(left.translation, np.zeros(3))
    np.testing.assert_array_equal(right.rotation, extrinsics.getNode("R").mat())
    np.testing.assert_array_equal(right.translation, extrinsics.getNode("T").mat().ravel())
    assert formats.load(folder / "intrinsics.yml", name="right", image_size=(640, 480)).has_pose
    with pytest.raises(CamcalError) as caught:
        formats.load_all(folder / "intrinsics.yml")  # stereo_calib stores no image size
    assert caught.value.remedy == ("image_size", "(width, height)")
    with pytest.raises(CamcalError, match=r"extrinsics.yml of OpenCV's stereo_calib; load the intrinsics.yml"):
        formats.load_all(folder / "extrinsics.yml")


def test_stereo_calib_without_extrinsics_is_an_unposed_pair(tmp_path, fixtures):
    shutil.copy(fixtures / "stereo_calib" / "intrinsics.yml", tmp_path / "left_intrinsics.yml")
    cameras = formats.load_all(tmp_path / "left_intrinsics.yml", image_size=(640, 480))
    assert [(c.name, c.has_pose) for c in cameras] == [("left", False), ("right", False)]
    (tmp_path / "left_extrinsics.yml").write_text("%YAML:1.0\n---\nQ: [1, 2]\n")
    with pytest.raises(CamcalError, match=r"left_extrinsics.yml: has no R and T"):
        formats.load_all(tmp_path / "left_intrinsics.yml", image_size=(640, 480))


def test_kitti_raw_file_with_appended_keys_stays_raw(fixtures):
    path = fixtures / "kitti_raw_extra_keys_calib_cam_to_cam.txt"
    with pytest.warns(UnreadDataWarning, match="'nyu_P_rect', 'P2'"):
        cameras = formats.load_all(path)  # no image_size needed: it is not an odometry file
    plain = formats.load_all(fixtures / "kitti_calib_cam_to_cam.txt")
    assert [c.name for c in cameras] == [c.name for c in plain]
    for a, b in zip(cameras, plain, strict=True):
        np.testing.assert_array_equal(a.intrinsics.matrix(), b.intrinsics.matrix())


def test_yaml_parses_our_ros_fixtures_the_same(fixtures):
    # the strict loader reads what PyYAML's safe_load reads for a well-formed file
    text = (fixtures / "ost.yaml").read_text()
    document = yaml.safe_load(text)
    camera = formats.load(fixtures / "ost.yaml")
    np.testing.assert_array_equal(camera.intrinsics.matrix().ravel(), document["camera_matrix"]["data"])


def test_writing_refuses_special_files_and_follows_links(tmp_path):
    camera = Camera(Intrinsics.from_matrix(K, 640, 480))
    fifo = tmp_path / "pipe.yml"
    os.mkfifo(fifo)
    with pytest.raises(CamcalError, match="is a FIFO"):
        formats.save(camera, fifo, "opencv")
    assert fifo.is_fifo()
    target = tmp_path / "real.yml"
    target.write_text("old")
    link = tmp_path / "link.yml"
    os.symlink(target, link)
    formats.save(camera, link, "opencv")
    assert link.is_symlink()
    assert formats.load(target).intrinsics.fx == 500.0


def test_reading_a_small_file_allocates_about_its_size(tmp_path):
    """read_text reads what the file holds, not the MAX_FILE_BYTES cap (a read(limit + 1)
    would allocate the whole cap for every calibration file)."""
    import tracemalloc

    path = tmp_path / "small.json"
    path.write_text('{"fx": 500}')
    tracemalloc.start()
    try:
        assert read_text(path) == '{"fx": 500}'
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20
