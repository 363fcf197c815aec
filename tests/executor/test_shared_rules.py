"""The pieces of the tick rules that the tick rules, the pick rules and the joint search share:
what one robot may do (check/actions.py) and the tiles staying one piece (check/connectivity.py).
Each ground answers as a plain search does, the shortcuts never change the rule's verdict, and
the table of actions follows the rules' words."""

from __future__ import annotations

import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tilebots.executor.check.actions import KINDS, PERMITTED, Target, broken_rule
from tilebots.executor.check.connectivity import (
    LABELLED_FROM,
    CellGround,
    FloodGround,
    MaskGround,
    picks_keep_connected,
    places_keep_connected,
)
from tilebots.executor.check.replay import world_of
from tilebots.executor.check.rules import ScheduleViolation, World, step
from tilebots.executor.joint.search import JointStatus, joint_search, start_situation
from tilebots.maps.generator import random_polyomino
from tilebots.maps.tilemap import components
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import Action, ActionKind, RobotState

from tests.conftest import make_problem
from tests.executor.helpers import CRAMPED, CRAMPED_MOVES, LINE, LINE_MOVES, moves


@st.composite
def grounds(draw):
    """A small map, its tiles as cells and as a mask, and the three grounds."""
    height, width = draw(st.integers(1, 6)), draw(st.integers(1, 6))
    cells = [(r, c) for r in range(height) for c in range(width)]
    obstacles = frozenset(c for c in cells if draw(st.integers(0, 9)) == 0)
    tiles = frozenset(c for c in cells if c not in obstacles and draw(st.booleans()))
    workspace = Workspace(height, width, obstacles)
    return workspace, tiles, mask_of(workspace, tiles)


def mask_of(workspace: Workspace, cells) -> int:
    return sum(1 << workspace.index(cell) for cell in cells)


def masks(workspace: Workspace) -> tuple[MaskGround, FloodGround]:
    return MaskGround(workspace), FloodGround(workspace)


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(grounds())
def test_every_ground_finds_one_piece_where_a_plain_search_does(drawn):
    workspace, tiles, bits = drawn
    one_piece = len(components(tiles)) <= 1
    assert CellGround.connected(tiles) == one_piece
    for ground in masks(workspace):
        assert ground.connected(bits) == one_piece


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(grounds())
def test_the_look_round_a_tile_agrees_in_every_form_and_never_parts_one_piece(drawn):
    workspace, tiles, bits = drawn
    for cell in tiles:
        rest = tiles - {cell}
        joined = CellGround.ring_joined(rest, cell)
        index = workspace.index(cell)
        for ground in masks(workspace):
            # The mask may hold the tile itself or not: the ring leaves the centre out.
            assert ground.ring_joined(bits & ~(1 << index), index) == joined
            assert ground.ring_joined(bits, index) == joined
        if joined and len(components(tiles)) == 1:
            assert len(components(rest)) <= 1


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(grounds(), st.data())
def test_single_and_touching_agree_in_every_form(drawn, data):
    workspace, tiles, bits = drawn
    free = [workspace.cell(i) for i in range(workspace.size) if workspace.free[i]]
    if not free:
        return
    cells = frozenset(data.draw(st.lists(st.sampled_from(free), max_size=3)))
    cell_mask = mask_of(workspace, cells)
    single = next(iter(cells)) if len(cells) == 1 else None
    touching = all(any(nb in tiles for nb in ring_of(cell)) for cell in cells)
    assert CellGround.single(cells) == single
    assert CellGround.touching(tiles, cells) == touching
    for ground in masks(workspace):
        assert ground.single(cell_mask) == (None if single is None else workspace.index(single))
        assert ground.touching(bits, cell_mask) == touching
        for cell in cells:
            touches = any(nb in tiles for nb in ring_of(cell))
            assert ground.touches(bits, workspace.index(cell)) == touches


def ring_of(cell):
    r, c = cell
    return ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1))


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(grounds(), st.data())
def test_the_shortcuts_never_change_the_rule(drawn, data):
    # From one piece, a pick and places: the rule with what is known says what a search says.
    workspace, tiles, _ = drawn
    if not tiles or len(components(tiles)) != 1:
        return
    picked = frozenset(data.draw(st.lists(st.sampled_from(sorted(tiles)), max_size=2)))
    after_picks = tiles - picked
    free = [workspace.cell(i) for i in range(workspace.size) if workspace.free[i]]
    placed = frozenset(data.draw(st.lists(st.sampled_from(free), max_size=2))) - after_picks
    placed -= picked  # a tile picked is in flight: it is placed on another tick
    after = after_picks | placed
    picks_bits, after_picks_bits = mask_of(workspace, picked), mask_of(workspace, after_picks)
    placed_bits, after_bits = mask_of(workspace, placed), mask_of(workspace, after)
    whole_after_picks = len(components(after_picks)) <= 1
    whole_after = len(components(after)) <= 1
    for known in (False, True):
        assert picks_keep_connected(CellGround(), after_picks, picked, known) == whole_after_picks
        for ground in masks(workspace):
            verdict = picks_keep_connected(ground, after_picks_bits, picks_bits, known)
            assert verdict == whole_after_picks
    if not whole_after_picks:
        return  # the places' shortcut holds only from one piece
    for known in (False, True):
        verdict = places_keep_connected(CellGround(), after_picks, after, placed, known)
        assert verdict == whole_after
        for ground in masks(workspace):
            verdict = places_keep_connected(
                ground, after_picks_bits, after_bits, placed_bits, known
            )
            assert verdict == whole_after


# docs/formats.md, "Schedule": what each action needs of its cell and of the robot.
REFUSALS = {
    (ActionKind.MOVE, False, Target.TILE): None,
    (ActionKind.MOVE, False, Target.TAKEN): None,
    (ActionKind.MOVE, False, Target.FREE): "no tile there",
    (ActionKind.MOVE, False, Target.BLOCKED): "no tile there",
    (ActionKind.PICK, False, Target.TILE): None,
    (ActionKind.PICK, False, Target.TAKEN): "no free tile to pick",
    (ActionKind.PICK, False, Target.FREE): "no free tile to pick",
    (ActionKind.PICK, True, Target.TILE): "already carries a tile",
    (ActionKind.PLACE, True, Target.FREE): None,
    (ActionKind.PLACE, True, Target.TILE): "the cell is not free",
    (ActionKind.PLACE, True, Target.BLOCKED): "the cell is not free",
    (ActionKind.PLACE, False, Target.FREE): "carries no tile",
}


@pytest.mark.parametrize(("kind", "carries", "target"), sorted(REFUSALS, key=str))
def test_each_action_is_refused_in_the_rules_words(kind, carries, target):
    assert broken_rule(kind, carries, target) == REFUSALS[kind, carries, target]


def test_the_table_permits_exactly_what_the_rules_permit():
    for carries in (False, True):
        for target in Target:
            allowed = [k for k in KINDS if broken_rule(k, carries, target) is None]
            assert list(PERMITTED[carries][target]) == allowed
    assert broken_rule(ActionKind.WAIT, True, Target.BLOCKED) is None


def test_a_tile_taken_by_another_robot_of_the_tick_is_no_free_tile():
    # Robots 0 and 1 beside the tile (0, 1): the second pick of it is refused; a place on a
    # cell another robot places on is refused too.
    tiles = frozenset({(0, 0), (0, 1), (0, 2), (1, 0), (1, 2)})
    robots = (RobotState(0, (0, 0)), RobotState(1, (0, 2)))
    world = World(3, 3, frozenset(), tiles, robots)
    picks = [Action(0, ActionKind.PICK, (0, 1)), Action(1, ActionKind.PICK, (0, 1))]
    with pytest.raises(ScheduleViolation, match=r"robot 1: pick \[0, 1\]: no free tile to pick"):
        step(world, 1, picks, connected=True)
    carriers = (RobotState(0, (1, 0), True), RobotState(1, (1, 2), True))
    world = World(3, 3, frozenset(), tiles, carriers)
    places = [Action(0, ActionKind.PLACE, (1, 1)), Action(1, ActionKind.PLACE, (1, 1))]
    with pytest.raises(ScheduleViolation, match=r"robot 1: place \[1, 1\]: the cell is not free"):
        step(world, 1, places, connected=True)
    # A robot's cell at the tick's start is a taken tile: a move onto it is fine (its robot
    # leaves), a pick of it is not.
    robots = (RobotState(0, (0, 0)), RobotState(1, (0, 1)))
    world = World(3, 3, frozenset(), tiles, robots)
    follow = [Action(0, ActionKind.MOVE, (1, 0)), Action(1, ActionKind.MOVE, (0, 0))]
    assert [r.cell for r in step(world, 1, follow).robots] == [(1, 0), (0, 0)]
    behind = [Action(0, ActionKind.MOVE, (1, 0)), Action(1, ActionKind.PICK, (0, 0))]
    with pytest.raises(ScheduleViolation, match=r"robot 1: pick \[0, 0\]: no free tile to pick"):
        step(world, 1, behind)


def test_every_tick_the_joint_search_finds_passes_the_tick_rules():
    # The joint search lists its options from the same table and keeps its tiles together by
    # the same rule; the rules between its robots are its own fast form of the tick rules'.
    rng = random.Random(7)
    found = 0
    for text, pairs in ((LINE, LINE_MOVES), (CRAMPED, CRAMPED_MOVES)):
        problem = make_problem(text)
        plan = moves(problem, *pairs)
        workspace = problem.workspace
        for _ in range(6):
            starts = tuple(sorted(rng.sample(list(problem.start.cells), 3)))
            situation = start_situation(problem.start.bits, starts, plan.moves)
            result = joint_search(workspace, situation)
            if result.status is not JointStatus.FOUND:
                continue
            found += 1
            world = world_of(problem, tuple(workspace.cell(c) for c in result.starts))
            for tick, actions in enumerate(result.ticks, start=1):
                world = step(world, tick, actions, connected=True)
    assert found >= 4


@pytest.mark.parametrize("seed", range(4))
def test_large_sets_of_cells_are_labelled_to_the_same_verdict(seed):
    # From LABELLED_FROM tiles on, CellGround labels a grid of them instead of walking them.
    rng = random.Random(seed)
    region = [(r, c) for r in range(40) for c in range(45)]
    shape = set(random_polyomino(np.random.default_rng(seed), region, 400 + 100 * seed))
    assert len(shape) >= LABELLED_FROM
    cases = [shape, shape - {rng.choice(sorted(shape)) for _ in range(60)}, shape | {(90, 90)}]
    for tiles in cases:
        assert CellGround.connected(tiles) == (len(components(tiles)) == 1)
    assert CellGround.connected(cases[0]) and not CellGround.connected(cases[2])
