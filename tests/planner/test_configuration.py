"""Connectivity and leaf detection agree with networkx on thousands of random polyominoes."""

from __future__ import annotations

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from tilebots.maps.generator import GeneratorSettings, generate, random_polyomino
from tilebots.planner import configuration as configuration_module
from tilebots.planner.configuration import (
    Configuration,
    LeafTest,
    move_distances,
    tile_distance,
    tile_distances,
)
from tilebots.planner.problem import Problem
from tilebots.planner.workspace import UNREACHABLE, Workspace


def as_graph(ws: Workspace, config: Configuration) -> nx.Graph:
    g = nx.Graph()
    g.add_nodes_from(config.cells)
    for c in config.cells:
        for nb in ws.neighbours[c]:
            if nb in config:
                g.add_edge(c, nb)
    return g


random_sets = st.builds(
    lambda seed, h, w, k, density: (seed, h, w, k, density),
    st.integers(0, 2**31),
    st.integers(1, 9),
    st.integers(1, 9),
    st.integers(1, 30),
    st.floats(0, 0.4),
)


@settings(max_examples=2500, deadline=None)
@given(random_sets)
def test_connectivity_and_leaves_match_networkx(case):
    seed, h, w, k, density = case
    rng = np.random.default_rng(seed)
    blocked = rng.random((h, w)) < density
    obstacles = {(int(r), int(c)) for r, c in zip(*np.nonzero(blocked), strict=True)}
    ws = Workspace(h, w, obstacles)
    free = [i for i in range(ws.size) if ws.free[i]]
    if not free:
        return
    if rng.random() < 0.5:
        chosen = rng.choice(free, size=min(k, len(free)), replace=False)  # often disconnected
        config = Configuration.from_cells(ws, (int(c) for c in chosen))
    else:
        cells = [ws.cell(i) for i in free]
        shape = random_polyomino(rng, cells, min(k, len(free)))
        if shape is None:
            return
        config = Configuration.from_cells(ws, map(ws.index, shape))
    g = as_graph(ws, config)
    assert config.is_connected() == nx.is_connected(g)
    if nx.is_connected(g):
        expected = set(config.cells) - set(nx.articulation_points(g))
        assert set(config.leaves()) == expected
        # One tile at a time (its ring, the empty space's labels), and the first of an order.
        alone = Configuration(ws, config.bits)
        assert {c for c in config.cells if alone.is_leaf(c)} == expected
        order = [int(c) for c in rng.permutation(config.cells)]
        first = next(c for c in order if c in expected)
        assert LeafTest(ws, config.bits).first(order) == first
        # Small structures walk over the tiles; larger ones label the empty space: the same.
        labelled = LeafTest(ws, config.bits)
        labelled.small = False
        assert {c for c in config.cells if labelled(c)} == expected
        assert labelled.first(order) == first
        walked = LeafTest(ws, config.bits)
        walked.small = True
        assert {c for c in config.cells if walked(c)} == expected
        assert walked.first(order) == first
        source = config.cells[0]
        lengths = nx.single_source_shortest_path_length(g, source)
        assert tile_distances(ws, config.bits, source) == lengths
        target = config.cells[-1]
        assert tile_distance(ws, config.bits, source, target) == lengths[target]
        # A move's two walks from one BFS: robot -> P over S, P -> D over S + {D}.
        dropoffs = config.boundary()
        if dropoffs:
            dropoff = dropoffs[int(rng.integers(len(dropoffs)))]
            g.add_edges_from((dropoff, nb) for nb in ws.neighbours[dropoff] if nb in config)
            carry = nx.shortest_path_length(g, target, dropoff)
            found = move_distances(ws, config.bits, source, target, dropoff)
            assert found == (lengths[target], carry)
            assert move_distances(ws, config.bits, None, target, dropoff) == (0, carry)


def test_boundary_and_moved():
    ws = Workspace(3, 3, {(0, 0)})
    config = Configuration.from_cells(ws, [ws.index((1, 1))])
    assert sorted(ws.cell(c) for c in config.boundary()) == [(0, 1), (1, 0), (1, 2), (2, 1)]
    moved = config.moved(ws.index((1, 1)), ws.index((2, 2)))
    assert moved.cells == (ws.index((2, 2)),)
    assert moved != config and hash(moved) == hash(Configuration.from_cells(ws, [8]))


def test_geodesic_respects_obstacles():
    # a wall with one gap: the way round is longer than the straight line
    ws = Workspace(3, 3, {(0, 1), (1, 1)})
    assert ws.distance(ws.index((0, 0)), ws.index((0, 2))) == 6
    assert ws.distance(ws.index((2, 0)), ws.index((2, 2))) == 2


def test_large_workspace_rows_match_networkx_and_the_cache_is_bounded(monkeypatch):
    import tilebots.planner.workspace as module

    monkeypatch.setattr(module, "ROW_CACHE_BYTES", 1)  # keep only the 64-row minimum
    rng = np.random.default_rng(0)
    blocked = rng.random((60, 60)) < 0.3
    obstacles = {(int(r), int(c)) for r, c in zip(*np.nonzero(blocked), strict=True)}
    ws = Workspace(60, 60, obstacles)
    assert ws.size > module.FULL_MATRIX_LIMIT
    g = nx.Graph()
    for i in range(ws.size):
        for nb in ws.neighbours[i]:
            g.add_edge(i, nb)
    free = [i for i in range(ws.size) if ws.free[i] and i in g]
    for source in free[:100]:
        row = ws.geodesic_row(source)
        lengths = nx.single_source_shortest_path_length(g, source)
        for target in free[::37]:
            expected = lengths.get(target, module.UNREACHABLE)
            assert row[target] == expected
    assert len(ws._rows) == 64


def test_geodesic_block_reads_the_distances_among_points_as_bfs_rows_give():
    # Above FULL_MATRIX_LIMIT a block comes from the last geodesic_among and BFS rows.
    rng = np.random.default_rng(3)
    blocked = rng.random((60, 60)) < 0.25
    ws = Workspace(60, 60, {(int(r), int(c)) for r, c in zip(*np.nonzero(blocked), strict=True)})
    free = [i for i in range(ws.size) if ws.free[i]]
    points = tuple(sorted(int(c) for c in rng.choice(free, 40, replace=False)))
    among = ws.geodesic_among(points)
    others = tuple(int(c) for c in rng.choice(free, 7, replace=False))
    sources = points[:25] + others[:3]
    targets = points[10:] + others[3:]
    expected = np.stack([ws.geodesic_row(s)[list(targets)] for s in sources])
    assert (ws.geodesic_block(sources, targets) == expected).all()
    assert (ws.geodesic_block(targets, sources) == expected.T).all()
    assert (among == np.stack([ws.geodesic_row(p)[list(points)] for p in points])).all()


def test_nearest_distances_and_the_closest_pair_from_one_search_match_the_block():
    # Above FULL_MATRIX_LIMIT they search from all targets at once (and walled-in cells reach
    # nothing).
    rng = np.random.default_rng(4)
    blocked = rng.random((60, 60)) < 0.3
    ws = Workspace(60, 60, {(int(r), int(c)) for r, c in zip(*np.nonzero(blocked), strict=True)})
    free = [i for i in range(ws.size) if ws.free[i]]
    for trial in range(12):
        count = 1 + trial * 3
        sources = tuple(sorted(int(c) for c in rng.choice(free, count, replace=False)))
        targets = tuple(sorted(int(c) for c in rng.choice(free, 2 + trial, replace=False)))
        if trial % 4 == 0:
            targets = tuple(sorted({*targets, sources[-1]}))  # distance 0 on the way
        block = np.stack([ws.geodesic_row(s)[list(targets)] for s in sources])
        assert (ws.nearest_distances(sources, targets) == block.min(axis=1)).all()
        i, j = divmod(int(np.argmin(block)), len(targets))  # the first minimum, row-major
        assert ws.closest_pair(sources, targets) == (sources[i], targets[j], int(block[i, j]))
    pocket = next(c for c in free if not ws.neighbours[c])  # a free cell walled in
    others = tuple(c for c in free[:4] if c != pocket)
    assert ws.nearest_distances((others[0], pocket), others[1:]).tolist()[1] == UNREACHABLE
    assert ws.closest_pair((pocket,), others) == (pocket, others[0], UNREACHABLE)


def test_a_large_workspaces_boundary_from_a_set_is_the_bit_masks(monkeypatch):
    problem = Problem.from_map(generate(GeneratorSettings(60, 50, 200, 0.2), 4))
    structures = [problem.start, problem.goal]
    assert problem.workspace.size >= configuration_module.LARGE_WORKSPACE
    found = [Configuration(s.workspace, s.bits).boundary() for s in structures]
    monkeypatch.setattr(configuration_module, "LARGE_WORKSPACE", 10**9)
    assert found == [Configuration(s.workspace, s.bits).boundary() for s in structures]
    assert all(len(cells) > 20 for cells in found)


def test_geodesic_distances_from_a_set_are_the_nearest_of_its_rows():
    rng = np.random.default_rng(5)
    blocked = rng.random((30, 40)) < 0.3
    ws = Workspace(30, 40, {(int(r), int(c)) for r, c in zip(*np.nonzero(blocked), strict=True)})
    free = [i for i in range(ws.size) if ws.free[i]]
    cells = tuple(sorted(int(c) for c in rng.choice(free, 12, replace=False)))
    found = ws.geodesic_from_set(cells)
    assert np.array_equal(found, np.min([ws.geodesic_row(c) for c in cells], axis=0))
    assert (found[list(cells)] == 0).all() and found.max() > 0
    assert ws.geodesic_from_set(cells) is found  # the last set is kept
