"""Lazy public names for a package (PEP 562): the loader of ``camcal`` and ``camcal.formats``.

A package lists its API once, in a literal ``__all__``, and each name's module once, in
``from .module import names`` lines under ``if TYPE_CHECKING:`` (which linters and type
checkers read). At run time those imports are not executed: the package's ``__getattr__``
imports a module on the first use of one of its names and keeps the name in the package, so
importing the package costs almost nothing. The name → module table is read from the
package's own source, once.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["lazy_names", "lazy_package", "locations_in", "read_locations"]

_IMPORT = re.compile(r"from \.([\w.]+) import (?:\(([^)]*)\)|([^(\n]*)$)", flags=re.MULTILINE)


def read_locations(source: str) -> dict[str, str]:
    """name -> module (relative to the package), from the ``from .module import names`` lines
    (one line, or names in parentheses over several) of the first ``if TYPE_CHECKING:`` block
    of ``source``.

    >>> read_locations("if TYPE_CHECKING:\\n    from .a import (\\n        x,\\n        y,\\n    )\\n"
    ...                "    from .b.c import z\\n\\nrest = 1\\n")
    {'x': 'a', 'y': 'a', 'z': 'b.c'}
    """
    block = source.split("if TYPE_CHECKING:\n", 1)[1].split("\n\n", 1)[0]
    return {
        name.strip(): module
        for module, wrapped, line in _IMPORT.findall(block)
        for name in (wrapped or line).split(",")
        if name.strip()
    }


def locations_in(file: str) -> dict[str, str]:
    """:func:`read_locations` of the source file ``file`` (a package's ``__file__``)."""
    with open(file, encoding="utf-8") as handle:
        return read_locations(handle.read())


def lazy_names(
    package: str, locations: dict[str, str], namespace: dict[str, Any], public: Sequence[str]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` (its ``__name__``, :func:`locations_in` its
    ``__file__``, its ``globals()`` and ``__all__``): ``__getattr__(name)`` imports the module
    that defines ``name``, stores the value in ``namespace`` (later look-ups are plain
    attribute reads) and returns it; an unknown name raises ``AttributeError``. Every name of
    ``public`` must have a module (checked here, once, so a name added to ``__all__`` alone
    fails on import rather than on first use)."""
    missing = sorted(set(public) - set(locations))
    if missing:
        raise ImportError(f"{package}: names in __all__ without a TYPE_CHECKING import: {', '.join(missing)}")

    def __getattr__(name: str) -> object:
        module = locations.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{module}", package), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(public))

    return __getattr__, __dir__


def lazy_package(
    package: str, file: str, namespace: dict[str, Any], public: Sequence[str]
) -> tuple[dict[str, str], Callable[[str], object], Callable[[], list[str]]]:
    """``(locations, __getattr__, __dir__)`` of a package from its ``__name__``, ``__file__``,
    ``globals()`` and ``__all__``: :func:`locations_in` the file, then :func:`lazy_names`.
    The one line a package's ``__init__`` ends with::

        _LOCATIONS, __getattr__, __dir__ = _lazy.lazy_package(__name__, __file__, globals(), __all__)
    """
    locations = locations_in(file)
    return (locations, *lazy_names(package, locations, namespace, public))
