"""The fixtures of the adapter's tests: a folder with the small map."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.bridge.zenoh_adapter.harness import SMALL_MAP


@pytest.fixture
def world(tmp_path: Path):
    path = tmp_path / "swap.map"
    path.write_text(SMALL_MAP)
    return tmp_path, path
