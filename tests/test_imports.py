"""`import camcal` and the CLI's common paths load numpy only: torch, kornia and cv2 load
lazily, when a function that needs them runs; camcal.formats loads each format's module on
first use (camcal/_lazy.py), so a conversion does not import every file format."""

from __future__ import annotations

import ast
import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

import camcal.formats

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "kornia", "cv2", "moderngl", "wgpu", "matplotlib", "yaml")


def loaded_after(code: str, roots: tuple[str, ...] = HEAVY) -> set[str]:
    """The modules under ``roots`` that ``code``, run in a fresh interpreter, has imported."""
    probe = f"{code}\nimport sys\nprint(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in {roots!r})))"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT,
                            env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    return set(result.stdout.split())


def test_import_camcal_loads_no_heavy_module():
    assert loaded_after("import camcal") == set()


CONVERSION = (
    "import camcal\n"
    "K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)\n"
    "P = camcal.projection_from_intrinsics(K, 0.1, 10.0)\n"
    "camcal.intrinsics_from_projection(P, 640, 480)\n"
    "import contextlib, io\n"
    "from cli.main import main\n"
    "with contextlib.redirect_stdout(io.StringIO()): main(['to-gl', '--fx', '500', '--fy', '500', '--cx', '319.5', "
    "'--cy', '239.5', '--width', '640', '--height', '480', '--near', '0.1', '--far', '10', '--json'])\n"
)


def test_conversion_and_cli_common_paths_load_no_heavy_module():
    assert loaded_after(CONVERSION) == set()


def test_to_gl_json_loads_only_camcals_own_json_format():
    formats = {m for m in loaded_after(CONVERSION, ("camcal",)) if m.startswith("camcal.formats")}
    assert formats == {"camcal.formats", "camcal.formats._io", "camcal.formats._record", "camcal.formats.camcal_json"}


def test_import_camcal_formats_loads_no_format_module():
    assert loaded_after("import camcal.formats", ("camcal",)) == {"camcal", "camcal._lazy", "camcal.formats"}


def test_a_formats_name_loads_its_module_on_first_use():
    loaded = loaded_after("import camcal.formats\ncamcal.formats.CameraBatch", ("camcal",))
    assert "camcal.formats._batch" in loaded
    assert "camcal.formats._api" not in loaded
    assert "camcal.formats.colmap" not in loaded


def type_checking_imports(path: str) -> dict[str, str]:
    """name -> module of the ``if TYPE_CHECKING:`` imports of a package's __init__, read by ast."""
    tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    block = next(node for node in tree.body if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING")
    return {alias.name: str(node.module) for node in block.body if isinstance(node, ast.ImportFrom)
            for alias in node.names}


def test_formats_all_agrees_with_its_type_checking_imports():
    imports = type_checking_imports(str(camcal.formats.__file__))
    assert sorted(camcal.formats.__all__) == sorted(imports)
    assert imports == camcal.formats._LOCATIONS  # the lazy loader reads the same lines
    assert set(dir(camcal.formats)) >= set(camcal.formats.__all__)


@pytest.mark.parametrize("name", sorted(camcal.formats.__all__))
def test_each_formats_name_is_the_one_its_module_defines(name: str) -> None:
    module = importlib.import_module(f"camcal.formats.{camcal.formats._LOCATIONS[name]}")
    assert getattr(camcal.formats, name) is getattr(module, name)


def test_an_unknown_formats_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match=r"module 'camcal\.formats' has no attribute 'lod'"):
        camcal.formats.lod  # noqa: B018


def test_verification_loads_cv2_when_it_runs():
    assert "cv2" in loaded_after(
        "import camcal\ncamcal.verify(camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.1, 10.0)"
    )
