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
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.network import Network, network_of, open_executor_session
from tilebots.bridge.cli.spawning import SpawnedBridges, alive_robots
from tilebots.bridge.cli.stopping import after_the_tick, terminating_on_sigterm
from tilebots.executor.core.events import RunStarted, start_view
from tilebots.executor.core.journal import Journal, JournalRecord, journal_header
from tilebots.robots.simulated import SimulatedRobot

if TYPE_CHECKING:  # the executor (numpy, scipy) and zenoh come when a run starts: fast --help
    import zenoh
    from tilebots.bridge.zenoh_adapter.fleet import EventPublisher, ZenohFleet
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
    remembered_endpoint: str | None = None,
    simulated: bool = False,
    resumed: JournalRecord | None = None,
) -> tuple[ExecutionResult, str]:
    """Drive ``result``'s schedule from ``first_tick`` through Zenoh bridges (or, with
    ``simulated``, simulated robots), journalling every acknowledged tick; returns the result
    and the journal's path. A new journal is started unless ``journal_path`` names the one a
    resumed run goes on with (``resumed``: what it was read to say, so it is appended to
    after the last whole line it was checked to hold)."""
    # The executor's driving (numpy, scipy) only when a run starts (fast --help).
    from tilebots.executor.driving import drive, run_started

    schedule = result.schedule
    assert schedule is not None
    durations = args.durations
    network = None if simulated else network_of(args, remembered_endpoint)
    path = journal_path or default_journal(args)
    started = run_started(problem, plan, schedule, durations, args.run_id, first_tick)
    bridges = SpawnedBridges()
    with terminating_on_sigterm(), contextlib.ExitStack() as stack, _resume_hint(path):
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
            )
            try:
                journal = Journal(path, header, args.journal_sync)
            except FileExistsError:
                raise CommandError(
                    f"{path}: a journal is already there (resume it with "
                    f"--resume, or name another with --journal)"
                ) from None
        else:
            journal = Journal(path, None, args.journal_sync, resumed)
        stack.callback(journal.close)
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
                )
            return outcome, path
        fleet = _open_fleet(args, network, started, stack)
        if network.spawn:
            up = (
                alive_robots(fleet.session, args.run_id, schedule.robots)
                if first_tick > 1
                else set()
            )
            missing = [r for r in range(schedule.robots) if r not in up]
            endpoint = network.bridge_endpoint
            assert endpoint is not None
            bridges.start(args.run_id, missing, endpoint, args)
        try:
            fleet.wait_for_bridges(bridges.check)
        except ConnectionError as error:
            raise CommandError(f"run: {error}") from None
        publisher = _publisher(fleet.session, args.run_id, stack)
        with after_the_tick() as stop:  # the tick at hand ends, journalled, before a stop
            outcome = drive(
                problem,
                plan,
                result,
                durations,
                [journal, publisher, *observers],
                fleet=fleet,
                run_id=args.run_id,
                first_tick=first_tick,
                stop=stop,
            )
        if outcome.finished:
            bridges.grace = 3.0
    return outcome, path


@contextlib.contextmanager
def _resume_hint(journal: str) -> Iterator[None]:
    """On an interrupt (Ctrl-C, a signal), say how to go on before the command ends."""
    try:
        yield
    except BaseException as stop:
        if not isinstance(stop, Exception) and os.path.exists(journal):
            print(f"tilebots: the journal keeps every acknowledged tick; go on with: "
                  f"tilebots run --resume {journal}", file=sys.stderr)  # fmt: skip
        raise


def _open_fleet(
    args: argparse.Namespace, network: Network, started: RunStarted, stack: contextlib.ExitStack
) -> ZenohFleet:
    # The adapter imports zenoh: only when a run over Zenoh starts (fast --help).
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
    return stack.enter_context(ZenohFleet(session, started, settings))


def _publisher(session: zenoh.Session, run: str, stack: contextlib.ExitStack) -> EventPublisher:
    # The adapter imports zenoh: only when a run over Zenoh starts (fast --help).
    from tilebots.bridge.zenoh_adapter.fleet import EventPublisher

    publisher = EventPublisher(session, run)
    stack.callback(publisher.close)
    return publisher
