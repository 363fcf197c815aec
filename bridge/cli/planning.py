"""`tilebots plan`: run a named planner on a map, check its plan, write a plan file.

The planner modules (numpy, scipy) are imported when a command runs, not when the parser is
built, so that ``tilebots --help`` starts fast.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import TYPE_CHECKING

from tilebots.bridge.cli import viewing
from tilebots.bridge.cli.choosing import add_objective_argument, objective_of
from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.progress import PlanningProgress
from tilebots.bridge.cli.progress import wanted as progress_wanted
from tilebots.bridge.cli.runs import add_run_id_argument, new_run_id
from tilebots.bridge.cli.stopping import Stopped, requested_signal, soft_stop
from tilebots.maps.atomic import Output, check_outputs, is_stdout
from tilebots.maps.mapfile import read_map
from tilebots.maps.text import one_line, shorten
from tilebots.maps.tilemap import Cell
from tilebots.planner.registry import (
    PlannerOptions,
    make_planner,
    option_fields,
    planner_names,
)
from tilebots.planner.termination import (
    Cancel,
    CancelToken,
    Never,
    Progress,
    TargetCost,
    Termination,
    TimeLimit,
)

if TYPE_CHECKING:
    from tilebots.planner.interface import PlannerResult
    from tilebots.planner.plan import PlanDocument
    from tilebots.planner.problem import Problem

# Planners that hold a complete plan at any moment once they found one: interrupted, they stop
# cleanly and their best plan is written.
ANYTIME = ("rrt*",)


def cell_argument(text: str) -> Cell:
    try:
        row, col = (int(part) for part in text.replace(" ", "").split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ROW,COL, found {shorten(repr(text))}") from None
    return (row, col)


def add_planner_arguments(parser: argparse.ArgumentParser, required: bool = True) -> None:
    """The options shared by every command that plans (`plan`, `run`): ``--planner`` from the
    registry, then one ``--name`` per field of :class:`PlannerOptions`, with its default,
    help and choices (planner/registry.py), so nothing here repeats them."""
    parser.add_argument(
        "--planner",
        choices=planner_names(),
        required=required,
        default=None,
        help="global planner",
    )
    for option in option_fields():
        flag = "--" + option.name.replace("_", "-")
        meta = dict(option.metadata)
        help_text = meta.pop("help")
        if isinstance(option.default, bool):
            parser.add_argument(flag, action="store_true", default=option.default, help=help_text)
            continue
        meta.setdefault("type", type(option.default))
        if callable(meta.get("choices")):
            meta["choices"] = meta["choices"]()  # read from the registry as it is now
        parser.add_argument(flag, default=option.default, help=help_text, **meta)
    parser.add_argument(
        "--target-cost",
        type=float,
        default=None,
        help="stop once a plan of at most this total cost is known (RRT*)",
    )
    parser.add_argument(
        "--robot-start",
        type=cell_argument,
        default=None,
        help="ROW,COL of the start tile the robot stands on",
    )


def options_from(args: argparse.Namespace) -> PlannerOptions:
    """The planner options of a command line (the options are named like the fields)."""
    return PlannerOptions(**{option.name: getattr(args, option.name) for option in option_fields()})


def register(commands: argparse._SubParsersAction) -> None:
    plan = commands.add_parser("plan", help="plan a reconfiguration and write a plan file")
    plan.add_argument("map", help="a .map file")
    add_planner_arguments(plan)
    plan.add_argument(
        "--robots",
        type=int,
        default=1,
        help="robots the plan is for (more than one: chosen by its schedule, --objective)",
    )
    add_objective_argument(plan)
    plan.add_argument(
        "-o", "--output", default=None, help="plan file to write (- for standard output)"
    )
    add_run_id_argument(plan)
    add_quiet_argument(plan)
    plan.add_argument(
        "--progress",
        action="store_true",
        help="report an anytime planner's progress on stderr (each better plan, at most 1/s)",
    )
    viewing.add_viewer_arguments(plan)
    plan.set_defaults(run=viewing.with_view(run_plan))


class ProgressLines:
    """The progress callback of ``--progress``: one stderr line per better plan, and one a
    second or so while nothing improves."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.best = float("inf")
        self.last = -1.0

    def __call__(self, progress: Progress) -> None:
        now = time.perf_counter()
        if progress.best_cost >= self.best and now - self.last < 1.0:
            return
        self.best = min(self.best, progress.best_cost)
        self.last = now
        best = "none yet" if self.best == float("inf") else f"{self.best:g}"
        print(
            f"tilebots: {self.name}: {progress.iterations} iterations, {progress.nodes} nodes, "
            f"best total {best}, {progress.elapsed:.1f} s",
            file=sys.stderr,
            flush=True,
        )


class PlanningFailed(Exception):
    """The planner returned no plan (stuck, timeout, exceeded, infeasible)."""


def plan_problem(
    args: argparse.Namespace,
    problem: Problem,
    progress=None,
    cancel: CancelToken | None = None,
) -> tuple[PlannerResult, PlanDocument, float]:
    """Run the chosen planner and self-check its plan with the validator; ``cancel`` (set by a
    signal) stops an anytime planner with the plan it has, marked ``interrupted``."""
    from tilebots.bridge.cli.options import check_tree_memory
    from tilebots.planner.plan import PlanDocument
    from tilebots.planner.validator import validate_plan

    options = options_from(args)
    if args.planner == "rrt*":
        check_tree_memory(options.nodes, problem.workspace.size, options.rad)
    planner = make_planner(args.planner, options)
    progress = viewing.planning_progress(args, problem, planner, progress)
    termination: Termination = Never()
    if options.time_limit is not None:
        termination = termination | TimeLimit(options.time_limit)
    if args.target_cost is not None:
        termination = termination | TargetCost(args.target_cost)
    if cancel is not None:
        termination = termination | Cancel(cancel)
    began = time.perf_counter()
    result = planner.solve(problem, termination, progress)
    elapsed = time.perf_counter() - began
    interrupted = cancel is not None and cancel.cancelled
    if not result.status.solved or result.plan is None:
        if interrupted:
            raise Stopped(requested_signal() or 2)
        raise PlanningFailed(f"{args.planner}: {result.status.value}: {result.message}")
    check = validate_plan(problem, result.plan)
    if not check.valid:
        raise PlanningFailed(f"{args.planner} produced an invalid plan: {check.message}")
    settings = {"name": args.planner} | dict(result.settings)
    stats = {"status": result.status.value, "seconds": round(elapsed, 6)} | dict(result.stats)
    if interrupted:
        stats["interrupted"] = True
    # The validator has just computed the cost and both bounds (seconds on a large map).
    bounds = {"lower_bound": check.lower_bound, "total_lower_bound": check.total_lower_bound}
    bounds |= dict(result.stats.get("bounds", {}))
    run_id = getattr(args, "run_id", None)
    document = PlanDocument.from_plan(
        problem, result.plan, settings, stats, bounds, run_id, known_cost=check.cost
    )
    return result, document, elapsed


def summary(name: str, document: PlanDocument, elapsed: float) -> str:
    cost = document.cost or {}
    total = cost.get("total", 0)
    bound = cost.get("lower_bound", 0)
    total_bound = cost.get("total_lower_bound", bound)
    return (
        f"{name}: total {total} (pickup {cost.get('pickup')}, carry "
        f"{cost.get('carry')}), {cost.get('moves')} moves; lower bound {bound}, gap "
        f"{total - bound}; total bound {total_bound}, gap {total - total_bound}; {elapsed:.3f} s"
    )


def plan_for_command(
    args: argparse.Namespace,
    problem: Problem,
    cancel: CancelToken | None = None,
    progress: ProgressLines | None = None,
) -> tuple[PlannerResult, PlanDocument, float] | None:
    """:func:`plan_problem` for a command: a planner without a plan is said in one line on
    stderr (``None`` returned, the command exits 1); bad settings become a CommandError.
    Without ``progress`` lines, a progress bar is drawn on a terminal (not with ``--quiet``)."""
    bar = None
    if progress is None and progress_wanted(getattr(args, "quiet", True)):
        from tilebots.planner.bounds import lower_bounds

        bound = lower_bounds(problem, problem.robot_start).get("total_lower_bound")
        bar = PlanningProgress(bound, args.nodes if args.planner == "rrt*" else None, True)
    try:
        return plan_problem(args, problem, progress or bar, cancel)
    except PlanningFailed as failure:
        print(f"tilebots: {one_line(str(failure))}", file=sys.stderr, flush=True)
        return None
    except ValueError as error:
        raise CommandError(str(error)) from None
    finally:
        if bar is not None:
            bar.close()


def add_quiet_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--quiet", action="store_true", help="no progress on the terminal (none off a terminal)"
    )


def plan_output(args: argparse.Namespace) -> Output | None:
    """``-o``, as an output to check (``-`` is standard output)."""
    return None if args.output is None else Output("-o", args.output)


def run_plan(args: argparse.Namespace) -> int:
    from tilebots.planner.plan import write_plan
    from tilebots.planner.problem import Problem

    args.run_id = args.run_id or new_run_id()
    # Refused now rather than after a long search.
    check_outputs([plan_output(args), viewing.saved_recording(args)], [args.map])
    problem = Problem.from_map(read_map(args.map), args.robot_start)
    progress = ProgressLines(args.planner) if args.progress else None
    if args.planner in ANYTIME:
        cancel = CancelToken()
        with soft_stop(cancel.cancel):
            planned = plan_for_command(args, problem, cancel, progress)
    else:
        planned = plan_for_command(args, problem, progress=progress)
    if planned is None:
        return 1
    result, document, elapsed = planned
    line = summary(args.planner, document, elapsed)
    chosen = for_robots(args, problem, result.plan, document)
    # With the plan on standard output, the summary is a diagnostic.
    to_stdout = args.output is not None and is_stdout(args.output)
    if chosen is not None:
        document, lines = chosen
    if args.output is not None:
        write_plan(document, args.output, [args.map])
        if not to_stdout:
            line += f" -> {args.output}"
    if chosen is not None:
        line = "\n".join([line, *lines])
    print(line, file=sys.stderr if to_stdout else sys.stdout, flush=True)
    if document.stats.get("interrupted"):
        stop = Stopped(requested_signal() or 2)
        where = "written" if args.output is not None else "not written (no -o)"
        print(f"tilebots: {stop.describe()}: the best plan so far is {where}", file=sys.stderr)
        return stop.status
    return 0


def for_robots(
    args: argparse.Namespace, problem: Problem, plan, document: PlanDocument
) -> tuple[PlanDocument, list[str]] | None:
    """`plan --robots K` by the objective (bridge/cli/choosing.py): the document to write and
    the lines that say how it was chosen; ``None`` where the planner's plan stays as it is
    (the total cost objective)."""
    from tilebots.bridge.cli.choosing import choose
    from tilebots.bridge.cli.running import SCHEDULE_BUDGET
    from tilebots.executor.objective import Objective
    from tilebots.executor.results import ExecutionStatus
    from tilebots.executor.settings import ExecutionSettings

    if objective_of(args, args.robots) is Objective.TOTAL:
        return None
    settings = ExecutionSettings(args.robots, time_budget=SCHEDULE_BUDGET)
    _, document, result, lines = choose(args, problem, plan, document, settings)
    if result is not None and result.status is ExecutionStatus.REFUSED:
        raise CommandError(f"plan: {result.message}")
    return document, lines
