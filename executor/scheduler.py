"""The scheduler: from a plan and k robots on start tiles to every robot's action, tick by tick.

How it works (docs/executor.md has the full story and the guarantees):

- tasks are handed to the nearest free robots in plan order, and handed over again when a
  robot that is closer becomes free (target swapping);
- robots walk along space-time tracks planned with reservations (paths.py); a robot that holds
  a tile another robot must cross, or the tile to be picked, is asked to step out of the way;
- picks start in plan order; a pick starts only if the ground stays connected, every tile in
  flight can still be placed where it goes, and every tile being picked stays attached
  (``_safe_to_pick``), so tiles may be carried by several robots at once;
- when no tile has been picked or placed for a long time the scheduler lets one robot fewer
  act on tasks, down to one; if even one acting robot makes no progress the robots block each
  other physically and the scheduler reports it (no schedule), so it always ends.

Inside, cells are the workspace's flat indices; the actions it emits use ``(row, col)``.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from executor.paths import Reservations, Track, distances_to, plan_path, walk
from executor.simulator import Assignment
from executor.tasks import Task, tasks_of
from planner.configuration import Configuration, cells_of, is_connected_bits, tile_distances
from planner.move import Move, check_move
from planner.problem import Problem
from robots.model import UNIT_DURATIONS, Action, ActionKind, Durations


class Phase(enum.Enum):
    """What a robot is doing about its task."""

    IDLE = "idle"
    FETCHING = "fetching"
    """Walking to, or waiting on, a tile next to its task's pickup."""
    PICKING = "picking"
    CARRYING = "carrying"
    PLACING = "placing"


IN_FLIGHT = (Phase.PICKING, Phase.CARRYING, Phase.PLACING)


class SchedulingStatus(enum.Enum):
    FINISHED = "finished"
    BLOCKED = "blocked"
    """The robots kept each other from moving even with one robot acting on tasks."""


@dataclass(frozen=True)
class SchedulerSettings:
    """How the scheduler works.

    ``max_active`` caps the robots acting on tasks at once (``None``: all of them; the others
    only step out of the way); ``swap_targets`` lets a closer free robot take over a task not
    yet picked; ``stall_ticks`` is how long without a pick or a place counts as a stall
    (``None``: ``(4 (n + k) + 40)`` times the longest action); ``search_budget`` caps the
    states one space-time search may expand.
    """

    max_active: int | None = None
    swap_targets: bool = True
    stall_ticks: int | None = None
    search_budget: int = 50_000


@dataclass(frozen=True)
class Scheduling:
    """What the scheduler produced; ``ticks`` is empty unless the status is FINISHED."""

    status: SchedulingStatus
    ticks: tuple[tuple[Action, ...], ...]
    assignments: tuple[Assignment, ...]
    message: str
    fallbacks: int
    """How many times a stall made one robot fewer act on tasks."""


class _Runner:
    """The scheduler's mutable view of one robot."""

    __slots__ = (
        "action",
        "busy_until",
        "carrying",
        "cell",
        "phase",
        "robot",
        "stuck_until",
        "task",
        "track",
    )

    def __init__(self, robot: int, cell: int) -> None:
        self.robot = robot
        self.cell = cell
        self.track = Track.hold(0, cell)
        self.carrying = False
        self.task: int | None = None
        self.phase = Phase.IDLE
        self.action: tuple[ActionKind, int] | None = None
        self.busy_until = 0
        # After a failed attempt to step aside, when to try again: a robot boxed in now is
        # rarely free a tick later, and each attempt is a full search.
        self.stuck_until = 0

    def free(self, tick: int) -> bool:
        """Whether the robot may be given something to do on ``tick``."""
        return self.action is None and self.track.end < tick


class Scheduler:
    """Builds the schedule of one plan for robots starting on ``starts`` (flat cells)."""

    def __init__(
        self,
        problem: Problem,
        moves: Sequence[Move],
        starts: Sequence[int],
        durations: Durations = UNIT_DURATIONS,
        settings: SchedulerSettings = SchedulerSettings(),
    ) -> None:
        self.workspace = problem.workspace
        self.neighbours = self.workspace.neighbours
        self.durations = durations
        self.settings = settings
        self.tasks: tuple[Task, ...] = tasks_of(tuple(moves))
        self.done = [False] * len(self.tasks)
        self.done_count = 0
        self.ground = problem.start.bits
        # Tiles a robot may stand on and walk over: the ground minus tiles being picked.
        self.walkable = self.ground
        # The same as a mask over the flat cells, for the path searches.
        self.mask = bytearray(self.workspace.size)
        for cell in problem.start.cells:
            self.mask[cell] = 1
        self.pending_picks: dict[int, int] = {}
        self.moves = tuple(moves)
        self.committed = [False] * len(self.tasks)
        self.next_pick = 0  # the lowest task not yet picked
        self.version = 0  # counts pick decisions, picks and places, to cache what they change
        self.reorder_cache: dict[tuple[int, int], bool] = {}
        # Distance tables depend on the walkable tiles only, which change with `version`.
        self.tables: dict[object, Any] = {}
        self.tables_version = 0
        self.runners = [_Runner(robot, cell) for robot, cell in enumerate(starts)]
        count = len(self.runners)
        self.most_active = min(count, settings.max_active or count)
        self.active = self.most_active
        self.stall_ticks = settings.stall_ticks or (
            (4 * (len(problem.start) + count) + 40) * durations.longest
        )
        self.reassign = True
        self.last_progress = 0
        self.completed_since_fallback = 0
        self.fallbacks = 0
        self.assignments: list[Assignment] = []
        # Routes robots have asked others to clear, by robot: robots with less urgent work
        # may cross them but not stop on them, or they would be sent off again and again.
        self.claims: dict[int, set[int]] = {}
        self.ticks: list[tuple[Action, ...]] = []

    # The tick loop -------------------------------------------------------------------------

    def run(self) -> Scheduling:
        tick = 0
        while self.done_count < len(self.tasks):
            tick += 1
            if tick - self.last_progress > self.stall_ticks:
                if self.active == 1:
                    return self._blocked()
                self.active -= 1
                self.fallbacks += 1
                self.completed_since_fallback = 0
                self.last_progress = tick
                self.reassign = True
            if self.reassign:
                self._assign(tick)
            for runner in sorted(self.runners, key=self._priority):
                if runner.free(tick):
                    self._decide(runner, tick)
            self._emit(tick)
        return Scheduling(
            SchedulingStatus.FINISHED,
            tuple(self.ticks),
            tuple(self.assignments),
            f"{len(self.tasks)} moves in {len(self.ticks)} ticks",
            self.fallbacks,
        )

    def _blocked(self) -> Scheduling:
        index = min(i for i, done in enumerate(self.done) if not done)
        task = self.tasks[index]
        cell = self.workspace.cell
        return Scheduling(
            SchedulingStatus.BLOCKED,
            (),
            tuple(self.assignments),
            f"{len(self.runners)} robots cannot carry out move {index} (pickup "
            f"{list(cell(task.pickup))}, dropoff {list(cell(task.dropoff))}): they block each "
            "other on the tiles even with one robot acting; use fewer robots",
            self.fallbacks,
        )

    def _priority(self, runner: _Runner) -> tuple[int, int, int]:
        rank = 0 if runner.phase in IN_FLIGHT else 1 if runner.phase is Phase.FETCHING else 2
        task = runner.task if runner.task is not None else len(self.tasks)
        return (rank, task, runner.robot)

    # Who does what -------------------------------------------------------------------------

    def _assign(self, tick: int) -> None:
        """Hand the next tasks not yet picked to the nearest robots not carrying."""
        self.reassign = False
        flying = sum(r.phase in IN_FLIGHT for r in self.runners)
        slots = max(self.active - flying, 0)
        upcoming = self._uncommitted(slots)
        candidates = [r for r in self.runners if r.phase in (Phase.IDLE, Phase.FETCHING)]
        # Distances reach across tiles still in flight: they will be there when it matters.
        landing = sum(1 << self.tasks[r.task].dropoff for r in self.runners if r.phase in IN_FLIGHT)
        chosen: dict[int, int] = {}
        for index in upcoming:
            if not candidates:
                break
            pickup = self.tasks[index].pickup
            around = self._cached().get(("around", pickup))
            if around is None:
                bits = self.walkable | landing | 1 << pickup
                around = self.tables["around", pickup] = tile_distances(
                    self.workspace, bits, pickup
                )

            def cost(runner: _Runner, index: int = index, around=around) -> tuple[int, int]:
                keep = runner.task == index
                if not self.settings.swap_targets:
                    return (0 if keep else 1, around.get(runner.cell, 1 << 30))
                # A robot already on its way keeps the task unless another is clearly closer.
                return (around.get(runner.cell, 1 << 30) - (2 if keep else 0), runner.robot)

            best = min(candidates, key=cost)
            candidates.remove(best)
            chosen[best.robot] = index
        for runner in self.runners:
            if runner.phase not in (Phase.IDLE, Phase.FETCHING):
                continue
            task = chosen.get(runner.robot)
            if task == runner.task:
                continue
            runner.task = task
            runner.phase = Phase.IDLE if task is None else Phase.FETCHING
            if task is not None:
                cell = self.workspace.cell
                t = self.tasks[task]
                self.assignments.append(
                    Assignment(tick, runner.robot, task, cell(t.pickup), cell(t.dropoff))
                )
            if runner.action is None and runner.track.end >= tick:
                self._reset(runner, tick)  # its walk led to the old task

    def _decide(self, runner: _Runner, tick: int) -> None:
        if runner.phase is Phase.CARRYING:
            self._decide_place(runner, tick)
        elif runner.phase is Phase.FETCHING:
            self._decide_pick(runner, tick)
        elif runner.phase is Phase.IDLE and runner.cell in self._upcoming_pickups():
            self._step_aside(runner, tick, {runner.cell}, self._upcoming_pickups())

    def _decide_place(self, runner: _Runner, tick: int) -> None:
        assert runner.task is not None
        dropoff = self.tasks[runner.task].dropoff
        stands = [c for c in self.neighbours[dropoff] if self.mask[c]]
        if runner.cell in stands:
            if not self.ground >> dropoff & 1:  # the tile picked from here has left
                self._start(runner, tick, ActionKind.PLACE, dropoff, Phase.PLACING)
            return
        self._route(runner, tick, dict.fromkeys(stands, 0))

    def _decide_pick(self, runner: _Runner, tick: int) -> None:
        assert runner.task is not None
        task = self.tasks[runner.task]
        stands = self._pick_stands(task)
        costs = self._stand_costs(task, stands)
        here = costs.get(runner.cell)
        best = self._table(tuple(sorted(costs.items())), costs).get(runner.cell, here)
        if here is None or (best is not None and best < here):
            # Not next to the pickup yet, or another stand makes walk plus carry shorter.
            if not self._crosses_carriers(runner, tick, stands):
                self._route(runner, tick, costs)
            if here is None or runner.track.end >= tick:
                return  # on its way; a robot kept on its stand by the others picks from there
        if task.index != self.next_pick and not self._may_jump(task):
            return
        if task.waits_for is not None and not self.done[task.waits_for]:
            return
        on_tile = [r for r in self.runners if r.cell == task.pickup]
        if on_tile:
            if on_tile[0].free(tick):
                self._step_aside(
                    on_tile[0], tick, {task.pickup}, self._upcoming_pickups() | set(stands)
                )
            return
        if self._safe_to_pick(task) and self._carry_is_clear(runner, task, tick):
            self._start(runner, tick, ActionKind.PICK, task.pickup, Phase.PICKING)
            self.pending_picks[task.pickup] = task.index
            self.walkable &= ~(1 << task.pickup)
            self.mask[task.pickup] = 0
            self.committed[task.index] = True
            while self.next_pick < len(self.tasks) and self.committed[self.next_pick]:
                self.next_pick += 1
            self.version += 1
            self.reassign = True
            for other in self.runners:
                if other is not runner and other.track.uses(task.pickup, tick):
                    self._reset(other, tick)

    def _crosses_carriers(self, runner: _Runner, tick: int, stands: list[int]) -> bool:
        """Whether walking to a stand would take ``runner`` through a narrow passage (tiles
        with at most two walkable neighbours) that a robot carrying a tile still has to cross.

        Robots cannot pass each other there; a robot fetching its next tile waits outside
        until the carrier is through, rather than meet it head-on in the passage.
        """
        carriers = [r for r in self.runners if r.phase in IN_FLIGHT and r is not runner]
        if not carriers:
            return False
        mask, neighbours = self.mask, self.neighbours
        key = ("narrow", runner.cell, tuple(stands))
        narrow = self._cached().get(key)
        if narrow is None:
            route = self._walk(runner.cell, stands) or []
            narrow = {c for c in route[1:] if sum(mask[nb] for nb in neighbours[c]) <= 2}
            self.tables[key] = narrow
        if not narrow:
            return False
        for carrier in carriers:
            assert carrier.task is not None
            dropoff = self.tasks[carrier.task].dropoff
            # A carrier on its way follows its track; one still waiting, its shortest walk.
            if carrier.track.end >= tick:
                ahead = carrier.track.cells[max(tick - 1 - carrier.track.start, 0) :]
            else:
                targets = [c for c in neighbours[dropoff] if mask[c]]
                ahead = self._walk(carrier.cell, targets) or []
            if narrow.intersection(ahead):
                return True
        return False

    def _pick_stands(self, task: Task) -> list[int]:
        stands = [c for c in self.neighbours[task.pickup] if self.mask[c]]
        # Do not wait on a tile an earlier task is about to pick.
        earlier = {
            self.tasks[i].pickup for i in range(self.next_pick, task.index) if not self.committed[i]
        }
        preferred = [c for c in stands if c not in earlier]
        return preferred or stands

    def _cached(self) -> dict[object, Any]:
        """The tables computed since the walkable tiles last changed."""
        if self.tables_version != self.version:
            self.tables.clear()
            self.tables_version = self.version
        return self.tables

    def _walk(
        self, start: int, targets: Sequence[int], held: frozenset[int] = frozenset()
    ) -> list[int] | None:
        """:func:`walk` over the walkable tiles minus ``held``, cached until they change."""
        key = ("walk", start, tuple(targets), held)
        cache = self._cached()
        if key not in cache:
            cache[key] = walk(self.neighbours, self.mask, start, targets, held)
        return cache[key]

    def _table(self, key: object, goals: dict[int, int]) -> dict[int, int]:
        """:func:`distances_to` ``goals`` over the walkable tiles, cached until they change."""
        table = self._cached().get(key)
        if table is None:
            table = distances_to(self.neighbours, self.mask, goals, self.durations.move)
            self.tables[key] = table
        return table

    def _stand_costs(self, task: Task, stands: list[int]) -> dict[int, int]:
        """Each stand's cost: the ticks of the carry that will follow from it."""
        cached = self._cached().get(("stands", task.index))
        if cached is not None:
            return cached
        mask = self.mask
        kept = mask[task.pickup]
        mask[task.pickup] = 0  # the carry goes over the tiles without the one carried
        targets = [c for c in self.neighbours[task.dropoff] if mask[c]]
        ahead = distances_to(self.neighbours, mask, dict.fromkeys(targets, 0), self.durations.move)
        mask[task.pickup] = kept
        costs = {s: ahead[s] for s in stands if s in ahead} or dict.fromkeys(stands, 0)
        self.tables["stands", task.index] = costs
        return costs

    def _upcoming_pickups(self) -> set[int]:
        return {self.tasks[i].pickup for i in self._uncommitted(len(self.runners) + 1)}

    def _uncommitted(self, count: int) -> list[int]:
        """The first ``count`` tasks not yet picked, in plan order."""
        found: list[int] = []
        index = self.next_pick
        while len(found) < count and index < len(self.tasks):
            if not self.committed[index]:
                found.append(index)
            index += 1
        return found

    def _may_jump(self, task: Task) -> bool:
        """Whether ``task`` may be picked before earlier tasks not yet picked.

        The scheduler keeps one invariant: the picks made so far, followed by the tasks not yet
        picked in plan order, form a valid move sequence. Moving ``task`` to the front of the
        tasks not yet picked keeps it if ``task`` and then the earlier ones are valid from the
        state all tiles in flight lead to: the set of tiles afterwards is the same as in plan
        order, so every later move stays valid. Only tasks close to the front may jump.
        """
        earlier = [i for i in range(self.next_pick, task.index) if not self.committed[i]]
        if len(earlier) > len(self.runners):
            return False
        key = (task.index, self.version)
        cached = self.reorder_cache.get(key)
        if cached is not None:
            return cached
        landing = sum(1 << self.tasks[r.task].dropoff for r in self.runners if r.phase in IN_FLIGHT)
        config = Configuration(self.workspace, self.walkable | landing)
        ok = True
        for index in (task.index, *earlier):
            move = self.moves[index]
            if check_move(config, move) is not None:
                ok = False
                break
            config = config.moved(move.pickup, move.dropoff)
        if len(self.reorder_cache) > 4096:
            self.reorder_cache.clear()
        self.reorder_cache[key] = ok
        return ok

    def _safe_to_pick(self, task: Task) -> bool:
        """:meth:`_safe_now`, cached until a tile is picked or placed."""
        key = ("safe", task.index)
        cache = self._cached()
        if key not in cache:
            cache[key] = self._safe_now(task)
        return cache[key]

    def _walkable_cells(self) -> tuple[int, ...]:
        """The walkable tiles, cached until they change."""
        cache = self._cached()
        if "cells" not in cache:
            cache["cells"] = cells_of(self.walkable)
        return cache["cells"]

    def _safe_now(self, task: Task) -> bool:
        """Whether picking now keeps the executor able to finish (the concurrency rule).

        After the pick the walkable tiles must stay connected, every tile still being picked
        must touch them (so the ground is connected at every tick whatever the order of the
        picks' last ticks), and every tile in flight, this one included, must have a walkable
        tile next to its dropoff (so it can always be placed). Places only add tiles, so the
        rule holds until the next pick.
        """
        rest = self.walkable & ~(1 << task.pickup)
        cells = cells_of(rest)
        if not cells or not is_connected_bits(self.workspace, rest, cells):
            return False
        neighbours = self.neighbours
        for cell in (*self.pending_picks, task.pickup):
            if not any(rest >> nb & 1 for nb in neighbours[cell]):
                return False
        dropoffs = [self.tasks[r.task].dropoff for r in self.runners if r.phase in IN_FLIGHT]
        for cell in (*dropoffs, task.dropoff):
            if not any(rest >> nb & 1 for nb in neighbours[cell]):
                return False
        return True

    def _start(self, runner: _Runner, tick: int, kind: ActionKind, cell: int, phase: Phase) -> None:
        self.claims.pop(runner.robot, None)
        runner.action = (kind, cell)
        runner.busy_until = tick + self.durations.of(kind) - 1
        runner.phase = phase
        runner.track = Track.hold(tick - 1, runner.cell)

    # Motion --------------------------------------------------------------------------------

    def _route(self, runner: _Runner, tick: int, goals: dict[int, int]) -> None:
        """Give ``runner`` a track to the cheapest goal, or make way for it."""
        rank = self._priority(runner)
        claimed = [
            cells
            for robot, cells in self.claims.items()
            if robot != runner.robot and self._priority(self.runners[robot]) < rank
        ]
        if claimed:
            goals = {c: v for c, v in goals.items() if not any(c in cells for cells in claimed)}
        if not goals:
            return
        others = [r for r in self.runners if r is not runner]
        held = frozenset(r.track.final for r in others)
        # Past every other track the other robots stand still: if the goal cannot be reached
        # around their last cells, no timing helps, and the robots in the way must move.
        if self._walk(runner.cell, sorted(goals), held) is None:
            self._clear_way(runner, tick, goals)
            return
        track = self._search(runner, tick, goals, others, key=tuple(sorted(goals.items())))
        if track is not None:
            runner.track = track
            self.claims.pop(runner.robot, None)

    def _search(
        self,
        runner: _Runner,
        tick: int,
        goals: dict[int, int],
        others: list[_Runner],
        key: object = None,
    ) -> Track | None:
        """A space-time search; ``key`` names ``goals`` to reuse their distance table."""
        reservations = Reservations([r.track for r in others], tick - 1)
        heuristic = None if key is None else self._table(key, goals)
        return plan_path(
            self.neighbours,
            self.mask,
            runner.cell,
            tick - 1,
            goals,
            reservations,
            self.durations.move,
            self.settings.search_budget,
            heuristic,
        )

    def _carry_is_clear(self, runner: _Runner, task: Task, tick: int) -> bool:
        """Whether, once the tile is picked, the other robots leave the carrier a way to the
        dropoff; if not, they are asked to clear it first, while the tile still gives them
        room (on a structure that the pick turns into a line they could not pass later)."""
        held = frozenset(r.track.final for r in self.runners if r is not runner)
        key = ("carry", runner.cell, task.index, held)
        cache = self._cached()
        if key not in cache:
            mask = self.mask
            mask[task.pickup] = 0
            targets = [c for c in self.neighbours[task.dropoff] if mask[c]]
            clear = walk(self.neighbours, mask, runner.cell, targets, held) is not None
            cache[key] = (
                clear,
                None if clear else walk(self.neighbours, mask, runner.cell, targets),
            )
            mask[task.pickup] = 1
        clear, route = cache[key]
        if route is not None:
            self._clear_route(runner, tick, set(route) | {task.pickup})
        return clear

    def _clear_way(self, runner: _Runner, tick: int, goals: dict[int, int]) -> None:
        """Ask the robots standing on the way (ignoring robots) to step aside."""
        route = self._walk(runner.cell, sorted(goals))
        if route is not None:
            self._clear_route(runner, tick, set(route))

    def _clear_route(self, runner: _Runner, tick: int, avoid: set[int]) -> None:
        """Robots on ``avoid`` with less urgent work step off it; ``runner`` backs off
        itself to let out one that cannot."""
        self.claims[runner.robot] = avoid
        rank = self._priority(runner)
        for other in sorted(self.runners, key=self._priority, reverse=True):
            # Only robots with less urgent work make way; a carrier is never sent off by a
            # robot fetching a later task.
            if other is runner or not other.free(tick) or other.cell not in avoid:
                continue
            if self._priority(other) < rank:
                continue
            moved = self._step_aside(other, tick, avoid, self._upcoming_pickups())
            if not moved:
                self._yield_to(runner, other, tick, avoid)

    def _yield_to(self, runner: _Runner, blocked: _Runner, tick: int, avoid: set[int]) -> None:
        """``blocked`` cannot leave ``runner``'s way because ``runner`` (or a robot behind it)
        is in its way: ``runner`` backs off the walk ``blocked`` would take out of the way."""
        held = {r.track.final for r in self.runners if r is not runner and r is not blocked}
        outside = [c for c in self._walkable_cells() if c not in avoid]
        escape = walk(self.neighbours, self.mask, blocked.cell, outside, held)
        if escape is None or not runner.free(tick):
            return
        if self._step_aside(runner, tick, set(escape), set()):
            # Now that the way out is opening, the blocked robot can plan to take it.
            blocked.stuck_until = 0
            self._step_aside(blocked, tick, avoid, self._upcoming_pickups())

    def _step_aside(self, runner: _Runner, tick: int, avoid: set[int], rather: set[int]) -> bool:
        """Move ``runner`` to the nearest tile outside ``avoid``, preferring tiles outside
        ``rather`` (pickups soon due: standing there would only mean stepping aside again)."""
        if runner.stuck_until > tick:
            return False
        penalty = 2 * self.ground.bit_count() * self.durations.move
        mask, neighbours = self.mask, self.neighbours
        # Dead ends and passages trap robots (and dead ends are the leaves picked next):
        # a few steps more to wait where the tiles are wide are worth it.
        narrow = 6 * self.durations.move
        goals = {}
        for c in self._walkable_cells():
            if c in avoid:
                continue
            degree = sum(mask[nb] for nb in neighbours[c])
            goals[c] = (penalty if c in rather else 0) + narrow * max(3 - degree, 0)
        others = [r for r in self.runners if r is not runner]
        track = self._search(runner, tick, goals, others)
        if track is None:
            runner.stuck_until = tick + 2
            return False
        runner.track = track
        return True

    def _reset(self, runner: _Runner, tick: int) -> None:
        """Stop ``runner`` where it stands; robots whose tracks cross that cell stop too."""
        runner.track = Track.hold(tick - 1, runner.cell)
        for other in self.runners:
            if other is not runner and other.track.uses(runner.cell, tick):
                self._reset(other, tick)

    # Output --------------------------------------------------------------------------------

    def _emit(self, tick: int) -> None:
        cell = self.workspace.cell
        actions = []
        finished: list[_Runner] = []
        for runner in self.runners:
            if runner.action is not None:
                kind, target = runner.action
                if runner.busy_until == tick:
                    actions.append(Action(runner.robot, kind, cell(target)))
                    finished.append(runner)
                else:
                    actions.append(Action.wait(runner.robot))
                continue
            here = runner.track.at(tick)
            if here != runner.cell:
                actions.append(Action(runner.robot, ActionKind.MOVE, cell(here)))
                runner.cell = here
            else:
                actions.append(Action.wait(runner.robot))
        for runner in finished:
            assert runner.action is not None and runner.task is not None
            kind, target = runner.action
            runner.action = None
            self.last_progress = tick
            if kind is ActionKind.PICK:
                self.ground &= ~(1 << target)
                del self.pending_picks[target]
                self.version += 1  # the pick rule depends on the tiles still being picked
                runner.carrying = True
                runner.phase = Phase.CARRYING
            else:
                self.ground |= 1 << target
                self.walkable |= 1 << target
                self.mask[target] = 1
                self.done[runner.task] = True
                self.done_count += 1
                self.version += 1
                runner.carrying = False
                runner.phase = Phase.IDLE
                runner.task = None
                self.reassign = True
                self.completed_since_fallback += 1
                if self.active < self.most_active and self.completed_since_fallback >= 2 * len(
                    self.runners
                ):
                    self.active += 1
                    self.completed_since_fallback = 0
        self.ticks.append(tuple(actions))
