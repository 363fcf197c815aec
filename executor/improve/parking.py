"""Parking: a schedule for fewer robots becomes one for more, the extra robots idle.

Several robots only pay off where they do not get in each other's way; where they would, the
best schedule for ``k`` robots may well be one in which some of them do nothing. The acting
robots' actions are kept as they are, in their order, and every extra robot is *parked*: it
walks, over the tiles of the moment and around the acting robots, to a tile where it can stay
to the end (a tile that is there from then on, never picked, and that no robot stands on
later), and waits there. Standing on no tile an acting robot needs, it bars no walk, no pick
and no place (a robot picks and places from the tile it stands on).

Where the acting robots pass along a one-tile-wide line that leaves no such tile, these let
an extra robot through (docs/executor.md, "Never slower"):

- *pauses*: a tick inserted into the schedule in which every other robot waits and only the
  extra robot moves (a wait more before an action is always allowed: an action of ``d``
  ticks is ``d - 1`` waits or more and then the action), so the schedule gets one tick longer;
- *hand-overs*: the robots are alike, so where an acting robot that carries nothing would
  step onto the extra robot's tile, neither moves: the extra robot goes on with the acting
  robot's actions from there, and the acting robot becomes the extra one (ids swap from that
  tick on; a task it was walking to is assigned again to the robot that takes over); where
  one beside it waits, it steps aside instead while the extra robot steps onto its cell to
  go on for it (a stand-in);
- *exchanges*: inserted ticks in which an acting robot beside the extra robot steps aside
  while the extra robot steps onto its cell to go on for it; one carrying a tile first puts
  it down beside it, and the extra robot picks it up (a relay).

The search is a breadth-first sweep over the ticks of the fixed schedule per number of ticks
inserted (fewest first), so the robot leaves its start before a robot or a pick needs it and
the schedule grows by as few ticks as possible; the extra robots are parked one after the
other, each over the schedule with the ones before. The executor checks the result rule by
rule like any other.

Cells are the workspace's flat indices; the schedule's actions use ``(row, col)``.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, replace

from tilebots.executor.core.records import Scheduling
from tilebots.executor.improve.extra_robot import Step, Steps, embed, exchange_ticks
from tilebots.planner.problem import Problem
from tilebots.robots.model import UNIT_DURATIONS, Action, ActionKind, Durations

NEVER = -1
"""The last tick of a cell no robot stands on and no pick takes."""

SEARCH_BUDGET = 200_000
"""The most (cell, tick) states one parking search visits before it gives up."""

SNAPSHOT_TICKS = 256
"""How often the tiles of a fixed schedule are kept, to find those of any tick quickly."""


@dataclass(frozen=True)
class Parked:
    """A schedule for ``len(starts)`` robots built from one for fewer: robots ``parked`` never
    pick or place (they only walk and wait); ``pauses`` ticks were inserted for them."""

    scheduling: Scheduling
    starts: tuple[int, ...]
    parked: tuple[int, ...]
    pauses: int = 0


class Outcome(enum.Enum):
    """How a parking search ended."""

    FOUND = "found"
    NONE = "none"
    """The robot cannot survive the schedule with the ticks allowed."""
    BUDGET = "budget"
    """The search visited :data:`SEARCH_BUDGET` states first."""


State = int
"""An extra robot's cell and how many ticks ``w`` it has waited since it last moved, at most
the waits ``m - 1`` a move of ``m`` ticks needs before it, as ``cell * m + w`` (the cell
with moves of one tick)."""


class _Timeline:
    """The tiles, the robots' cells and the picks of a fixed schedule, tick by tick."""

    def __init__(
        self,
        problem: Problem,
        ticks: Sequence[Sequence[Action]],
        starts: Sequence[int],
        *,
        snapshot_ticks: int = SNAPSHOT_TICKS,
    ):
        """``snapshot_ticks``: how often the tiles are kept (:meth:`tiles_after`)."""
        index = problem.workspace.index
        self.snapshot_ticks = snapshot_ticks
        self.makespan = len(ticks)
        cells = list(starts)
        loaded = [False] * len(cells)
        # at[t]: the robots' cells at the end of tick t (t = 0: the starts).
        self.at: list[dict[int, int]] = [{c: r for r, c in enumerate(cells)}]
        self.picks: list[frozenset[int]] = [frozenset()]
        self.places: list[frozenset[int]] = [frozenset()]
        # empty[t]: cell -> the robot carrying nothing that steps onto it in tick t.
        self.empty: list[dict[int, int]] = [{}]
        # carrying[t]: the robots carrying a tile at the end of tick t; busy[t]: the robots
        # that do more than wait in tick t.
        self.carrying: list[frozenset[int]] = [frozenset()]
        self.busy: list[frozenset[int]] = [frozenset()]
        self.last_stand = dict.fromkeys(cells, 0)
        self.last_pick: dict[int, int] = {}
        nothing: frozenset[int] = frozenset()
        holding = nothing
        for t, tick in enumerate(ticks, start=1):
            picks, places, empty = set(), set(), {}
            busy = []
            for action in tick:
                if action.cell is None:
                    continue
                busy.append(action.robot)
                cell = index(action.cell)
                if action.kind is ActionKind.MOVE:
                    cells[action.robot] = cell
                    if not loaded[action.robot]:
                        empty[cell] = action.robot
                elif action.kind is ActionKind.PICK:
                    picks.add(cell)
                    loaded[action.robot] = True
                    self.last_pick[cell] = t
                else:
                    places.add(cell)
                    loaded[action.robot] = False
            self.at.append({c: r for r, c in enumerate(cells)})
            for c in cells:
                self.last_stand[c] = t
            self.picks.append(frozenset(picks) if picks else nothing)
            self.places.append(frozenset(places) if places else nothing)
            self.empty.append(empty)
            if picks or places:  # what the robots carry changes only there
                holding = frozenset(r for r, load in enumerate(loaded) if load)
            self.carrying.append(holding)
            self.busy.append(frozenset(busy))
        self.picks.append(nothing)  # nothing is picked after the last tick
        self._snapshots: dict[frozenset[int], list[frozenset[int]]] = {}

    def tiles_after(self, start: frozenset[int], t: int) -> set[int]:
        """The tiles at the end of tick ``t`` (``start`` at tick 0), from the last of the
        snapshots kept every ``snapshot_ticks`` ticks (each search per number of ticks
        inserted starts at another tick)."""
        every = self.snapshot_ticks
        snapshots = self._snapshots.setdefault(start, [start])
        while len(snapshots) <= t // every:
            base = (len(snapshots) - 1) * every
            snapshots.append(frozenset(self._applied(set(snapshots[-1]), base, every)))
        base = t // every * every
        return self._applied(set(snapshots[t // every]), base, t - base)

    def _applied(self, tiles: set[int], after: int, ticks: int) -> set[int]:
        """``tiles`` at the end of tick ``after``, changed by the next ``ticks`` ticks."""
        for k in range(after + 1, min(after + ticks, self.makespan) + 1):
            tiles = (tiles - self.picks[k]) | self.places[k]
        return tiles


Parent = State | tuple[int, State, Step, int, int] | None
"""Where a search state came from: the state before it at the tick before (a plain step
along the fixed schedule), or the tick and state before, the step, the robot taken over
(else -1) and where its tile is put down for the extra robot (else -1)."""


@dataclass(frozen=True)
class _Rules:
    """What one parking search allows: hand-overs, stand-ins and exchanges (``trades``),
    relays among the exchanges, stand-ins at all (not where a wait may be the first tick of
    a longer action), and the durations."""

    trades: bool
    relays: bool
    durations: Durations

    @property
    def span(self) -> int:
        """States per cell: the waits a move needs before it, and none."""
        return self.durations.move

    @property
    def stand_ins(self) -> bool:
        return self.trades and self.durations.longest == 1


def _park_one(
    timeline: _Timeline,
    problem: Problem,
    start: int,
    slack: int,
    durations: Durations,
    trades: bool = True,
    relays: bool = True,
) -> tuple[Outcome, Steps, int]:
    """The way of a robot starting on ``start`` to a parking tile, with at most ``slack``
    ticks inserted, and hand-overs and exchanges if ``trades`` (with robots carrying a tile
    too if ``relays``): how the search ended, the steps up to the tick it reaches the
    parking tile, and the ticks inserted."""
    if start in timeline.at[0] or start not in problem.start.cells or start in timeline.picks[1]:
        return Outcome.NONE, [], 0
    rules = _Rules(trades, relays, durations)
    span = rules.span
    neighbours = problem.workspace.neighbours
    last_stand, last_pick = timeline.last_stand, timeline.last_pick
    goal = problem.goal.bits
    n = len(problem.start)
    # reached[t]: state -> where it came from, for the states reached at the end of tick t
    # (each at its fewest ticks inserted). Its first move waits out its duration too: a move
    # of d ticks comes at tick d at the earliest.
    reached: list[dict[State, Parent] | None] = [None] * (timeline.makespan + 1)
    reached[0] = {start * span: None}
    # seeds[pauses]: tick -> the states first reached with that many ticks inserted.
    seeds: dict[int, dict[int, dict[State, Parent]]] = {0: {0: {}}}
    visited = 0
    for pauses in range(slack + 1):
        level = seeds.pop(pauses, None)
        if level is None:
            continue
        t = min(level)
        tiles = timeline.tiles_after(problem.start.cells, t)
        layer: set[State] = {start * span} if pauses == 0 else set()
        # The first parking tile found is kept only if no dead end of the goal is found in a
        # few more ticks: a robot parked deep in a dead end leaves the way to others open.
        best: tuple[int, int, int, State] | None = None  # (goal neighbours, tick, cell, state)
        deadline = timeline.makespan
        while True:
            seeded = level.pop(t, None)
            if seeded:
                known = reached[t]
                if known is None:
                    known = reached[t] = {}
                for state, parent in seeded.items():
                    if state not in known:
                        known[state] = parent
                        layer.add(state)
            for state in layer:
                cell = state // span
                # A tile no robot stands on and no pick takes after tick t: it may stay.
                if last_stand.get(cell, NEVER) <= t and last_pick.get(cell, NEVER) <= t:
                    key = (sum(goal >> nb & 1 for nb in neighbours[cell]), t, cell, state)
                    if best is None:
                        deadline = min(deadline, t + n)
                    if best is None or key < best:
                        best = key
            # A robot safe where it starts stays there.
            if best is not None and (t == deadline or best[0] <= 1 or best[1] == 0):
                break
            visited += len(layer)
            if visited > SEARCH_BUDGET:
                break
            if trades and pauses < slack:  # a tick inserted costs one at least
                known = reached[t] or {}
                for option, parent, cost in _inserted(timeline, neighbours, tiles, t, layer, rules):
                    if pauses + cost <= slack and option not in known:
                        later = seeds.setdefault(pauses + cost, {}).setdefault(t, {})
                        later.setdefault(option, parent)
            if t == timeline.makespan:
                break
            following = _along(timeline, neighbours, tiles, t, layer, rules)
            t += 1
            tiles = (tiles - timeline.picks[t]) | timeline.places[t]
            known = reached[t]
            if known is None:
                known = reached[t] = {}
            layer = set()
            for state, parent in following.items():
                if state not in known:
                    known[state] = parent
                    layer.add(state)
            if not layer:
                if not level:
                    break
                # On to the next tick reached with this many ticks inserted.
                t = min(level)
                tiles = timeline.tiles_after(problem.start.cells, t)
        if best is not None:
            return Outcome.FOUND, _steps(reached, span, best[1], best[3]), pauses
        if visited > SEARCH_BUDGET:
            return Outcome.BUDGET, [], 0
    return Outcome.NONE, [], 0


def _inserted(
    timeline: _Timeline,
    neighbours: Sequence[Sequence[int]],
    tiles: set[int],
    t: int,
    layer: set[State],
    rules: _Rules,
) -> list[tuple[State, Parent, int]]:
    """The states an extra robot can reach from ``layer`` (at the end of tick ``t``) with
    ticks inserted after it, and how many: a pause (it moves onto a free tile, the others
    wait) or an exchange with an acting robot beside it (carrying a tile: with relays)."""
    at, ahead, carrying = timeline.at[t], timeline.picks[t + 1], timeline.carrying[t]
    span = rules.span
    ready = span - 1
    options: list[tuple[State, Parent, int]] = []
    for state in sorted(layer):
        cell, waited = divmod(state, span)
        pause = (t, state, Step.PAUSE, -1, -1)
        if waited < ready:
            options.append((state + 1, pause, 1))
            continue
        for nb in neighbours[cell]:
            if nb not in tiles or nb in ahead:
                continue
            robot = at.get(nb)
            if robot is None:
                options.append((nb * span, pause, 1))
                continue
            # The robot on ``nb`` steps aside onto a free tile, the extra robot onto ``nb``.
            spot = -1
            if robot in carrying:
                if rules.relays:
                    spot = next((c for c in neighbours[nb] if c not in tiles), -1)
                if spot < 0:
                    continue  # nowhere to put its tile down
            cost = exchange_ticks(rules.durations, spot >= 0)
            exchange = (t, state, Step.EXCHANGE, robot, spot)
            for aside in neighbours[nb]:
                if aside != cell and aside in tiles and aside not in at and aside not in ahead:
                    options.append((aside * span + ready, exchange, cost))
    return options


def _along(
    timeline: _Timeline,
    neighbours: Sequence[Sequence[int]],
    tiles: set[int],
    t: int,
    layer: set[State],
    rules: _Rules,
) -> dict[State, Parent]:
    """The states an extra robot can reach from ``layer`` (at the end of tick ``t``) by tick
    ``t + 1`` of the fixed schedule: waiting, moving, or (with trades) taking over from an
    acting robot carrying nothing that would step onto its cell, or that waits beside it
    (a stand-in)."""
    picked, at_before, at_now = timeline.picks[t + 1], timeline.at[t], timeline.at[t + 1]
    ahead, carrying, busy = timeline.picks[t + 2], timeline.carrying[t], timeline.busy[t + 1]
    span, trades, stand_ins = rules.span, rules.trades, rules.stand_ins
    ready = span - 1
    following: dict[State, Parent] = {}
    # Every robot ends on a tile not picked, on a cell no robot ends on, and not on one
    # picked next tick (a pick needs its tile free at the start of the tick).
    barred = at_now.keys() | picked | ahead
    for state in sorted(layer):
        cell, waited = divmod(state, span)
        along = state  # the plainest parent: one tick on from this state
        if cell in at_now:
            # It cannot stay: a robot steps onto its cell.
            mover = timeline.empty[t + 1].get(cell)
            source = next((c for c, r in at_before.items() if r == mover), None)
            free = source is not None and source not in at_now and source not in ahead
            if trades and mover is not None and free:
                # The mover stays on its cell and the extra robot carries on for it; the
                # mover had waited out its move's duration.
                parent = (t, state, Step.HAND_OVER, mover, -1)
                following.setdefault(source * span + ready, parent)  # type: ignore[operator]
        elif cell not in ahead:
            following.setdefault(state + (waited < ready), along)
        if waited < ready:
            continue
        for nb in neighbours[cell]:
            # A move goes onto a tile of the tick's start.
            moved = nb * span
            if moved in following or nb not in tiles or nb in barred:
                continue
            coming = at_before.get(nb)
            if coming is not None and at_now.get(cell) == coming:
                continue  # a swap with the robot coming the other way
            following[moved] = along
        if stand_ins:
            for nb in neighbours[cell]:
                robot = at_before.get(nb)
                if robot is None or robot in busy or robot in carrying:
                    continue  # not a robot waiting there with nothing in hand
                for aside in neighbours[nb]:
                    if aside == cell or aside not in tiles or aside in at_before:
                        continue
                    if aside in picked or aside in at_now or aside in ahead:
                        continue
                    following.setdefault(aside * span, (t, state, Step.STAND_IN, robot, -1))
    return following


def _steps(reached: list[dict[State, Parent] | None], span: int, t: int, state: State) -> Steps:
    steps = []
    parent = reached[t][state]  # type: ignore[index]
    while parent is not None:
        if isinstance(parent, int):
            parent = (t - 1, parent, Step.ALONG, -1, -1)
        steps.append((parent[2], state // span, parent[3], parent[4]))
        t, state = parent[0], parent[1]
        parent = reached[t][state]  # type: ignore[index]
    return steps[::-1]


def with_parked(
    problem: Problem,
    scheduling: Scheduling,
    acting: Sequence[int],
    robots: int,
    starts: Sequence[int],
    candidates: Sequence[Sequence[int]],
    slack: int = 0,
    durations: Durations = UNIT_DURATIONS,
    relays: bool = True,
) -> Parked | None:
    """``scheduling`` (robots on ``starts``) as a schedule for ``robots`` robots: the acting
    robot ``i`` becomes robot ``acting[i]``, and every other robot (in id order) is parked,
    starting on the first of its ``candidates`` it can park from with the others' actions
    as they are, else on the one it needs the fewest ticks inserted from (the first of
    those; one cell when its start is given), with at most ``slack`` ticks inserted in all;
    a tile is put down for an extra robot to take over only if ``relays``. ``None`` when a
    robot cannot be parked so."""
    current, current_starts = scheduling, tuple(starts)
    pauses = 0
    for options in candidates:
        timeline = _Timeline(problem, current.ticks, current_starts)
        found: tuple[int, Steps, int] | None = None
        # Where the plain search runs out of budget, the one with more steps does too.
        hopeful = []
        for start in options:
            outcome, steps, _ = _park_one(timeline, problem, start, 0, durations, trades=False)
            if outcome is Outcome.FOUND:
                found = (0, steps, start)
                break
            if outcome is Outcome.NONE:
                hopeful.append(start)
        for start in hopeful if found is None else ():
            limit = slack - pauses if found is None else found[0] - 1
            if limit < 0:
                break
            outcome, steps, ticks = _park_one(
                timeline, problem, start, limit, durations, relays=relays
            )
            if outcome is Outcome.FOUND:
                found = (ticks, steps, start)
        if found is None:
            return None
        pauses += found[0]
        current, current_starts = embed(
            problem, current, current_starts, found[2], found[1], durations
        )
    # The schedule's robots so far are the acting ones, then the extra ones in turn.
    ids = [*acting, *(r for r in range(robots) if r not in set(acting))]
    ticks = []
    for tick in current.ticks:
        renamed = {ids[a.robot]: replace(a, robot=ids[a.robot]) for a in tick}
        ticks.append(tuple(renamed[r] for r in range(robots)))
    assignments = tuple(replace(a, robot=ids[a.robot]) for a in current.assignments)
    all_starts = [0] * robots
    for robot, start in enumerate(current_starts):
        all_starts[ids[robot]] = start
    kinds = (ActionKind.PICK, ActionKind.PLACE)
    working = {a.robot for tick in ticks for a in tick if a.kind in kinds}
    widened = replace(current, ticks=tuple(ticks), assignments=assignments)
    idle = tuple(r for r in range(robots) if r not in working)
    return Parked(widened, tuple(all_starts), idle, pauses)


def parking_candidates(
    problem: Problem, scheduling: Scheduling, starts: Sequence[int]
) -> list[int]:
    """Start tiles to try a parked robot on, best first: tiles no robot of ``scheduling``
    ever stands on and no move picks (it need not move at all), then the rest, by cell."""
    timeline = _Timeline(problem, scheduling.ticks, starts)
    free = [c for c in problem.start.cells if c not in timeline.at[0]]
    return sorted(free, key=lambda c: (c in timeline.last_stand or c in timeline.last_pick, c))
