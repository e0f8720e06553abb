"""Error lines in the command line's own terms: library parameters become flags, unknown
options get the closest known one, long values are cut to an excerpt.

A :class:`camcal.CamcalError` carries ``problem`` (what is wrong) and, optionally,
``remedy = (parameter, what)``: the library argument that fixes it and what to pass. The
command line prints ``problem; pass FLAG WHAT`` with the flag of :data:`REMEDY_FLAGS` (per
command where commands differ), e.g. ``image_size`` → ``--image-size WIDTH HEIGHT``.
"""

from __future__ import annotations

import argparse
import difflib
import re
from collections.abc import Sequence

from camcal.errors import CamcalError

MAX_LINE = 600
"""The longest error line printed; longer ones keep their start and end around an ellipsis."""

MAX_TOKEN = 240
"""A single word (a quoted value) longer than this is shown as an excerpt with its length."""

REMEDY_FLAGS: dict[str, tuple[str, str | None]] = {
    # library parameter: (flag, what to pass in command-line syntax; None keeps the library's)
    "image_size": ("--image-size", "WIDTH HEIGHT"),
    "format": ("--format-in", None),
    "name": ("--name", None),
    "near": ("--near", None),
    "far": ("--far", None),
    "pixel_convention": ("--pixel-convention", None),
    "api": ("--api", None),
    "depth_range": ("--depth-range", None),
    "reversed_z": ("--reversed-z", ""),
    "ndc_y": ("--ndc-y", None),
    "handedness": ("--handedness", None),
    "width": ("--width", None),
    "height": ("--height", None),
    "layout": ("--layout", None),
    "depth_format": ("--depth-format", None),
}
"""Library parameter → command-line flag, for every command unless :data:`COMMAND_FLAGS` says otherwise."""

COMMAND_FLAGS: dict[str, dict[str, tuple[str, str | None]]] = {
    # from-gl takes the image size as two flags
    "from-gl": {"image_size": ("--width/--height", "WIDTH, HEIGHT")},
    "from-camera-matrix": {"image_size": ("--width/--height", "WIDTH, HEIGHT")},
    # to-gl --format is the output format; the input file's format is --format-in
    "to-gl": {"format": ("--format-in", None)},
}
"""Per-command exceptions to :data:`REMEDY_FLAGS`."""


def remedy_flag(parameter: str, command: str | None) -> tuple[str, str | None] | None:
    """The ``(flag, what)`` that ``command`` offers for library ``parameter``, if any."""
    return COMMAND_FLAGS.get(command or "", {}).get(parameter) or REMEDY_FLAGS.get(parameter)


_SUBJECT = re.compile(r"([a-z][a-z_]*) must ")


def _flag_subject(problem: str, parser: argparse.ArgumentParser | None, command: str | None = None) -> str:
    """``"near must …"`` → ``"--near must …"`` when ``parser`` takes that value as a flag
    (:data:`COMMAND_FLAGS` first: in to-gl, the library's ``format`` is ``--format-in``)."""
    match = _SUBJECT.match(problem)
    if parser is None or match is None:
        return problem
    dest = match.group(1)
    special = COMMAND_FLAGS.get(command or "", {}).get(dest)
    if special is not None:
        flag = special[0]
    elif any(action.dest == dest and action.option_strings for action in parser._actions):
        flag = flag_of(parser, dest)
    else:
        return problem
    rest = problem[len(dest) :].replace(f"got {dest} =", f"got {flag} =").replace(f"got {dest}[", f"got {flag}[")
    return flag + rest


def render(error: CamcalError, command: str | None, parser: argparse.ArgumentParser | None = None) -> str:
    """One bounded line for ``error``: its subject and remedy in the flag terms of ``command``
    (whose ``parser``, when given, tells which library names are its flags)."""
    remedy = getattr(error, "remedy", None)
    text = _flag_subject(str(error), parser, command)
    if remedy is not None:
        parameter, what = remedy
        found = remedy_flag(parameter, command)
        if found is not None:
            flag, cli_what = found
            shown = what if cli_what is None else cli_what
            text = f"{_flag_subject(error.problem, parser, command)}; pass {flag}{' ' + shown if shown else ''}"
    return one_line(text)


def _excerpt(word: str) -> str:
    if len(word) <= MAX_TOKEN:
        return word
    return f"{word[:60]}…{word[-20:]} ({len(word)} characters)"


def one_line(message: str) -> str:
    """``message`` on one line, each over-long word cut to an excerpt, at most :data:`MAX_LINE` long."""
    text = " ".join(_excerpt(word) for word in message.split())
    if len(text) > MAX_LINE:
        text = f"{text[: MAX_LINE - 120]} … {text[-100:]}"
    return text


def option_strings(parser: argparse.ArgumentParser) -> list[str]:
    """Every option string (``--fx``, ``-o``, …) that ``parser`` accepts."""
    return [s for action in parser._actions for s in action.option_strings]


def check_options(parser: argparse.ArgumentParser, argv: Sequence[str]) -> None:
    """Refuse an unknown ``--option`` in ``argv`` before argparse does, suggesting the closest
    known one (``--aip`` → ``--api``); argparse's own abbreviations stay valid."""
    known = option_strings(parser)
    for token in argv:
        if token == "--":
            return
        if not token.startswith("--") or len(token) < 3:
            continue
        option = token.split("=", 1)[0]
        if option in known or any(k.startswith(option) for k in known if k.startswith("--")):
            continue
        close = difflib.get_close_matches(option, known, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]}?)" if close else ""
        prefix = parser.prog.removeprefix("camcal").strip()
        raise CamcalError(f"{prefix + ': ' if prefix else ''}unrecognized option {option}{hint}")


def subparser(parser: argparse.ArgumentParser, command: str | None) -> argparse.ArgumentParser:
    """The parser of subcommand ``command`` (``parser`` itself when there is none)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            return action.choices[command]
    return parser


def flag_of(parser: argparse.ArgumentParser, dest: str) -> str:
    """The long option that stores into ``dest`` (``--R`` for ``rotation``), else ``--dest``."""
    for action in parser._actions:
        if action.dest == dest and action.option_strings:
            return max(action.option_strings, key=len)
    return "--" + dest.replace("_", "-")
