"""`--objective makespan|total` of `tilebots plan` and `tilebots run`: with several robots,
the plan whose schedule is shortest among the planners' candidates (executor/objective.py).

The candidates are the named planner's plan, then GLC's and MWPMexpand's (global, seconds on
large maps), after an RRT* or `best` planner seeded RRT* runs with the next seeds, each given
a quarter of ``--time-limit`` (5 s without one), and last GLC's and MWPMexpand's plans of the
problem backwards (``G -> S0``), reversed: their moves taken from the other end. Every
candidate is scheduled as `run` would schedule it; the plan file says which won, with every
candidate's makespan and total.

The planner and executor modules are imported when a command runs, not when the parser is
built, so that ``tilebots --help`` starts fast.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import TYPE_CHECKING

from tilebots.bridge.cli.errors import CommandError

if TYPE_CHECKING:
    from tilebots.executor.objective import Choice, Objective, Offer
    from tilebots.executor.results import ExecutionResult
    from tilebots.executor.settings import ExecutionSettings
    from tilebots.planner.plan import Plan, PlanDocument
    from tilebots.planner.problem import Problem

OBJECTIVES = ("makespan", "total")
RRT_SEEDS = 2
"""Seeded RRT* runs beyond the planner's own (seeds ``seed + 1``, ...) after `rrt*` or `best`."""
RRT_SHARE = 0.25
"""Each seeded RRT* run's share of ``--time-limit``."""
DEFAULT_SECONDS = 5.0
"""A seeded RRT* run's time limit base without ``--time-limit``."""


def add_objective_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--objective",
        choices=OBJECTIVES,
        default=None,
        help="what the plan is chosen by: the scheduled makespan for the robots, or the total "
        "cost (default: makespan with more than one robot; docs/executor.md, 'The objective')",
    )


def objective_of(args: argparse.Namespace, robots: int) -> Objective:
    from tilebots.executor.objective import Objective, default_objective

    chosen = getattr(args, "objective", None)
    return default_objective(robots) if chosen is None else Objective(chosen)


def candidate_offers(
    args: argparse.Namespace, problem: Problem, plan: Plan, document: PlanDocument
) -> list[Offer]:
    """The planner's plan first, then the other planners' (module docstring)."""
    from tilebots.bridge.cli.planning import options_from
    from tilebots.executor.objective import Offer
    from tilebots.planner.registry import make_planner
    from tilebots.planner.reversal import backwards, reversed_plan
    from tilebots.planner.termination import Never, TimeLimit

    offers = [Offer(args.planner, plan, int((document.cost or {})["total"]))]
    # The others as they come: `--improve` is the named planner's (its time is spent).
    options = replace(options_from(args), improve=None)
    runs = [("glc", "glc", options, Never()), ("mwpm", "mwpm", options, Never())]
    if args.planner in ("rrt*", "best"):
        seconds = (options.time_limit or DEFAULT_SECONDS) * RRT_SHARE
        for seed in range(options.seed + 1, options.seed + 1 + RRT_SEEDS):
            seeded = replace(options, seed=seed, init_solution=True, time_limit=seconds)
            runs.append((f"rrt* seed {seed}", "rrt*", seeded, Never() | TimeLimit(seconds)))
    for label, name, planner_options, termination in runs:
        if name == args.planner:
            continue
        result = make_planner(name, planner_options).solve(problem, termination)
        if result.plan is not None and result.cost is not None:
            offers.append(Offer(label, result.plan, int(result.cost.total)))
    # The same global planners backwards (planner/reversal.py): their moves from the other end.
    back = backwards(problem)
    for name in ("glc", "mwpm"):
        result = make_planner(name, options).solve(back, Never())
        if result.plan is not None:
            forward = reversed_plan(result.plan)
            offers.append(Offer(f"{name} backwards", forward, forward.cost(problem).total))
    return offers


def choose(
    args: argparse.Namespace,
    problem: Problem,
    plan: Plan,
    document: PlanDocument,
    settings: ExecutionSettings,
) -> tuple[Plan, PlanDocument, ExecutionResult | None, list[str]]:
    """The plan to write or run for ``settings.robots`` robots by the objective: the plan,
    its document (the planner's, or the winner's with the choice in ``planner`` and
    ``stats``), the winner's result for these settings (``None`` with ``total``), and the lines
    that report the choice."""
    from tilebots.executor.objective import ChoiceStatus, Objective, choose_plan
    from tilebots.planner.plan import PlanDocument
    from tilebots.planner.validator import validate_plan

    objective = objective_of(args, settings.robots)
    if objective is Objective.TOTAL:
        return plan, document, None, []
    offers = candidate_offers(args, problem, plan, document)
    choice = choose_plan(problem, offers, settings, objective)
    if choice.status is not ChoiceStatus.CHOSEN or choice.best is None:
        # Nothing to choose from: the planner's plan goes on, and its own result says why.
        return plan, document, choice.scored[0].result, []
    best = choice.best
    if best.offer.plan is not plan:
        check = validate_plan(problem, best.offer.plan)
        if not check.valid:
            raise CommandError(f"{best.offer.name} produced an invalid plan: {check.message}")
        bounds = {"lower_bound": check.lower_bound, "total_lower_bound": check.total_lower_bound}
        document = PlanDocument.from_plan(
            problem, best.offer.plan, {"name": best.offer.name}, {}, bounds,
            document.run_id, known_cost=check.cost,
        )  # fmt: skip
    planner = dict(document.planner) | {"objective": objective.value, "robots": settings.robots}
    stats = dict(document.stats) | {"objective": choice_stats(choice)}
    document = replace(document, planner=planner, stats=stats)
    return best.offer.plan, document, best.result, report(choice, settings.robots)


def choice_stats(choice: Choice) -> dict:
    """What the plan file keeps of the choice (``stats.objective``, docs/formats.md)."""
    best = choice.best
    return {
        "objective": choice.objective.value,
        "chosen": None if best is None else best.offer.name,
        "candidates": [
            {"planner": s.offer.name, "total": s.offer.total, "makespan": s.makespan}
            for s in choice.scored
        ],
    }


def report(choice: Choice, robots: int) -> list[str]:
    """One line for the choice and, where a plan cheaper in total takes longer, one more."""
    shown = ", ".join(
        f"{s.offer.name} {'no schedule' if s.makespan is None else f'{s.makespan} ticks'} "
        f"(total {s.offer.total})"
        for s in choice.scored
    )
    best = choice.best
    assert best is not None
    lines = [
        f"objective makespan, {robots} robots: {best.offer.name} chosen, {best.makespan} ticks, "
        f"total {best.offer.total} (candidates: {shown})"
    ]
    cheaper = choice.cheaper
    if cheaper is not None:
        longer = "no schedule" if cheaper.makespan is None else f"{cheaper.makespan} ticks"
        lines.append(
            f"note: {cheaper.offer.name} is cheaper in total ({cheaper.offer.total} against "
            f"{best.offer.total}) but its schedule for {robots} robots is longer ({longer} "
            f"against {best.makespan})"
        )
    return lines
