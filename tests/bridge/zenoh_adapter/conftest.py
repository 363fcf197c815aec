"""Fixtures of the adapter's process tests: the small map written as a file."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.bridge.zenoh_adapter.harness import SMALL_MAP


@pytest.fixture
def world(tmp_path: Path) -> tuple[Path, Path]:
    """A temporary folder and the small map in it."""
    path = tmp_path / "swap.map"
    path.write_text(SMALL_MAP)
    return tmp_path, path
