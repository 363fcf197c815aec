"""Global planners made of a local planner applied until ``S == G`` (paper Sec. V-A): GLC
(complete, Theorem 1) and MWPMexpand (can get stuck: no move, a repeated configuration, or the
step cap, each reported as ``stuck`` with the reason)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from tilebots.planner.configuration import Configuration
from tilebots.planner.cost import sequence_cost
from tilebots.planner.interface import (
    LocalPlanner,
    PlannerBase,
    PlannerResult,
    PlannerStatus,
    ProgressCallback,
)
from tilebots.planner.move import Move, check_move
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.registry import PlannerOptions, make_local_planner
from tilebots.planner.termination import Progress, StopReason, Termination


@dataclass(frozen=True)
class Walk:
    """The moves a local planner made from ``start`` toward ``target``, and how it ended
    (``stop``: the termination's reason when it cut the walk short)."""

    status: PlannerStatus
    moves: tuple[Move, ...]
    end: Configuration
    message: str = ""
    stop: StopReason = StopReason.COMPLETED


def default_step_cap(problem: Problem) -> int:
    """Generous for GLC, which needs at most the S-G gap plus ``n`` moves (Theorem 1)."""
    return 4 * (problem.workspace.size + len(problem.start))


def walk(
    local: LocalPlanner,
    start: Configuration,
    target: Configuration,
    max_steps: int,
    termination: Termination | None = None,
) -> Walk:
    """Apply ``local`` from ``start`` until ``target``, no move, a repeat, or the cap."""
    config = start
    moves: list[Move] = []
    seen = {config.bits}
    # Valid moves keep a connected structure connected: rule 1 is then asked of the pickup's
    # neighbourhood only (check_move's ``connected``).
    connected = start.is_connected()
    while config.bits != target.bits:
        if len(moves) >= max_steps:
            return Walk(
                PlannerStatus.STUCK, tuple(moves), config, f"step cap of {max_steps} moves reached"
            )
        # Asked before every move: a step of MWPMexpand at n = 1,000 takes a matching, so
        # asking every 64 moves overran a 30 s clock by 20 s.
        if termination is not None:
            reason = termination.reason(Progress(iterations=len(moves)))
            if reason is not None:
                return Walk(
                    PlannerStatus.TIMEOUT,
                    tuple(moves),
                    config,
                    f"the termination condition stopped it ({reason.value})",
                    reason,
                )
        move = local.step(config, target)
        if move is None:
            return Walk(
                PlannerStatus.STUCK, tuple(moves), config, f"no valid move after {len(moves)} moves"
            )
        rule = check_move(config, move, connected)
        if rule is not None:  # a planner bug, never a user error
            raise AssertionError(f"{local.name} proposed an invalid move: {rule.value}")
        config = config.moved(move.pickup, move.dropoff)
        moves.append(move)
        if config.bits in seen:
            return Walk(
                PlannerStatus.STUCK,
                tuple(moves),
                config,
                f"configuration repeated after {len(moves)} moves",
            )
        seen.add(config.bits)
    return Walk(PlannerStatus.SOLVED, tuple(moves), config)


class IteratedPlanner(PlannerBase):
    """A local planner used as a global planner."""

    def __init__(self, local: LocalPlanner, max_steps: int | None = None) -> None:
        self.local = local
        self.name = local.name
        self.max_steps = max_steps

    def settings(self) -> dict[str, Any]:
        return {"local": self.local.name, "max_steps": self.max_steps}

    def _solve(
        self, problem: Problem, termination: Termination, progress: ProgressCallback | None
    ) -> PlannerResult:
        began = time.perf_counter()
        cap = self.max_steps or default_step_cap(problem)
        # The bounds are due once the plan is found (its optimality check, the plan file);
        # computed first, their distances among S0 ^ G answer most of the local planner's
        # geodesic questions without a BFS (Workspace.geodesic_block).
        problem.start_bound  # noqa: B018 (computed for its side effect, then kept)
        outcome = walk(self.local, problem.start, problem.goal, cap, termination)
        elapsed = time.perf_counter() - began
        stats = {"steps": len(outcome.moves), "seconds": round(elapsed, 6)}
        if outcome.status is not PlannerStatus.SOLVED:
            return PlannerResult(
                outcome.status, None, None, outcome.message, self.settings(), stats, outcome.stop
            )
        plan = Plan(outcome.moves, problem.robot_start)
        cost = sequence_cost(problem.start, problem.robot_start, plan.moves)
        if progress is not None:
            progress(Progress(iterations=len(plan.moves), best_cost=cost.total, elapsed=elapsed))
        return PlannerResult(PlannerStatus.SOLVED, plan, cost, "", self.settings(), stats)


def glc_planner(options: PlannerOptions | None = None) -> IteratedPlanner:
    return IteratedPlanner(make_local_planner("glc"))


def mwpm_planner(options: PlannerOptions | None = None) -> IteratedPlanner:
    return IteratedPlanner(make_local_planner("mwpm"))
