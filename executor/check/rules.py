"""The rules of a tick, as docs/formats.md ("Schedule") states them: the world (the ground
tiles, the obstacles, every robot's state), the world before the first tick, and one tick's
actions applied with every rule checked (:class:`TickRules`, :func:`step`), or
:class:`ScheduleViolation` naming the tick, the robot and the rule.

The rules are stated once in the executor, in three pieces: what one robot may do
(actions.py: a move onto a tile, a pick of a free tile, a place on a free cell), what the
robots of one tick may not do together (here, :meth:`TickRules.apply`: no two pick one tile or
place on one cell, no two end on one cell, none swap, none ends on a tile being picked), and
that the tiles stay one piece after the picks and at the end of the tick (connectivity.py).
The replay of whole schedules (replay.py) and the robots' driving (driving.py) build on
:class:`TickRules`; the pick rules (pick_rules.py) ask connectivity.py; the joint search
(joint/search.py) lists its options from actions.py and keeps its tiles connected with
connectivity.py, and checks the rules between its robots on bit masks, a fast form of those
here (every schedule it finds is replayed here all the same). The tests check the verdicts
again with their own, independent checker.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from tilebots.executor.check.actions import PERMITTED, Target, broken_rule
from tilebots.executor.check.connectivity import (
    CellGround,
    picks_keep_connected,
    places_keep_connected,
)
from tilebots.maps.tilemap import Cell
from tilebots.robots.model import Action, ActionKind, RobotState

_CELLS = CellGround()
"""The world's tiles, a set of ``(row, col)`` cells, for the connectivity rule."""

# Bound once: an enum's members are slow to look up for every action of every tick.
_TILE, _TAKEN, _FREE, _BLOCKED = Target


class ScheduleViolation(ValueError):
    """A schedule breaks a rule; the message names the tick, the robot and the rule."""


@dataclass(frozen=True)
class World:
    """The ground tiles, the obstacles, the map size and every robot's state."""

    height: int
    width: int
    obstacles: frozenset[Cell]
    tiles: frozenset[Cell]
    robots: tuple[RobotState, ...]

    def is_free(self, cell: Cell) -> bool:
        inside = 0 <= cell[0] < self.height and 0 <= cell[1] < self.width
        return inside and cell not in self.obstacles and cell not in self.tiles


def start_world(
    height: int, width: int, obstacles: frozenset[Cell], tiles: frozenset[Cell], starts
) -> World:
    """The world before the first tick; starts must be distinct tiles."""
    robots = []
    for robot, cell in enumerate(starts):
        if cell not in tiles:
            raise ScheduleViolation(f"robot {robot}: start {list(cell)} is not a tile")
        robots.append(RobotState(robot, tuple(cell)))
    if len({r.cell for r in robots}) != len(robots):
        raise ScheduleViolation("two robots start on the same cell")
    return World(height, width, obstacles, frozenset(tiles), tuple(robots))


def step(world: World, tick: int, actions: Sequence[Action], connected: bool = False) -> World:
    """The world after one tick, or :class:`ScheduleViolation` naming the broken rule;
    ``connected``: the tiles of ``world`` are known to be one piece (a pick then needs only
    a look around the picked tile, see :func:`connectivity.picks_keep_connected`)."""
    rules = TickRules(world)
    rules.apply(tick, actions, connected)
    return rules.world()


class TickRules:
    """The world as it changes tick by tick, with every rule checked at every tick: what
    :func:`step` does, without a new :class:`World` per tick where nobody needs one (a
    check alone). It starts from a world that :func:`start_world` or a step built, so its
    robots stand on distinct tiles."""

    def __init__(self, world: World) -> None:
        self.height, self.width, self.obstacles = world.height, world.width, world.obstacles
        self.tiles = world.tiles
        self.states: list[RobotState | None] = list(world.robots)
        """Each robot's state, ``None`` where it changed since the last :meth:`world`."""
        self.robots = [r.robot for r in world.robots]
        self.cells = [r.cell for r in world.robots]
        self.carrying = [r.carrying for r in world.robots]

    def world(self) -> World:
        states = self.states
        for index, state in enumerate(states):
            if state is None:
                states[index] = RobotState(
                    self.robots[index], self.cells[index], self.carrying[index]
                )
        return World(self.height, self.width, self.obstacles, self.tiles, tuple(states))  # type: ignore[arg-type]

    def apply(self, tick: int, actions: Sequence[Action], connected: bool) -> None:
        """Carry out one tick's actions, or raise :class:`ScheduleViolation`."""
        robots = self.robots
        if [a.robot for a in actions] != robots:
            # Not one action per robot in robot order (a file may leave waits out).
            by_robot = {a.robot: a for a in actions}
            actions = [by_robot.get(r) or Action.wait(r) for r in robots]
        tiles = self.tiles
        before = self.cells
        cells = list(before)
        picked: set[Cell] = set()
        placed: set[Cell] = set()
        standing: set[Cell] | None = None
        moved: list[int] = []
        move, pick, wait = ActionKind.MOVE, ActionKind.PICK, ActionKind.WAIT
        carrying, permitted = self.carrying, PERMITTED
        for index, action in enumerate(actions):
            kind = action.kind
            if kind is wait:
                continue
            cell = action.cell
            assert cell is not None
            here = before[index]
            # robots.model.adjacent, inline: this runs for every action of every tick.
            if abs(here[0] - cell[0]) + abs(here[1] - cell[1]) != 1:
                raise self._broken(tick, action.robot, kind, cell, "not edge-adjacent to its cell")
            self.states[index] = None
            carries = carrying[index]
            if cell in tiles:
                if standing is None:
                    standing = set(before)
                target = _TAKEN if cell in standing or cell in picked else _TILE
            elif self._inside(cell) and cell not in self.obstacles and cell not in placed:
                target = _FREE
            else:
                target = _BLOCKED
            if kind not in permitted[carries][target]:
                rule = broken_rule(kind, carries, target)
                assert rule is not None
                raise self._broken(tick, action.robot, kind, cell, rule)
            if kind is move:
                cells[index] = cell
                moved.append(index)
            elif kind is pick:
                picked.add(cell)
                carrying[index] = True
            else:
                placed.add(cell)
                carrying[index] = False
        if moved:
            if len(set(cells)) != len(cells):
                raise ScheduleViolation(f"tick {tick}: two robots share a cell")
            if len(moved) > 1:  # a swap moves two robots
                for index in moved:
                    target_cell = cells[index]
                    # The robots are few: a look along the cells beats building an index.
                    other = before.index(target_cell) if target_cell in before else index
                    if other != index and cells[other] == before[index]:
                        # The first robot of a swap in robot order comes first.
                        raise ScheduleViolation(
                            f"tick {tick}: robots {robots[index]} and {robots[other]} swap cells"
                        )
        self.cells = cells
        if not picked and not placed:
            return  # moves alone leave the tiles (one piece) and every robot on one
        # A robot that moved stands on a tile (checked above), the others on theirs: only a
        # tile picked under a robot takes one off the tiles.
        for robot, cell in zip(self.robots, cells, strict=True):
            if cell in picked:
                raise ScheduleViolation(f"tick {tick}: robot {robot} ends off the tiles")
        after_picks = tiles - picked if picked else tiles
        after = after_picks | placed if placed else after_picks
        # Moves alone cannot change the tiles, so only ticks that pick or place need the check.
        if picked and not picks_keep_connected(_CELLS, after_picks, picked, connected):
            raise ScheduleViolation(f"tick {tick}: the tiles come apart after the picks")
        # The tiles after the picks are taken as one piece: the check above found them so, or
        # nothing was picked and a robot carries a tile, which it picked on a tick whose check
        # found them so, every tick since keeping them so.
        if placed and not places_keep_connected(_CELLS, after_picks, after, placed, True):
            raise ScheduleViolation(f"tick {tick}: the tiles come apart at the end of the tick")
        self.tiles = after

    def _inside(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.height and 0 <= cell[1] < self.width

    @staticmethod
    def _broken(
        tick: int, robot: int, kind: ActionKind, cell: Cell, rule: str
    ) -> ScheduleViolation:
        return ScheduleViolation(f"tick {tick}: robot {robot}: {kind.value} {list(cell)}: {rule}")
