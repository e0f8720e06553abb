"""The intrinsics table: cameras.csv / cameras.npy of bare pinhole intrinsics, read into arrays."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camcal
from camcal import CamcalError, formats
from camcal.formats import intrinsics_table

FIXTURES = Path(__file__).parent / "fixtures"
HEADER = "fx,fy,cx,cy,width,height"


def values(K):
    return tuple((type(getattr(K, f)), getattr(K, f)) for f in ("fx", "fy", "cx", "cy", "width", "height", "skew"))


def summary(camera):
    pose = None if camera.rotation is None else (camera.rotation.tolist(), camera.translation.tolist())
    bounds = camera.near, camera.far
    return values(camera.intrinsics), camera.distortion, pose, camera.name, camera.source_format, bounds


def write(tmp_path: Path, text: str, name: str = "cameras.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_csv_fixture_any_column_order_with_skew():
    batch = camcal.load_batch(FIXTURES / "intrinsics_table.csv")
    K = batch.intrinsics
    assert batch.source_format == "intrinsics_table"
    assert batch.names == ("row 0", "row 1", "row 2")
    assert K.fx.tolist() == [525.0, 1500.25, 900.0]
    assert K.fy.tolist() == [525.0, 1499.75, 905.0]
    assert K.cx.tolist() == [319.5, 959.5, 640.25]
    assert K.cy.tolist() == [239.5, 539.5, 360.75]
    assert K.width.tolist() == [640, 1920, 1280]
    assert K.height.tolist() == [480, 1080, 720]
    assert K.skew.tolist() == [0.0, 0.5, 0.0]
    assert not batch.has_poses
    assert batch.distortions == (None,)
    assert formats.detect_format(FIXTURES / "intrinsics_table.csv") == "intrinsics_table"


def test_records_are_the_batch_and_one_is_chosen_by_name():
    records = camcal.load_all(FIXTURES / "intrinsics_table.csv")
    assert [summary(c) for c in records] == [
        summary(c) for c in camcal.load_batch(FIXTURES / "intrinsics_table.csv").records()
    ]
    one = camcal.load(FIXTURES / "intrinsics_table.csv", name="row 1")
    assert values(one.intrinsics) == values(camcal.Intrinsics(1500.25, 1499.75, 959.5, 539.5, 1920, 1080, 0.5))
    assert one.rotation is None
    assert one.distortion is None


def test_the_npy_fixture_is_told_from_llff_by_its_shape():
    assert formats.detect_format(FIXTURES / "intrinsics_table.npy") == "intrinsics_table"
    assert formats.detect_format(FIXTURES / "llff_poses_bounds.npy") == "llff"
    batch = camcal.load_batch(FIXTURES / "intrinsics_table.npy")
    assert batch.intrinsics.fx.tolist() == [525.0, 1500.25]
    assert batch.intrinsics.skew.tolist() == [0.0, 0.0]
    assert [values(c.intrinsics) for c in camcal.load_all(FIXTURES / "intrinsics_table.npy")] == [
        values(camcal.Intrinsics(525.0, 525.0, 319.5, 239.5, 640, 480)),
        values(camcal.Intrinsics(1500.25, 1499.75, 959.5, 539.5, 1920, 1080)),
    ]
    llff = camcal.load_batch(FIXTURES / "llff_poses_bounds.npy")
    assert llff.source_format == "llff"
    assert llff.near is not None
    assert [summary(c) for c in llff] == [summary(c) for c in camcal.load_all(FIXTURES / "llff_poses_bounds.npy")]


def test_header_spellings_line_endings_and_blank_lines(tmp_path):
    text = ' "FX" , Fy,cx ,cy,WIDTH,height\r\n\r\n500, 500 ,319.5,239.5,640,480\r\n\r\n+1e3,1000.,.5,-2.5,64,48\r\n\n'
    batch = camcal.load_batch(write(tmp_path, text))
    assert batch.intrinsics.fx.tolist() == [500.0, 1000.0]
    assert batch.intrinsics.cx.tolist() == [319.5, 0.5]
    assert batch.intrinsics.cy.tolist() == [239.5, -2.5]  # a principal point outside the image (a crop) is legal
    assert batch.names == ("row 0", "row 1")


def test_a_table_under_another_name_is_detected_by_its_exact_header(tmp_path):
    path = write(tmp_path, f"{HEADER},skew\n500,500,319.5,239.5,640,480,0\n", "intrinsics")
    assert formats.detect_format(path) == "intrinsics_table"
    named = write(tmp_path, path.read_text(), "table.txt")  # .txt is COLMAP's, KITTI's, ...: forced
    assert formats.load(named, "intrinsics_table").name == "row 0"
    assert camcal.load_batch(named, "intrinsics_table").names == ("row 0",)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("fx,fy,cx,cy,width\n1,1,1,1,1\n", "line 1 (the header): missing column height"),
        ("fx,fy,cx,width\n1,1,1,1\n", "missing columns cy, height"),
        (f"{HEADER},fz\n1,1,1,1,1,1,1\n", "unknown column 'fz'"),
        (f"{HEADER},fx\n1,1,1,1,1,1,1\n", "column 'fx' appears twice (columns 1 and 7)"),
        (f",{HEADER}\n0,1,1,1,1,1,1\n", "column 1 has no name (an index column?"),
        ("500,500,319.5,239.5,640,480\n", "the first line must name the columns"),
        (f"{HEADER}\n", "has a header but no camera rows"),
        (f"{HEADER}\n\n  \n", "has a header but no camera rows"),
        (f"{HEADER}\n500,500,319.5,239.5,640,480\n500,abc,1,1,640,480\n", "line 3 (row 1), column fy"),
        (f"{HEADER}\n500,500,319.5,239.5,640\n", "line 2 (row 0): expected 6 comma-separated values"),
        (f"{HEADER}\n500,500,319.5,239.5,640,480,1\n", "expected 6 comma-separated values"),
        (f"{HEADER}\n\n500,nan,1,1,640,480\n", "line 3 (row 0), column fy"),
        (f"{HEADER}\n500,500,inf,1,640,480\n", "column cx"),
        (f"{HEADER}\n500,500,1e999,1,640,480\n", "line 2 (row 0), column cx: must be a finite number; got inf"),
        (f"{HEADER}\n500,500,1,1,640,480\n500,-1,1,1,640,480\n", "line 3 (row 1), column fy: must be positive"),
        (f"{HEADER}\n0,500,1,1,640,480\n", "column fx: must be positive; got 0.0"),
        (f"{HEADER}\n500,500,1,1,640.5,480\n", "column width: must be a positive whole number of pixels"),
        (f"{HEADER}\n500,500,1,1,640,0\n", "column height: must be a positive whole number of pixels"),
        (f"{HEADER}\n500,500,1,1,640,1e12\n", "column height: must be a positive whole number of pixels"),
        (f"{HEADER}\n500,500,1,1,640,4٥0\n", "line 2 (row 0), column height"),
        (f"{HEADER}\n500,500,1,1,640,1_000\n", "column height"),
        (f"{HEADER}\n500,500,1,1,0x10,480\n", "column width"),
        (f"{HEADER}\n500,500,,1,640,480\n", "column cx"),
        (f'{HEADER}\n500,500,"1",1,640,480\n', "column cx"),
    ],
)
def test_a_bad_table_names_the_line_row_and_column(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(CamcalError, match=None) as error:
        camcal.load_batch(path)
    assert message in str(error.value)
    assert str(error.value).startswith(str(path))
    with pytest.raises(CamcalError) as again:  # the records view refuses it with the same words
        camcal.load_all(path)
    assert str(again.value) == str(error.value)


def npy(tmp_path: Path, array: np.ndarray, name: str = "cameras.npy") -> Path:
    path = tmp_path / name
    np.save(path, array)
    return path


def test_npy_tables_of_six_and_seven_columns_float32_included(tmp_path):
    six = np.array([[500.0, 510.0, 319.5, 239.5, 640, 480]])
    seven = np.array([[500.0, 510.0, 319.5, 239.5, 640, 480, -1.25]], dtype=np.float32)
    assert camcal.load_batch(npy(tmp_path, six)).intrinsics.fy.tolist() == [510.0]
    K = camcal.load_batch(npy(tmp_path, seven, "seven.npy")).intrinsics
    assert K.skew.tolist() == [-1.25]
    assert K.width.tolist() == [640]


@pytest.mark.parametrize(
    ("array", "message"),
    [
        (np.ones((2, 6), dtype=np.int64), "expected a float array of intrinsics, got dtype int64"),
        (np.ones((2, 7), dtype=np.complex128), "got dtype complex128"),
        (np.zeros((0, 6)), "expected an N x 6 or N x 7 array"),
        (np.array([[500.0, 500, 1, 1, 640, 480], [500, 500, 1, 1, 640, -480]]), "row 1, column height"),
        (np.array([[500.0, np.nan, 1, 1, 640, 480]]), "row 0, column fy: must be a finite number; got nan"),
        (np.ones((2, 5)), "expected an N x 17 array"),  # neither table nor LLFF: the LLFF reader says both shapes
        (np.ones((2, 3, 6)), "a .npy intrinsics table is N x 6 or N x 7"),
    ],
)
def test_a_bad_npy_table_is_refused_by_shape_dtype_or_value(tmp_path, array, message):
    path = npy(tmp_path, array)
    with pytest.raises(CamcalError) as error:
        camcal.load_batch(path)
    assert message in str(error.value)
    with pytest.raises(CamcalError):
        camcal.load_all(path)


def test_forcing_the_format_on_other_files_is_a_clear_error(tmp_path):
    for fixture in ("ost.yaml", "llff_poses_bounds.npy", "nerfstudio_transforms.json"):
        with pytest.raises(CamcalError, match=fixture):
            camcal.load_all(FIXTURES / fixture, "intrinsics_table")
        with pytest.raises(CamcalError, match=fixture):
            camcal.load_batch(FIXTURES / fixture, "intrinsics_table")
    with pytest.raises(CamcalError, match="N x 17"):
        camcal.load_all(FIXTURES / "intrinsics_table.npy", "llff")
    binary = tmp_path / "cameras.csv"
    binary.write_bytes(b"fx,fy\xff\n")
    with pytest.raises(CamcalError, match="not UTF-8"):
        camcal.load_batch(binary)


def test_the_format_is_read_only():
    assert "intrinsics_table" in formats.FORMATS
    assert "intrinsics_table" not in formats.WRITABLE_FORMATS


finite = st.floats(-1e7, 1e7, allow_nan=False, allow_infinity=False)
positive = st.floats(1e-6, 1e7, allow_nan=False, allow_infinity=False)
size = st.integers(1, 2**31 - 1)
row = st.tuples(positive, positive, finite, finite, size, size, finite)


@settings(max_examples=60, deadline=None)
@given(rows=st.lists(row, min_size=1, max_size=40), order=st.permutations(list(range(7))), skew=st.booleans())
def test_any_table_reads_back_exactly_as_written(tmp_path_factory, rows, order, skew):
    """For every table of valid cameras written with repr (shortest round-trip digits), in any
    column order, the batch holds exactly those values, row by row."""
    names = [*intrinsics_table.COLUMNS, "skew"]
    columns = [i for i in order if skew or i != 6]
    text = ",".join(names[i] for i in columns) + "\n"
    text += "".join(",".join(repr(r[i]) for i in columns) + "\n" for r in rows)
    folder = tmp_path_factory.mktemp("table")
    K = camcal.load_batch(write(folder, text)).intrinsics
    for i, name in enumerate(names):
        expected = [r[i] if skew or name != "skew" else 0.0 for r in rows]
        assert np.asarray(getattr(K, name)).tolist() == expected, name
    array = np.array([r[:7] if skew else r[:6] for r in rows], dtype=np.float64)
    K2 = camcal.load_batch(npy(folder, array)).intrinsics
    for i, name in enumerate(names):
        assert np.asarray(getattr(K2, name)).tolist() == [r[i] if skew or name != "skew" else 0.0 for r in rows]
    record = camcal.load(write(folder, text), name=f"row {len(rows) - 1}")
    assert math.isclose(record.intrinsics.fx, rows[-1][0], rel_tol=0)
