"""The ``camcal`` command: parse, call the library, format. ``main(argv) -> int``.

Exit status: 0 success, 1 a verification that failed, 2 invalid input (one line
``camcal: error: ...`` on stderr, nothing on stdout). Library errors are printed in the
command's own terms (cli/messages.py); numpy's floating-point warnings never reach stderr
(every printed number is checked to be finite instead, cli/output.py); other warnings become
one ``camcal: warning: …`` line each.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings
from collections.abc import Sequence

from camcal.errors import CamcalError

from . import commands, messages

# numpy and cli.output load once a command runs: `camcal --help` and usage errors need neither

CONVENTIONS = (
    "Pixels: OpenCV convention by default ((0, 0) is the centre of the top-left pixel; "
    "--pixel-convention corner for COLMAP/NeRF/pyrender). Matrices: clip = M · [x, y, z, 1] in "
    "the API's eye space (OpenGL: x right, y up, looking down -z), printed row-major."
)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors become :class:`CamcalError` (one stderr line)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        command = self.prog.removeprefix("camcal").strip()
        raise CamcalError(f"{command}: {message}" if command else message)


def build_parser(argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The ``camcal`` parser, with the subcommand of ``argv`` registered in full (the others by
    their help line only: ``camcal --help`` imports no subcommand module)."""
    parser = _Parser(
        prog="camcal",
        description="Camera calibration ⇄ render projection matrices (OpenGL, Vulkan, Direct3D, Metal, WebGPU). "
        + CONVENTIONS,
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    subparsers.required = True
    commands.register(subparsers, argv)
    return parser


def _command(argv: Sequence[str]) -> str | None:
    chosen = next((a for a in argv if not a.startswith("-")), None)
    return chosen if chosen in commands.COMMANDS else None


EXTREME_DECADES = 30
"""A flag value beyond 1e±30 is named as the likely cause of a result that overflows."""


def _extreme_inputs(parser: argparse.ArgumentParser, args: argparse.Namespace) -> str:
    """The given numeric flag farthest from 1 in magnitude when it is extreme (the likely
    cause of an overflow), else the camera of ``--input`` when there is one."""
    found: list[tuple[float, str]] = []
    for dest, value in vars(args).items():
        values = value if isinstance(value, list) else [value]
        for v in values:
            if isinstance(v, float) and math.isfinite(v) and v != 0 and abs(math.log10(abs(v))) >= EXTREME_DECADES:
                found.append((abs(math.log10(abs(v))), f"{messages.flag_of(parser, dest)} {v!r}"))
    found.sort(reverse=True)
    if found:
        return found[0][1]
    source = getattr(args, "input", None)
    return f"the camera of --input {source}" if isinstance(source, str) else ""


def _run(argv: list[str], command: str | None, parsers: list[argparse.ArgumentParser]) -> int:
    parser = build_parser(argv)
    parsers.append(messages.subparser(parser, command))
    messages.check_options(parsers[0], argv[1:] if command else argv)
    args = parser.parse_args(argv)
    import numpy as np

    from . import output

    try:
        with np.errstate(all="ignore"):
            return int(args.run(args))
    except output.NonFiniteResult as error:
        culprit = _extreme_inputs(messages.subparser(parser, command), args)
        hint = f" (check {culprit})" if culprit else ""
        raise CamcalError(f"{error}{hint}") from None


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``camcal`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    command = _command(argv)
    caught: list[warnings.WarningMessage] = []
    parsers: list[argparse.ArgumentParser] = []  # the command's parser, once built
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            status = _run(argv, command, parsers)
        _print_warnings(caught)
        return status
    except CamcalError as error:
        print(f"camcal: error: {messages.render(error, command, parsers[0] if parsers else None)}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as error:
        hint = _EXTRAS.get((error.name or "").split(".")[0], f"pip install {error.name}")
        print(
            f"camcal: error: this needs the Python package {error.name!r}, which is not installed: {hint}",
            file=sys.stderr,
        )
        return 2
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print("camcal: error: interrupted", file=sys.stderr)
        return 130
    except OSError as error:  # the file system's answer about a named file: the user's to fix
        if error.filename is None:
            return _internal(error)
        print(f"camcal: error: {messages.one_line(f'{error.filename}: {error.strerror or error}')}", file=sys.stderr)
        return 2
    except (ArithmeticError, ValueError, TypeError, IndexError, KeyError) as error:
        return _internal(error)


def _internal(error: Exception) -> int:
    """One line for an error camcal did not foresee (a bug): its type and message."""
    if os.environ.get("CAMCAL_DEBUG"):
        raise error
    print(
        f"camcal: error: internal error, please report it (CAMCAL_DEBUG=1 shows the traceback): "
        f"{messages.one_line(f'{type(error).__name__}: {error}')}",
        file=sys.stderr,
    )
    return 2


_DROPPED_WARNINGS = (RuntimeWarning, DeprecationWarning, PendingDeprecationWarning, ResourceWarning)
"""Warnings for developers, not for the user of a command (numbers are checked instead)."""


def _print_warnings(caught: list[warnings.WarningMessage]) -> None:
    """Each distinct warning meant for the user as one ``camcal: warning:`` line (numpy's
    RuntimeWarnings are dropped: the printed numbers are checked instead)."""
    if not caught:
        return
    from . import output

    seen = set()
    for warning in caught:
        if issubclass(warning.category, _DROPPED_WARNINGS):
            continue
        text = messages.one_line(str(warning.message))
        if text not in seen:
            seen.add(text)
            output.warn(text)


_EXTRAS = {
    "torch": "pip install 'camcal[torch]'",
    "kornia": "pip install 'camcal[torch]'",
    "moderngl": "pip install 'camcal[render]'",
    "wgpu": "pip install 'camcal[render]'",
    "vulkan": "pip install 'camcal[render]'",
    "matplotlib": "pip install 'camcal[render]'",
}


def entry_point() -> None:
    """Console-script entry: ``sys.exit(main())``."""
    sys.exit(main())
