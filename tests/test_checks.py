"""camcal._checks: one rule per kind of value, one message form, and every public function of
the core refusing a wrong type with a CamcalError (never an AttributeError or TypeError)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import camcal
from camcal import _checks
from camcal.adapters import centring_crop, graphdeco, gsplat, open3d, threejs, unity
from camcal.formats import Camera
from camcal.render import check_renderer, reference_plane

K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
P = camcal.projection_from_intrinsics(K, 0.1, 100.0)


@pytest.mark.parametrize("value", [True, False, np.True_, np.array([True, False])])
def test_a_boolean_is_never_a_number(value):
    with pytest.raises(camcal.CamcalError, match=r"a boolean is not a number"):
        camcal.projection_from_intrinsics(K, value, 100.0)


def test_torch_booleans_are_not_numbers_either():
    torch = pytest.importorskip("torch")
    with pytest.raises(camcal.CamcalError, match=r"fx must be a number; .* \(a boolean is not a number\)"):
        camcal.Intrinsics(torch.tensor([True]), 500.0, 319.5, 239.5, 640, 480)


@pytest.mark.parametrize("value, ok", [(True, True), (np.False_, True), (1, False), (0.0, False), ("True", False)])
def test_flags_are_true_or_false_only(value, ok):
    if ok:
        assert _checks.check_flag(value, "reversed_z") is bool(value)
    else:
        with pytest.raises(camcal.CamcalError, match="reversed_z must be True or False"):
            _checks.check_flag(value, "reversed_z")


def test_shape_messages_come_from_one_place():
    for call, message in [
        (lambda: _checks.check_shape(np.zeros((2, 3)), (4, 4), "P"), "P must have shape (*, 4, 4); got shape (2, 3)"),
        (lambda: _checks.check_shape(np.zeros((1, 3)), (3,), "t", batched=False), "t must have shape (3,); got shape (1, 3)"),
        (lambda: _checks.check_rank(np.zeros(3), 2, "image", "(H, W)"), "image must have shape (H, W); got shape (3,)"),
    ]:
        with pytest.raises(camcal.CamcalError) as error:
            call()
        assert str(error.value) == message


def test_first_index_inside_a_block_is_the_whole_batch_index():
    bad = np.zeros(10, dtype=bool)
    bad[7] = True
    with _checks.block_offset(20, (3, 10), 10):
        assert _checks.first_index(np, bad) == (2, 7)
        assert _checks.first_index(np, np.array(True)) == ()
    assert _checks.first_index(np, bad) == (7,)


@pytest.mark.parametrize("call", [
    lambda: camcal.projection_from_intrinsics(K, "near", 100.0),
    lambda: camcal.intrinsics_from_projection(P, "640", 480),
    lambda: camcal.intrinsics_from_projection(None, 640, 480),
    lambda: camcal.Frustum.from_matrix({"P": 1}),
    lambda: camcal.intrinsics_from_frustum(P, 640, 480),
    lambda: camcal.ortho(0, 1, 0, 1, 0, 1, api=3),
    lambda: camcal.clip_space(None),
    lambda: camcal.ClipSpace(depth_range=0),
    lambda: camcal.detect_clip_space(P, depth_range=None),
    lambda: camcal.detect_clip_space("P", depth_range="zero_to_one"),
    lambda: camcal.flatten_matrix(P, layout=None),
    lambda: camcal.matrix_for_layout([1, 2, 3]),
    lambda: camcal.shader_literal(P, 3),
    lambda: camcal.rotation_from_rvec(None),
    lambda: camcal.quaternion_from_rotation("R"),
    lambda: camcal.view_from_extrinsics(np.eye(3), np.zeros(3), api=object()),
    lambda: camcal.pose_from_extrinsics(np.eye(3), [0, 0, "z"]),
    lambda: camcal.intrinsics_from_camera_projection(object(), 640, 480),
    lambda: camcal.pixel_from_ndc(0.0, 0.0, 640, 480, pixel_convention=None),
    lambda: camcal.tile_intrinsics(K, 2.0, 2),
    lambda: camcal.tile_intrinsics(K, True, 2),
    lambda: camcal.crop_intrinsics(K, "x", 0, 10, 10),
    lambda: camcal.from_kornia(3),
    lambda: camcal.to_kornia(K, extrinsics="pose"),
    lambda: camcal.image_from_framebuffer(None),
])
def test_wrong_types_are_camcal_errors(call):
    with pytest.raises(camcal.CamcalError):
        call()


@pytest.mark.parametrize("size", [(640, 480), [1, 65536], (np.int64(8), np.uint16(6)), np.array([3, 2])])
def test_image_sizes_are_two_whole_numbers_of_pixels(size):
    assert _checks.check_image_size(size) == (int(size[0]), int(size[1]))


@pytest.mark.parametrize(
    ("size", "message"),
    [
        (640, r"size must be \(width, height\); got 640"),
        ((640, 480, 3), r"size must be \(width, height\)"),
        ((True, 480), r"size must be \(width, height\), whole numbers of pixels in \[1, 65536\]; got width = True"),
        ((640.0, 480), "size must be .*; got width = 640.0"),
        ((640, 0), "size must be .*; got height = 0"),
        ((65537, 480), "size must be .*; got width = 65537"),
    ],
)
def test_image_size_refusals_name_the_side(size, message):
    with pytest.raises(camcal.CamcalError, match=message):
        _checks.check_image_size(size)


@pytest.mark.parametrize("value", [0, 0.5, np.float32(1e-6), np.int8(3), 1e300])
def test_tolerances_come_back_as_floats(value):
    checked = _checks.check_tolerance(value, "tolerance_px")
    assert type(checked) is float
    assert checked == float(value)


@pytest.mark.parametrize("value", [-1e-9, float("nan"), float("inf"), True, np.bool_(False), "1", None, 1j])
def test_tolerances_are_finite_numbers_not_below_zero(value):
    with pytest.raises(camcal.CamcalError, match="tolerance_px must be a finite number >= 0"):
        _checks.check_tolerance(value, "tolerance_px")



POSED = [Camera(K, None, np.eye(3), np.array([0.0, 0.0, 1.0]))]
DISTORTED = Camera(K, camcal.Distortion("plumb_bob", (0.1, 0.0, 0.0, 0.0, 0.0)))
SCALAR_ARGUMENTS = {  # a public function's scalar argument -> a call with that value
    "alpha": lambda v: camcal.undistort_camera(DISTORTED, alpha=v),
    "sensor_width": lambda v: unity(K, 0.1, 100.0, sensor_width=v),
    "tolerance_px": lambda v: camcal.verify(K, 0.1, 100.0, tolerance_px=v, points=10),
}


@pytest.mark.parametrize("name", sorted(SCALAR_ARGUMENTS))
@pytest.mark.parametrize("value", [True, np.True_, float("nan"), "1", None, 1j, [0.5]])
def test_scalar_arguments_follow_one_rule(name, value):
    """A boolean, NaN, text, None, a complex number or a list is refused by name, the value
    quoted (camcal._checks.check_scalar)."""
    with pytest.raises(camcal.CamcalError, match=rf"^{name} must .*; got {name} = "):
        SCALAR_ARGUMENTS[name](value)


@pytest.mark.parametrize("name", sorted(SCALAR_ARGUMENTS))
@pytest.mark.parametrize("value", [np.float32(0.5), np.float64(0.5), 0.5, np.int64(1)])
def test_scalar_arguments_take_python_and_numpy_numbers_alike(name, value):
    SCALAR_ARGUMENTS[name](value)


@pytest.mark.parametrize("value", [0, -1.0, float("inf"), True, 10**400])
def test_plot_depth_is_a_positive_finite_number(value, tmp_path):
    pytest.importorskip("plotly")
    with pytest.raises(camcal.CamcalError, match=r"^depth must be a positive finite number; got depth = "):
        camcal.plot_cameras(POSED, tmp_path / "cameras.html", depth=value)
    assert not list(tmp_path.iterdir())


ONE_CAMERA_PLANES = {  # a public function that takes one camera's near and far -> a call with them
    "verify": lambda n, f: camcal.verify(K, n, f, points=10),
    "reference_plane": lambda n, f: reference_plane(K, n, f),
    "check_renderer": lambda n, f: check_renderer(K, n, f, backend="opengl"),
    "distorted_render": lambda n, f: camcal.distorted_render(SMALL, n, f),
    "graphdeco": lambda n, f: graphdeco(K, n, f),
    "gsplat": lambda n, f: gsplat(K, n, f),
    "open3d": lambda n, f: open3d(K, n, f),
    "threejs": lambda n, f: threejs(K, n, f),
    "unity": lambda n, f: unity(K, n, f),
}


@pytest.mark.parametrize("function", sorted(ONE_CAMERA_PLANES))
@pytest.mark.parametrize(
    ("near", "far", "message"),
    [
        (True, 5.0, "near must be a number; got True"),
        (np.True_, 5.0, "near must be a number; got np.True_"),
        (0.1, "5", "far must be a real number"),
        (0.1, [5.0], r"far must be one number; got far = \[5.0\]"),
        (np.array([0.1]), 5.0, r"near must be one number; got near = array\(\[0.1\]\)"),
        (0.0, 5.0, "near must be positive"),
        (0.5, 0.5, "far must be greater than near"),
        (0.1, float("nan"), "far must be greater than near"),
    ],
)
def test_one_cameras_planes_follow_one_rule(function, near, far, message):
    """Every function that takes one camera's planes reads them by the same rule
    (camcal._checks.check_planes): one real number each, 0 < near < far."""
    with pytest.raises(camcal.CamcalError, match=f"^{message}"):
        ONE_CAMERA_PLANES[function](near, far)


SPARSE = camcal.SparsePoints(np.zeros((3, 3)), np.zeros((3, 3), np.uint8), np.zeros(3), np.arange(3))
INTEGER_ARGUMENTS = {  # a public function's integer argument -> a call with that value
    "points": lambda v: camcal.verify(K, 0.1, 100.0, points=v),
    "seed": lambda v: camcal.synthetic_points(K, 0.1, 100.0, count=10, seed=v),
    "subdivisions": lambda v: reference_plane(K, 0.1, 100.0).scene(v),
    "unorm_bits": lambda v: camcal.distance_from_depth_buffer(np.zeros(4, np.uint32), 0.1, 100.0, unorm_bits=v),
    "count": lambda v: SPARSE.subsample(v),
    "n": lambda v: camcal.set_num_threads(v),
}


@pytest.mark.parametrize("name", sorted(INTEGER_ARGUMENTS))
@pytest.mark.parametrize("value", [True, np.False_, 2.0, -1, "2", 1j, "too large"])
def test_integer_arguments_follow_one_rule(name, value):
    """A boolean, a float (even 2.0), text, a complex number, a number below or above the
    range is refused by name with the range (camcal._checks.check_integer)."""
    if value == "too large":
        value = {"points": 10**6 + 1, "subdivisions": 1025, "unorm_bits": 33, "n": 1025}.get(name)
        if value is None:
            return  # no upper bound: any seed, any subsample size
    with pytest.raises(camcal.CamcalError, match=rf"^{name} must be an integer (in \[|>= ).*; got {name} = "):
        INTEGER_ARGUMENTS[name](value)
    camcal.set_num_threads(None)


@pytest.mark.parametrize("name", sorted(INTEGER_ARGUMENTS))
@pytest.mark.parametrize("value", [1, np.int64(2), np.uint8(3)])
def test_integer_arguments_take_python_and_numpy_integers_alike(name, value):
    INTEGER_ARGUMENTS[name](value)
    camcal.set_num_threads(None)



SMALL = Camera(camcal.Intrinsics(60.0, 60.0, 31.5, 23.5, 64, 48), camcal.Distortion("plumb_bob", (0.1, 0.0, 0.0, 0.0, 0.0)))


def _warp(interpolation: object) -> object:
    result = camcal.distorted_render(SMALL, 0.5, 50.0)
    width, height = result.render_size
    return result.warp(np.zeros((height, width), np.float32), interpolation=interpolation)


CHOICE_ARGUMENTS = {  # a public function's named choice -> (a call with that value, a value it takes)
    "mode": (lambda v: centring_crop(K, mode=v), "PAD"),
    "distortion model": (lambda v: camcal.Distortion(v, (0.0, 0.0, 0.0, 0.0, 0.0)), "Plumb_Bob"),
    "interpolation": (_warp, "Nearest"),
    "backend": (lambda v: camcal.check_distorted_render(SMALL, 0.5, 50.0, backend=v), None),
}


@pytest.mark.parametrize("name", sorted(CHOICE_ARGUMENTS))
@pytest.mark.parametrize("value", ["bogus", 3, None, "x" * 10_000])
def test_choices_follow_one_rule(name, value):
    """A value outside the choices is refused naming every choice, quoted as an excerpt
    (camcal._checks.check_choice); letter case does not matter."""
    call, accepted = CHOICE_ARGUMENTS[name]
    with pytest.raises(camcal.CamcalError, match=rf"^{name} must be one of '.*'; got ") as caught:
        call(value)
    assert len(str(caught.value)) < 300
    if accepted is not None:
        call(accepted)


@pytest.mark.parametrize(
    ("matrices", "message"),
    [
        ("abc", r"matrices must be a real number or an array of real numbers; got 'abc'"),
        (np.ones((1, 4, 4), bool), r"matrices must be a number; got array\(\[\[\[ True, True, .*\(a boolean is not"),
        (np.zeros((2, 4, 3)), r"matrices must have shape \(N, 4, 4\), \(N, 3, 4\) or \(N, 3, 3\); got shape \(2, 4, 3\)"),
        (np.eye(4), r"matrices must have shape .*; got shape \(4, 4\)"),
        (np.full((1, 3, 3), np.nan), r"matrices must be finite; got matrices\[0, 0, 0\] = nan"),
    ],
)
def test_pose_matrices_follow_the_shape_and_number_rules(matrices, message):
    """check_pose_matrices takes (N, 4, 4), (N, 3, 4) or (N, 3, 3) real numbers: text was a
    ValueError, booleans and (N, 4, 3) were read as matrices."""
    from camcal.dataset_check import check_pose_matrices

    with pytest.raises(camcal.CamcalError, match=f"^{message}"):
        check_pose_matrices(matrices)


def test_a_quoted_array_stays_on_one_line():
    with pytest.raises(camcal.CamcalError) as caught:
        camcal.Intrinsics(np.eye(3, dtype=bool), 500.0, 319.5, 239.5, 640, 480)
    assert "\n" not in str(caught.value)
    assert str(caught.value).startswith("fx must be a number; got array([[ True, False, False…se], [False, False, True]])")


CAMERA = Camera(K)
REFUSED = {  # a public call with one wrong argument -> the start of its CamcalError
    "ndc_from_pixel width": (lambda: camcal.ndc_from_pixel(319.5, 239.5, -1, 480), "width must be positive and finite"),
    "ndc_from_pixel u": (lambda: camcal.ndc_from_pixel(np.nan, 239.5, 640, 480), "u must be finite; got u = nan"),
    "pixel_from_ndc width": (lambda: camcal.pixel_from_ndc(-1.0, 1.0, 0, 480), "width must be positive and finite"),
    "pixel_from_ndc x": (lambda: camcal.pixel_from_ndc(np.array([0.0, np.inf]), 0.0, 640, 480), r"x must be finite; got x\[1\] = inf"),
    "scalar_first": (lambda: camcal.quaternion_from_rotation(np.eye(3), scalar_first=None), "scalar_first must be True or False"),
    "scalar_first array": (lambda: camcal.rotation_from_quaternion(np.array([1.0, 0, 0, 0]), scalar_first=np.array([True])),
                           "scalar_first must be True or False"),
    "cubemap": (lambda: camcal.distorted_render(SMALL, 0.5, 50.0, cubemap="x"), "cubemap must be True or False"),
    "complex points": (lambda: camcal.pixels_from_points(CAMERA, np.array([[1 + 2j, 0, 1]])), "points must be a real number"),
    "text points": (lambda: camcal.pixels_from_points(CAMERA, np.array([["1", "0", "1"]])), "points must be a real number"),
    "complex rotation": (lambda: Camera(K, None, np.eye(3) + 0j, np.zeros(3)), "rotation must be a real number"),
    "complex adapter pose": (lambda: unity(K, 0.1, 100.0, rotation=np.eye(3) + 0j, translation=np.zeros(3)),
                             "rotation must be a real number"),
    "huge values": (lambda: camcal.matrix_from_memory([10**400] * 16, layout="row_major"), "values must be a real number"),
    "huge far": (lambda: camcal.projection_from_intrinsics(K, 0.1, 10**400), "far must be a real number"),
    "huge width": (lambda: camcal.intrinsics_from_projection(P, 10**400, 480), "width must be a real number"),
    "nan width": (lambda: camcal.intrinsics_from_projection(P, np.nan, 480), "width must be a positive whole number"),
    "frustum width": (lambda: camcal.intrinsics_from_frustum(camcal.frustum_from_intrinsics(K, 0.1, 10.0), -640, 480),
                      "width must be a positive whole number"),
    "frustum near": (lambda: camcal.frustum_from_intrinsics(K, np.nan, 3.0), "near must be positive and finite"),
    "convention source": (lambda: camcal.convert_pixel_convention(K, source=None, target="corner"), "source must be one of"),
    "reversed_z array": (lambda: camcal.clip_space("opengl", reversed_z=np.array([True])), "reversed_z must be True or False"),
    "empty near": (lambda: camcal.ndc_depth_from_distance(np.ones(3), [], 3.0), r"near \(batch shape \(0,\)\) does not broadcast"),
    "mismatched planes": (lambda: camcal.projection_from_intrinsics(K, np.array([0.1, 0.2]), np.array([1.0, 2.0, 3.0])),
                          r"far \(batch shape \(3,\)\) does not broadcast with near \(batch shape \(2,\)\)"),
    "mismatched poses": (lambda: camcal.view_projection_from_camera(K, np.tile(np.eye(3), (4, 1, 1)), np.zeros((2, 3)), 1.0, 3.0),
                         r"t \(batch shape \(2,\)\) does not broadcast with R \(batch shape \(4,\)\)"),
    "camera near": (lambda: Camera(K, near=[1.0], far=[2.0]), r"a Camera's near is one number; got near = \[1.0\]"),
    "source_format": (lambda: Camera(K, source_format=np.nan), "source_format must be one of"),
    "coefficients": (lambda: camcal.Distortion("plumb_bob", None), "distortion coefficients must be a sequence of numbers"),
    "records": (lambda: camcal.formats.dumps(None, "ros"), "cameras must be a camcal.Camera or a sequence of them"),
    "dataset": (lambda: camcal.check_dataset(None), "cameras must be a camcal.Camera or a sequence of them"),
    "verify K": (lambda: camcal.verify(None, 0.1, 10.0), "K must be a camcal.Intrinsics"),
    "describe": (lambda: camcal.formats.describe(None), "camera must be a camcal.Camera"),
    "blender sensor": (lambda: camcal.formats.blender_from_intrinsics(K, sensor_width=None), "sensor_width must be a positive"),
    "blender camera": (lambda: camcal.formats.intrinsics_from_blender(None), "camera must be a camcal.formats.BlenderCamera"),
    "warn target": (lambda: camcal.formats.warn_distortion_ignored(CAMERA, target=None), "target must be a str"),
    "centring_crop": (lambda: centring_crop(None), "camera must be a camcal.Intrinsics or a camcal.Camera"),
    "st map": (lambda: camcal.write_st_map(None, "map.exr"), "result must be a camcal.DistortedRender"),
    "load path": (lambda: camcal.load(None), r"path must be a file name \(a str or an os.PathLike\); got NoneType"),
    "load name": (lambda: camcal.load("cameras.txt", name=np.array(["a"])), "name must be a str"),
    "load format": (lambda: camcal.load("cameras.txt", format=np.array(["colmap"])), "format must be one of"),
    "batch path": (lambda: camcal.load_batch(3), "path must be a file name"),
    "points path": (lambda: camcal.load_colmap_points(None), "path must be a file name"),
    "detect text": (lambda: camcal.formats.detect_format("x.yaml", text=5), "text must be a str"),
    "save path": (lambda: camcal.save(CAMERA, None, "ros"), "path must be a file name"),
    "pose names": (lambda: _checks_pose_matrices(np.eye(4)[None], names=True), "names must be a sequence of labels"),
    "far meant as infinite": (lambda: camcal.projection_from_intrinsics(K, 0.1, 1e308),
                              "far must keep the depth row within float64's range"),
    "planes past the range": (lambda: camcal.view_projection_from_camera(K, np.eye(3), np.zeros(3), 1e300, 1e301),
                              "far must keep the depth row within float64's range"),
    "batch far": (lambda: camcal.projection_from_intrinsics(KB, 0.1, np.array([100.0, 1e308])),
                  r"far must keep the depth row .*; got far\[1\] = 1e\+308"),
    "shader literal": (lambda: camcal.shader_literal(np.full((4, 4), 1e300), "glsl"), "M must fit a float32 shader literal"),
    "verify huge near": (lambda: camcal.verify(K, 1e308, np.inf), "near = 1e\\+308 is too large for an infinite far plane"),
}


def _checks_pose_matrices(*args: object, **kwargs: object) -> object:
    from camcal.dataset_check import check_pose_matrices

    return check_pose_matrices(*args, **kwargs)


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_a_wrong_argument_is_refused_by_name(case):
    """Each of these was a TypeError, ValueError, AttributeError or OverflowError, a silently
    dropped imaginary part, a wrong finite number or a NaN before (a sweep of every public
    function with hostile values); now one CamcalError that names the argument."""
    call, message = REFUSED[case]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(camcal.CamcalError, match=f"^{message}"):
            call()


def test_an_image_size_is_read_even_where_the_file_stores_its_own(tmp_path):
    (tmp_path / "cameras.txt").write_text("1 PINHOLE 640 480 500 500 320 240\n")
    with pytest.raises(camcal.CamcalError, match=r"^image_size must be \(width, height\)"):
        camcal.load_batch(tmp_path / "cameras.txt", image_size="x")


def test_torch_poses_convert_without_a_warning():
    torch = pytest.importorskip("torch")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        R = torch.eye(3, dtype=torch.float64, requires_grad=True)
        camera = Camera(K, None, R, torch.zeros(3, dtype=torch.float64))
        assert camera.rotation.dtype == np.float64
        a = camcal.view_projection_from_camera(K, torch.eye(3, dtype=torch.float64), torch.zeros(2, 3, dtype=torch.float64), 1.0, 3.0)
        b = camcal.view_projection_from_camera(K, np.eye(3), np.zeros((2, 3)), 1.0, 3.0)
    np.testing.assert_array_equal(a.numpy(), b)


def test_torch_arguments_are_read_like_numpy_ones():
    """A tensor that requires grad, a 0-d tensor where a sequence belongs and an empty batch
    of planes get the same CamcalError as their numpy twins (they were a RuntimeError, a
    TypeError or a UserWarning)."""
    torch = pytest.importorskip("torch")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(camcal.CamcalError, match="^R is not a rotation"):
            camcal.camera_projection_from_intrinsics(K, torch.zeros(3, 3, dtype=torch.float64, requires_grad=True),
                                                     torch.zeros(3, dtype=torch.float64))
        with pytest.raises(camcal.CamcalError, match="^a Camera's near is one number"):
            Camera(K, near=torch.ones(2, requires_grad=True), far=torch.full((2,), 2.0))
        with pytest.raises(camcal.CamcalError, match="^distortion coefficients must be a sequence of numbers"):
            camcal.Distortion("plumb_bob", torch.tensor(0.5))
        with pytest.raises(camcal.CamcalError, match=r"^near \(batch shape \(0,\)\) does not broadcast"):
            camcal.distance_from_ndc_depth(torch.zeros(2, dtype=torch.float64), torch.zeros(0), 3.0)


KB = camcal.Intrinsics(np.full(2, 500.0), 500.0, 319.5, 239.5, 640, 480)
POSES = (np.tile(np.eye(3), (2, 1, 1)), np.zeros((2, 3)))


def _batch(**fields: object) -> object:
    from camcal.formats import CameraBatch

    return CameraBatch(KB, **fields)


def _lens_render() -> object:
    return camcal.distorted_render(SMALL, 0.5, 50.0)


METHOD_REFUSED = {  # a public method or constructor with one wrong argument -> its CamcalError
    "batch ids wrap": (lambda: _batch(ids=np.array([2**64 - 1, 1], np.uint64)), r"ids must be integers in \[0, 2\^63\)"),
    "batch ids negative": (lambda: _batch(ids=np.array([-1, 1])), r"ids must be integers in \[0, 2\^63\)"),
    "batch source_format": (lambda: _batch(source_format=np.nan), "source_format must be one of"),
    "batch names text": (lambda: _batch(names="ab"), r"names must be a sequence \(one entry each\); got 'ab'"),
    "batch models text": (lambda: _batch(group_models="x"), "group_models must be a sequence"),
    "batch distortions": (lambda: _batch(distortions=0), "distortions must be a sequence"),
    "batch quaternions": (lambda: _batch(rotations=POSES[0], translations=POSES[1], quaternions=np.zeros((2, 4))),
                          "quaternions must be finite and non-zero"),
    "batch translations": (lambda: _batch(rotations=POSES[0], translations="x"), "translations must be a real number"),
    "batch plane shape": (lambda: _batch().projection(np.ones((2, 2, 2)), 10.0),
                          r"near must be one number or one per camera, shape \(2,\); got shape \(2, 2, 2\)"),
    "batch group": (lambda: _batch().group(-1), r"g must be an integer in \[0, 0\]; got g = -1"),
    "batch group type": (lambda: _batch().group("x"), r"g must be an integer in \[0, 0\]"),
    "batch bounds mixed": (lambda: camcal.formats.CameraBatch.from_cameras([Camera(K, near=0.1, far=10.0), Camera(K)]),
                           r"a CameraBatch holds scene bounds \(near, far\) for every camera or for none"),
    "face": (lambda: _lens_render().face_projection(1), r"index must be an integer in \[0, 0\]; got index = 1"),
    "warp image": (lambda: _lens_render().warp(None), r"image must be an \(H, W, ...\) array of numbers"),
    "warp complex": (lambda: _lens_render().warp(np.zeros(tuple(reversed(_lens_render().render_size)), complex)),
                     "image must be an .* got dtype complex128"),
    "warp fill": (lambda: _lens_render().warp(np.zeros(tuple(reversed(_lens_render().render_size)), np.float32), fill=1e300),
                  "fill must fit the float32 image it fills"),
    "warp fill type": (lambda: _lens_render().warp(np.zeros(tuple(reversed(_lens_render().render_size))), fill=None),
                       r"fill must be a number \(NaN included\)"),
    "depth buffer bool": (lambda: _lens_render().metric_depth(np.ones(tuple(reversed(_lens_render().render_size)), bool)),
                          "depth_buffer must hold numbers; got a boolean image"),
    "window depth range": (lambda: camcal.clip_space("opengl").window_depth_from_ndc(5.0),
                           r"ndc_depth must lie within \[-1, 1\]"),
    "window depth complex": (lambda: camcal.clip_space("vulkan").ndc_depth_from_window(1 + 2j),
                             "window_depth must be a real number"),
    "plane pixel": (lambda: reference_plane(K, 0.1, 100.0).depth(-1e9, 0.0), r"u must lie on the reference plane, \[-16.5, 655.5\]"),
    "plane text": (lambda: reference_plane(K, 0.1, 100.0).points("1", "2"), "u must be a real number"),
    "plane cam": (lambda: camcal.render.ReferencePlane(None, 0.1, 10.0), "cam must be a camcal.reference.ScalarCamera"),
    "points": (lambda: camcal.SparsePoints(None, None, None, None), "xyz must be a real number"),
    "points lengths": (lambda: camcal.SparsePoints(np.zeros((2, 3)), np.zeros((2, 3), np.uint8), np.zeros(2), np.arange(3)),
                       r"ids must have shape \(2,\); got shape \(3,\)"),
    "points colours": (lambda: camcal.SparsePoints(np.zeros((2, 3)), np.full((2, 3), 300), np.zeros(2), np.arange(2)),
                       r"rgb must be 8-bit colours in \[0, 255\]"),
    "points seed": (lambda: camcal.SparsePoints(np.zeros((3, 3)), np.zeros((3, 3), np.uint8), np.zeros(3), np.arange(3))
                    .subsample(2, "x"), "seed must be an integer >= 0"),
}


@pytest.mark.parametrize("case", sorted(METHOD_REFUSED))
def test_a_wrong_argument_to_a_method_is_refused_by_name(case):
    """The methods and constructors of the public classes follow the same rules (a second
    sweep found each of these silently accepted, wrapped, or raising another exception type)."""
    call, message = METHOD_REFUSED[case]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(camcal.CamcalError, match=f"^{message}"):
            call()


def test_torch_planes_on_a_frozen_batch_convert_without_a_warning():
    torch = pytest.importorskip("torch")
    batch = _batch(rotations=POSES[0], translations=POSES[1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        P = batch.projection(torch.tensor(0.1, dtype=torch.float64), 10.0)
        M = batch.view_projection(torch.tensor(0.1, dtype=torch.float64), 10.0)
    np.testing.assert_array_equal(np.asarray(P), batch.projection(0.1, 10.0))
    np.testing.assert_array_equal(np.asarray(M), batch.view_projection(0.1, 10.0))


@pytest.mark.parametrize("points", [np.array([[1 + 2j, 0.0, 1.0]]), np.array([["1", "0", "1"]]), np.zeros((2, 2))])
def test_plotted_points_follow_the_array_rule(points, tmp_path):
    """plot_cameras' points are read by real_array: complex points lost their imaginary part
    and text was parsed as numbers."""
    pytest.importorskip("plotly")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(camcal.CamcalError, match="^points must "):
            camcal.plot_cameras(POSED, tmp_path / "cameras.html", points=points)
    assert not list(tmp_path.iterdir())
