"""A lost robot's work taken over (docs/executor.md, "A lost robot's work taken over"): from the
world a lost robot left (takeover_world.py), the rest of the work for the survivors, as a
checked schedule of every robot from where they stand, or one line that says why there is no
way on.

In order:

1. *Refused at once*: no robot left; a lost robot carries a tile, or was lost picking or
   placing one (its tile is gone with it, or may be).
2. *What the others can still do of the schedule* (takeover_world.drained), on its ticks.
3. *Tiles in flight landed* (takeover_landing.py), the lost robots frozen on their cells (lost
   during a move one holds both: a frozen stand-in holds the other).
4. *Who goes on*: where the lost robots part the tiles, the piece with the most tiles that has
   a survivor; the robots elsewhere wait, the tiles elsewhere stay (*fixed*, as the lost
   robots' own).
5. *The rest*: the survivors' problem has the fixed cells as obstacles (nobody walks there,
   their tiles are never picked). The moves not yet started, where they are valid there and
   the fixed cells are goal cells, are kept (``RESCHEDULED``); else the rest is replanned from
   the tiles now (GLC, then MWPMexpand) to the goal less the fixed cells (``REPLANNED``) or,
   where fixed cells lie off the goal, to the goal with as many cells left empty
   (takeover_goal.py; ``GOAL_CHANGED``: the run then ends on a configuration that is not the
   plan's goal).
6. *Scheduled* for the survivors from their cells by the front door (planning.py), with the
   run's settings.
7. *Checked*: all of it, every robot in it (the lost ones only wait), replayed by the tick
   rules from the world at the loss, the fixed tiles counted for the connectivity, to the
   tiles the takeover promises; where the survivors' tiles would leave the fixed ones apart,
   the tiles picked there stay too and the rest is planned again (``ANCHORINGS`` times).
"""

from __future__ import annotations

import enum
import time
from collections import Counter
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace

from tilebots.executor.check.replay import check_goal
from tilebots.executor.check.rules import ScheduleViolation, TickRules, World
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.graph import ActionGraph, Step
from tilebots.executor.joint.search import Situation
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionResult
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.takeover_goal import survivors_goal
from tilebots.executor.takeover_landing import land
from tilebots.executor.takeover_world import drain_ticks, drained, holding, remains
from tilebots.maps.tilemap import Cell
from tilebots.planner.configuration import Configuration, cells_of, is_connected_bits
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import TimeLimit
from tilebots.planner.validator import validate_plan
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import Action, ActionKind, RobotState

ANCHORINGS = 6
"""How many times the survivors' tiles next to those that stay are made to stay too, where
the survivors' schedule would leave the lost robot's tiles (and those beyond it) apart: each
time the tiles picked that cut them off stay."""

NO_GOAL = (
    "the others cannot build a goal that keeps its tile and the tiles beyond it in one "
    "piece"
)
"""Why a takeover stops where the lost robot's cells part the goal too badly."""


class TakeoverStatus(enum.Enum):
    """What became of a lost robot's work; the value is how a run reports it."""

    RESCHEDULED = "rescheduled"
    """The moves not yet started, as they were, for the survivors: the plan's goal."""
    REPLANNED = "replanned"
    """The rest replanned around the lost robot's tile, which is a goal tile: the plan's goal."""
    GOAL_CHANGED = "goal changed"
    """The lost robot stands off the goal: the rest replanned to the goal with its tile kept
    and as many goal cells left empty (``Takeover.dropped``); not the plan's goal."""
    STOPPED = "stopped"
    """No way on without the lost robot: the message says why; nothing was scheduled."""

    @property
    def goes_on(self) -> bool:
        return self is not TakeoverStatus.STOPPED


@dataclass(frozen=True)
class TakeoverSettings:
    """How the survivors take over: the run's ``execution`` settings (the robot count and
    starts are the survivors'), the joint search's ``landing_budget`` of states to land the
    tiles in flight, the ``planners`` tried in turn where the rest is replanned, each for at
    most ``plan_seconds``."""

    execution: ExecutionSettings = field(default_factory=ExecutionSettings)
    landing_budget: int = 20_000
    planners: tuple[str, ...] = ("glc", "mwpm")
    plan_seconds: float = 10.0


@dataclass(frozen=True)
class Takeover:
    """A takeover's outcome. Where the run goes on (``status.goes_on``): ``schedule`` holds
    every robot (the lost one waiting throughout) from the cells they stand on, survivors
    carrying where ``start`` says, and ends with exactly ``goal``; ``start`` (flat) and its
    ``moves`` are where the schedule begins, for a takeover after this one; ``landing`` its
    first ticks, the tiles in flight landed; ``moves`` the moves after them; ``dropped`` the
    goal cells left empty (``GOAL_CHANGED``); ``result`` the survivors' scheduling."""

    status: TakeoverStatus
    message: str
    lost: int
    cell: Cell
    holds: tuple[Cell, ...] = ()
    schedule: Schedule | None = None
    start: Situation | None = None
    goal: frozenset[Cell] = frozenset()
    landing: int = 0
    moves: tuple[Move, ...] = ()
    dropped: tuple[Cell, ...] = ()
    result: ExecutionResult | None = None
    cpu_seconds: float = 0.0
    """The processor time the takeover took (this process: segments scheduled by forked
    workers not counted); for measuring, never for deciding."""


def take_over(
    problem: Problem,
    graph: ActionGraph,
    start: Situation,
    done: Collection[int],
    lost: int,
    in_flight: int | None = None,
    settings: TakeoverSettings = TakeoverSettings(),
    also_lost: Mapping[int, int | None] | None = None,
) -> Takeover:
    """The survivors' schedule after robot ``lost`` was lost in step ``in_flight`` (``None``:
    between steps) of ``graph``, a schedule that began in ``start`` (flat; its moves those the
    schedule starts, in order) and carried out the steps ``done`` (``problem``: the run's map
    and goal); or a STOPPED takeover whose message names the lost robot, its cell and why
    there is no way on. ``also_lost``: the other robots lost (before, or at the same time),
    each with the step it was lost in; they stand where they are, as the lost one does."""
    workspace = problem.workspace
    began = time.process_time()
    before = remains(workspace, graph, start, done, lost, in_flight)
    situation = before.situation
    cell = workspace.cell(situation.cells[lost])
    held = tuple(workspace.cell(c) for c in before.holds)
    robots = len(situation.cells)
    others = dict(sorted((also_lost or {}).items()))
    gone = {lost, *others}
    survivors = tuple(r for r in range(robots) if r not in gone)
    standing = list(before.holds)
    stand_ins = list(before.holds[1:])
    for robot in (lost, *others):
        step = before.in_flight if robot == lost else _step(graph, others[robot])
        where = _where(workspace, situation, robot, step)
        if robot != lost:
            holds = holding(workspace, situation, robot, step)
            standing += holds
            stand_ins += holds[1:]
        why = _no_way(situation, robot, step, bool(survivors))
        if why is not None:
            message = f"{where}: {why}"
            return Takeover(TakeoverStatus.STOPPED, message, lost, cell, held)
    where = _where(workspace, situation, lost, before.in_flight)
    if others:
        also = ", ".join(f"robot {r} at {list(workspace.cell(situation.cells[r]))}" for r in others)
        where += f" (also lost: {also})"

    def stop(why: str) -> Takeover:
        return Takeover(TakeoverStatus.STOPPED, f"{where}: {why}", lost, cell, held)

    # What the survivors can still do of the schedule, then the tiles still in flight landed.
    more = drained(graph, done, gone)
    drain = drain_ticks(graph, more, settings.execution.durations.longest)
    after = remains(workspace, graph, start, set(done) | more, lost, in_flight)
    # The lost robots, and a stand-in on every other cell they hold, frozen: they only wait.
    frozen = frozenset({*gone, *range(robots, robots + len(stand_ins))})
    padded = _with_stand_ins(after.situation, stand_ins)
    landing = land(workspace, padded, frozen, settings.execution.durations, settings.landing_budget)
    if not landing.landed:
        return stop(
            "the others cannot land the tiles they carry with it standing there (searches of "
            f"{landing.states} states found no way)"
        )
    cells, tiles = landing.situation.cells, landing.situation.tiles
    held_mask = sum(1 << c for c in standing)
    pieces = _pieces(workspace, tiles & ~held_mask)
    # Where the lost robot parts the structure, the side with the most tiles that has a
    # survivor goes on (the tiles of the others stay, so the more it holds, the closer the
    # goal stays); the robots on the other sides cannot cross to it and wait. The
    # tiles beyond it stay where they are, as the lost robot's own do: obstacles of the
    # survivors' problem, kept in the goal.
    sides = Counter(pieces[cells[r]] for r in survivors)
    sizes = Counter(pieces.values())
    side = max(sides, key=lambda p: (sizes[p], sides[p], -p))
    stranded = tuple(r for r in survivors if pieces[cells[r]] != side)
    survivors = tuple(r for r in survivors if pieces[cells[r]] == side)
    ground = sum(1 << c for c, piece in pieces.items() if piece == side)
    fixed = tiles & ~ground
    survivors_at = tuple(workspace.cell(cells[r]) for r in survivors)
    execution = replace(
        settings.execution, robots=len(survivors), starts=survivors_at, compare_single=False
    )
    head = drain + tuple(tuple(a for a in tick if a.robot < robots) for tick in landing.ticks)
    waiting = (*gone, *stranded)
    obstacles = {workspace.cell(i) for i in range(workspace.size) if not workspace.free[i]}
    broken: ScheduleViolation | None = None
    for _ in range(ANCHORINGS + 1):
        fixed_cells = cells_of(fixed)
        blocked = Workspace(workspace.height, workspace.width,
                            obstacles | {workspace.cell(c) for c in fixed_cells})  # fmt: skip
        rest = landing.situation.moves
        status, plan, goal, dropped = _rest(problem, blocked, fixed_cells, ground, rest, settings)
        if plan is None:
            assert isinstance(goal, str)
            return stop(goal)  # why no plan was found
        assert isinstance(goal, int)
        sub = Problem(
            problem.name, blocked, Configuration(blocked, ground), Configuration(blocked, goal)
        )
        result = plan_schedule(sub, plan, execution)
        if result.schedule is None:
            return stop(f"the others cannot go on without it ({result.message})")
        ticks = head + tuple(
            tuple(_merged(tick, survivors, waiting)) for tick in result.schedule.ticks
        )
        schedule = Schedule(problem.name, tuple(workspace.cell(c) for c in situation.cells), ticks)
        final = frozenset(workspace.cell(c) for c in cells_of(goal | fixed))
        try:
            _check(workspace, _with_stand_ins(situation, stand_ins), schedule, final)
        except ScheduleViolation as error:
            broken = error
        else:
            broken = None
            break
        # The survivors' tiles moved away from the tiles that stay: the tiles of theirs next
        # to them that the tick picked stay too, and the rest is planned again without them.
        picked = () if not isinstance(broken, _Broken) else schedule.ticks[broken.tick]
        anchors = _anchors(workspace, fixed, ground, picked, {cells[r] for r in survivors})
        if not anchors:
            break
        fixed |= anchors
        ground &= ~anchors
    if broken is not None:
        return stop(f"the others' schedule breaks a rule with it standing there ({broken})")
    moves = tuple(plan.moves if result.executed is None else result.executed.moves)
    begun = tuple(start.moves[m] for m in after.started[len(before.started) :])
    begun += after.situation.moves[: landing.started]
    dropped_cells = tuple(workspace.cell(c) for c in dropped)
    message = _summary(
        where, status, len(drain), len(head) - len(drain), len(moves), len(survivors), dropped_cells
    )
    beyond = len(fixed_cells) - len(standing)
    if stranded:
        named = " and ".join(f"robot {r}" for r in stranded)
        message += f"; {named}, beyond it, {'wait' if len(stranded) > 1 else 'waits'} there"
    if beyond:
        message += f"; {_count(beyond, 'tile')} beyond it, out of their reach, kept in place"
    return Takeover(
        status,
        message,
        lost,
        cell,
        held,
        schedule,
        replace(situation, moves=begun + moves),
        final,
        len(head),
        moves,
        dropped_cells,
        result,
        time.process_time() - began,
    )


def _anchors(
    workspace: Workspace, fixed: int, ground: int, tick: Sequence[Action], standing: set[int]
) -> int:
    """The survivors' tiles next to the tiles that stay that ``tick`` picks, to stay as
    well, each only where the survivors' tiles stay one piece without it and no survivor
    stands on it (a mask; 0: none)."""
    neighbours = workspace.neighbours
    picked = {workspace.index(a.cell) for a in tick if a.kind is ActionKind.PICK and a.cell}
    anchors = 0
    for cell in sorted(picked):
        touching = any(fixed >> nb & 1 for nb in neighbours[cell])
        if not ground >> cell & 1 or cell in standing or not touching:
            continue
        rest = ground & ~anchors & ~(1 << cell)
        if rest and is_connected_bits(workspace, rest, cells_of(rest)):
            anchors |= 1 << cell
    return anchors


def _step(graph: ActionGraph, node: int | None) -> Step | None:
    return None if node is None else graph.steps[node]


def _where(workspace: Workspace, situation: Situation, robot: int, step: Step | None) -> str:
    """Where a lost robot is, in words: its cell, and the one it was moving to."""
    where = f"robot {robot} lost at {list(workspace.cell(situation.cells[robot]))}"
    if step is not None and step.action.kind is ActionKind.MOVE:
        where += f" (or {list(step.cell)}, where it was moving)"
    return where


def _no_way(situation: Situation, robot: int, step: Step | None, survivors: bool) -> str | None:
    """Why a lost robot leaves no way on (``None``: the others may go on)."""
    if not survivors:
        return "no robot is left to go on"
    if step is not None and step.action.kind is not ActionKind.MOVE:
        kind = step.action.kind.value
        return (
            f"it was lost during a {kind}, so whether it holds a tile is unknown; no way on "
            "without it"
        )
    if situation.carrying[robot]:
        return "it carries a tile; no way on without it"
    return None


def _pieces(workspace: Workspace, tiles: int) -> dict[int, int]:
    """Every tile of ``tiles`` with the number of its 4-connected piece."""
    neighbours = workspace.neighbours
    piece: dict[int, int] = {}
    todo = set(cells_of(tiles))
    number = -1
    for root in sorted(todo):
        if root in piece:
            continue
        number += 1
        piece[root] = number
        stack = [root]
        while stack:
            for nb in neighbours[stack.pop()]:
                if nb in todo and nb not in piece:
                    piece[nb] = number
                    stack.append(nb)
    return piece


def _with_stand_ins(situation: Situation, cells: Sequence[int]) -> Situation:
    """``situation`` with a robot more on each of ``cells``, carrying nothing."""
    extra = len(cells)
    return replace(
        situation,
        cells=situation.cells + tuple(cells),
        carrying=situation.carrying + (False,) * extra,
        waited=situation.waited + (0,) * extra,
    )


def _rest(
    problem: Problem,
    blocked: Workspace,
    holds: Sequence[int],
    ground: int,
    rest: Sequence[Move],
    settings: TakeoverSettings,
) -> tuple[TakeoverStatus, Plan | None, int | str, tuple[int, ...]]:
    """How the survivors go on from the tiles ``ground`` (the lost robot's cells left out, as
    obstacles of ``blocked``): the status, the plan, the survivors' goal (a mask) and the goal
    cells left empty; or no plan and why."""
    goal = problem.goal.bits
    held_mask = sum(1 << c for c in holds)
    start = Configuration(blocked, ground)
    if goal & held_mask == held_mask:
        kept = goal & ~held_mask
        sub = Problem(problem.name, blocked, start, Configuration(blocked, kept))
        if validate_plan(sub, Plan(tuple(rest)), costs=False).valid:
            return TakeoverStatus.RESCHEDULED, Plan(tuple(rest)), kept, ()
    chosen = survivors_goal(problem.workspace, goal, holds, ground | held_mask)
    if chosen is None:
        return TakeoverStatus.STOPPED, None, NO_GOAL, ()
    kept, dropped = chosen
    status = TakeoverStatus.GOAL_CHANGED if dropped else TakeoverStatus.REPLANNED
    sub = Problem(problem.name, blocked, start, Configuration(blocked, kept))
    reasons = []
    for name in settings.planners:
        planned = make_planner(name).solve(sub, TimeLimit(settings.plan_seconds))
        if planned.plan is not None and planned.status.solved:
            return status, planned.plan, kept, dropped
        reasons.append(f"{name}: {planned.status.value}")
    why = "no plan around its tile (" + ", ".join(reasons) + ")"
    return TakeoverStatus.STOPPED, None, why, ()


def _merged(
    tick: Sequence[Action], survivors: Sequence[int], gone: Collection[int]
) -> list[Action]:
    """A tick of the survivors' schedule with the run's robot ids, the lost robots waiting."""
    actions = [Action(survivors[a.robot], a.kind, a.cell) for a in tick]
    actions += [Action.wait(r) for r in gone]
    return sorted(actions, key=lambda a: a.robot)


def _check(
    workspace: Workspace, start: Situation, schedule: Schedule, final: frozenset[Cell]
) -> None:
    """Replay ``schedule`` by the tick rules from the world of ``start`` (survivors carrying
    where it says; the stand-ins of the lost robot's other cells as robots that only wait) to
    exactly ``final``: :class:`ScheduleViolation` at the first broken rule."""
    cell = workspace.cell
    robots = schedule.robots
    states = [
        RobotState(r, cell(c), carrying)
        for r, (c, carrying) in enumerate(zip(start.cells, start.carrying, strict=True))
    ]
    obstacles = frozenset(cell(i) for i in range(workspace.size) if not workspace.free[i])
    world = World(
        workspace.height,
        workspace.width,
        obstacles,
        frozenset(cell(c) for c in cells_of(start.tiles)),
        tuple(states),
    )
    rules = TickRules(world)
    waits = tuple(Action.wait(r) for r in range(robots, len(states)))
    for index, tick in enumerate(schedule.ticks):
        try:
            rules.apply(index + 1, tick + waits, False)
        except ScheduleViolation as error:
            raise _Broken(str(error), index) from None
    check_goal(rules.world(), schedule, final)


class _Broken(ScheduleViolation):
    """A rule broken on the tick of index ``tick`` (0-based) of the checked schedule."""

    def __init__(self, message: str, tick: int) -> None:
        super().__init__(message)
        self.tick = tick


def _summary(
    where: str,
    status: TakeoverStatus,
    drain: int,
    landing: int,
    moves: int,
    survivors: int,
    dropped: Sequence[Cell],
) -> str:
    """The one line a run reports of a takeover."""
    what = {
        TakeoverStatus.RESCHEDULED: f"the {_count(moves, 'move')} left rescheduled",
        TakeoverStatus.REPLANNED: f"the rest replanned around its tile ({_count(moves, 'move')})",
        TakeoverStatus.GOAL_CHANGED: (
            f"the rest replanned to a goal that keeps its tile, leaving "
            f"{_cells(dropped)} empty ({_count(moves, 'move')})"
        ),
    }[status]
    first = []
    if drain:
        first.append(f"{_count(drain, 'tick')} of its schedule the others could still do")
    if landing:
        first.append(f"{_count(landing, 'tick')} landing the tiles in flight")
    after = f", after {' and '.join(first)}" if first else ""
    others = "the other robot" if survivors == 1 else f"the {survivors} others"
    return f"{where}: {what} for {others}{after}"


def _count(count: int, word: str) -> str:
    return f"{count} {word}" if count == 1 else f"{count} {word}s"


def _cells(cells: Sequence[Cell]) -> str:
    """Goal cells left empty, in words: the first three and how many more."""
    shown = ", ".join(str(list(c)) for c in cells[:3])
    return shown if len(cells) <= 3 else f"{shown} and {len(cells) - 3} more goal cells"
