"""Fixtures of the executor's tests."""

from __future__ import annotations

import importlib
import shutil
import sysconfig
from pathlib import Path
from types import ModuleType

import pytest


def can_build_extensions() -> bool:
    """Whether this Python could have built the optional C extension at install: a C
    compiler and the Python headers are here."""
    compiler = (sysconfig.get_config_var("CC") or "cc").split()[0]
    headers = Path(sysconfig.get_paths()["include"]) / "Python.h"
    return shutil.which(compiler) is not None and headers.exists()


@pytest.fixture(scope="session")
def compiled() -> ModuleType:
    """The compiled searches (executor/search/c/), for the tests that hold them to their
    Python versions (test_walks.py, test_paths.py; the Python tests there run without them).
    Where the extension is not built those tests are skipped only if it could not be built
    (no C compiler or no Python headers); with both at hand a missing build fails."""
    try:
        return importlib.import_module("tilebots.executor.search._searches")
    except ImportError:
        if can_build_extensions():
            pytest.fail("the compiled searches are not built here: reinstall (pip install -e .)")
        pytest.skip("no C compiler or Python headers: the compiled searches cannot be built")
