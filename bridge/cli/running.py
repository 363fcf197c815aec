"""`tilebots run`: execute a plan (read from a file, or planned first) with k robots, print
the schedule's metrics and write the schedule file.

The executor and planner modules are imported when the command runs, not when the parser is
built, so that ``tilebots --help`` starts fast.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from contextlib import nullcontext
from dataclasses import replace
from typing import TYPE_CHECKING

from tilebots.bridge.cli import viewing
from tilebots.bridge.cli.choosing import add_objective_argument, choose
from tilebots.bridge.cli.dispatching import (
    add_dispatch_arguments,
    dispatch_line,
    dispatch_outputs,
    dispatch_wanted,
    drive_dispatched,
)
from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.inspect import warn_if_other_map
from tilebots.bridge.cli.network import (
    SIMULATED,
    add_zenoh_arguments,
    network_of,
    recorded_network,
    wants_zenoh,
)
from tilebots.bridge.cli.options import option_name, seconds_or_none
from tilebots.bridge.cli.pacing import check_resumable, check_run_options, say_resuming
from tilebots.bridge.cli.planning import (
    add_planner_arguments,
    add_quiet_argument,
    cell_argument,
    plan_for_command,
    summary,
)
from tilebots.bridge.cli.progress import ExecutionProgress, StageProgress
from tilebots.bridge.cli.progress import wanted as progress_wanted
from tilebots.bridge.cli.runs import add_run_id_argument, new_run_id
from tilebots.bridge.cli.takeovers import check_lost_steps, check_run_flags
from tilebots.bridge.cli.zenoh_run import default_journal, drive_over_zenoh
from tilebots.executor.strategies import check_strategies, strategy_names
from tilebots.maps.atomic import Output, check_outputs, is_stdout
from tilebots.maps.mapfile import parse_map, read_map, render_map
from tilebots.maps.text import one_line
from tilebots.planner.registry import planner_names

if TYPE_CHECKING:
    from tilebots.executor.results import ExecutionResult
    from tilebots.planner.plan import Plan, PlanDocument
    from tilebots.planner.problem import Problem


SCHEDULE_BUDGET = 5.0
"""Seconds `run` gives the executor's portfolio by default: on long plans further attempts
gain a few percent at the cost of as many schedules again; short plans never reach it."""


def register(commands: argparse._SubParsersAction) -> None:
    run = commands.add_parser("run", help="execute a plan with k robots and write the schedule")
    run.add_argument("map", nargs="?", default=None, help="a .map file (not with --resume)")
    run.add_argument("--plan", default=None, help="a tilebots-plan/1 file to execute")
    add_planner_arguments(run, required=False)
    run.add_argument("--robots", type=int, default=1, help="number of robots (k)")
    add_objective_argument(run)
    run.add_argument(
        "--start",
        type=cell_argument,
        action="append",
        default=None,
        metavar="ROW,COL",
        help="a robot's start tile, once per robot (default: chosen and reported)",
    )
    run.add_argument("--move-ticks", type=int, default=1, help="ticks per move")
    run.add_argument("--pick-ticks", type=int, default=1, help="ticks per pick")
    run.add_argument("--place-ticks", type=int, default=1, help="ticks per place")
    run.add_argument(
        "--schedule-out",
        default=None,
        help="tilebots-schedule/1 file to write (- for standard output)",
    )
    run.add_argument("--plan-out", default=None, help="tilebots-plan/1 file of the plan run")
    run.add_argument(
        "--executed-plan-out",
        default=None,
        help="tilebots-plan/1 file of the moves in the order the robots carried them out",
    )
    run.add_argument(
        "--schedule-budget",
        type=seconds_or_none,
        default=SCHEDULE_BUDGET,
        metavar="SECONDS",
        help="seconds the search for a shorter schedule may take once one is found "
        f"(default {SCHEDULE_BUDGET:g}; none: no limit, the schedule then depends on the "
        "inputs alone, not on the machine's speed; docs/executor.md, 'Invariants')",
    )
    run.add_argument(
        "--segment-moves",
        type=int,
        default=None,
        metavar="MOVES",
        help="several robots' plans of more than MOVES moves are scheduled in segments side "
        "by side (default 600; 0: in one piece; docs/executor.md, 'Segments')",
    )
    run.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes that schedule the segments (default: one per core; the schedule is "
        "the same with any number)",
    )
    run.add_argument(
        "--without",
        type=strategies_argument,
        default=frozenset(),
        metavar="NAMES",
        help="strategies of the scheduling not to try, comma-separated, to measure what each "
        f"buys ({', '.join(strategy_names())}; docs/executor.md, 'Stages')",
    )
    # Everything so far shapes the run; a resumed run takes it from its journal.
    shaping = {
        action.dest: (action.default, tuple(action.option_strings)) for action in run._actions
    }
    run.add_argument("--json", action="store_true", help="print the metrics as JSON")
    add_run_id_argument(run)
    shaping["run_id"] = (None, ("--run-id",))
    add_quiet_argument(run)
    add_zenoh_arguments(run)
    add_dispatch_arguments(run)
    # How the run is networked is the journal's too (a resume listens and connects as the run
    # did); --bridges may still say how its robots are driven now.
    for action in run._actions:
        if action.dest in ("zenoh", "zenoh_listen", "zenoh_connect", "zenoh_config"):
            shaping[action.dest] = (action.default, tuple(action.option_strings))
    viewing.add_viewer_arguments(run)
    for dest in ("help", "map", "plan", "planner"):
        shaping.pop(dest, None)
    run.set_defaults(run=viewing.with_view(run_run), run_shaping=shaping)


def strategies_argument(text: str) -> frozenset[str]:
    """``--without``: comma-separated names of executor/strategies.py."""
    names = frozenset(name.strip() for name in text.split(",") if name.strip())
    try:
        check_strategies(names)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return names


DEFAULT_TIME_LIMIT = 5.0
"""Seconds `run` plans for when no planner is named (and no --time-limit given)."""


def use_default_planner(args: argparse.Namespace) -> None:
    """`run` with neither --plan nor --planner: the `best` chain (global plans, seeded RRT*,
    the improver) where it is registered, else RRT* with the GLC local planner seeded with the
    better global plan; both within --time-limit (default 5 s) and the node budget, so a 30x30
    map with n = 15 plans in seconds and the plan is never worse than GLC's."""
    args.planner = "best" if "best" in planner_names() else "rrt*"
    args.init_solution = True
    if args.time_limit is None:
        args.time_limit = DEFAULT_TIME_LIMIT


def plan_to_execute(args: argparse.Namespace, problem: Problem) -> tuple[Plan, PlanDocument] | int:
    """The plan of ``--plan`` (checked against the map) or of ``--planner`` (by default the
    best planner there is, see :func:`use_default_planner`); an exit status when the planner
    fails."""
    from tilebots.planner.plan import read_plan
    from tilebots.planner.validator import validate_document

    if args.plan is not None and args.planner is not None:
        raise CommandError("run: give at most one of --plan PLAN and --planner NAME")
    if args.plan is None and args.planner is None:
        use_default_planner(args)
    if args.plan is not None:
        document = read_plan(args.plan)
        warn_if_other_map(document, problem, args.plan)
        validation = validate_document(problem, document)
        if not validation.valid or validation.plan is None:
            raise CommandError(f"{args.plan}: invalid plan: {validation.message}")
        return validation.plan, document
    planned = plan_for_command(args, problem)
    if planned is None:
        return 1
    result, document, elapsed = planned
    if not args.json:
        print(summary(args.planner, document, elapsed), file=report_stream(args))
    assert result.plan is not None
    return result.plan, document


def check_run_outputs(args: argparse.Namespace) -> None:
    """Refuse every output of `run` that cannot or must not be written, before any work (a
    plan, a schedule, a tick): the files, the recording, the journal and the bridges' logs,
    none of them an input or another of them (maps/atomic.py, ``check_outputs``)."""
    recording = viewing.saved_recording(args)
    if args.resume:
        # The journal is both: read, then appended to. How many robots it has is known once
        # it is read; every run has robot 0, whose log shares the others' folder.
        logs = _bridge_logs(args, 1)
        check_outputs([*logs, recording], [args.resume, args.zenoh_config])
        return
    inputs = [args.map, args.plan, args.zenoh_config]
    outputs = [
        None if path is None else Output(option, path)
        for option, path in (
            ("--schedule-out", args.schedule_out),
            ("--plan-out", args.plan_out),
            ("--executed-plan-out", args.executed_plan_out),
        )
    ] + dispatch_outputs(args)
    journal = None
    if wants_zenoh(args) or args.journal is not None:
        journal = args.journal if args.journal is not None else default_journal(args)
        option = "--journal" if args.journal is not None else "the journal"
        outputs.append(Output(option, journal, stream=False))
    check_outputs([*outputs, *_bridge_logs(args, args.robots), recording], inputs)
    if journal and os.path.lexists(journal):
        raise CommandError(
            f"{journal}: a journal is already there (resume it with --resume, or name "
            f"another with --journal)"
        )


def _bridge_logs(args: argparse.Namespace, robots: int) -> list[Output]:
    """The logs of the bridges `run` starts (``--bridge-log PREFIX``: ``PREFIX<robot>.jsonl``)."""
    if args.bridge_log is None:
        return []
    return [
        Output("--bridge-log", f"{args.bridge_log}{robot}.jsonl", stream=False)
        for robot in range(robots)
    ]


def run_run(args: argparse.Namespace) -> int:
    if not args.resume:
        args.run_id = args.run_id or new_run_id()  # the default journal is named for it
    check_run_outputs(args)
    check_run_flags(args, wants_zenoh(args) or args.journal is not None)
    if args.resume:
        return resume_run(args)
    if args.map is None:
        raise CommandError("run: give a map (or --resume JOURNAL)")
    from tilebots.executor.core.schedule import write_schedule
    from tilebots.executor.driving import drive
    from tilebots.executor.planning import plan_schedule
    from tilebots.executor.results import ExecutionStatus
    from tilebots.executor.settings import ExecutionSettings
    from tilebots.planner.plan import PlanDocument, write_plan
    from tilebots.planner.problem import Problem
    from tilebots.robots.model import Durations

    inputs = [args.map] + ([args.plan] if args.plan is not None else [])
    network = network_of(args) if wants_zenoh(args) else SIMULATED  # refused now, not later
    if wants_zenoh(args) or args.journal:
        check_run_options(args, wants_zenoh(args))  # bad combinations: before any output
    tile_map = read_map(args.map)
    problem = Problem.from_map(tile_map, args.robot_start)
    try:
        args.durations = Durations(args.move_ticks, args.pick_ticks, args.place_ticks)
    except ValueError as error:
        raise CommandError(str(error)) from None
    if args.plan is not None and args.objective == "makespan":
        raise CommandError(
            "run: --objective makespan chooses among the planners' plans, not with --plan"
        )
    # A plan given is checked here; a planner draws its own progress.
    stages = StageProgress(
        progress_wanted(args.quiet), 1 + (args.plan is not None) + (args.schedule_out is not None)
    )
    with stages.stage("checking the plan") if args.plan is not None else nullcontext():
        planned = plan_to_execute(args, problem)
    if isinstance(planned, int):
        return planned
    plan, document = planned
    document = replace(document, run_id=args.run_id)
    starts = tuple(args.start) if args.start else None
    settings = ExecutionSettings(
        args.robots,
        starts,
        args.durations,
        compare_single=True,
        time_budget=args.schedule_budget,
        workers=args.workers,
        without=args.without,
        **({} if args.segment_moves is None else {"segment_moves": args.segment_moves}),
    )
    result, lines = None, []
    # The objective's choice schedules every candidate: one stage with the schedule's own.
    with stages.stage(f"scheduling {len(plan.moves):,} moves for {args.robots} robots"):
        if args.plan is None:
            plan, document, result, lines = choose(args, problem, plan, document, settings)
        if result is None:
            result = plan_schedule(problem, plan, settings)
    if lines and not args.json:
        print("\n".join(lines), file=report_stream(args))
    if args.plan_out is not None:
        write_plan(document, args.plan_out, inputs)
    if result.status is ExecutionStatus.REFUSED or result.status is ExecutionStatus.INVALID_PLAN:
        raise CommandError(f"run: {result.message}")
    if result.status is ExecutionStatus.BLOCKED:
        if args.json:
            print(json.dumps({"status": result.status.value, "message": result.message}))
        else:
            print(f"tilebots: blocked: {one_line(result.message)}", file=sys.stderr, flush=True)
        return 1
    assert result.schedule is not None
    check_lost_steps(args, result.schedule)
    executed = None
    if args.executed_plan_out and result.executed is not None:
        executor = {"name": "executor", "robots": args.robots}
        executed = PlanDocument.from_plan(problem, result.executed, executor, run_id=args.run_id)
    observers = (*viewing.execution_observers(args), ExecutionProgress(progress_wanted(args.quiet)))
    if args.schedule_out is not None:
        # Written before the first tick: whatever happens to the robots, the schedule is kept.
        schedule = replace(result.schedule, run_id=args.run_id)
        with stages.stage(f"writing the schedule ({schedule.makespan:,} ticks)"):
            write_schedule(schedule, args.schedule_out, inputs)
    journal, figures = None, None
    if wants_zenoh(args) or args.journal:
        result, journal = drive_over_zenoh(
            args, problem, plan, result, render_map(tile_map), document.to_json(), observers,
            network=network,
        )  # fmt: skip
    elif dispatch_wanted(args):
        result, figures = drive_dispatched(args, problem, plan, result, observers, inputs)
    else:
        result = drive(problem, plan, result, args.durations, observers, run_id=args.run_id)
    figures = figures or getattr(args, "dispatch_report", None)  # at the robots' own pace
    if executed is not None:
        # The order the robots carried the moves out in: only true of a run that carried the
        # whole schedule out (a takeover, a failure or a stop did something else).
        if result.status is ExecutionStatus.FINISHED and not (figures or {}).get("takeovers"):
            write_plan(executed, args.executed_plan_out, inputs)
        else:
            print(
                f"tilebots: {args.executed_plan_out} not written: the run did not carry the "
                "schedule out as planned",
                file=sys.stderr,
                flush=True,
            )
    return report_run(
        args, result, len(plan.moves), journal, document.stats.get("objective"), figures
    )


def report_run(
    args: argparse.Namespace,
    result: ExecutionResult,
    moves: int,
    journal: str | None,
    objective: dict | None = None,
    dispatched: dict | None = None,
) -> int:
    """The run's report (``objective``: how the plan was chosen, for ``--json``)."""
    from tilebots.executor.results import ExecutionStatus

    if result.status is ExecutionStatus.ROBOT_FAILED:
        print(f"tilebots: robot failed: {one_line(result.message)}", file=sys.stderr, flush=True)
        if journal:
            print(f"tilebots: the journal keeps every acknowledged tick or step; go on with: "
                  f"tilebots run --resume {journal}", file=sys.stderr)  # fmt: skip
        return 1
    files = {
        "plan": getattr(args, "plan_out", None),
        "journal": journal,
        "recording": getattr(args, "rerun_save", None),
    }
    files = {name: path for name, path in files.items() if path}
    extra = {} if dispatched is None else {"dispatch": dispatched}
    if args.json:
        chosen = {} if objective is None else {"objective": objective}
        report = report_json(result, moves) | {"run_id": args.run_id} | files | chosen | extra
        print(json.dumps(report), file=report_stream(args))
    else:
        lines = report_lines(result, moves, args.schedule_out, args.run_id)
        lines += [] if dispatched is None else [dispatch_line(dispatched)]
        lines += [f"{name} -> {path}" for name, path in files.items()]
        print("\n".join(lines), file=report_stream(args))
    return 0


def resume_run(args: argparse.Namespace) -> int:
    """Go on with the run a journal recorded, from the tick after its last acknowledged one."""
    from tilebots.executor.core.events import RunStatus
    from tilebots.executor.core.journal import JournalError, read_journal
    from tilebots.executor.core.metrics import measure
    from tilebots.executor.results import ExecutionResult, ExecutionStatus
    from tilebots.planner.plan import plan_from_json
    from tilebots.planner.problem import Problem
    from tilebots.planner.validator import validate_document
    from tilebots.robots.model import Durations

    if args.map is not None or args.plan is not None or args.planner is not None:
        raise CommandError("run: --resume takes the map, plan and schedule from the journal")
    check_resume_outputs(args)
    try:
        record = read_journal(args.resume)
    except JournalError as error:
        raise CommandError(str(error)) from None
    check_resume_flags(args, record)
    args.run_id = record.run_id
    if record.finished == RunStatus.FINISHED.value:
        print(f"run {record.run_id} already finished at tick {record.last_tick}")
        return 0
    check_resumable(record, args.resume)
    source = f"{args.resume}:1"
    tile_map = parse_map(record.map_text, f"{source}: map", record.map_name)
    problem = Problem.from_map(tile_map)
    document = plan_from_json(record.plan, f"{source}: plan")
    validation = validate_document(problem, document)
    if not validation.valid or validation.plan is None:
        raise CommandError(f"{source}: invalid plan: {validation.message}")
    plan = validation.plan
    schedule = record.schedule
    check_resumed_schedule(problem, schedule, source)
    args.durations = Durations(*record.durations)
    if record.cut is not None:
        # Appending goes on from the last whole line (the journal truncates the rest).
        print(f"tilebots: warning: {one_line(record.cut)} (a crash mid-write): dropped, the "
              f"run goes on from the last whole line", file=sys.stderr)  # fmt: skip
    result = ExecutionResult(
        status=ExecutionStatus.FINISHED,
        message=f"resumed after tick {record.last_tick}",
        schedule=schedule,
        metrics=measure(schedule, args.durations, len(plan.moves)),
        starts=schedule.starts,
    )
    args.schedule_out = None
    # How the run was networked is checked before anything is said of resuming it.
    network = recorded_network(args, record.network, record.endpoint, args.resume)
    if not args.json and record.done is not None:
        say_resuming(record)
    elif not args.json:
        print(f"run {record.run_id}: resuming after tick {record.last_tick} of "
              f"{schedule.makespan}", flush=True)  # fmt: skip
    result, journal = drive_over_zenoh(
        args, problem, plan, result, record.map_text, record.plan,
        viewing.execution_observers(args),
        first_tick=record.last_tick + 1, journal_path=args.resume,
        network=network, epoch=record.epoch + 1, resumed=record,
    )  # fmt: skip
    figures = getattr(args, "dispatch_report", None)  # a run at the robots' own pace
    return report_run(args, result, len(plan.moves), journal, dispatched=figures)


RESUME_MATCHED = {
    "robots": lambda record: record.schedule.robots,
    "run_id": lambda record: record.run_id,
    "move_ticks": lambda record: record.durations[0],
    "pick_ticks": lambda record: record.durations[1],
    "place_ticks": lambda record: record.durations[2],
}
"""The options that may be given with --resume when they say what the journal says."""


def check_resume_flags(args: argparse.Namespace, record) -> None:
    """Refuse an option that would shape the run, given with --resume: the journal decides
    (one that says what the journal says is fine)."""
    typed = getattr(args, "argv", ())
    for dest, (default, options) in getattr(args, "run_shaping", {}).items():
        value = getattr(args, dest, default)
        given = any(word == o or word.startswith(o + "=") for word in typed for o in options)
        if value == default and not given:  # "--robots 1" on a 3-robot journal is given
            continue
        name = option_name(dest)
        if dest in RESUME_MATCHED:
            recorded = RESUME_MATCHED[dest](record)
            if value != recorded:
                raise CommandError(
                    f"run: {name} {shown_value(value)} contradicts the journal "
                    f"{args.resume} ({shown_value(recorded)}); leave it out to resume"
                )
            continue
        raise CommandError(
            f"run: {name} is not taken with --resume (the journal {args.resume} holds the run)"
        )


def shown_value(value) -> str:
    return one_line(str(value))


def check_resume_outputs(args: argparse.Namespace) -> None:
    """A resumed run goes on in its journal: another ``--journal`` is refused (the other
    outputs were checked against the journal with every input, :func:`check_run_outputs`)."""
    path = args.journal
    if path and not same_file(path, args.resume):
        raise CommandError(
            f"run: --journal {one_line(path)} is not taken with --resume (the run goes "
            f"on in {one_line(args.resume)})"
        )


def same_file(one: str, other: str) -> bool:
    """Whether two paths name one file (also through links), or would."""
    try:
        return os.path.samefile(one, other)
    except OSError:
        return os.path.realpath(one) == os.path.realpath(other)


def check_resumed_schedule(problem: Problem, schedule, source: str) -> None:
    """Before one robot moves, the journal's schedule is checked by the simulator against
    its map and plan, every rule, to the goal: an edited schedule is refused here rather than
    found broken ticks into the run."""
    from tilebots.executor.check.replay import goal_cells, replay, world_of
    from tilebots.executor.check.rules import ScheduleViolation

    if schedule.map != problem.name:
        raise CommandError(
            f"{source}: schedule: for map {shown_value(schedule.map)}, the journal's map is "
            f"{shown_value(problem.name)}"
        )
    try:
        replay(world_of(problem, schedule.starts), schedule, goal_cells(problem))
    except (ScheduleViolation, ValueError) as violation:
        raise CommandError(
            f"{source}: schedule: does not hold on the journal's map ({violation})"
        ) from None


def report_stream(args: argparse.Namespace):
    """Where the report goes: stdout, unless the schedule itself is written there."""
    stdout = args.schedule_out is not None and is_stdout(args.schedule_out)
    return sys.stderr if stdout else sys.stdout


def report_json(result: ExecutionResult, moves: int) -> dict:
    assert result.metrics is not None
    return {
        "status": result.status.value,
        "moves": moves,
        "starts": [list(cell) for cell in result.starts],
        "starts_chosen": result.starts_chosen,
        "fallbacks": result.fallbacks,
        "attempts": result.attempts,
        "seconds": round(result.seconds, 6),
        "parked": list(result.parked),
        "segments": result.segments,
    } | result.metrics.as_dict()


def report_lines(
    result: ExecutionResult, moves: int, schedule_out: str | None, run_id: str | None = None
) -> list[str]:
    metrics = result.metrics
    assert metrics is not None
    robots = len(result.starts)
    speedup = metrics.speedup
    single = (
        f" (1 robot: {metrics.single_robot_makespan} ticks, speed-up {speedup:.2f}x)"
        if robots > 1 and speedup is not None
        else ""
    )
    # Relays change the physical sequence (extra places and picks), so they are said.
    relays = f"; {result.relays} relay{'s' if result.relays != 1 else ''}" if result.relays else ""
    bound = metrics.bound
    gap = "" if bound is None else f" (lower bound {bound.value}, gap {metrics.gap:.0%})"
    segments = f" ({result.segments} segments side by side)" if result.segments > 1 else ""
    lines = [
        f"run: {moves} moves, {robots} robot{'s' if robots > 1 else ''}; makespan "
        f"{metrics.makespan} ticks{gap}{single}{relays}; utilisation {metrics.utilisation:.0%}; "
        f"scheduled in {result.seconds:.3f} s{segments}"
    ]
    if result.parked:
        lines.append(
            f"  parked, idle: robot{'s' if len(result.parked) > 1 else ''} "
            f"{', '.join(map(str, result.parked))} (fewer acting robots were faster)"
        )
    how = "chosen" if result.starts_chosen else "given"
    for figures, cell in zip(metrics.robots, result.starts, strict=True):
        lines.append(
            f"  robot {figures.robot} (start {list(cell)}, {how}): {figures.steps} steps "
            f"({figures.carry_steps} carrying), {figures.picks} picks, {figures.places} places, "
            f"{figures.waiting} ticks waiting, utilisation {figures.utilisation:.0%}"
        )
    if run_id:
        lines.append(f"run id: {run_id}")
    if schedule_out is not None and not is_stdout(schedule_out):
        lines.append(f"schedule -> {schedule_out}")
    return lines
