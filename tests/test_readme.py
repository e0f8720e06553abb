"""The README's examples are tests: its Python blocks run as doctests and each `camcal`
command of its console block runs through the real CLI with exit status 0."""

from __future__ import annotations

import doctest
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def test_python_examples_run():
    result = doctest.testfile(str(README), module_relative=False, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 5


def console_commands() -> list[str]:
    blocks = re.findall(r"```console\n(.*?)```", README.read_text(), flags=re.S)
    return [line[2:] for block in blocks for line in block.splitlines() if line.startswith("$ camcal ")]


@pytest.mark.parametrize("command", console_commands())
def test_console_examples_run(command):
    if "--renderer" in command and not os.environ.get("CI"):
        from camcal.render import available_backends

        if not available_backends():
            pytest.skip("no rasterizer here (CI installs Mesa's drivers)")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    python_cli = f"{shlex.quote(sys.executable)} -m cli"
    shell = re.sub(r"(^|\| )camcal ", lambda m: f"{m.group(1)}{python_cli} ", command)
    result = subprocess.run(shell, shell=True, capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout
    # only the distortion warning of the example calibration file may reach stderr
    assert all(line.startswith("camcal: warning: ") for line in result.stderr.splitlines()
               if "XDG_RUNTIME_DIR" not in line), result.stderr


def test_quick_start_commands_are_the_ones_ci_relies_on():
    text = README.read_text()
    assert "pip install . && camcal to-gl" in text
    assert "python -m pytest -q" in text and "python -m pytest -q" in (ROOT / ".ci" / "run").read_text()
