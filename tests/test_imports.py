"""`import camcal` and the CLI's common paths load numpy only: torch, kornia and cv2 load
lazily, when a function that needs them runs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "kornia", "cv2", "moderngl", "wgpu", "matplotlib", "yaml")


def loaded_after(code: str) -> set[str]:
    probe = f"{code}\nimport sys\nprint(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r})))"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT,
                            env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    return set(result.stdout.split())


def test_import_camcal_loads_no_heavy_module():
    assert loaded_after("import camcal") == set()


def test_conversion_and_cli_common_paths_load_no_heavy_module():
    assert loaded_after(
        "import camcal\n"
        "K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)\n"
        "P = camcal.projection_from_intrinsics(K, 0.1, 10.0)\n"
        "camcal.intrinsics_from_projection(P, 640, 480)\n"
        "import contextlib, io\n"
        "from cli.main import main\n"
        "with contextlib.redirect_stdout(io.StringIO()): main(['to-gl', '--fx', '500', '--fy', '500', '--cx', '319.5', '--cy', '239.5', '--width', '640',"
        " '--height', '480', '--near', '0.1', '--far', '10', '--json'])\n"
    ) == set()


def test_verification_loads_cv2_when_it_runs():
    assert "cv2" in loaded_after(
        "import camcal\ncamcal.verify(camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.1, 10.0)"
    )
