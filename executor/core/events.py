"""Typed executor events, delivered to observers tick by tick, and their JSON form.

Observers (a Rerun view, a Zenoh publisher, a test) subscribe by passing callables to the
executor; the executor knows only this module's types, never who listens. The first event of
a run, :class:`RunStarted`, carries everything static (the map, the start and goal tiles, the
robots' starts, the plan's moves, the durations and the whole schedule), so an observer in
another process can rebuild the run from the event stream alone: :func:`apply_event` is that
rebuilding, and :func:`event_to_json` / :func:`event_from_json` the stable JSON form events
cross process boundaries in (``docs/zenoh.md`` documents it).
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Mapping
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any

from tilebots.maps.tilemap import Cell
from tilebots.robots.model import Action, ActionKind

EVENT_SCHEMA = 1
"""The version of the events' JSON form; a reader refuses any other."""


class RunStatus(enum.Enum):
    """How a run ended, as :class:`Finished` tells it."""

    FINISHED = "finished"
    """The goal configuration is reached."""
    ROBOT_FAILED = "robot failed"
    """A robot (or its bridge) failed or disagreed; the ticks before were carried out."""
    INTERRUPTED = "interrupted"
    """The run was stopped from outside (Ctrl-C, a cancel); the ticks before were carried out."""


@dataclass(frozen=True, slots=True)
class RunStarted:
    """Everything static about a run, sent before its first tick.

    ``obstacles``, ``start_tiles`` and ``goal_tiles`` are sorted cells; ``moves`` are the plan's
    ``(pickup, dropoff)`` pairs in plan order; ``durations`` are the ticks of a move, a pick and
    a place; ``ticks`` is the whole schedule (every robot's action, tick by tick), so a viewer
    can draw the path a robot is about to walk. ``first_tick`` is 1, or the tick a resumed run
    goes on from (the ticks before it were carried out by an earlier process). ``epoch``
    counts the processes that drove the run: 1, raised at each resume (the journal keeps it),
    so a bridge tells the executor of now from one that was taken over.
    """

    run_id: str
    map_name: str
    height: int
    width: int
    obstacles: tuple[Cell, ...]
    start_tiles: tuple[Cell, ...]
    goal_tiles: tuple[Cell, ...]
    robot_starts: tuple[Cell, ...]
    moves: tuple[tuple[Cell, Cell], ...]
    durations: tuple[int, int, int]
    ticks: tuple[tuple[Action, ...], ...]
    first_tick: int = 1
    epoch: int = 1

    @property
    def makespan(self) -> int:
        return len(self.ticks)

    @property
    def robots(self) -> int:
        return len(self.robot_starts)


@dataclass(frozen=True, slots=True)
class TickStarted:
    tick: int


@dataclass(frozen=True, slots=True)
class TickEnded:
    """Every action of ``tick`` is carried out (and, on hardware, acknowledged)."""

    tick: int


@dataclass(frozen=True, slots=True)
class TaskAssigned:
    """``robot`` takes plan move ``task`` (it may lose it again to a closer robot)."""

    tick: int
    robot: int
    task: int
    pickup: Cell
    dropoff: Cell


@dataclass(frozen=True, slots=True)
class RobotMoved:
    tick: int
    robot: int
    source: Cell
    target: Cell
    carrying: bool


@dataclass(frozen=True, slots=True)
class TilePicked:
    """``relay``: the tile is picked where another robot relayed it, not at the move's ``P``."""

    tick: int
    robot: int
    cell: Cell
    task: int | None
    relay: bool = False


@dataclass(frozen=True, slots=True)
class TilePlaced:
    """``relay``: the tile is put down for another robot to carry on, not on the move's ``D``."""

    tick: int
    robot: int
    cell: Cell
    task: int | None
    relay: bool = False


@dataclass(frozen=True, slots=True)
class RobotWaited:
    """``busy`` when the wait is one of the first ticks of a longer action."""

    tick: int
    robot: int
    busy: bool


@dataclass(frozen=True, slots=True)
class ActionSent:
    """Asynchronous dispatch: ``robot``'s step ``sequence`` (its ``sequence``-th action,
    waits not counted; planned for ``tick``) is sent to it as the run's ``number``-th
    dispatch event, ``at`` seconds after the run started (virtual seconds in simulation)."""

    tick: int
    robot: int
    sequence: int
    action: str
    cell: Cell
    number: int
    at: float


@dataclass(frozen=True, slots=True)
class ActionDone:
    """Asynchronous dispatch: ``robot`` acknowledged its step ``sequence`` done as the run's
    ``number``-th dispatch event (``sent``: the number of its :class:`ActionSent`), at
    ``done_at`` seconds; the schedule planned it done at ``planned_at`` (its tick times the
    seconds of a tick), so ``done_at - planned_at`` is the robot's lag. :class:`RobotMoved`,
    :class:`TilePicked` or :class:`TilePlaced` follows it, as in lockstep."""

    tick: int
    robot: int
    sequence: int
    action: str
    cell: Cell
    sent: int
    number: int
    sent_at: float
    done_at: float
    planned_at: float

    @property
    def lag(self) -> float:
        return self.done_at - self.planned_at


@dataclass(frozen=True, slots=True)
class DependencyWaited:
    """Asynchronous dispatch: ``robot`` is ready for its step ``sequence`` (planned for
    ``tick``) at ``at`` seconds but waits for robot ``on_robot``'s step ``on_sequence``
    (``why``: ``cell``, ``tile`` or ``connected``, as the dependency graph says)."""

    tick: int
    robot: int
    sequence: int
    on_robot: int
    on_sequence: int
    why: str
    at: float


@dataclass(frozen=True, slots=True)
class Finished:
    """The last event of a run; ``makespan`` is the last tick carried out."""

    makespan: int
    status: RunStatus
    message: str


Event = (
    RunStarted
    | TickStarted
    | TaskAssigned
    | RobotMoved
    | TilePicked
    | TilePlaced
    | RobotWaited
    | TickEnded
    | ActionSent
    | ActionDone
    | DependencyWaited
    | Finished
)
Observer = Callable[[Event], None]

EVENT_TYPES: dict[str, type] = {
    "run_started": RunStarted,
    "tick_started": TickStarted,
    "task_assigned": TaskAssigned,
    "robot_moved": RobotMoved,
    "tile_picked": TilePicked,
    "tile_placed": TilePlaced,
    "robot_waited": RobotWaited,
    "tick_ended": TickEnded,
    "action_sent": ActionSent,
    "action_done": ActionDone,
    "dependency_waited": DependencyWaited,
    "finished": Finished,
}
_TYPE_NAMES = {kind: name for name, kind in EVENT_TYPES.items()}

# How each field that is not a plain int, bool or str crosses JSON.
_CELL_FIELDS = {"pickup", "dropoff", "source", "target", "cell"}
_CELLS_FIELDS = {"obstacles", "start_tiles", "goal_tiles", "robot_starts"}
_OPTIONAL_INT_FIELDS = {"task"}
_SECONDS_FIELDS = {"at", "sent_at", "done_at", "planned_at"}
_STEP_ACTIONS = ("move", "pick", "place")
_WHY = ("cell", "tile", "connected")


class EventFormatError(ValueError):
    """A JSON document that is not an event of :data:`EVENT_SCHEMA`; says what and where."""


def event_to_json(event: Event) -> dict[str, Any]:
    """The event as a JSON-ready dict: ``{"schema": 1, "type": ..., field: value, ...}``."""
    out: dict[str, Any] = {"schema": EVENT_SCHEMA, "type": _TYPE_NAMES[type(event)]}
    for f in fields(event):
        value = getattr(event, f.name)
        if f.name in _CELL_FIELDS:
            value = list(value)
        elif f.name in _CELLS_FIELDS:
            value = [list(c) for c in value]
        elif f.name == "moves":
            value = [[list(p), list(d)] for p, d in value]
        elif f.name == "durations":
            value = list(value)
        elif f.name == "ticks":
            value = [[_action_json(a) for a in tick] for tick in value]
        elif isinstance(value, enum.Enum):
            value = value.value
        out[f.name] = value
    return out


def event_from_json(data: Any) -> Event:
    """The event a dict of :func:`event_to_json` describes, or :class:`EventFormatError`."""
    if not isinstance(data, dict):
        raise EventFormatError(f"an event is a JSON object, found {type(data).__name__}")
    if data.get("schema") != EVENT_SCHEMA:
        raise EventFormatError(
            f"schema: expected {EVENT_SCHEMA}, found {_short(data.get('schema'))}"
        )
    name = data.get("type")
    kind = EVENT_TYPES.get(name) if isinstance(name, str) else None
    if kind is None:
        raise EventFormatError(f"type: unknown event type {_short(name)}")
    values: dict[str, Any] = {}
    for f in fields(kind):
        if f.name not in data:
            if f.default is not MISSING:  # a field with a default may be left out
                continue
            raise EventFormatError(f"{name}: missing field {f.name!r}")
        values[f.name] = _field_from_json(name, f.name, data[f.name])
    try:
        return kind(**values)
    except TypeError as error:
        raise EventFormatError(f"{name}: {error}") from None


def _field_from_json(event: str, name: str, value: Any) -> Any:
    where = f"{event}.{name}"
    if name in _CELL_FIELDS:
        return _cell(value, where)
    if name in _CELLS_FIELDS:
        return tuple(_cell(c, f"{where}[{i}]") for i, c in enumerate(_list(value, where)))
    if name == "moves":
        pairs = []
        for i, pair in enumerate(_list(value, where)):
            pair = _list(pair, f"{where}[{i}]")
            if len(pair) != 2:
                raise EventFormatError(f"{where}[{i}]: expected [pickup, dropoff]")
            pairs.append((_cell(pair[0], f"{where}[{i}][0]"), _cell(pair[1], f"{where}[{i}][1]")))
        return tuple(pairs)
    if name == "durations":
        items = _list(value, where)
        if len(items) != 3 or not all(_is_int(v) and v >= 1 for v in items):
            raise EventFormatError(f"{where}: expected [move, pick, place] ticks, each >= 1")
        return (items[0], items[1], items[2])
    if name == "ticks":
        return tuple(
            tuple(_action(a, r, f"{where}[{t}][{r}]") for r, a in enumerate(_list(tick, where)))
            for t, tick in enumerate(_list(value, where))
        )
    if name == "status":
        try:
            return RunStatus(value)
        except ValueError:
            raise EventFormatError(f"{where}: unknown status {_short(value)}") from None
    if name in _OPTIONAL_INT_FIELDS:
        if value is None or _is_int(value):
            return value
        raise EventFormatError(f"{where}: expected an integer or null, found {_short(value)}")
    if name in ("carrying", "busy", "relay"):
        if isinstance(value, bool):
            return value
        raise EventFormatError(f"{where}: expected true or false, found {_short(value)}")
    if name in _SECONDS_FIELDS:
        if isinstance(value, int | float) and not isinstance(value, bool) and 0 <= value < 1e12:
            return float(value)
        raise EventFormatError(f"{where}: expected seconds >= 0, found {_short(value)}")
    if name == "action":
        if value in _STEP_ACTIONS:
            return value
        raise EventFormatError(f"{where}: expected move, pick or place, found {_short(value)}")
    if name == "why":
        if value in _WHY:
            return value
        raise EventFormatError(f"{where}: expected cell, tile or connected, found {_short(value)}")
    if name in ("run_id", "map_name", "message"):
        if isinstance(value, str):
            return value
        raise EventFormatError(f"{where}: expected a string, found {_short(value)}")
    if _is_int(value) and value >= 0:
        return value
    raise EventFormatError(f"{where}: expected an integer >= 0, found {_short(value)}")


def _action_json(action: Action) -> list[Any]:
    # Compact on purpose: a schedule of thousands of ticks rides in RunStarted; the robot is
    # the action's position in its tick.
    return [action.kind.value, *(action.cell or ())]


def _action(value: Any, robot: int, where: str) -> Action:
    items = _list(value, where)
    try:
        kind = ActionKind(items[0]) if items else None
    except (ValueError, TypeError):
        kind = None
    if kind is None:
        raise EventFormatError(f"{where}: expected [action, row, col] or ['wait']")
    if kind is ActionKind.WAIT:
        if len(items) != 1:
            raise EventFormatError(f"{where}: a wait has no cell")
        return Action.wait(robot)
    return Action(robot, kind, _cell(items[1:], where))


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _list(value: Any, where: str) -> list:
    if not isinstance(value, list):
        raise EventFormatError(f"{where}: expected a list, found {_short(value)}")
    return value


def _cell(value: Any, where: str) -> Cell:
    if isinstance(value, list) and len(value) == 2 and all(_is_int(v) and v >= 0 for v in value):
        return (value[0], value[1])
    raise EventFormatError(f"{where}: expected a cell [row, col], found {_short(value)}")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


# -- rebuilding a run from its events --------------------------------------------------------


@dataclass(frozen=True)
class RunView:
    """What an observer knows of a run after some of its events: the static part, the tiles on
    the ground, every robot's cell and whether it carries, the last tick seen, the end."""

    started: RunStarted
    tiles: frozenset[Cell]
    robots: tuple[Cell, ...]
    carrying: tuple[bool, ...]
    tick: int = 0
    placed: int = 0
    finished: Finished | None = None
    tasks: Mapping[int, int] = field(default_factory=dict)


def start_view(started: RunStarted) -> RunView:
    """The view at ``started``: the start tiles and the robots on their starts.

    A resumed run (``first_tick > 1``) is rebuilt by applying its schedule's earlier ticks,
    which the stream of the resumed process does not repeat.
    """
    view = RunView(
        started,
        frozenset(started.start_tiles),
        started.robot_starts,
        (False,) * len(started.robot_starts),
    )
    return advance_to(view, started.first_tick - 1)


def advance_to(view: RunView, tick: int) -> RunView:
    """The view once the schedule's ticks up to ``tick`` are carried out (a tick already
    behind, or past the schedule's end, changes nothing)."""
    ticks = view.started.ticks
    while view.tick < min(tick, len(ticks)):
        view = apply_tick(view, view.tick + 1, ticks[view.tick])
    return view


def apply_tick(view: RunView, tick: int, actions: tuple[Action, ...]) -> RunView:
    """The view after one tick of the schedule (no rule is checked: the executor did)."""
    tiles = set(view.tiles)
    robots, carrying = list(view.robots), list(view.carrying)
    placed = view.placed
    for action in actions:
        if action.kind is ActionKind.MOVE and action.cell is not None:
            robots[action.robot] = action.cell
        elif action.kind is ActionKind.PICK and action.cell is not None:
            tiles.discard(action.cell)
            carrying[action.robot] = True
        elif action.kind is ActionKind.PLACE and action.cell is not None:
            tiles.add(action.cell)
            carrying[action.robot] = False
            placed += 1
    return replace(
        view,
        tiles=frozenset(tiles),
        robots=tuple(robots),
        carrying=tuple(carrying),
        tick=tick,
        placed=placed,
    )


def apply_event(view: RunView | None, event: Event) -> RunView | None:
    """The view after ``event``; ``None`` until the run's :class:`RunStarted` arrives."""
    if isinstance(event, RunStarted):
        return start_view(event)
    if view is None:
        return None
    if isinstance(event, TickStarted):
        return replace(view, tick=event.tick)
    if isinstance(event, RobotMoved):
        robots = list(view.robots)
        robots[event.robot] = event.target
        return replace(view, robots=tuple(robots))
    if isinstance(event, TilePicked):
        carrying = list(view.carrying)
        carrying[event.robot] = True
        return replace(view, tiles=view.tiles - {event.cell}, carrying=tuple(carrying))
    if isinstance(event, TilePlaced):
        carrying = list(view.carrying)
        carrying[event.robot] = False
        return replace(
            view,
            tiles=view.tiles | {event.cell},
            carrying=tuple(carrying),
            placed=view.placed + 1,
        )
    if isinstance(event, TaskAssigned):
        return replace(view, tasks={**view.tasks, event.robot: event.task})
    if isinstance(event, Finished):
        return replace(view, finished=event)
    return view
