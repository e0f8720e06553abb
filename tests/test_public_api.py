"""The public API is a contract: a name that disappears from camcal, camcal.formats or
camcal.render fails this test (tests/public_api.txt is the checked-in listing; change it
deliberately), and camcal's ``__all__`` agrees with the type-checking imports that tell the
lazy loader where each name lives."""

from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path

import pytest

import camcal
import camcal.adapters
import camcal.formats
import camcal.render

LISTING = Path(__file__).with_name("public_api.txt")
MODULES = ("camcal", "camcal.formats", "camcal.render")


def listed() -> dict[str, set[str]]:
    sections: dict[str, set[str]] = {}
    current = None
    for line in LISTING.read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("["):
            current = sections.setdefault(line.strip("[]"), set())
        else:
            assert current is not None, f"{line!r} stands before any [module] header"
            current.add(line)
    return sections


def test_the_listing_covers_each_public_module():
    assert set(listed()) == set(MODULES)


@pytest.mark.parametrize("module_name", MODULES)
def test_every_listed_name_is_still_exported(module_name):
    module = importlib.import_module(module_name)
    names = listed()[module_name]
    missing = sorted(name for name in names if not hasattr(module, name))
    assert not missing, f"removed from {module_name}'s public API: {missing}"
    unlisted = sorted(set(module.__all__) - names)
    assert not unlisted, f"exported by {module_name} but not in tests/public_api.txt: {unlisted}"
    assert len(module.__all__) == len(set(module.__all__)), f"{module_name}.__all__ lists a name twice"


def type_checking_imports() -> dict[str, str]:
    """name -> module of the ``if TYPE_CHECKING:`` imports of camcal/__init__.py, read by ast."""
    tree = ast.parse(Path(camcal.__file__).read_text(encoding="utf-8"))
    block = next(node for node in tree.body if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING")
    return {alias.name: node.module for node in block.body if isinstance(node, ast.ImportFrom)
            for alias in node.names}


def test_all_is_a_literal_that_agrees_with_the_type_checking_imports():
    tree = ast.parse(Path(camcal.__file__).read_text(encoding="utf-8"))
    literal = next(node.value for node in tree.body if isinstance(node, ast.Assign)
                   and [ast.unparse(t) for t in node.targets] == ["__all__"])
    assert isinstance(literal, ast.List) and all(isinstance(e, ast.Constant) for e in literal.elts)
    imports = type_checking_imports()
    assert sorted(camcal.__all__) == sorted(imports)
    assert camcal._LOCATIONS == imports  # the lazy loader reads the same lines


@pytest.mark.parametrize("name", sorted(camcal.__all__))
def test_each_name_loads_from_the_module_the_imports_name(name):
    module = importlib.import_module(f"camcal.{type_checking_imports()[name]}")
    assert getattr(camcal, name) is getattr(module, name)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="has no attribute 'flatten'"):
        camcal.flatten  # noqa: B018  (the old name of flatten_matrix)


def test_every_public_function_has_a_docstring_with_an_example_and_types():
    for name in camcal.__all__:
        obj = getattr(camcal, name)
        if inspect.isfunction(obj):
            assert obj.__doc__ and ">>>" in obj.__doc__, f"{name} lacks a doctest example"
            hints = inspect.get_annotations(obj)
            assert "return" in hints, f"{name} lacks a return annotation"


CONVENTION_SWITCHES = {"pixel_convention", "api", "layout", "depth_range", "convention", "source", "target"}
# the convention is the function's subject, not a switch: clip_space("vulkan"),
# pixel_centre_offset("corner"), backends_for(clip_space), ClipSpace's and RendererCheck's
# own fields; warn_distortion_ignored's target is what the lens is lost in, not a convention
SUBJECT = {"ClipSpace", "clip_space", "pixel_centre_offset", "backends_for", "RendererCheck", "warn_distortion_ignored"}


@pytest.mark.parametrize("module", [camcal, camcal.render, camcal.formats, camcal.adapters], ids=lambda m: m.__name__)
def test_convention_switches_are_keyword_only(module):
    for name in sorted(set(module.__all__) - SUBJECT):
        obj = getattr(module, name)
        functions = [obj] if inspect.isfunction(obj) else [
            member for member in vars(obj).values() if inspect.isfunction(member)
            or isinstance(member, classmethod)] if inspect.isclass(obj) else []
        for function in functions:
            function = getattr(function, "__func__", function)
            for parameter in inspect.signature(function).parameters.values():
                if parameter.name in CONVENTION_SWITCHES:
                    assert parameter.kind is inspect.Parameter.KEYWORD_ONLY, f"{name}: {parameter.name}"
