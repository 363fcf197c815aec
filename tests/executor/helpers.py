"""What several of the executor's test files share, besides the instances (instances.py) and
the independent checker (checker.py): a plan from cell pairs, the inline maps more than one
file schedules on, the golden maps and plans, a corridor for the searches, and a scheduling
read as a schedule and checked twice."""

from __future__ import annotations

from pathlib import Path

from tilebots.executor.check.replay import goal_cells, replay, world_of
from tilebots.executor.core.schedule import Schedule
from tilebots.maps.mapfile import read_map
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan, read_plan
from tilebots.planner.problem import Problem
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import UNIT_DURATIONS, ActionKind

from tests.executor.checker import problems_of

ROOT = Path(__file__).resolve().parents[2]


def moves(problem: Problem, *pairs) -> Plan:
    """The plan of the moves ``(pickup, dropoff)``, given as ``(row, col)`` pairs."""
    ws = problem.workspace
    return Plan(tuple(Move(ws.index(p), ws.index(d)) for p, d in pairs))


# Inline maps --------------------------------------------------------------------------------

# Two separate jobs far apart on one wide structure: the robots can work at the same time.
WIDE = """
gsbbbbbbbbsg
bbbbbbbbbbbb
"""

# A one-tile-wide line over a wall: the carriers cross it end to end with three robots on
# it, and the only free cells beside it are at its ends (the "corridor" family, seed 1).
LINE = """
sbbbbbbg
sb####.g
"""
LINE_MOVES = (
    ((0, 0), (1, 6)),
    ((1, 6), (0, 7)),
    ((0, 7), (0, 0)),
    ((1, 0), (0, 7)),
    ((0, 0), (1, 6)),
    ((1, 6), (1, 7)),
)

# The golden maps and plans (test_schedule_identity.py) --------------------------------------

GOLDEN = Path(__file__).resolve().parent / "golden"

MAPS = {
    **{f"map{i}": ROOT / "maps" / "paper" / f"map{i}.map" for i in range(1, 6)},
    **{
        name.split("-")[0]: ROOT / "maps" / "bench" / "optimality" / f"{name}.map"
        for name in ("opt02-8x8-n5-p0", "opt07-7x7-n6-p10", "opt11-8x8-n6-p20", "opt19-7x7-n6-p30")
    },
    "gen0": GOLDEN / "gen0.map",
    "gen1": GOLDEN / "gen1.map",
}


def problem_of(name: str) -> Problem:
    """The problem of the golden map ``name`` (a key of :data:`MAPS`)."""
    return Problem.from_map(read_map(MAPS[name]))


def plan_of(problem: Problem, name: str) -> Plan:
    """The golden plan of the map ``name``."""
    document = read_plan(GOLDEN / f"{name}.plan.json")
    ws = problem.workspace
    return Plan(tuple(Move(ws.index(p), ws.index(d)) for p, d in document.moves))


# A corridor for the searches (test_paths.py, test_walks.py) --------------------------------

# A corridor of 5 cells with one side cell above the middle:
#   . . S . .      row 0: only (0,2) is free
#   . . . . .      row 1: the corridor
WORKSPACE = Workspace(2, 5, frozenset({(0, 0), (0, 1), (0, 3), (0, 4)}))
MASK = bytes(1 if ok else 0 for ok in WORKSPACE.free)
NB = WORKSPACE.neighbours


def at(r: int, c: int) -> int:
    """The corridor's flat cell of ``(r, c)``."""
    return WORKSPACE.index((r, c))


# Schedulings checked ------------------------------------------------------------------------


def replayed(problem, scheduling, starts, durations=UNIT_DURATIONS):
    """The schedule of ``scheduling`` (robots on the flat cells ``starts``), checked by the
    tick rules' replay and the independent checker, and every action given its duration:
    an action of ``d`` ticks follows ``d - 1`` waits of its robot after its previous action
    (the file's rules do not say so; the scheduler, retiming and parking must)."""
    cells = tuple(problem.workspace.cell(c) for c in starts)
    schedule = Schedule(problem.name, cells, scheduling.ticks)
    replay(world_of(problem, cells), schedule, goal_cells(problem))
    assert problems_of(problem, schedule) == []
    for robot in range(len(cells)):
        done = 0  # the last tick of the robot's previous action
        for tick, actions in enumerate(schedule.ticks, start=1):
            action = actions[robot]
            if action.kind is not ActionKind.WAIT:
                began = tick - durations.of(action.kind) + 1
                assert began > done, f"robot {robot} at tick {tick}: {action.kind.value} too soon"
                done = tick
    return schedule


# Five tiles for three robots: the idle ones must stand exactly where no pickup or dropoff
# needs them (the "random" family, seed 14; no relay needed).
CRAMPED = """
ssb.....
bgg#....
b.#....#
"""
CRAMPED_MOVES = (
    ((0, 2), (1, 1)),
    ((2, 0), (2, 1)),
    ((2, 1), (2, 0)),
    ((2, 0), (1, 2)),
    ((0, 1), (0, 2)),
    ((0, 0), (2, 0)),
)


def moves_of(schedule, robot):
    """A robot's actions other than waits, with their ticks."""
    return [
        (t, a.kind, a.cell)
        for t, tick in enumerate(schedule.ticks, 1)
        for a in tick
        if a.robot == robot and a.kind is not ActionKind.WAIT
    ]
