"""The tick-by-tick simulator: applies a schedule to the world, checks every rule of
docs/formats.md ("Schedule") at every tick, drives the robot ports and tells the observers.

The scheduler's output passes through here before anything is reported, so a schedule the
executor hands out has been checked rule by rule; the tests check it again with their own,
independent checker.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from tilebots.executor.core.events import (
    Event,
    Finished,
    Observer,
    RobotMoved,
    RobotWaited,
    RunStarted,
    RunStatus,
    TaskAssigned,
    TickEnded,
    TickStarted,
    TilePicked,
    TilePlaced,
)
from tilebots.executor.core.observers import Observers
from tilebots.executor.core.schedule import Schedule
from tilebots.maps.tilemap import Cell, neighbours
from tilebots.planner.configuration import RING, RING_JOINED
from tilebots.robots.model import (
    UNIT_DURATIONS,
    Action,
    ActionKind,
    Durations,
    RobotState,
)
from tilebots.robots.port import PortFleet, RobotError, RobotFleet, RobotPort


class ScheduleViolation(ValueError):
    """A schedule breaks a rule; the message names the tick, the robot and the rule."""


class RobotFailure(RuntimeError):
    """A robot port refused an action, failed, or reports a state the schedule does not
    expect; the ticks before ``tick`` were carried out."""

    def __init__(self, tick: int, robot: int, reason: str) -> None:
        super().__init__(f"robot {robot} at tick {tick}: {reason}")
        self.tick = tick
        self.robot = robot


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


@dataclass(frozen=True)
class Assignment:
    """``robot`` took ``task`` (pickup, dropoff) at the start of ``tick``."""

    tick: int
    robot: int
    task: int
    pickup: Cell
    dropoff: Cell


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
    a look around the picked tile, see :func:`_pick_keeps_connected`)."""
    rules = _Rules(world)
    rules.apply(tick, actions, connected)
    return rules.world()


class _Rules:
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
            if kind is move:
                if cell not in tiles:
                    raise self._broken(tick, action.robot, kind, cell, "no tile there")
                cells[index] = cell
                moved.append(index)
            elif kind is pick:
                if self.carrying[index]:
                    raise self._broken(tick, action.robot, kind, cell, "already carries a tile")
                if standing is None:
                    standing = set(before)
                if cell not in tiles or cell in standing or cell in picked:
                    raise self._broken(tick, action.robot, kind, cell, "no free tile to pick")
                picked.add(cell)
                self.carrying[index] = True
            else:
                if not self.carrying[index]:
                    raise self._broken(tick, action.robot, kind, cell, "carries no tile")
                if not self._free(cell) or cell in placed:
                    raise self._broken(tick, action.robot, kind, cell, "the cell is not free")
                placed.add(cell)
                self.carrying[index] = False
        if moved:
            if len(set(cells)) != len(cells):
                raise ScheduleViolation(f"tick {tick}: two robots share a cell")
            if len(moved) > 1:  # a swap moves two robots
                for index in moved:
                    target = cells[index]
                    # The robots are few: a look along the cells beats building an index.
                    other = before.index(target) if target in before else index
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
        if (
            picked
            and not (connected and _pick_keeps_connected(after_picks, picked))
            and not _connected(after_picks)
        ):
            raise ScheduleViolation(f"tick {tick}: the tiles come apart after the picks")
        # A connected ground stays connected when every placed tile touches it.
        attached = all(any(nb in after_picks for nb in neighbours(cell)) for cell in placed)
        if placed and not attached and not _connected(after):
            raise ScheduleViolation(f"tick {tick}: the tiles come apart at the end of the tick")
        self.tiles = after

    def _free(self, cell: Cell) -> bool:
        inside = 0 <= cell[0] < self.height and 0 <= cell[1] < self.width
        return inside and cell not in self.obstacles and cell not in self.tiles

    @staticmethod
    def _broken(
        tick: int, robot: int, kind: ActionKind, cell: Cell, rule: str
    ) -> ScheduleViolation:
        return ScheduleViolation(f"tick {tick}: robot {robot}: {kind.value} {list(cell)}: {rule}")


def _connected(cells: frozenset[Cell]) -> bool:
    """Whether ``cells`` are one 4-connected piece (a search from one cell reaches all)."""
    if not cells:
        return True
    start = next(iter(cells))
    seen = {start}
    stack = [start]
    while stack:
        r, c = stack.pop()
        for nb in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if nb in cells and nb not in seen:
                seen.add(nb)
                stack.append(nb)
    return len(seen) == len(cells)


def _pick_keeps_connected(after: frozenset[Cell], picked: set[Cell]) -> bool:
    """A sufficient local test that taking one tile from a connected set of tiles leaves
    ``after`` connected: its remaining edge neighbours are joined by tiles around it
    (:data:`RING_JOINED`). ``False`` means "do not know": the caller searches the whole
    set."""
    if len(picked) != 1:
        return False
    r, c = next(iter(picked))
    pattern = sum(1 << k for k, (dr, dc) in enumerate(RING) if (r + dr, c + dc) in after)
    return RING_JOINED[pattern]


def busy_ticks(actions: Sequence[Action], durations: Durations) -> list[bool]:
    """For one robot's actions tick by tick: which waits are the first ticks of a longer
    action (an action of ``d`` ticks is written as ``d - 1`` waits and then itself)."""
    busy = [False] * len(actions)
    for t, action in enumerate(actions):
        if action.kind is ActionKind.WAIT:
            continue
        for k in range(max(t - durations.of(action.kind) + 1, 0), t):
            if actions[k].kind is ActionKind.WAIT:
                busy[k] = True
    return busy


def replay(
    world: World,
    schedule: Schedule,
    goal: frozenset[Cell],
    durations: Durations = UNIT_DURATIONS,
    ports: Sequence[RobotPort] | None = None,
    observers: Iterable[Observer] | Observers = (),
    assignments: Iterable[Assignment] = (),
    *,
    fleet: RobotFleet | None = None,
    started: RunStarted | None = None,
    first_tick: int = 1,
) -> World:
    """Apply ``schedule`` tick by tick: check every rule, drive the robots, emit events.

    The robots are ``fleet`` (or ``ports``, driven one after the other), all of a tick's
    actions at once; ``started`` is sent to the observers first. Ticks before ``first_tick``
    (a resumed run: an earlier process carried them out) are applied and checked without
    driving anything or telling anyone. Raises :class:`ScheduleViolation` at the first broken
    rule, or when the last tick does not leave exactly ``goal`` with no robot carrying; an
    interrupt (Ctrl-C) is passed on after a :class:`Finished` ``INTERRUPTED`` event.
    """
    audience = observers if isinstance(observers, Observers) else Observers(observers)
    emit = audience.emit
    if fleet is None and ports is not None:
        fleet = PortFleet(ports)
    last_done = first_tick - 1

    def fail(tick: int, robot: int, reason: str) -> RobotFailure:
        failure = RobotFailure(tick, robot, reason)
        emit(Finished(last_done, RunStatus.ROBOT_FAILED, str(failure)))
        return failure

    for index in range(first_tick - 1):
        world = step(world, index + 1, schedule.ticks[index])
    if started is not None:
        emit(started)
    if fleet is not None:
        # A resumed run's robots may already have carried out the first tick it sends (the
        # earlier process died before every acknowledgement was in): they acknowledge it
        # again without doing it twice, so either state is where they may be.
        ahead = (
            step(world, first_tick, schedule.ticks[first_tick - 1]).robots
            if 1 < first_tick <= schedule.makespan
            else world.robots
        )
        for state, expected, later in zip(fleet.states(), world.robots, ahead, strict=True):
            if (state.cell, state.carrying) not in (
                (expected.cell, expected.carrying),
                (later.cell, later.carrying),
            ):
                raise fail(
                    first_tick - 1,
                    expected.robot,
                    f"reports {state}, the schedule has it on {list(expected.cell)} "
                    + ("carrying a tile" if expected.carrying else "carrying nothing"),
                )

    if fleet is None and not audience:
        # A check alone (no robots, nobody listening): only the rules, no events to build.
        # The tiles stay one piece from tick to tick once they are (every tick checks it).
        connected = _connected(world.tiles)
        rules = _Rules(world)
        for index in range(first_tick - 1, schedule.makespan):
            rules.apply(index + 1, schedule.ticks[index], connected)
        world = rules.world()
        _check_goal(world, schedule, goal)
        return world
    by_tick: dict[int, list[Assignment]] = {}
    for assignment in assignments:
        by_tick.setdefault(assignment.tick, []).append(assignment)
    columns = [[tick[r] for tick in schedule.ticks] for r in range(schedule.robots)]
    busy = [busy_ticks(column, durations) for column in columns]
    tasks = _Tasks()
    try:
        for index in range(first_tick - 1, schedule.makespan):
            actions = schedule.ticks[index]
            tick = index + 1
            emit(TickStarted(tick))
            for a in by_tick.get(tick, ()):
                tasks.assigned[a.robot] = a
                emit(TaskAssigned(tick, a.robot, a.task, a.pickup, a.dropoff))
            following = step(world, tick, actions)
            if fleet is not None:
                try:
                    states = fleet.perform(actions, tick)
                except RobotError as error:
                    if error.robot is None or not 0 <= error.robot < len(actions):
                        raise fail(tick, -1, f"the fleet failed: {error}") from None
                    kind = actions[error.robot].kind.value
                    raise fail(tick, error.robot, f"{kind} failed: {error}") from None
                for state, expected in zip(states, following.robots, strict=True):
                    if (state.cell, state.carrying) != (expected.cell, expected.carrying):
                        raise fail(
                            tick,
                            expected.robot,
                            f"reports {state} after {actions[expected.robot].kind.value}, "
                            f"expected {expected}",
                        )
            for action in actions:
                emit(_event(world, following, tick, action, busy, index, tasks))
            world = following
            last_done = tick
            emit(TickEnded(tick))
    except BaseException as stop:
        # Ctrl-C, a signal turned into an exception by the caller, a SystemExit: the ticks so
        # far were carried out; say so before passing it on. (Errors are not interruptions.)
        if not isinstance(stop, Exception):
            message = f"interrupted after tick {last_done}"
            emit(Finished(last_done, RunStatus.INTERRUPTED, message))
        raise
    _check_goal(world, schedule, goal)
    emit(Finished(schedule.makespan, RunStatus.FINISHED, "the goal configuration is reached"))
    return world


def _check_goal(world: World, schedule: Schedule, goal: frozenset[Cell]) -> None:
    """The last tick leaves exactly ``goal`` with no robot carrying."""
    if world.tiles != goal or any(r.carrying for r in world.robots):
        missing = len(goal - world.tiles)
        raise ScheduleViolation(
            f"after tick {schedule.makespan}: {missing} goal cells are empty"
            + (", a robot still carries a tile" if any(r.carrying for r in world.robots) else "")
        )


class _Tasks:
    """Which task each robot holds, and where relayed tiles rest (to mark relay events)."""

    def __init__(self) -> None:
        self.assigned: dict[int, Assignment] = {}
        self.relay_cells: set[Cell] = set()

    def task(self, robot: int) -> int | None:
        held = self.assigned.get(robot)
        return None if held is None else held.task


def _event(
    before: World,
    after: World,
    tick: int,
    action: Action,
    busy: Sequence[Sequence[bool]],
    index: int,
    tasks: _Tasks,
) -> Event:
    robot = action.robot
    if action.kind is ActionKind.MOVE:
        assert action.cell is not None
        state = after.robots[robot]
        return RobotMoved(tick, robot, before.robots[robot].cell, action.cell, state.carrying)
    if action.kind is ActionKind.PICK:
        assert action.cell is not None
        relayed = action.cell in tasks.relay_cells
        tasks.relay_cells.discard(action.cell)
        return TilePicked(tick, robot, action.cell, tasks.task(robot), relayed)
    if action.kind is ActionKind.PLACE:
        assert action.cell is not None
        held = tasks.assigned.get(robot)
        relay = held is not None and action.cell != held.dropoff
        if relay:
            tasks.relay_cells.add(action.cell)
        return TilePlaced(tick, robot, action.cell, tasks.task(robot), relay)
    return RobotWaited(tick, robot, busy[robot][index])
