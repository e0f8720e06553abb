"""The subcommands, in the order ``camcal --help`` lists them; each module has
``register(subparsers)`` and ``run(args) -> int``."""

from __future__ import annotations

from types import ModuleType

from . import convert_cmd, depth_cmd, from_camera_matrix_cmd, from_gl_cmd, info_cmd, to_gl_cmd, verify_cmd


def modules() -> list[ModuleType]:
    """The subcommand modules."""
    return [to_gl_cmd, from_gl_cmd, from_camera_matrix_cmd, depth_cmd, verify_cmd, convert_cmd, info_cmd]
