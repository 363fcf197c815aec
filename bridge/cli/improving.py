"""`tilebots improve`: make a valid plan file cheaper with the anytime improver, keep it valid.

The planner modules are imported when the command runs (a fast ``tilebots --help``).
"""

from __future__ import annotations

import argparse
import time

from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.inspect import warn_if_other_map
from tilebots.bridge.cli.planning import summary
from tilebots.maps.atomic import Output, check_outputs
from tilebots.maps.mapfile import read_map
from tilebots.planner.termination import TimeLimit


def register(commands: argparse._SubParsersAction) -> None:
    improve = commands.add_parser("improve", help="make a plan file cheaper, keeping it valid")
    improve.add_argument("map", help="a .map file")
    improve.add_argument("plan", help="a tilebots-plan/1 JSON file (valid for the map)")
    improve.add_argument("-o", "--output", required=True, help="plan file to write")
    improve.add_argument("--time-limit", type=float, default=10.0, help="seconds (default 10)")
    improve.add_argument("--seed", type=int, default=0, help="random seed")
    improve.set_defaults(run=run_improve)


def run_improve(args: argparse.Namespace) -> int:
    from tilebots.planner.bounds import lower_bounds
    from tilebots.planner.improve import Improver, ImproverSettings
    from tilebots.planner.plan import PlanDocument, read_plan, write_plan
    from tilebots.planner.problem import Problem
    from tilebots.planner.validator import validate_document, validate_plan

    if not args.time_limit >= 0:
        raise CommandError(f"improve: --time-limit must be >= 0, got {args.time_limit}")
    check_outputs([Output("-o", args.output)], [args.map, args.plan])
    tile_map = read_map(args.map)
    document = read_plan(args.plan)
    problem = Problem.from_map(tile_map)
    warn_if_other_map(document, problem, args.plan)
    validation = validate_document(problem, document)
    if not validation.valid or validation.plan is None:
        raise CommandError(f"{args.plan}: invalid plan: {validation.message}")
    plan = validation.plan
    problem = problem.with_robot_start(plan.robot_start)
    improver = Improver(ImproverSettings(seed=args.seed))
    began = time.perf_counter()
    result = improver.improve(problem, plan, TimeLimit(args.time_limit).started())
    elapsed = time.perf_counter() - began
    check = validate_plan(problem, result.plan)
    if not check.valid:  # a bug of ours, never the user's: say so rather than write it
        raise AssertionError(f"the improver produced an invalid plan: {check.message}")
    settings = {"name": "improve", "input": dict(document.planner)} | dict(result.settings)
    stats = {"status": result.status.value, "stop": result.stop.value} | dict(result.stats)
    bounds = lower_bounds(problem, plan.robot_start)
    better = PlanDocument.from_plan(problem, result.plan, settings, stats, bounds)
    write_plan(better, args.output, [args.map, args.plan])
    print(summary("improve", better, elapsed) + f" (from {validation.cost.total}) -> {args.output}")
    return 0
