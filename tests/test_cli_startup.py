"""`camcal --help` lists every subcommand without importing any subcommand module, numpy, or
any camcal module beyond the error type (so it stays faster than a conversion)."""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cli import commands
from cli.main import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", list(commands.COMMANDS))
def test_help_line_is_the_modules_own(name: str) -> None:
    subparsers = argparse.ArgumentParser().add_subparsers()
    importlib.import_module(f"cli.{commands.COMMANDS[name]}").register(subparsers)
    (action,) = subparsers._choices_actions
    assert action.help == commands.HELP[name]
    assert set(commands.HELP) == set(commands.COMMANDS)


def test_top_level_help_imports_no_subcommand_module() -> None:
    code = ("import sys\nfrom cli.main import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in sys.modules if m.startswith('cli.') and m.endswith('_cmd')))\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('camcal', 'numpy')))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=60, check=True)
    *help_lines, imported, library = done.stdout.strip().splitlines()
    assert imported == "[]"
    assert library == "['camcal', 'camcal._lazy', 'camcal.errors']"
    text = "\n".join(help_lines)
    for name, line in commands.HELP.items():
        assert name in text
        assert line.split()[0] in text


def test_unknown_command_lists_the_choices(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["to-gll"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("camcal: error: ")
    assert "to-gl" in err
    assert err.count("\n") == 1
