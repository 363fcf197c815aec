"""The loader of the planner's compiled searches: the optional C extension
``tilebots.planner._geodesic`` built from c/ at install (geodesic distances among points, whole
geodesic rows, tile walks of a move). workspace.py and configuration.py take their searches
from it where it is built and current, and keep their Python versions as the reference and
fallback."""

from __future__ import annotations

import importlib
from types import ModuleType

SEARCHES = ("among", "rows", "tile_levels")
"""What the compiled module holds."""


def compiled_geodesic() -> ModuleType | None:
    """The compiled searches, where they are built and current (a build older than these
    sources may lack some: then the Python versions serve; ``pip install -e .`` rebuilds)."""
    try:
        module = importlib.import_module("tilebots.planner._geodesic")
    except ImportError:
        return None
    if all(callable(getattr(module, name, None)) for name in SEARCHES):
        return module
    return None
