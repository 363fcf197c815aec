"""Anytime plan improvement: large-neighbourhood search with exact windows.

Given any valid plan, cut it at moves ``i`` and ``j``, and solve the *window* exactly: the
cheapest move sequence from configuration ``S_i`` (robot where the plan has it before move
``i``) to ``S_j``, its cost counting the walk to the next pickup ``P_j`` from wherever the
new window leaves the robot (the rest of the plan is untouched, so that walk is the only
cost outside the window that depends on it). The window is searched by A* over
``(configuration, robot cell)`` states (:func:`solve_window`, the exact solver's search of
:mod:`planner.astar`) restricted to a neighbourhood of cells: the cells the window touches
(re-ordering, re-matching which tile goes where, dropping detours) and, in a wider pass, the
free cells around them (other drop cells and walks). With no restriction a window over a
whole plan is the exact solver's problem, and it finds the same optimum (the tests check
that on tiny maps).

A window's new sequence replaces the old one only when strictly cheaper, and it ends in the
very configuration the old one did, so every intermediate plan is valid and the cost never
rises. The windows are drawn from a seeded generator: the same seed and the same budget of
windows (``MaxIterations``) give the same plan; a time limit or a cancel stops the sequence
early and returns the best plan so far (the plan in hand, always valid).
"""

from __future__ import annotations

import dataclasses
import math
import random
import time
from dataclasses import asdict, dataclass
from typing import Any

from tilebots.planner.astar import SearchResult, SearchStatus
from tilebots.planner.bounds import total_lower_bound
from tilebots.planner.configuration import Configuration
from tilebots.planner.cost import sequence_cost, step_cost
from tilebots.planner.interface import (
    Planner,
    PlannerBase,
    PlannerResult,
    PlannerStatus,
    ProgressCallback,
)
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.termination import (
    AsOf,
    Cancel,
    Progress,
    StopReason,
    Termination,
    TimeLimit,
)
from tilebots.planner.window import solve_window
from tilebots.planner.workspace import Workspace


@dataclass(frozen=True)
class ImproverSettings:
    """The knobs of the large-neighbourhood search.

    - ``seed``: drives the choice of windows; same seed, same sequence of windows.
    - ``min_window``/``max_window``: moves per window in the first round (a window of ``w``
      moves is replaced by any number of moves); each later round widens by 2 moves.
    - ``window_expanded``: A* states one window may expand before it is given up, in the
      first round; a round after one where a search gave up quadruples it (to 256x at most).
    - ``ring``: how many rings of free cells around the touched cells the wide pass adds.

    The termination condition is looked at before every window and every 128 expansions
    inside one, so a time limit is honoured closely.
    """

    seed: int = 0
    min_window: int = 2
    max_window: int = 6
    window_expanded: int = 1_000
    ring: int = 1

    def __post_init__(self) -> None:
        if not 1 <= self.min_window <= self.max_window:
            raise ValueError(
                f"windows need 1 <= min_window <= max_window, got {self.min_window} and "
                f"{self.max_window}"
            )
        if self.window_expanded < 1 or self.ring < 0:
            raise ValueError("window_expanded must be >= 1 and ring >= 0")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class _Trace:
    """The plan in hand, with the configuration, robot cell and step cost before each move."""

    def __init__(self, problem: Problem, moves: tuple[Move, ...]) -> None:
        self.problem = problem
        self.set(moves)

    def set(self, moves: tuple[Move, ...]) -> None:
        self.moves = moves
        configs = [self.problem.start]
        robots: list[int | None] = [self.problem.robot_start]
        costs: list[int] = []
        _walk(configs, robots, costs, moves)
        self.configs, self.robots, self.costs = configs, robots, costs
        self.total = sum(costs)

    def splice(self, i: int, j: int, window: tuple[Move, ...]) -> None:
        """Moves ``i .. j-1`` replaced by ``window``, which ends in the same configuration:
        only the window and the next move's pickup walk are costed again (a whole new
        trace costs a walk per move: seconds on a plan of thousands of moves)."""
        configs, robots, costs = self.configs[: i + 1], self.robots[: i + 1], self.costs[:i]
        _walk(configs, robots, costs, window)
        assert configs[-1].bits == self.configs[j].bits  # a window ends where the old one did
        if j < len(self.moves):
            costs.append(sum(step_cost(configs[-1], robots[-1], self.moves[j])))
            configs.extend(self.configs[j + 1 :])
            robots.extend(self.robots[j + 1 :])
            costs.extend(self.costs[j + 1 :])
        self.moves = self.moves[:i] + window + self.moves[j:]
        self.configs, self.robots, self.costs = configs, robots, costs
        self.total = sum(costs)

    def window_cost(self, i: int, j: int) -> int:
        """What moves ``i .. j-1`` cost, the pickup walk of move ``j`` included."""
        cost = sum(self.costs[i:j])
        if j < len(self.moves):
            config, robot = self.configs[j], self.robots[j]
            cost += step_cost(config, robot, self.moves[j])[0]
        return cost

    def touched(self, i: int, j: int) -> int:
        cells = 0
        for move in self.moves[i:j]:
            cells |= 1 << move.pickup | 1 << move.dropoff
        return cells


def _walk(
    configs: list[Configuration],
    robots: list[int | None],
    costs: list[int],
    moves: tuple[Move, ...],
) -> None:
    """Append the states after ``moves`` (from the last of ``configs`` and ``robots``) and
    the step cost of each move."""
    config, robot = configs[-1], robots[-1]
    for move in moves:
        costs.append(sum(step_cost(config, robot, move)))
        config = config.moved(move.pickup, move.dropoff)
        robot = move.dropoff
        configs.append(config)
        robots.append(robot)


def grow(workspace: Workspace, cells: int, rings: int) -> int:
    """``cells`` and the free cells within ``rings`` steps of them."""
    neighbours = workspace.neighbours
    for _ in range(rings):
        around = cells
        bits = cells
        while bits:
            low = bits & -bits
            for nb in neighbours[low.bit_length() - 1]:
                around |= 1 << nb
            bits ^= low
        cells = around
    return cells


class Improver:
    """The anytime improver: ``improve(problem, plan, termination)`` returns a plan at most
    as expensive, valid whenever the input was (see the module docstring)."""

    name = "improve"

    def __init__(self, settings: ImproverSettings | None = None) -> None:
        self.settings = settings or ImproverSettings()

    def improve(
        self,
        problem: Problem,
        plan: Plan,
        termination: Termination,
        progress: ProgressCallback | None = None,
        bound: int | None = None,
    ) -> PlannerResult:
        """Improve ``plan`` (valid for ``problem``) until ``termination`` (started by the
        caller) fires, the plan meets the total lower bound, or every window of every width
        was tried without a gain (``stall``)."""
        settings = self.settings
        began = time.perf_counter()
        problem = problem.with_robot_start(plan.robot_start)  # costs as the plan counts them
        rng = random.Random(settings.seed)
        trace = _Trace(problem, plan.moves)
        first = trace.total
        if bound is None:
            bound = total_lower_bound(problem, problem.robot_start)
        windows = accepted = expanded = 0
        history = [[0, first]]
        stop = StopReason.STALL
        # Work list: every (start, width) pair, in a seeded order, rebuilt after each gain.
        # A window is fully determined by its signature (the states at both ends, the next
        # pickup, its moves): one proven to hold nothing cheaper is never searched again, one
        # given up is retried only with a larger state cap. When the list runs out, the next
        # round widens the windows by 2 moves and, if any search gave up, quadruples the cap.
        tried: dict[tuple, float] = {}
        cap, widest = settings.window_expanded, settings.max_window
        gave_up = False
        pending = self._schedule(len(trace.moves), widest, rng)
        while True:
            if trace.total <= bound:
                stop = StopReason.BOUND_MET
                break
            seen = Progress(
                iterations=windows,
                best_cost=trace.total,
                elapsed=time.perf_counter() - began,
                expanded=expanded,
            )
            reason = termination.reason(seen)
            if reason is not None:
                stop = reason
                break
            if not pending:
                grown = widest < len(trace.moves)
                widest = min(widest + 2, max(len(trace.moves), settings.max_window))
                if gave_up and cap < settings.window_expanded * 256:
                    cap, grown = cap * 4, True
                if not grown:
                    break
                gave_up = False
                pending = self._schedule(len(trace.moves), widest, rng)
                continue
            i, width = pending.pop()
            j = min(i + width, len(trace.moves))
            after = trace.moves[j].pickup if j < len(trace.moves) else None
            signature = (
                trace.configs[i].bits,
                trace.robots[i],
                trace.configs[j].bits,
                after,
                trace.moves[i:j],
            )
            if i >= j or tried.get(signature, -1) >= cap:
                continue
            windows += 1
            old = trace.window_cost(i, j)
            # inside the window, the condition is asked as of the progress just looked at
            found, complete = self._window(trace, i, j, AsOf(termination, seen), old, cap)
            expanded += found.expanded
            if found.status is not SearchStatus.FOUND:
                tried[signature] = math.inf if complete else cap
                gave_up |= not complete
            else:
                before = trace.total
                trace.splice(i, j, found.moves)
                assert trace.total == before - old + found.cost  # the splice is exact
                accepted += 1
                history.append([windows, trace.total])
                if progress is not None:
                    progress(
                        Progress(
                            iterations=windows,
                            best_cost=trace.total,
                            elapsed=time.perf_counter() - began,
                            expanded=expanded,
                        )
                    )
                pending = self._schedule(len(trace.moves), widest, rng)
        improved = Plan(trace.moves, plan.robot_start)
        cost = sequence_cost(problem.start, problem.robot_start, improved.moves)
        stats = {
            "start_cost": first,
            "windows": windows,
            "accepted": accepted,
            "expanded": expanded,
            "widest": widest,
            "state_cap": cap,
            "seconds": round(time.perf_counter() - began, 6),
            "improve_history": history,
        }
        status = PlannerStatus.OPTIMAL if cost.total <= bound else PlannerStatus.SOLVED
        return PlannerResult(status, improved, cost, "", settings.as_dict(), stats, stop)

    def _window(
        self, trace: _Trace, i: int, j: int, termination: Termination, upper: int, cap: int
    ) -> tuple[SearchResult, bool]:
        """Moves ``i .. j-1`` solved exactly over the touched cells and the ring around them
        (when that search expands ``cap`` states, over the touched cells alone); only a window
        cheaper than ``upper`` is returned. The flag: the widest search ran to its end."""
        settings = self.settings
        workspace = trace.problem.workspace
        touched = trace.touched(i, j)
        after = None
        if j < len(trace.moves):
            after = trace.moves[j].pickup
            touched |= 1 << after
        expanded = 0
        complete = True
        for rings in sorted({settings.ring, 0}, reverse=True):
            found = solve_window(
                workspace,
                trace.configs[i],
                trace.robots[i],
                trace.configs[j],
                next_pickup=after,
                allowed=grow(workspace, touched, rings),
                max_expanded=cap,
                termination=termination,
                upper=upper,
            )
            expanded += found.expanded
            if found.status.finished:
                break  # found, or proven: nothing cheaper in the wider neighbourhood either
            complete = False
        return dataclasses.replace(found, expanded=expanded), complete

    def _schedule(self, length: int, widest: int, rng: random.Random) -> list[tuple[int, int]]:
        """Every window to try, popped from the end: narrow windows first, up to ``widest``
        moves, each width's starts in a seeded order."""
        settings = self.settings
        order: list[tuple[int, int]] = []
        for width in range(settings.min_window, widest + 1):
            starts = list(range(max(1, length - width + 1)))
            rng.shuffle(starts)
            order.extend((i, width) for i in starts)
        order.reverse()
        return order


class ImprovingPlanner(PlannerBase):
    """Any planner followed by the improver for ``seconds`` (``plan ... --improve S``): the
    planner runs under the caller's termination, the improver under its own clock (and the
    cancel). A planner without a plan, or with a proven optimal one, is returned as it is."""

    def __init__(
        self, planner: Planner, seconds: float, settings: ImproverSettings | None = None
    ) -> None:
        if not seconds >= 0:
            raise ValueError(f"the improvement time must be >= 0 seconds, got {seconds}")
        self.planner = planner
        self.seconds = seconds
        self.improver = Improver(settings)
        self.name = planner.name

    def settings(self) -> dict[str, Any]:
        return dict(self.planner.settings()) | {
            "improve": {"seconds": self.seconds} | self.improver.settings.as_dict()
        }

    def cancel(self) -> None:
        self.planner.cancel()
        super().cancel()

    def _solve(
        self, problem: Problem, termination: Termination, progress: ProgressCallback | None
    ) -> PlannerResult:
        first = self.planner.solve(problem, termination, progress)
        if first.status is not PlannerStatus.SOLVED or first.plan is None:
            # no plan, or one proven optimal: nothing to improve
            return dataclasses.replace(first, settings=self.settings())
        assert self._cancel_token is not None  # set by PlannerBase.solve while running
        clock = TimeLimit(self.seconds).started() | Cancel(self._cancel_token)
        better = self.improver.improve(problem, first.plan, clock, progress)
        stats = dict(first.stats) | {"improve": dict(better.stats)}
        return PlannerResult(
            better.status,
            better.plan,
            better.cost,
            first.message,
            self.settings(),
            stats,
            better.stop,
        )
