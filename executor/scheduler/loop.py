"""The scheduler's tick loop: from a plan and k robots on start tiles to every robot's action,
tick by tick.

How it works (docs/executor.md has the full story and the guarantees); each concept has its
own module:

- the ground state: tiles, walkable tiles, picks under way, relay tiles (ground.py);
- the robots' state: phases, tracks, actions under way (runners.py);
- tasks are handed to the nearest free robots in plan order, and handed over again when a
  robot that is closer becomes free (target swapping, task_book.py);
- robots walk along space-time tracks planned with reservations (paths.py); a robot that holds
  a tile another robot must cross, or the tile to be picked, is asked to step out of the way
  (traffic.py);
- picks start in plan order; a pick starts only if the ground stays connected, every tile in
  flight can still be placed where it goes, and every tile being picked stays attached
  (pick_rules.py), so tiles may be carried by several robots at once;
- a carrier barred for good by a robot that cannot make way puts its tile down on a free cell
  beside it (a relay tile: in flight, on the ground, never walkable) and that robot picks it
  and carries it on, so robots get past each other on lines of tiles (relays.py);
- a robot whose decision changed nothing sleeps until something that decision read changes
  (sleepers.py);
- when no tile has been picked or placed for a long time the scheduler lets one robot fewer
  act on tasks, down to one; if even one acting robot makes no progress the robots block each
  other physically and the scheduler reports it (no schedule), so it always ends.

This module holds the loop itself: each tick the tasks are assigned (when something changed),
every free robot decides what to do, most urgent first, and the tick's actions are emitted.
Inside, cells are the workspace's flat indices; the actions it emits use ``(row, col)``.
"""

from __future__ import annotations

import enum
from collections import Counter
from collections.abc import Callable, Sequence

from tilebots.executor.check.pick_rules import order_allows, safe_to_pick
from tilebots.executor.core.records import Scheduling, SchedulingStatus
from tilebots.executor.core.tasks import Task
from tilebots.executor.scheduler.ground import Ground
from tilebots.executor.scheduler.relays import Relays
from tilebots.executor.scheduler.runners import Phase, Runner
from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.executor.scheduler.sleepers import Sleepers
from tilebots.executor.scheduler.stalls import Attempt, Stall, StallHook, StallSearches
from tilebots.executor.scheduler.task_book import TaskBook
from tilebots.executor.scheduler.traffic import Traffic
from tilebots.planner.move import Move
from tilebots.planner.problem import Problem
from tilebots.robots.model import UNIT_DURATIONS, Action, ActionKind, Durations


class Hold(enum.Enum):
    """What keeps a robot standing without an action on a tick (``Scheduler.held``)."""

    TIMED = "a wait planned into its track (letting another pass)"
    NO_TASK = "no task for it (the next moves are taken or held back)"
    RELAY = "relaying, or coming to take a relayed tile"
    CARRIER_AHEAD = "a carrier still has to cross the narrow passage ahead"
    WAY_TO_PICKUP = "robots standing still bar its way to the pickup"
    EARLIER_MOVES = "its move may not go ahead of earlier moves not yet picked"
    TILE_NOT_THERE = "its tile is still carried by an earlier move"
    ROBOT_ON_PICKUP = "a robot stands on its pickup"
    PICK_UNSAFE = "picking now would disconnect the tiles or strand a tile in flight"
    WAY_TO_DROPOFF = "robots bar the way to its dropoff"
    DROPOFF_TAKEN = "its dropoff still holds the tile picked from there"
    UNDECIDED = "none of the above (its decision led to no action)"


DEFAULT_SETTINGS = SchedulerSettings()
"""The settings of a scheduler given none."""

ONE_ACTING = "they block each other on the tiles even with one robot acting"
"""Why the scheduler reports BLOCKED (a joint search may say more, joint/search.py)."""


def blocked_message(problem: Problem, robots: int, move: Move, index: int, why: str) -> str:
    """The message of a BLOCKED attempt: which move, and ``why``."""
    cell = problem.workspace.cell
    return (
        f"{robots} robots cannot carry out move {index} (pickup {list(cell(move.pickup))}, "
        f"dropoff {list(cell(move.dropoff))}): {why}; use fewer robots"
    )


class Scheduler:
    """Builds the schedule of one plan for robots starting on ``starts`` (flat cells)."""

    def __init__(
        self,
        problem: Problem,
        moves: Sequence[Move],
        starts: Sequence[int],
        durations: Durations = UNIT_DURATIONS,
        settings: SchedulerSettings = DEFAULT_SETTINGS,
        out_of_time: Callable[[], str | None] | None = None,
        longest: int | None = None,
        *,
        on_stall: StallHook | None = None,
        attempt: Attempt | None = None,
    ) -> None:
        """``out_of_time`` says, at a stall, whether the caller's time budget is spent (and
        why, in words): then the attempt ends BLOCKED at once, without the fallbacks; with
        ``longest`` the run ends LONGER once the schedule has that many ticks; ``on_stall``
        is asked at a stall before any fallback (while ``settings`` allow a stall search);
        ``attempt`` carries on an attempt another scheduler began (:meth:`carrying_on`)."""
        self.problem = problem
        self.on_stall = on_stall
        self.out_of_time = out_of_time
        self.longest = longest
        self.moves = tuple(moves)
        self.starts = tuple(starts)
        self.workspace = problem.workspace
        self.durations = durations
        self.settings = settings
        self.ground = Ground(problem.start)
        self.book = TaskBook(moves, settings.swap_targets)
        self.runners = [Runner(robot, cell) for robot, cell in enumerate(starts)]
        count = len(self.runners)
        self.traffic = Traffic(
            self.ground,
            self.runners,
            self.book,
            durations,
            settings.search_budget,
            remember_failed=settings.shortcuts,
        )
        self.relay_patience = settings.relay_patience or (count + 4) * durations.longest
        self.relays = Relays(
            self.ground, self.runners, self.book, self.traffic, self.relay_patience
        )
        self.most_active = min(count, settings.max_active or count)
        self.active = self.most_active
        self.stall_ticks = settings.stall_ticks or (
            (4 * (len(problem.start) + count) + 40) * durations.longest
        )
        self.last_progress = 0
        self.completed_since_fallback = 0
        self.fallbacks = 0
        self.stall_searches = StallSearches()
        if attempt is not None:
            self.active = attempt.active
            self.completed_since_fallback = attempt.completed_since_fallback
            self.stall_searches = attempt.searches
        self.ticks: list[tuple[Action, ...]] = []
        self.waits = [Action.wait(r.robot) for r in self.runners]  # values: one per robot
        self.holding: list[Hold] = [Hold.UNDECIDED] * count
        """What held each robot at its last decision (a sleeping robot's still holds)."""
        self.held: Counter[Hold] = Counter()
        """Robot-ticks a robot stood waiting, by what held it (where robots wait and why)."""
        self.moves_to: dict[tuple[int, int], Action] = {}  # by robot and cell, made once
        self.sleepers = Sleepers(
            self.ground,
            self.traffic,
            self.relays,
            self.runners,
            self.relay_patience,
            enabled=settings.shortcuts,
        )

    @classmethod
    def carrying_on(
        cls, stall: Stall, problem: Problem, moves: Sequence[Move], starts: Sequence[int]
    ) -> Scheduler:
        """A scheduler of ``moves`` from ``problem``'s start with the robots on ``starts``
        that goes on as the attempt of ``stall``: the same settings, time budget, acting
        count, stall searches and hook."""
        return cls(
            problem,
            moves,
            starts,
            stall.durations,
            stall.settings,
            stall.out_of_time,
            on_stall=stall.hook,
            attempt=stall.attempt,
        )

    # The tick loop -------------------------------------------------------------------------

    def run(self) -> Scheduling:
        book, sleepers = self.book, self.sleepers
        tick = 0
        longest = self.longest
        while not book.finished:
            tick += 1
            if longest is not None and tick >= longest:
                return self._longer()
            if tick - self.last_progress > self.stall_ticks:
                # A stalled attempt is the dear kind (every robot searches every tick), so a
                # spent budget ends it here rather than after k fallbacks.
                late = self.out_of_time() if self.out_of_time is not None else None
                if late is not None:
                    return self._blocked(late)
                if self.on_stall is not None and self._may_rescue():
                    rescued = self.on_stall(self._stall())
                    if rescued is not None:
                        return rescued
                    self.stall_searches.misses += 1
                if self.active == 1:
                    return self._blocked()
                self.active -= 1
                self.fallbacks += 1
                self.completed_since_fallback = 0
                self.last_progress = tick
                book.reassign = True
            if book.reassign:
                book.assign(tick, self.runners, self.active, self.ground, self.traffic.stop)
            if self._has_decisions(tick):
                for runner in sorted(self.runners, key=self.traffic.priority):
                    if runner.free(tick) and not sleepers.asleep(runner, tick):
                        sleepers.decide(runner, tick, self._decide)
            self._emit(tick)
        return Scheduling(
            SchedulingStatus.FINISHED,
            tuple(self.ticks),
            tuple(book.assignments),
            f"{len(book)} moves in {len(self.ticks)} ticks",
            self.fallbacks,
            self.relays.count,
            tuple(book.order),
        )

    def _stall(self) -> Stall:
        assert self.on_stall is not None
        return Stall(
            self.problem,
            self.moves,
            self.starts,
            self.durations,
            self.settings,
            self.out_of_time,
            self.book.done.index(False),
            self.last_progress,
            tuple(self.ticks),
            tuple(self.book.assignments),
            self.fallbacks,
            Attempt(self.active, self.completed_since_fallback, self.stall_searches),
            self.on_stall,
        )

    def _may_rescue(self) -> bool:
        """Whether to try a joint search at this stall: one of a short plan with every robot
        free to act (the attempts with fewer acting robots would mostly repeat it), while the
        attempt's stall searches stay within their states in all."""
        settings = self.settings
        return (
            bool(settings.stall_search)
            and len(self.book) <= settings.stall_search_moves
            and self.stall_searches.misses < settings.stall_search_misses
            and self.most_active == len(self.runners)
        )

    def _longer(self) -> Scheduling:
        return Scheduling(
            SchedulingStatus.LONGER,
            (),
            tuple(self.book.assignments),
            f"stopped at {self.longest} ticks: a schedule as short is known",
            self.fallbacks,
            self.relays.count,
        )

    def _blocked(self, why: str = ONE_ACTING) -> Scheduling:
        index = self.book.done.index(False)
        task = self.book.tasks[index]
        move = Move(task.pickup, task.dropoff)
        return Scheduling(
            SchedulingStatus.BLOCKED,
            (),
            tuple(self.book.assignments),
            blocked_message(self.problem, len(self.runners), move, index, why),
            self.fallbacks,
            self.relays.count,
            stalled=index,
            why=why,
        )

    # Decisions -----------------------------------------------------------------------------

    def _has_decisions(self, tick: int) -> bool:
        """Whether some robot may decide something on ``tick``: one free to act that has a
        task, or that idles on a cell to keep clear. Most ticks the robots only walk their
        tracks or wait idle, and a robot that decides nothing changes nothing, so such a
        tick only plays the tracks out (this saves the decisions, nothing else)."""
        kept = None
        for runner in self.runners:
            if not runner.free(tick):
                continue
            if runner.phase is not Phase.IDLE or runner.meeting is not None:
                return True
            if kept is None:
                kept = self.traffic.kept_clear()
            if runner.cell in kept:
                return True
        return False

    def _decide(self, runner: Runner, tick: int) -> None:
        if runner.phase is Phase.CARRYING:
            self._decide_place(runner, tick)
        elif runner.phase in (Phase.FETCHING, Phase.COLLECTING):
            self._decide_pick(runner, tick)
        elif runner.meeting is not None:
            if runner.cell != runner.meeting.cell:
                self.traffic.route(runner, tick, {runner.meeting.cell: 0})
        elif runner.phase is Phase.IDLE and runner.cell in self.traffic.kept_clear():
            self.traffic.step_aside(runner, tick, {runner.cell}, self.traffic.kept_clear())

    def _decide_place(self, runner: Runner, tick: int) -> None:
        assert runner.task is not None
        dropoff = self.book.tasks[runner.task].dropoff
        stands = self.ground.stands(dropoff)
        if runner.cell in stands:
            runner.blocked = 0
            self._hold(runner, Hold.DROPOFF_TAKEN)
            if not self.ground.has_tile(dropoff):  # the tile picked from here has left
                self.traffic.start(runner, tick, ActionKind.PLACE, dropoff, Phase.PLACING)
            return
        if runner.relay is not None:
            self.relays.go(runner, tick)
            return
        targets = self.traffic.dropoff_stands(dropoff)
        if self.traffic.route(runner, tick, dict.fromkeys(targets, 0)):
            runner.blocked = 0
            return
        self._hold(runner, Hold.WAY_TO_DROPOFF)
        runner.blocked += 1
        if self.settings.relays and runner.blocked >= self.relay_patience:
            runner.relay = self.relays.plan(runner, dropoff)
            if runner.relay is not None:
                self.relays.go(runner, tick)
            else:
                self.relays.push(runner, tick, targets)

    def _decide_pick(self, runner: Runner, tick: int) -> None:
        assert runner.task is not None
        ground, book, traffic = self.ground, self.book, self.traffic
        if runner.phase is Phase.COLLECTING and self.relays.keep_promise(runner, tick):
            return
        task = book.tasks[runner.task]
        stands = book.pick_stands(task, ground)
        step = self.durations.move
        costs = ground.carry_costs(task.index, task.pickup, task.dropoff, stands, step)
        here = costs.get(runner.cell)
        if here is not None and self._best_here(runner.cell, here, costs, step):
            best = here  # no walk to another stand can make up for its carry
        else:
            table = ground.table(tuple(sorted(costs.items())), costs, step, lasting=True)
            best = table.get(runner.cell, here)
        if here is None or (best is not None and best < here):
            # Not next to the pickup yet, or another stand makes walk plus carry shorter.
            self._hold(runner, Hold.CARRIER_AHEAD)
            if not traffic.crosses_carriers(runner, tick, stands):
                routed = traffic.route(runner, tick, costs)
                self._hold(runner, Hold.WAY_TO_PICKUP if not routed else Hold.UNDECIDED)
                if here is None and runner.phase is Phase.COLLECTING:
                    runner.blocked = 0 if routed else runner.blocked + 1
                    if runner.blocked >= self.relay_patience and self.relays.pass_on(
                        runner, tick, stands
                    ):
                        return
            if here is None or runner.track.end >= tick:
                return  # on its way; a robot kept on its stand by the others picks from there
        if runner.phase is Phase.FETCHING:
            if task.index != book.next_pick and not book.may_jump(task, ground, self.runners):
                self._hold(runner, Hold.EARLIER_MOVES)
                return
            if not order_allows(task, book.done, ground.resting.values()):
                self._hold(runner, Hold.TILE_NOT_THERE)
                return
        on_tile = [r for r in self.runners if r.cell == task.pickup]
        if any(r.track.end >= tick and r.track.uses(task.pickup, tick - 1) for r in self.runners):
            traffic.until = tick + 1  # a robot on its way over the pickup, or off it
        if on_tile:
            self._hold(runner, Hold.ROBOT_ON_PICKUP)
            if on_tile[0].free(tick):
                rather = traffic.kept_clear() | set(stands)
                traffic.step_aside(on_tile[0], tick, {task.pickup}, rather)
            return
        if not self._safe_to_pick(task):
            self._hold(runner, Hold.PICK_UNSAFE)
        elif not self._may_carry(runner, task, tick):
            self._hold(runner, Hold.WAY_TO_DROPOFF)
        else:
            traffic.start(runner, tick, ActionKind.PICK, task.pickup, Phase.PICKING)
            ground.begin_pick(task.pickup, task.index)
            book.commit(task.index)
            book.reassign = True
            for other in self.runners:
                if other is not runner and other.track.uses(task.pickup, tick):
                    traffic.stop(other, tick)

    def _best_here(self, cell: int, here: int, costs: dict[int, int], step: int) -> bool:
        """Whether walk plus carry from the stand ``cell`` (its carry ``here``) is the least
        from it: each other stand costs at least its carry and the steps over to it."""
        width = self.workspace.width
        row, col = divmod(cell, width)
        for stand, cost in costs.items():
            if stand != cell:
                other_row, other_col = divmod(stand, width)
                if cost + (abs(other_row - row) + abs(other_col - col)) * step < here:
                    return False
        return True

    def _safe_to_pick(self, task: Task) -> bool:
        """:func:`safe_to_pick` now, cached until a tile is picked or placed."""
        ground = self.ground
        key = ("safe", task.index)
        cache = ground.cached()
        if key not in cache:
            # Relay tiles are tiles being picked later: they too must stay attached.
            attached = (*ground.pending_picks, *ground.resting.values())
            dropoffs = self.book.flying_dropoffs(self.runners)
            cache[key] = safe_to_pick(
                self.workspace,
                ground.walkable,
                task.pickup,
                task.dropoff,
                attached,
                dropoffs,
                ground.connected,
            )
        return cache[key]

    def _may_carry(self, runner: Runner, task: Task, tick: int) -> bool:
        """Whether ``runner`` may pick: the way to the dropoff is clear, or it has been barred
        for ``relay_patience`` ticks and a relay will get the tile past the robot barring it
        (planned before the others are asked to make way again, which changes where they
        will stand)."""
        if self.settings.relays and runner.blocked >= self.relay_patience:
            relays = self.relays
            with self.ground.without(task.pickup):
                stands = self.traffic.dropoff_stands(task.dropoff)
                passed = relays.pass_on(runner, tick, stands)
                if not passed:
                    runner.relay = relays.plan(runner, task.dropoff)
                    if runner.relay is None:
                        relays.push(runner, tick, stands)
            if passed:
                return False
            if runner.relay is not None:
                return True
        if self.traffic.carry_is_clear(runner, task, tick):
            runner.blocked = 0
            return True
        runner.blocked += 1
        return False

    # Where robots wait and why -------------------------------------------------------------

    def _hold(self, runner: Runner, hold: Hold) -> None:
        self.holding[runner.robot] = hold

    def _held(self, runner: Runner, tick: int) -> Hold:
        """What holds ``runner``, standing without an action on ``tick``."""
        if runner.track.end >= tick:
            return Hold.TIMED  # a wait planned into its track, to let another pass
        if runner.phase is Phase.IDLE and runner.meeting is None:
            return Hold.NO_TASK
        if runner.phase is Phase.RELAYING or runner.meeting is not None:
            return Hold.RELAY
        return self.holding[runner.robot]

    # Output --------------------------------------------------------------------------------

    def _emit(self, tick: int) -> None:
        cell = self.workspace.cell
        waits, moves = self.waits, self.moves_to
        actions = []
        finished: list[Runner] = []
        for runner in self.runners:
            if runner.action is not None:
                kind, target = runner.action
                if runner.busy_until == tick:
                    actions.append(Action(runner.robot, kind, cell(target)))
                    finished.append(runner)
                else:
                    actions.append(waits[runner.robot])
                continue
            here = runner.track.at(tick)
            if here != runner.cell:
                move = moves.get((runner.robot, here))
                if move is None:
                    move = moves[runner.robot, here] = Action(
                        runner.robot, ActionKind.MOVE, cell(here)
                    )
                actions.append(move)
                runner.cell = here
            else:
                actions.append(waits[runner.robot])
                self.held[self._held(runner, tick)] += 1
        for runner in finished:
            self._finish_action(runner, tick)
        self.ticks.append(tuple(actions))

    def _finish_action(self, runner: Runner, tick: int) -> None:
        """``runner``'s pick or place takes effect on ``tick``."""
        assert runner.action is not None and runner.task is not None
        kind, target = runner.action
        runner.action = None
        if runner.phase is Phase.RELAYING:
            # Relays are not progress: a tile handed to and fro ends in a stall fallback.
            self.relays.hand_over(runner, target, tick)
            return
        if kind is ActionKind.PLACE or runner.task not in self.relays.relayed:
            self.last_progress = tick
        if kind is ActionKind.PICK:
            self.ground.end_pick(target)
            runner.carrying = True
            runner.phase = Phase.CARRYING
            return
        self.ground.place(target)
        self.book.complete(runner.task)
        runner.carrying = False
        runner.phase = Phase.IDLE
        runner.task = None
        self.book.reassign = True
        self.completed_since_fallback += 1
        if self.active < self.most_active and self.completed_since_fallback >= 2 * len(
            self.runners
        ):
            self.active += 1
            self.completed_since_fallback = 0
