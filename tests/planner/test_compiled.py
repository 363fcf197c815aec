"""The planner's compiled searches (planner/c/geodesic.c) against their Python versions: the
geodesic distances among points, whole geodesic rows, and the tile walks of a move."""

from __future__ import annotations

import importlib
import random
from types import ModuleType

import numpy as np
import pytest
from scipy.sparse.csgraph import shortest_path
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.planner import configuration, workspace
from tilebots.planner.configuration import Configuration, move_distances, tile_distance
from tilebots.planner.problem import Problem
from tilebots.planner.workspace import UNREACHABLE, Workspace

from tests.executor.conftest import can_build_extensions


@pytest.fixture(scope="module")
def compiled() -> ModuleType:
    """Skipped only where the extension could not have been built (no C compiler or Python
    headers); with both at hand a missing build fails."""
    try:
        return importlib.import_module("tilebots.planner._geodesic")
    except ImportError:
        if can_build_extensions():
            pytest.fail("the planner's compiled searches are not built: pip install -e .")
        pytest.skip("no C compiler or Python headers: the compiled searches cannot be built")


def random_workspace(seed: int, height: int, width: int, density: float) -> Workspace:
    rng = np.random.default_rng(seed)
    blocked = rng.random((height, width)) < density
    return Workspace(
        height, width, {(int(r), int(c)) for r, c in zip(*np.nonzero(blocked), strict=True)}
    )


@pytest.mark.parametrize("seed", range(6))
def test_compiled_distances_among_points_equal_the_bit_parallel_bfs(compiled, seed):
    # Obstacle cells among the points, walls that split the free space: unreachable pairs.
    ws = random_workspace(seed, 7 + seed * 9, 60 - seed * 7, 0.1 + 0.08 * seed)
    rng = random.Random(seed)
    points = tuple(sorted(rng.sample(range(ws.size), min(ws.size, 150))))
    expected = ws.geodesic_among_by_bits(points, words=1)
    out = np.empty((len(points), len(points)), dtype=np.int32)
    compiled.among(ws.free_bytes, ws.height, ws.width, np.array(points, dtype=np.int64), out)
    assert np.array_equal(out, expected)
    assert (out == UNREACHABLE).any() == (expected == UNREACHABLE).any()


@pytest.mark.parametrize("seed", range(4))
def test_compiled_rows_equal_scipys_shortest_paths(compiled, seed):
    ws = random_workspace(seed, 31, 29 + seed, 0.3)
    sources = [0, ws.size - 1, *random.Random(seed).sample(range(ws.size), 20)]
    out = np.empty((len(sources), ws.size), dtype=np.int32)
    compiled.rows(ws.free_bytes, ws.height, ws.width, np.array(sources, dtype=np.int64), out)
    found = shortest_path(ws._graph, unweighted=True, directed=False, indices=sources)
    expected = np.where(np.isfinite(found), found, UNREACHABLE).astype(np.int32)
    assert np.array_equal(out, expected)


@pytest.mark.parametrize("seed", range(8))
def test_compiled_tile_walks_equal_the_big_int_bfs(compiled, seed, monkeypatch):
    tile_map = generate(GeneratorSettings(60, 55, 120 + 20 * seed, 0.15), seed)
    problem = Problem.from_map(tile_map)
    ws = problem.workspace
    assert ws.size >= configuration.LARGE_WORKSPACE
    rng = random.Random(seed)
    structures = [problem.start, problem.goal, Configuration(ws, problem.start.bits | 1)]
    asked = []
    for structure in structures:
        cells = structure.cells
        for _ in range(60):
            # Robots and dropoffs anywhere (tiles, free cells, obstacles), pickups on tiles.
            robot = rng.choice([None, rng.choice(cells), rng.randrange(ws.size)])
            asked.append((structure.bits, robot, rng.choice(cells), rng.randrange(ws.size)))
    found = [move_distances(ws, bits, r, p, d) for bits, r, p, d in asked]
    walks = [tile_distance(ws, bits, p, d) for bits, _, p, d in asked]
    monkeypatch.setattr(configuration, "COMPILED", None)
    assert found == [move_distances(ws, bits, r, p, d) for bits, r, p, d in asked]
    assert walks == [tile_distance(ws, bits, p, d) for bits, _, p, d in asked]
    assert any(d_p > 0 for d_p, _ in found) and any(d_d < 0 for _, d_d in found)


def test_the_planner_uses_the_compiled_searches_where_built(compiled):
    assert workspace.COMPILED is compiled and configuration.COMPILED is compiled


def test_compiled_searches_refuse_cells_outside_the_grid(compiled):
    ws = random_workspace(0, 3, 3, 0.0)
    out = np.empty((1, 1), dtype=np.int32)
    with pytest.raises(ValueError, match="outside the grid"):
        compiled.among(ws.free_bytes, 3, 3, np.array([9], dtype=np.int64), out)
    with pytest.raises(ValueError, match="outside the grid"):
        compiled.tile_levels(ws.free_bytes, 3, 3, b"\xff\x01", 0, 9, -1)
    with pytest.raises(ValueError, match="one byte per cell"):
        compiled.rows(ws.free_bytes, 3, 4, np.array([0], dtype=np.int64), out)
