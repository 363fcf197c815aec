"""The exact solver (``--planner optimal``): the A* of :mod:`planner.astar` from the start to
the goal over all cells, under the :class:`RemainingCostBound` heuristic.

A state is the tile set ``S`` and the cell the robot stands on (``robot_start`` before the
first move; none given: nowhere, so the first pickup is free); its successors are the valid
moves ``(P, D)`` costing ``d_P + d_D`` exactly as :func:`planner.cost.step_cost` computes them
(:func:`planner.astar.move_table`).

**Heuristic.** ``h(S, robot)`` is :meth:`planner.bounds.RemainingCostBound.total`, the larger
of the chain bound ``MWPM(S - G, G - S) + k - 1 + [robot given and not in S - G]`` and the
walk bound ``MST(S - G + G - S + robot)`` (geodesic weights). It is admissible because both
are lower bounds on the cost of *every* valid sequence from ``S`` with the robot at ``robot``
(proofs in that class's docstring and in docs/optimal.md): they use the robot's position
(the ``[robot not in S - G]`` term, the robot as an MST point) and account for the free first
pickup (with no robot, neither term charges the walk to the first pickup). ``h`` is 0 exactly
at the goal. It need not be consistent (the search queues a state again when its best cost
improves); with an admissible ``h`` the first goal state taken from the queue is optimal.

**Budget.** ``max_expanded`` caps the expanded states (each expansion stores at most
``leaves x boundary`` new states), after which the result is ``EXCEEDED``; so is a
termination condition that fires (polled every :attr:`ExactSettings.check_every`
expansions). An exhausted queue means no sequence reaches ``G``: ``INFEASIBLE``.
Determinism: moves are generated in ascending cell order and queue ties are broken by lower
``h`` (deeper states first), then by insertion order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tilebots.planner.astar import SearchBudget, SearchStatus, SearchTask, search
from tilebots.planner.bounds import RemainingCostBound
from tilebots.planner.interface import PlannerBase, PlannerResult, PlannerStatus, ProgressCallback
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.registry import PlannerOptions
from tilebots.planner.termination import Termination


@dataclass(frozen=True)
class ExactSettings:
    """``max_expanded``: the cap on expanded states; ``check_every``: expansions between two
    polls of the termination condition and the progress callback."""

    max_expanded: int = 2_000_000
    check_every: int = 1000


class OptimalPlanner(PlannerBase):
    """A* with the :class:`RemainingCostBound` heuristic; ``OPTIMAL`` means proven optimal."""

    name = "optimal"

    def __init__(self, settings: ExactSettings) -> None:
        self._settings = settings

    def settings(self) -> dict[str, Any]:
        return {
            "max_expanded": self._settings.max_expanded,
            "heuristic": "max(chain bound, walk bound)",
        }

    def idle_stats(self) -> dict[str, Any]:
        return {"expanded": 0, "generated": 0, "states": 0}

    def _solve(
        self, problem: Problem, termination: Termination, progress: ProgressCallback | None
    ) -> PlannerResult:
        bound = RemainingCostBound(problem.workspace, problem.start, problem.goal)
        task = SearchTask(
            problem.workspace,
            problem.start.bits,
            problem.robot_start,
            problem.goal.bits,
            bound.total,
        )
        budget = SearchBudget(self._settings.max_expanded, self._settings.check_every)
        found = search(task, budget, termination, progress)
        stats = {
            "expanded": found.expanded,
            "generated": found.generated,
            "states": found.states,
            "configurations": found.configurations,
        }
        if found.status is SearchStatus.FOUND:
            plan = Plan(found.moves, problem.robot_start)
            cost = plan.cost(problem)
            return PlannerResult(
                PlannerStatus.OPTIMAL,
                plan,
                cost,
                f"optimal: total {cost.total}",
                self.settings(),
                stats | {"optimum": found.cost},
            )
        if found.status is SearchStatus.EXHAUSTED:
            status = PlannerStatus.INFEASIBLE
            message = f"no valid sequence reaches the goal ({found.expanded} states expanded)"
        elif found.status is SearchStatus.CAPPED:
            status = PlannerStatus.EXCEEDED
            message = (
                f"state cap reached: {found.expanded} expanded states "
                f"(max_expanded {budget.max_expanded})"
            )
        else:
            status = PlannerStatus.EXCEEDED
            message = (
                f"stopped by the termination condition ({found.stop.value}) after "
                f"{found.expanded} expanded states"
            )
        return PlannerResult(status, None, None, message, self.settings(), stats, found.stop)


def optimal_planner(options: PlannerOptions) -> OptimalPlanner:
    """The registry's factory: reads ``options.max_expanded``."""
    return OptimalPlanner(ExactSettings(max_expanded=options.max_expanded))
