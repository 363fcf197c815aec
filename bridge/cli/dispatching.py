"""`tilebots run --dispatch adg|lockstep --delays SPEC --delay-seed N --action-log FILE`: the
run's robots at their own pace (docs/executor.md, "Asynchronous execution").

Without ``--zenoh`` the robots are simulated on a virtual clock (a discrete-event simulation
under the seeded delay model); any of these options makes the run dispatched, lockstep by
default (``adg`` by default with ``--zenoh``, which bridge/cli/zenoh_run.py drives). With none
of them a simulated run is driven tick by tick as before.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.takeovers import (
    add_lose_argument,
    check_losses,
    dispatch_run,
    takeover_figures,
    takeover_lines,
)
from tilebots.maps.atomic import Output

if TYPE_CHECKING:
    from tilebots.executor.core.events import Observer
    from tilebots.executor.core.schedule import Schedule
    from tilebots.executor.dispatch.delays import DelaySpec
    from tilebots.executor.dispatch.graph import ActionGraph
    from tilebots.executor.results import ExecutionResult
    from tilebots.planner.plan import Plan
    from tilebots.planner.problem import Problem
    from tilebots.robots.model import Durations

DISPATCH_MODES = ("adg", "lockstep")


def add_dispatch_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group(
        "robots at their own pace (docs/executor.md, 'Asynchronous execution')"
    )
    group.add_argument(
        "--dispatch",
        choices=DISPATCH_MODES,
        default=None,
        help="adg: each robot goes on as soon as what its next action depends on is done; "
        "lockstep: tick by tick (default: adg with --zenoh, else lockstep; any of these "
        "options runs simulated robots on a virtual clock)",
    )
    group.add_argument(
        "--delays",
        type=delays_argument,
        default=None,
        metavar="SPEC",
        help="how long actions really take: lognormal:SIGMA, stops:K, slow:ROBOT:FACTOR or "
        "none, comma-separated (default none)",
    )
    group.add_argument(
        "--delay-seed",
        type=int,
        default=0,
        metavar="N",
        help="the seed of the delay draws; the same seed gives the same draws in both modes",
    )
    group.add_argument(
        "--reorder",
        action="store_true",
        help="adg: a robot ready to step onto a cell passes a late robot scheduled there "
        "before it, where that keeps the dependencies acyclic",
    )
    group.add_argument(
        "--action-log",
        default=None,
        metavar="FILE",
        help="write one JSON line per action carried out (docs/formats.md, 'Action log')",
    )
    add_lose_argument(group)


def delays_argument(text: str) -> DelaySpec:
    from tilebots.executor.dispatch.delays import DelaySpecError, parse_delays

    try:
        return parse_delays(text)
    except DelaySpecError as error:
        raise argparse.ArgumentTypeError(str(error).removeprefix("--delays: ")) from None


def dispatch_wanted(args: argparse.Namespace) -> bool:
    """Whether the run is dispatched (any of the options given)."""
    given = ("dispatch", "delays", "action_log", "lose")
    return getattr(args, "reorder", False) or any(getattr(args, n, None) is not None for n in given)


def dispatch_outputs(args: argparse.Namespace) -> list[Output]:
    """The files the dispatch writes, for the check of every output before any work."""
    path = getattr(args, "action_log", None)
    return [] if path is None else [Output("--action-log", path)]


def run_graph(schedule: Schedule, durations: Durations) -> ActionGraph:
    """The dependency graph of the run's schedule, or one line saying where it cycles."""
    from tilebots.executor.dispatch.graph import DependencyCycle, build_graph

    try:
        return build_graph(schedule, durations)
    except DependencyCycle as cycle:
        message = f"run: the schedule cannot run at the robots' own pace: {cycle}"
        raise CommandError(message) from None


def drive_dispatched(
    args: argparse.Namespace,
    problem: Problem,
    plan: Plan,
    result: ExecutionResult,
    observers: tuple[Observer, ...],
    inputs: list[str],
) -> tuple[ExecutionResult, dict]:
    """Dispatch ``result``'s schedule to simulated robots under the delay model; the result
    as the report shows it and the dispatch's own figures (``dispatch`` in the report)."""
    from dataclasses import replace

    from tilebots.executor.core.observers import Observers
    from tilebots.executor.dispatch.actionlog import ActionLog
    from tilebots.executor.dispatch.delays import NO_DELAYS, Delays, DelaySpecError
    from tilebots.executor.dispatch.dispatcher import (
        DispatchMode,
        DispatchSettings,
    )
    from tilebots.executor.dispatch.simulation import SimulatedFleet
    from tilebots.executor.driving import run_started
    from tilebots.executor.results import ExecutionStatus

    schedule = result.schedule
    assert schedule is not None
    spec = args.delays or NO_DELAYS
    try:
        delays = Delays(spec, args.delay_seed, schedule.robots)
    except DelaySpecError as error:
        raise CommandError(str(error)) from None
    lose = getattr(args, "lose", None)
    graph = run_graph(schedule, args.durations)
    unfit = check_losses(lose, schedule.robots, [len(nodes) for nodes in graph.of_robot])
    if unfit is not None:
        raise CommandError(unfit)
    mode = DispatchMode(args.dispatch or "lockstep")
    log = ActionLog()
    audience = Observers([*observers, log])
    audience.emit(run_started(problem, plan, schedule, args.durations, args.run_id))
    fleet = SimulatedFleet(schedule.starts, delays.seconds, lose_on=lose)
    settings = DispatchSettings(mode=mode, reorder=args.reorder)
    taken = dispatch_run(problem, plan, result, fleet, audience, settings, args.durations,
                         result.assignments)  # fmt: skip
    outcome = taken.dispatched
    if args.action_log is not None:
        log.write(args.action_log, inputs)
    figures = {
        "mode": mode.value,
        "delays": str(spec),
        "delay_seed": args.delay_seed,
        "status": outcome.status.value,
        "seconds": round(outcome.seconds, 6),
        "planned_seconds": float(schedule.makespan),
        "actions": len(outcome.done),
        "dependency_waits": outcome.waits,
        "following_moves": graph.following,
        "switches": outcome.switches,
    }
    if lose is not None or taken.takeovers:
        figures |= takeover_figures(taken)
    dropped = tuple(audience.dropped)
    if taken.finished:
        return replace(result, dropped_observers=dropped), figures
    failed = replace(result, status=ExecutionStatus.ROBOT_FAILED, message=taken.message)
    return replace(failed, dropped_observers=dropped), figures


def dispatch_line(figures: dict) -> str:
    """The report's line of a dispatched run."""
    line = (
        f"dispatch: {figures['mode']}, delays {figures['delays']} (seed {figures['delay_seed']}): "
        f"{figures['seconds']:.2f} s on the {figures.get('clock', 'virtual')} clock for "
        f"{figures['planned_seconds']:g} s "
        f"planned; {figures['actions']} actions, {figures['dependency_waits']} dependency waits, "
        f"{figures['following_moves']} following moves serialised"
        + (f", {figures['switches']} cells passed first" if figures["switches"] else "")
    )
    return "\n".join([line, *takeover_lines(figures)])
