"""Plans made for ``k`` robots: among valid plans, the one whose ``k``-robot schedule is
shortest (docs/executor.md, "The objective").

The planners know nothing of the robots: they minimise the total cost (one robot's walks and
carries). With several robots the measure is the makespan of the schedule the executor builds,
so each candidate plan (the planners' own, in the order given) is scheduled as it would be run
and the shortest schedule wins; ties go to the lower total cost, then to the earlier
candidate. The total cost is still reported, and where a plan cheaper in total gives a longer
makespan, :attr:`Choice.cheaper` names it. The planner package never imports the executor, so
the choice lives here and the command line hands the candidates in.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionResult
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem


class Objective(enum.Enum):
    """What a plan for several robots is chosen by."""

    MAKESPAN = "makespan"
    """The scheduled makespan for the robots (the default for more than one robot)."""
    TOTAL = "total"
    """The planner's total cost (one robot's walks and carries): the planner's plan as is."""


def default_objective(robots: int) -> Objective:
    """Makespan for several robots, total cost for one."""
    return Objective.MAKESPAN if robots > 1 else Objective.TOTAL


@dataclass(frozen=True)
class Offer:
    """A candidate plan: who made it (``name``), the plan, and its total cost."""

    name: str
    plan: Plan
    total: int


@dataclass(frozen=True)
class Scored:
    """A candidate with the result of scheduling it (``makespan`` ``None``: no schedule)."""

    offer: Offer
    result: ExecutionResult

    @property
    def makespan(self) -> int | None:
        schedule = self.result.schedule
        return schedule.makespan if self.result.finished and schedule is not None else None


class ChoiceStatus(enum.Enum):
    CHOSEN = "chosen"
    """A candidate was scheduled and is the shortest (or, for ``total``, the planner's)."""
    NONE_SCHEDULED = "none scheduled"
    """No candidate could be scheduled for these robots (each result says why)."""


@dataclass(frozen=True)
class Choice:
    """The outcome: ``status``, the candidates with their results in the order given, and the
    index of the chosen one (``None`` when none was scheduled)."""

    status: ChoiceStatus
    objective: Objective
    scored: tuple[Scored, ...]
    chosen: int | None

    @property
    def best(self) -> Scored | None:
        return None if self.chosen is None else self.scored[self.chosen]

    @property
    def cheaper(self) -> Scored | None:
        """The cheapest candidate in total when it is cheaper than the chosen one and its
        schedule is longer (or there is none): what the makespan objective gave up."""
        best = self.best
        if best is None:
            return None
        cheapest = min(self.scored, key=lambda s: s.offer.total)
        if cheapest.offer.total >= best.offer.total:
            return None
        return cheapest


def distinct(offers: Sequence[Offer]) -> tuple[Offer, ...]:
    """The offers without repeats of one move sequence (the first kept)."""
    seen: set[tuple] = set()
    kept = []
    for offer in offers:
        key = tuple((m.pickup, m.dropoff) for m in offer.plan.moves)
        if key not in seen:
            seen.add(key)
            kept.append(offer)
    return tuple(kept)


def choose_plan(
    problem: Problem,
    offers: Sequence[Offer],
    settings: ExecutionSettings,
    objective: Objective,
) -> Choice:
    """Schedule the candidates for ``settings.robots`` robots and choose by ``objective``:
    with ``total`` only the first (the planner's plan) is scheduled and kept; with
    ``makespan`` every distinct one, the shortest kept (then the cheaper, then the earlier).
    Each schedule is checked like any (plan_schedule); determinism is plan_schedule's (no
    time budget: the inputs alone decide)."""
    offers = distinct(offers)
    if not offers:
        raise ValueError("choose_plan: no candidate plans")
    if objective is Objective.TOTAL:
        offers = offers[:1]
    scored = tuple(Scored(o, plan_schedule(problem, o.plan, settings)) for o in offers)
    ranked = [
        (s.makespan, s.offer.total, index)
        for index, s in enumerate(scored)
        if s.makespan is not None
    ]
    if not ranked:
        return Choice(ChoiceStatus.NONE_SCHEDULED, objective, scored, None)
    return Choice(ChoiceStatus.CHOSEN, objective, scored, min(ranked)[2])
