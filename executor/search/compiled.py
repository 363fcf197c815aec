"""The loader of the compiled searches: the optional C extension
``tilebots.executor.search._searches`` built from c/ at install, where it is built and current.
walks.py and paths.py take their searches from it and keep their Python versions as the
reference and fallback."""

from __future__ import annotations

import importlib
from types import ModuleType

SEARCHES = ("distances_to", "changed_distances", "walk", "spread", "connects", "search", "reserve")
"""What the compiled module holds: walks.py's searches and paths.py's ``search`` and
``reserve``."""


def compiled_searches() -> ModuleType | None:
    """The compiled searches, where they are built and current: a build older than these
    sources may lack some, and then the Python versions serve, as where none is built
    (reinstall, ``pip install -e .``, to rebuild)."""
    try:
        module = importlib.import_module("tilebots.executor.search._searches")
    except ImportError:
        return None
    if all(callable(getattr(module, name, None)) for name in SEARCHES):
        return module
    return None
