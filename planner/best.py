"""``--planner best``: the global planners, the exact solver where it can finish, seeded RRT*
and the improver, chained within one budget.

The stages, each handed only the clock and the cancel of the caller's termination (plus its
own share of the time that is left) and each starting from the cheapest plan so far:

1. GLC (complete: there is a plan from here on) and MWPMexpand with ``mwpm_share`` of the
   time left (a quarter: on a large instance it may run for long before it gets stuck);
2. on small instances (``n <= exact_max_n``), the exact solver with ``exact_share`` of the
   time left: when it finishes, its plan is optimal and the chain stops;
3. seeded RRT* (``init_solution``) with ``rrt_share`` of the time left (5 %), up to
   ``rrt_max_n`` tiles (beyond, its own GLC seed takes seconds past that share);
4. the improver (:mod:`planner.improve`) on the cheapest plan, until the budget is spent,
   the plan meets the total lower bound, or no window improves it.

Without a time limit the chain gives itself ``BestSettings.default_seconds`` (10 s): the
improver's later rounds would otherwise run for hours on a large map.
Determinism: every stage is seeded; under a time limit a stage may get further on a faster
machine, so the same seed gives the same plan only for the same amount of work done.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

from tilebots.planner.bounds import total_lower_bound
from tilebots.planner.exact import ExactSettings, OptimalPlanner
from tilebots.planner.improve import Improver, ImproverSettings
from tilebots.planner.interface import (
    PlannerBase,
    PlannerResult,
    PlannerStatus,
    ProgressCallback,
)
from tilebots.planner.iterated import glc_planner, mwpm_planner
from tilebots.planner.problem import Problem
from tilebots.planner.registry import PlannerOptions
from tilebots.planner.rrt import RRTParameters, RRTStar
from tilebots.planner.termination import (
    AllOf,
    AnyOf,
    Progress,
    StopReason,
    Termination,
    TimeLimit,
)


@dataclass(frozen=True)
class BestSettings:
    """The chain's knobs: ``seed`` for RRT* and the improver; ``mwpm_share`` of the time
    left for MWPMexpand (GLC gets the whole clock: it is the plan every later stage starts
    from); ``exact_max_n`` the largest ``n`` the exact solver is tried on, with
    ``exact_share`` of the time left and at most ``exact_expanded`` states; ``rrt_share`` of
    the time left (0: no RRT*) and at most ``rrt_nodes`` nodes for seeded RRT*, on instances
    of at most ``rrt_max_n`` tiles (its seeding runs GLC again, to its end: seconds past its
    share on a large one); ``default_seconds`` the budget when the caller gives no time
    limit; ``improver`` the improver's settings (its seed is ``seed``)."""

    seed: int = 0
    mwpm_share: float = 0.25
    exact_max_n: int = 8
    exact_share: float = 0.5
    exact_expanded: int = 2_000_000
    rrt_share: float = 0.05
    rrt_nodes: int = 10_000
    rrt_max_n: int = 100
    default_seconds: float = 10.0
    improver: ImproverSettings = field(default_factory=ImproverSettings)

    def __post_init__(self) -> None:
        for share in (self.mwpm_share, self.exact_share, self.rrt_share):
            if not 0.0 <= share <= 1.0:
                raise ValueError(f"a time share must be in [0, 1], got {share}")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def deadline(termination: Termination) -> float:
    """The earliest moment a started ``termination`` stops for time (``inf``: never)."""
    if isinstance(termination, TimeLimit):
        return termination.deadline
    if isinstance(termination, AnyOf):
        return min((deadline(part) for part in termination.parts), default=math.inf)
    if isinstance(termination, AllOf):
        return max((deadline(part) for part in termination.parts), default=math.inf)
    return math.inf


class BestPlanner(PlannerBase):
    """The chain of the module docstring, as one planner."""

    name = "best"

    def __init__(self, settings: BestSettings | None = None) -> None:
        self._settings = settings or BestSettings()
        self._rrt: RRTStar | None = None

    @property
    def tree(self):
        """The RRT* stage's search tree while that stage runs (read-only, for a viewer that
        draws it from the progress callback), else ``None``."""
        return None if self._rrt is None else self._rrt.tree

    def settings(self) -> dict[str, Any]:
        return self._settings.as_dict()

    def _solve(
        self, problem: Problem, termination: Termination, progress: ProgressCallback | None
    ) -> PlannerResult:
        settings = self._settings
        began = time.perf_counter()
        clock = termination.time_part()
        if not math.isfinite(deadline(clock)):
            own = TimeLimit(settings.default_seconds).started()
            clock, termination = clock | own, termination | own
        end = deadline(clock)
        bound = total_lower_bound(problem, problem.robot_start)
        stages: list[dict[str, Any]] = []
        best: PlannerResult | None = None
        winner = ""

        def share(fraction: float) -> Termination:
            """The clock and cancel, and ``fraction`` of the time left."""
            left = max(0.0, end - time.perf_counter())
            return clock | TimeLimit(left * fraction).started()

        def offer(stage: str, result: PlannerResult, started: float) -> None:
            nonlocal best, winner
            stages.append(
                {
                    "stage": stage,
                    "status": result.status.value,
                    "cost": None if result.cost is None else result.cost.total,
                    "seconds": round(time.perf_counter() - started, 6),
                }
            )
            if result.cost is None:
                return
            # a proof of optimality wins a tie: the plan is then known to be the best there is
            if (
                best is None
                or result.cost.total < best.cost.total
                or (result.cost.total == best.cost.total and result.status is PlannerStatus.OPTIMAL)
            ):
                best, winner = result, stage
                if progress is not None:
                    progress(
                        Progress(best_cost=best.cost.total, elapsed=time.perf_counter() - began)
                    )

        started = time.perf_counter()
        offer("glc", glc_planner().solve(problem, clock), started)
        # MWPMexpand may get stuck only after thousands of moves on a large instance (at
        # 200x200, n = 1,000: half a minute): a share, so the improver keeps its time.
        started = time.perf_counter()
        offer("mwpm", mwpm_planner().solve(problem, share(settings.mwpm_share)), started)

        def finished() -> bool:
            return best is not None and (
                best.cost.total <= bound or clock.reason(Progress()) is not None
            )

        if problem.n <= settings.exact_max_n and not finished() and settings.exact_share > 0:
            started = time.perf_counter()
            # look at the clock often: its expansions are dear on the larger small instances
            exact = OptimalPlanner(
                ExactSettings(max_expanded=settings.exact_expanded, check_every=100)
            )
            offer("optimal", exact.solve(problem, share(settings.exact_share)), started)
            if best is not None and best.status is PlannerStatus.OPTIMAL:
                return self._result(best, winner, stages, StopReason.BOUND_MET, began)
        if settings.rrt_share > 0 and problem.n <= settings.rrt_max_n and not finished():
            started = time.perf_counter()
            rrt = RRTStar(
                RRTParameters(max_nodes=settings.rrt_nodes, init_solution=True, seed=settings.seed)
            )
            self._rrt = rrt
            try:
                offer("rrt*", rrt.solve(problem, share(settings.rrt_share), progress), started)
            finally:
                self._rrt = None
        if best is None:  # GLC is complete: only a fired clock or a cancel gets here
            reason = clock.reason(Progress()) or StopReason.COMPLETED
            return PlannerResult(
                PlannerStatus.TIMEOUT,
                None,
                None,
                "stopped before any plan was found",
                self.settings(),
                {"stages": stages},
                reason,
            )
        stop = StopReason.BOUND_MET if best.cost.total <= bound else StopReason.COMPLETED
        if stop is not StopReason.BOUND_MET:
            started = time.perf_counter()
            improver = Improver(
                ImproverSettings(**{**asdict(settings.improver), "seed": settings.seed})
            )
            improved = improver.improve(problem, best.plan, termination, progress, bound)
            offer("improve", improved, started)
            stop = improved.stop
        return self._result(best, winner, stages, stop, began)

    def _result(
        self,
        best: PlannerResult,
        winner: str,
        stages: list[dict[str, Any]],
        stop: StopReason,
        began: float,
    ) -> PlannerResult:
        stats = {
            "stages": stages,
            "winner": winner,
            "seconds": round(time.perf_counter() - began, 6),
        }
        return PlannerResult(best.status, best.plan, best.cost, "", self.settings(), stats, stop)


def best_planner(options: PlannerOptions | None = None) -> BestPlanner:
    """The registry's factory: reads ``options.seed``, ``options.nodes`` (RRT*'s cap) and
    ``options.max_expanded`` (the exact solver's)."""
    options = options or PlannerOptions()
    return BestPlanner(
        BestSettings(
            seed=options.seed,
            rrt_nodes=options.nodes,
            exact_expanded=options.max_expanded,
        )
    )
