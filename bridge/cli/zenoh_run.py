"""`run --zenoh` (and `--resume JOURNAL`): a schedule driven through Zenoh hardware bridges,
every acknowledged tick journalled; with `--journal` alone, the same journalled run on
simulated robots.

The bridges the executor starts, its session, the journal and the event publisher are closed
on every way out, Ctrl-C and SIGTERM included; while the robots are driven, the first of
those lets the tick at hand end and be journalled first; after an interrupt the command says
how to go on from the journal.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tilebots.bridge.cli.dispatching import run_graph
from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.network import SIMULATED, Network, open_executor_session
from tilebots.bridge.cli.pacing import (
    NOT_RESUMABLE,
    TICK_SECONDS,
    Pacing,
    Work,
    check_lockstep_options,
    dispatched,
    pacing_of,
    recorded_delays,
    recorded_pacing,
    report,
    simulated_fleet,
    steps_done,
    wants_adg,
)
from tilebots.bridge.cli.spawning import REJOIN_WINDOW, SpawnedBridges
from tilebots.bridge.cli.stopping import after_the_tick, terminating_on_sigterm
from tilebots.executor.core.events import (
    Event,
    Finished,
    RobotMoved,
    RunStarted,
    TickStarted,
    TilePicked,
    TilePlaced,
    start_view,
)
from tilebots.executor.core.journal import Journal, JournalRecord, journal_header
from tilebots.maps.text import one_line
from tilebots.robots.simulated import SimulatedRobot

if TYPE_CHECKING:  # the executor (numpy, scipy) and zenoh come when a run starts: fast --help
    import zenoh
    from tilebots.bridge.zenoh_adapter.action_fleet import ZenohActionFleet
    from tilebots.bridge.zenoh_adapter.fleet import EventPublisher, ZenohFleet
    from tilebots.executor.dispatch.delays import Delays
    from tilebots.executor.dispatch.graph import ActionGraph
    from tilebots.executor.results import ExecutionResult


def default_journal(args: argparse.Namespace) -> str:
    if args.journal:
        return args.journal
    if args.schedule_out:
        schedule = Path(args.schedule_out)
        return str(schedule.with_name(schedule.stem + ".journal"))
    return f"{args.run_id}.journal"


def drive_over_zenoh(
    args: argparse.Namespace,
    problem,
    plan,
    result: ExecutionResult,
    map_text: str,
    plan_document: dict,
    observers: Sequence = (),
    first_tick: int = 1,
    journal_path: str | None = None,
    network: Network | None = None,
    epoch: int = 1,
    resumed: JournalRecord | None = None,
) -> tuple[ExecutionResult, str | None]:
    """Drive ``result``'s schedule from ``first_tick`` through Zenoh bridges on ``network``
    (its ``bridges`` mode ``simulated``, or none: simulated robots), journalling every
    acknowledged tick; returns the result and the journal's path (``None`` for a run that
    failed past a takeover: its journal cannot be resumed). A new journal is started
    (recording the network) unless ``journal_path`` names the one a resumed run goes on with
    (``resumed``: what it was read to say, so it is appended to after the last whole line it
    was checked to hold)."""
    # The executor's driving (numpy, scipy) only when a run starts (fast --help).
    from tilebots.executor.driving import drive, run_started

    schedule = result.schedule
    assert schedule is not None
    durations = args.durations
    if network is not None and network.bridges == "simulated":
        network = None
    path = journal_path or default_journal(args)
    started = run_started(problem, plan, schedule, durations, args.run_id, first_tick, epoch)
    if resumed is not None:
        pacing: Pacing | None = recorded_pacing(args, resumed)
    elif wants_adg(args, network is not None):
        pacing = pacing_of(args)
    else:
        check_lockstep_options(args, network is not None)
        pacing = None
    # The bridges' pace in lockstep too (the same draws), as the journal keeps it.
    if pacing is None and resumed is not None:
        paced = recorded_delays(resumed, path)
    else:
        paced = pacing or pacing_of(args)
    # Refused before anything is written: a schedule that cycles, delays for a robot not there.
    delays = paced.delays(schedule.robots)
    if pacing is not None:
        graph = run_graph(schedule, durations)
    bridges = SpawnedBridges()
    journalled: list[Journal] = []  # the journal, once open: whether it can be resumed
    with terminating_on_sigterm(), contextlib.ExitStack() as stack, _resume_hint(path, journalled):
        stack.callback(bridges.close)
        if journal_path is None:
            header = journal_header(
                args.run_id,
                map_text,
                problem.name,
                plan_document,
                schedule,
                (durations.move, durations.pick, durations.place),
                None if network is None else network.bridge_endpoint,
            ) | {"network": (network or SIMULATED).to_json()}
            header |= paced.header()
            done = None if pacing is None else [0] * schedule.robots
            try:
                journal = Journal(path, header, args.journal_sync, done=done)
            except FileExistsError:
                raise CommandError(
                    f"{path}: a journal is already there (resume it with "
                    f"--resume, or name another with --journal)"
                ) from None
        else:
            assert resumed is not None
            done = None if resumed.done is None else list(resumed.done)
            journal = Journal(path, None, args.journal_sync, resumed, done=done)
        stack.callback(journal.close)
        journalled.append(journal)
        if pacing is not None:
            run = _PacedRun(args, graph, pacing, journal, started, result, observers, delays)
            # A new run's lost robot is taken over; a resumed run's journal does not hold
            # the order the robots pick the moves in.
            work = Work(problem, plan, durations, journal) if resumed is None else None
            outcome = run.drive(network, stack, bridges, work)
            # A run past a takeover is not resumed: no hint to resume it where it failed.
            return outcome, path if outcome.finished or not journal.taken_over else None
        if network is None:
            view = start_view(started)
            ports = [
                SimulatedRobot(r, cell, carrying)
                for r, (cell, carrying) in enumerate(zip(view.robots, view.carrying, strict=True))
            ]
            with after_the_tick() as stop:
                outcome = drive(
                    problem,
                    plan,
                    result,
                    durations,
                    [journal, *observers],
                    ports,
                    run_id=args.run_id,
                    first_tick=first_tick,
                    stop=stop,
                    epoch=epoch,
                )
            return outcome, path
        fleet = _open_fleet(args, network, started, stack)
        try:
            if network.spawn:
                # The bridges' own pace: the same delay draws as a run at their own pace.
                options = paced.bridge_options()
                _start_missing_bridges(args, network, fleet, bridges, first_tick > 1, options)
            fleet.wait_for_bridges(lambda: bridges.check(fleet.present))
        except ConnectionError as error:
            raise CommandError(f"run: {error}") from None
        publisher = _publisher(fleet.session, args.run_id, stack)
        clock = LockstepClock()
        with after_the_tick() as stop:  # the tick at hand ends, journalled, before a stop
            outcome = drive(
                problem,
                plan,
                result,
                durations,
                [journal, publisher, *observers, clock],
                fleet=fleet,
                run_id=args.run_id,
                first_tick=first_tick,
                stop=stop,
                epoch=epoch,
            )
        args.dispatch_report = clock.report(args, schedule.makespan - first_tick + 1)
        if outcome.finished:
            bridges.grace = 3.0
    return outcome, path


class LockstepClock:
    """An observer timing a lockstep run over Zenoh on the wall clock, from its first tick's
    start to its end: the figure a run at the robots' own pace is compared with."""

    name = "lockstep clock"

    def __init__(self) -> None:
        self.first: float | None = None
        self.last: float | None = None
        self.actions = 0

    def __call__(self, event: Event) -> None:
        if isinstance(event, TickStarted) and self.first is None:
            self.first = time.monotonic()
        elif isinstance(event, RobotMoved | TilePicked | TilePlaced):
            self.actions += 1
        elif isinstance(event, Finished):
            self.last = time.monotonic()

    def report(self, args: argparse.Namespace, ticks: int) -> dict[str, Any]:
        """The figures of the report (as a run at the robots' own pace has them)."""
        seconds = 0.0 if self.first is None or self.last is None else self.last - self.first
        spec = pacing_of(args)
        latency = getattr(args, "bridge_latency", 0.0)
        return {
            "mode": "lockstep",
            "delays": str(spec.spec),
            "delay_seed": spec.seed,
            "seconds": round(seconds, 6),
            "planned_seconds": ticks * (latency / 1000 if latency > 0 else 1.0),
            "actions": self.actions,
            "dependency_waits": 0,
            "following_moves": 0,
            "switches": 0,
            "clock": "wall",
        }


class _PacedRun:
    """A run at the robots' own pace (bridge/cli/pacing.py), on simulated robots or over
    Zenoh, journalled step by step."""

    def __init__(
        self,
        args: argparse.Namespace,
        graph: ActionGraph,
        pacing: Pacing,
        journal: Journal,
        started: RunStarted,
        result: ExecutionResult,
        observers: Sequence,
        delays: Delays,
    ) -> None:
        self.args, self.graph, self.pacing, self.journal = args, graph, pacing, journal
        self.delays = delays
        self.started, self.result, self.observers = started, result, observers
        assert journal.done is not None
        self.counts = journal.done
        self.inputs = [journal.path]
        """What the action log must not overwrite (the map and the plan were checked before)."""
        """Every robot's steps done: the journal's, kept up to date by it."""

    def drive(
        self,
        network: Network | None,
        stack: contextlib.ExitStack,
        bridges: SpawnedBridges,
        work: Work | None = None,
    ) -> ExecutionResult:
        from tilebots.executor.core.observers import Observers
        from tilebots.executor.dispatch.actionlog import ActionLog

        args, graph = self.args, self.graph
        log = ActionLog()
        if network is None:
            fleet = simulated_fleet(graph, self.counts, self.delays)
            audience = Observers([self.journal, log, *self.observers])
            tick_seconds, clock = TICK_SECONDS, "virtual"
        else:
            fleet = self._zenoh_fleet(network, stack, bridges)
            publisher = _publisher(fleet.session, args.run_id, stack)
            audience = Observers([self.journal, publisher, log, *self.observers])
            latency = getattr(args, "bridge_latency", 0.0)
            tick_seconds = latency / 1000 if network.spawn and latency > 0 else 1.0
            clock = "wall"
        audience.emit(self.started)
        with after_the_tick() as stop:  # the orders in flight end, journalled, before a stop
            try:
                outcome, figures, taken = dispatched(
                    graph, fleet, audience, self.result, self.counts, self.pacing, stop,
                    tick_seconds, work,
                )  # fmt: skip
            finally:  # what was carried out, also when the run stopped
                if getattr(args, "action_log", None) is not None:
                    log.write(args.action_log, self.inputs)
        args.dispatch_report = report(figures, graph, self.pacing, tick_seconds, clock) | taken
        if outcome.finished:
            bridges.grace = 3.0
        return replace(outcome, dropped_observers=tuple(audience.dropped))

    def _zenoh_fleet(
        self, network: Network, stack: contextlib.ExitStack, bridges: SpawnedBridges
    ) -> ZenohActionFleet:
        from tilebots.bridge.zenoh_adapter.action_fleet import LockstepBridge
        from tilebots.robots.port import RobotError

        args = self.args
        fleet = _open_fleet(args, network, self.started, stack, paced=True)
        try:
            if network.spawn:
                options = self.pacing.bridge_options()
                resumed = self.started.epoch > 1
                steps = dict(enumerate(self.counts)) if resumed else {}
                _start_missing_bridges(args, network, fleet, bridges, resumed, options, steps)
            fleet.wait_for_bridges(lambda: bridges.check(fleet.present))
            states = fleet.states()
        except (ConnectionError, RobotError) as error:
            reason = str(error) if isinstance(error, LockstepBridge) else one_line(str(error))
            raise CommandError(f"run: {reason}") from None
        self.counts[:] = steps_done(self.graph, self.counts, states, self.pacing.queue)
        return fleet


def _start_missing_bridges(
    args: argparse.Namespace,
    network: Network,
    fleet: ZenohFleet,
    bridges: SpawnedBridges,
    resumed: bool,
    options: Sequence[str] = (),
    steps: dict[int, int] | None = None,
) -> None:
    """One driver per robot: a resumed run first waits for the bridges that outlived their
    executor (they rejoin its endpoint) and starts bridges only for the robots without one."""
    up = fleet.wait_for_present(REJOIN_WINDOW) if resumed else set()
    fleet.check_drivers()
    missing = [r for r in range(fleet.robots) if r not in up]
    if resumed:
        kept = ", ".join(map(str, sorted(up))) or "none"
        print(f"run {args.run_id}: bridges still up for robots {kept}; starting "
              f"{', '.join(map(str, missing)) or 'none'}", file=sys.stderr)  # fmt: skip
    endpoint = network.bridge_endpoint
    assert endpoint is not None
    bridges.start(args.run_id, missing, endpoint, args, options, steps or {})


@contextlib.contextmanager
def _resume_hint(journal: str, opened: Sequence[Journal]) -> Iterator[None]:
    """On an interrupt (Ctrl-C, a signal), say how to go on before the command ends (the
    journal ``opened``, once it is: a run that went past a takeover cannot go on)."""
    try:
        yield
    except BaseException as stop:
        if not isinstance(stop, Exception) and os.path.exists(journal):
            if any(j.taken_over for j in opened):
                print(f"tilebots: {journal}: {NOT_RESUMABLE}", file=sys.stderr)
            else:
                print(f"tilebots: the journal keeps every acknowledged tick or step; go on "
                      f"with: tilebots run --resume {journal}", file=sys.stderr)  # fmt: skip
        raise


def _open_fleet(
    args: argparse.Namespace,
    network: Network,
    started: RunStarted,
    stack: contextlib.ExitStack,
    paced: bool = False,
) -> ZenohFleet:
    """The fleet of the run's bridges (``paced``: robots at their own pace, taking orders)."""
    # The adapter imports zenoh: only when a run over Zenoh starts (fast --help).
    from tilebots.bridge.zenoh_adapter.action_fleet import ZenohActionFleet
    from tilebots.bridge.zenoh_adapter.fleet import FleetSettings, ZenohFleet

    try:
        settings = FleetSettings(args.ack_timeout, args.retries, args.presence_timeout)
    except ValueError as error:
        raise CommandError(str(error)) from None
    try:
        session = open_executor_session(network)
    except ConnectionError as error:
        raise CommandError(str(error)) from None
    stack.callback(session.close)
    kind = ZenohActionFleet if paced else ZenohFleet
    try:
        return stack.enter_context(kind(session, started, settings))
    except ConnectionError as error:  # a second executor for the run
        raise CommandError(f"run: {error}") from None


def _publisher(session: zenoh.Session, run: str, stack: contextlib.ExitStack) -> EventPublisher:
    # The adapter imports zenoh: only when a run over Zenoh starts (fast --help).
    from tilebots.bridge.zenoh_adapter.fleet import EventPublisher

    publisher = EventPublisher(session, run)
    stack.callback(publisher.close)
    return publisher
