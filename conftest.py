"""Repository-wide pytest setup: ``python -m cli``'s module is not a doctest target."""

collect_ignore = ["cli/__main__.py"]
