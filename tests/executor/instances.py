"""Test instances: random maps whose plans come from seeded random valid moves, and narrow
corridors; the goal is wherever the moves lead, so every plan is valid by construction."""

from __future__ import annotations

import random
from functools import cache
from pathlib import Path

from tilebots.maps.mapfile import read_map, render_map
from tilebots.maps.tilemap import TileMap
from tilebots.planner.configuration import Configuration
from tilebots.planner.move import Move, check_move
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never
from tilebots.planner.workspace import Workspace

from tests.conftest import make_problem
from tests.executor.checker import component_of


def random_walk_plan(start: Configuration, moves: int, rng: random.Random) -> tuple[Move, ...]:
    """``moves`` random valid moves from ``start`` (a leaf to a free cell next to the rest)."""
    config = start
    chosen = []
    for _ in range(moves):
        options = [
            Move(p, d)
            for p in config.leaves()
            for d in config.boundary()
            if check_move(config, Move(p, d)) is None
        ]
        if not options:
            break
        move = rng.choice(options)
        chosen.append(move)
        config = config.moved(move.pickup, move.dropoff)
    return tuple(chosen)


def instance(workspace: Workspace, start_cells, moves: int, seed: int, name: str):
    """A problem and its plan: ``moves`` random moves from the start define the goal."""
    rng = random.Random(seed)
    start = Configuration.from_cells(workspace, (workspace.index(c) for c in start_cells))
    plan_moves = random_walk_plan(start, moves, rng)
    goal = start
    for move in plan_moves:
        goal = goal.moved(move.pickup, move.dropoff)
    return Problem(name, workspace, start, goal), Plan(plan_moves)


def random_instance(seed: int, moves: int = 6):
    """A small grid with random obstacles and a random start polyomino."""
    rng = random.Random(seed)
    height, width = rng.randint(3, 6), rng.randint(4, 8)
    obstacles = {(r, c) for r in range(height) for c in range(width) if rng.random() < 0.15}
    free = [(r, c) for r in range(height) for c in range(width) if (r, c) not in obstacles]
    n = rng.randint(3, 7)
    seed_cell = rng.choice(free)
    shape = {seed_cell}
    while len(shape) < n:
        frontier = sorted(
            {
                (r + dr, c + dc)
                for r, c in shape
                for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if (r + dr, c + dc) in free and (r + dr, c + dc) not in shape
            }
        )
        if not frontier:
            break
        shape.add(rng.choice(frontier))
    workspace = Workspace(height, width, frozenset(obstacles))
    return instance(workspace, shape, moves, seed, f"random-{seed}")


def corridor_instance(seed: int, moves: int = 6):
    """Two rooms joined by a one-cell-wide corridor that the tiles span."""
    rng = random.Random(seed)
    room, length = rng.randint(2, 3), rng.randint(2, 4)
    height, width = room, 2 * room + length
    corridor_row = rng.randrange(room)
    obstacles = {
        (r, c) for r in range(height) for c in range(room, room + length) if r != corridor_row
    }
    start = {(r, c) for r in range(room) for c in range(room) if rng.random() < 0.7}
    start |= {(corridor_row, c) for c in range(room + 1)}
    start |= {(corridor_row, c) for c in range(room, room + length + 1)}
    start = component_of(start, (corridor_row, 0))
    workspace = Workspace(height, width, frozenset(obstacles))
    return instance(workspace, start, moves, seed, f"corridor-{seed}")


def tile_map_of(problem: Problem) -> TileMap:
    ws = problem.workspace
    obstacles = frozenset(ws.cell(i) for i in range(ws.size) if not ws.free[i])
    start = frozenset(ws.cell(i) for i in problem.start.cells)
    goal = frozenset(ws.cell(i) for i in problem.goal.cells)
    return TileMap(problem.name, ws.height, ws.width, obstacles, start, goal)


def map_text(problem: Problem) -> str:
    return render_map(tile_map_of(problem))


def rooms_instance(seed: int, moves: int = 6):
    """Two rooms full of tiles joined by a one-cell-wide tiled corridor: robots cannot pass
    each other in the corridor but can wait in the rooms."""
    rng = random.Random(seed)
    room, length = rng.randint(2, 3), rng.randint(2, 4)
    height, width = room + 2, 2 * room + length + 2
    corridor_row = 1 + rng.randrange(room)
    inner = {(r, c) for r in range(1, room + 1) for c in range(1, width - 1)}
    hall = {(corridor_row, c) for c in range(room + 1, room + length + 1)}
    free = {cell for cell in inner if not room < cell[1] <= room + length} | hall
    border = {(r, c) for r in range(height) for c in range(width)} - inner
    obstacles = (inner - free) | {cell for cell in border if rng.random() < 0.5}
    workspace = Workspace(height, width, frozenset(obstacles))
    return instance(workspace, free, moves, seed, f"rooms-{seed}")


def block_instance(seed: int, moves: int = 5):
    """A full rectangle of tiles (at least 3x3) in an open grid: room for robots to pass."""
    rng = random.Random(seed)
    rows, cols = rng.randint(3, 4), rng.randint(3, 5)
    height, width = rows + 3, cols + 4
    top, left = rng.randint(0, 3), rng.randint(0, 4)
    start = {(top + r, left + c) for r in range(rows) for c in range(cols)}
    obstacles = {
        (r, c)
        for r in range(height)
        for c in range(width)
        if (r, c) not in start and rng.random() < 0.1
    }
    workspace = Workspace(height, width, frozenset(obstacles))
    return instance(workspace, start, moves, seed, f"block-{seed}")


FAMILIES = {
    "random": random_instance,
    "corridor": corridor_instance,
    "rooms": rooms_instance,
    "block": block_instance,
}
"""The instance families by name (test_property.py draws from them, test_never_slower.py too)."""


PAPER = Path(__file__).resolve().parents[2] / "maps" / "paper"


@cache
def paper_instance(number: int) -> tuple[Problem, Plan]:
    """A bundled paper map and its GLC plan."""
    problem = Problem.from_map(read_map(PAPER / f"map{number}.map"))
    plan = make_planner("glc").solve(problem, Never()).plan
    assert plan is not None
    return problem, plan


# Three robots do best with one of them parked; a fourth one parked into the three robots' own
# schedule costs fewer ticks than into that one, and fewer again where some robots act late.
CORRIDOR_WITH_A_BAY = """
bbs###...
.bs###gg.
bbbbbbb..
"""


def bay_instance() -> tuple[Problem, Plan]:
    """A corridor with a bay (:data:`CORRIDOR_WITH_A_BAY`) and a plan of six moves."""
    problem = make_problem(CORRIDOR_WITH_A_BAY)
    at = problem.workspace.index
    pairs = [((2, 6), (1, 0)), ((1, 1), (2, 6)), ((2, 6), (1, 1)), ((1, 2), (2, 6))]
    pairs += [((0, 2), (1, 6)), ((1, 0), (1, 7))]
    return problem, Plan(tuple(Move(at(p), at(d)) for p, d in pairs))
