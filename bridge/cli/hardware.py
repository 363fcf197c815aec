"""Robots over Zenoh on the command line: `run --zenoh` (and `--resume JOURNAL`), the reference
hardware bridge (`tilebots bridge`) and a remote follower of a run (`tilebots watch`).

The embedded default needs no server: the executor opens a Zenoh peer listening on a free
port of 127.0.0.1 and starts one reference bridge per robot as a subprocess, connected to it;
the bridges are stopped and reaped on every way out (Ctrl-C and SIGTERM included). For real
robots, `--zenoh-listen` / `--zenoh-connect` (and a Zenoh JSON5 `--zenoh-config`) say where
the hardware bridges are, and none is started (`--bridges external`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from tilebots.bridge.cli.errors import CommandError
from tilebots.executor.events import (
    Event,
    EventFormatError,
    Finished,
    RunStarted,
    RunStatus,
    RunView,
    TickEnded,
    advance_to,
    apply_event,
    event_from_json,
    start_view,
)
from tilebots.executor.journal import Journal, journal_header
from tilebots.robots.simulated import SimulatedRobot

if TYPE_CHECKING:  # the executor (numpy, scipy) is imported when a run starts: fast --help
    from tilebots.executor.execution import ExecutionResult

ZENOH_OPTIONS = ("zenoh_listen", "zenoh_connect", "zenoh_config")


def add_zenoh_arguments(parser: argparse.ArgumentParser) -> None:
    """`run`'s options for robots over Zenoh."""
    group = parser.add_argument_group("robots over Zenoh (docs/zenoh.md)")
    group.add_argument(
        "--zenoh",
        action="store_true",
        help="drive the robots through Zenoh hardware bridges (embedded default: a peer on "
        "127.0.0.1 and one reference bridge per robot as a subprocess)",
    )
    group.add_argument(
        "--zenoh-listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="listen on this Zenoh endpoint (e.g. tcp/127.0.0.1:7447)",
    )
    group.add_argument(
        "--zenoh-connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="connect to this Zenoh endpoint (a router or the bridges' peer)",
    )
    group.add_argument(
        "--zenoh-config",
        default=None,
        metavar="FILE",
        help="a Zenoh JSON5 configuration (the options above win)",
    )
    group.add_argument(
        "--bridges",
        choices=("spawn", "external"),
        default=None,
        help="start reference bridges (default when no endpoint is given) or "
        "wait for external ones",
    )
    group.add_argument(
        "--journal",
        default=None,
        metavar="FILE",
        help="the run journal (default: beside the schedule, or RUN_ID.journal)",
    )
    group.add_argument(
        "--journal-sync",
        action="store_true",
        help="also sync the journal to disk every tick (survives a power cut; costs ms a tick)",
    )
    group.add_argument(
        "--resume",
        default=None,
        metavar="JOURNAL",
        help="go on with the run a journal recorded, from its last tick",
    )
    group.add_argument(
        "--ack-timeout", type=float, default=0.5, help="seconds before a command is sent again"
    )
    group.add_argument("--retries", type=int, default=5, help="times a command is sent again")
    group.add_argument(
        "--presence-timeout",
        type=float,
        default=60.0,
        help="seconds to wait for every robot's bridge (a bridge that ends sooner fails at once)",
    )
    group.add_argument(
        "--bridge-latency",
        type=float,
        default=0.0,
        metavar="MS",
        help="spawned bridges: simulated latency per command",
    )
    group.add_argument(
        "--bridge-jitter",
        type=float,
        default=0.0,
        metavar="MS",
        help="spawned bridges: latency jitter",
    )
    group.add_argument(
        "--bridge-drop-rate",
        type=float,
        default=0.0,
        metavar="P",
        help="spawned bridges: share of acknowledgements lost",
    )
    group.add_argument(
        "--bridge-log",
        default=None,
        metavar="PREFIX",
        help="spawned bridges: log commands carried out to PREFIX<robot>.jsonl",
    )


def wants_zenoh(args: argparse.Namespace) -> bool:
    return bool(args.zenoh or any(getattr(args, name) for name in ZENOH_OPTIONS))


def default_journal(args: argparse.Namespace) -> str:
    if args.journal:
        return args.journal
    if args.schedule_out:
        schedule = Path(args.schedule_out)
        return str(schedule.with_name(schedule.stem + ".journal"))
    return f"{args.run_id}.journal"


# -- sessions and bridges ----------------------------------------------------------------------


@dataclass(frozen=True)
class Network:
    """Where the executor's session sits: its settings and the endpoint bridges connect to."""

    listen: tuple[str, ...]
    connect: tuple[str, ...]
    config_file: str | None
    spawn: bool

    @property
    def bridge_endpoint(self) -> str | None:
        return self.listen[0] if self.listen else (self.connect[0] if self.connect else None)


def network_of(args: argparse.Namespace, remembered: str | None = None) -> Network:
    from tilebots.bridge.zenoh_adapter.protocol import free_loopback_port, loopback_endpoint

    listen = tuple(args.zenoh_listen or ())
    connect = tuple(args.zenoh_connect or ())
    spawn = args.bridges == "spawn" or (
        args.bridges is None and not listen and not connect and not args.zenoh_config
    )
    if not listen and not connect and not args.zenoh_config:
        # Embedded: a resumed run listens where it did, so surviving bridges find it again.
        listen = (remembered or loopback_endpoint(free_loopback_port()),)
    return Network(listen, connect, args.zenoh_config, spawn)


@contextlib.contextmanager
def terminating_on_sigterm() -> Iterator[None]:
    """SIGTERM unwinds like Ctrl-C, so every `finally` (bridges, sessions, files) runs."""

    def interrupt(signum: int, _frame: object) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def bridge_command(run: str, robots: Sequence[int], endpoint: str, *options: str) -> list[str]:
    """The command line of a reference bridge for ``robots`` of ``run`` at ``endpoint``."""
    ids = ",".join(map(str, robots))
    return [sys.executable, "-m", "tilebots.bridge.cli", "bridge", "--run", run,
            "--robots", ids, "--connect", endpoint, *options]  # fmt: skip


class SpawnedBridges:
    """Reference bridges as subprocesses, one per robot; stopped and reaped on close."""

    def __init__(self) -> None:
        self.processes: list[subprocess.Popen] = []
        self.grace = 0.0

    def start(
        self, run: str, robots: Sequence[int], endpoint: str, args: argparse.Namespace
    ) -> None:
        for robot in robots:
            command = bridge_command(
                run, (robot,), endpoint,
                "--latency", str(args.bridge_latency), "--jitter", str(args.bridge_jitter),
                "--drop-rate", str(args.bridge_drop_rate), "--seed", str(robot),
                "--idle-timeout", "10",
            )  # fmt: skip
            if args.bridge_log:
                command += ["--log", f"{args.bridge_log}{robot}.jsonl"]
            # Own process group: a Ctrl-C at the terminal reaches us, and we stop them.
            self.processes.append(
                subprocess.Popen(command, stdin=subprocess.DEVNULL, start_new_session=True)
            )

    def check(self) -> None:
        """Raise when a bridge started here has already ended (it will never show up)."""
        for process in self.processes:
            if process.poll() is not None:
                raise ConnectionError(f"a reference bridge ended with status {process.returncode}")

    def close(self) -> None:
        """Stop and reap every bridge. After a finished run they end by themselves (they heard
        its last event): :attr:`grace` gives them the time to before they are asked."""
        deadline = time.monotonic() + self.grace
        for process in self.processes:
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(timeout=max(deadline - time.monotonic(), 0))
        for process in self.processes:
            if process.poll() is None:
                process.terminate()
        for process in self.processes:
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        self.processes.clear()


def open_executor_session(network: Network):
    from tilebots.bridge.zenoh_adapter.protocol import SessionSettings, open_session

    return open_session(
        SessionSettings("peer", network.listen, network.connect, network.config_file)
    )


def alive_robots(session, run: str, robots: int, timeout: float = 0.5) -> set[int]:
    """The robots whose bridge is up now (a resumed run starts bridges only for the others)."""
    from tilebots.bridge.zenoh_adapter.protocol import alive_robot_key

    found: set[int] = set()
    for reply in session.liveliness().get(alive_robot_key(run, "*"), timeout=timeout):
        if reply.ok is not None:
            tail = str(reply.ok.key_expr).rsplit("/", 1)[-1]
            if tail.isdigit() and int(tail) < robots:
                found.add(int(tail))
    return found


# -- run over Zenoh ----------------------------------------------------------------------------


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
) -> tuple[ExecutionResult, str]:
    """Drive ``result``'s schedule from ``first_tick`` through Zenoh bridges (or, with
    ``simulated``, simulated robots), journalling every acknowledged tick; returns the result
    and the journal's path. A new journal is started unless ``journal_path`` names the one a
    resumed run goes on with."""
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
            journal = Journal(path, None, args.journal_sync)
        stack.callback(journal.close)
        if network is None:
            view = start_view(started)
            ports = [
                SimulatedRobot(r, cell, carrying)
                for r, (cell, carrying) in enumerate(zip(view.robots, view.carrying, strict=True))
            ]
            outcome = drive(
                problem,
                plan,
                result,
                durations,
                [journal, *observers],
                ports,
                run_id=args.run_id,
                first_tick=first_tick,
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
        outcome = drive(
            problem,
            plan,
            result,
            durations,
            [journal, publisher, *observers],
            fleet=fleet,
            run_id=args.run_id,
            first_tick=first_tick,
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


def _open_fleet(args: argparse.Namespace, network: Network, started: RunStarted, stack):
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


def _publisher(session, run: str, stack):
    from tilebots.bridge.zenoh_adapter.fleet import EventPublisher

    publisher = EventPublisher(session, run)
    stack.callback(publisher.close)
    return publisher


# -- tilebots bridge ---------------------------------------------------------------------------


def robots_argument(text: str) -> tuple[int, ...]:
    try:
        robots = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected robot ids like 0,1, found {text!r}") from None
    if not robots or any(r < 0 or r > 9999 for r in robots) or len(set(robots)) != len(robots):
        raise argparse.ArgumentTypeError(f"expected distinct robot ids 0..9999, found {text!r}")
    return robots


def register(commands: argparse._SubParsersAction) -> None:
    from tilebots.bridge.cli.runs import run_id_argument

    bridge = commands.add_parser(
        "bridge", help="a reference hardware bridge: simulated robots driven over Zenoh"
    )
    bridge.add_argument(
        "--run", dest="run_id", required=True, type=run_id_argument, help="the run id"
    )
    bridge.add_argument("--robots", required=True, type=robots_argument, help="ids, e.g. 0,1")
    bridge.add_argument(
        "--connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="the executor's endpoint (default tcp/127.0.0.1:7447)",
    )
    bridge.add_argument("--listen", action="append", default=None, metavar="ENDPOINT")
    bridge.add_argument("--zenoh-config", default=None, metavar="FILE")
    bridge.add_argument("--latency", type=float, default=0.0, metavar="MS")
    bridge.add_argument("--jitter", type=float, default=0.0, metavar="MS")
    bridge.add_argument("--drop-rate", type=float, default=0.0, metavar="P")
    bridge.add_argument("--seed", type=int, default=0)
    bridge.add_argument(
        "--idle-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="stop after this long without an executor",
    )
    bridge.add_argument(
        "--log",
        default=None,
        help="the bridge's memory: a JSON line per command carried out; started again with "
        "the same file, a bridge goes on from it (no command carried out twice)",
    )
    bridge.set_defaults(run=run_bridge)

    watch = commands.add_parser("watch", help="follow a run from its Zenoh event stream")
    watch.add_argument(
        "--run", dest="run_id", required=True, type=run_id_argument, help="the run id"
    )
    watch.add_argument(
        "--connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="the executor's endpoint (default tcp/127.0.0.1:7447)",
    )
    watch.add_argument("--zenoh-config", default=None, metavar="FILE")
    watch.add_argument(
        "--timeout", type=float, default=600.0, metavar="S", help="give up after this long"
    )
    watch.add_argument("--json", action="store_true", help="print the final state as JSON")
    watch.add_argument("--quiet", action="store_true", help="no progress lines")
    from tilebots.bridge.cli import viewing

    viewing.add_viewer_arguments(watch, connect="--rerun-connect")
    watch.set_defaults(run=viewing.with_view(run_watch))


def _client(args: argparse.Namespace, mode: str = "client"):
    from tilebots.bridge.zenoh_adapter.protocol import SessionSettings, open_session

    connect = tuple(args.connect or ("tcp/127.0.0.1:7447",))
    listen = tuple(getattr(args, "listen", None) or ())
    return open_session(SessionSettings(mode, listen, connect, args.zenoh_config))


class _Quit(Exception):
    """SIGTERM or Ctrl-C before a bridge serves, or while it closes: just end."""


def run_bridge(args: argparse.Namespace) -> int:
    from tilebots.bridge.zenoh_adapter.reference import BridgeSettings, ReferenceBridge

    try:
        settings = BridgeSettings(
            args.latency, args.jitter, args.drop_rate, args.seed, args.idle_timeout, args.log
        )
    except ValueError as error:
        raise CommandError(str(error)) from None
    serving: list[ReferenceBridge] = []

    def stop(_signum: int, _frame: object) -> None:
        # SIGTERM and Ctrl-C are how a bridge is told to stop: while it serves, it finishes
        # the command at hand; before or after, it just ends. Never a message: it was asked.
        if serving:
            serving[0].stop()
        else:
            raise _Quit

    previous = {signum: signal.signal(signum, stop) for signum in (signal.SIGTERM, signal.SIGINT)}
    try:
        session = _client(args)
        try:
            bridge = ReferenceBridge(session, args.run_id, args.robots, settings)
            serving.append(bridge)
            try:
                bridge.serve()
            finally:
                serving.clear()
                bridge.close()
        finally:
            session.close()
    except _Quit:
        return 0
    except ConnectionError as error:
        raise CommandError(str(error)) from None
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return 0


# -- tilebots watch ----------------------------------------------------------------------------


class RunFollower:
    """Rebuilds a run from its event stream (and its ``run`` queryable, for a late joiner):
    the static part from ``RunStarted``, the state from the schedule as ticks end; every event
    also goes to ``observers`` (a Rerun view)."""

    def __init__(self, session, run: str, observers: Sequence = ()) -> None:
        from tilebots.bridge.zenoh_adapter.protocol import (
            GarbageLog,
            PayloadError,
            alive_executor_key,
            alive_watcher_key,
            decode_json,
            events_key,
        )

        self.session = session
        self.run = run
        self.view: RunView | None = None
        self.observers = list(observers)
        self._decode = decode_json
        self._payload_error = PayloadError
        self.garbage = GarbageLog("watch")
        self._changed = threading.Condition()
        self._pending: list[Event] = []
        self._subscriber = session.declare_subscriber(events_key(run), self._on_event)
        self.executor_gone = False
        self._executor = session.liveliness().declare_subscriber(
            alive_executor_key(run), self._on_executor, history=True
        )
        # Declared after the subscriber: whoever sees the token knows the follower listens.
        self._token = session.liveliness().declare_token(alive_watcher_key(run, str(session.zid())))

    def _on_event(self, sample) -> None:
        key = str(sample.key_expr)
        try:
            event = event_from_json(self._decode(sample.payload.to_bytes(), self.run))
        except self._payload_error as error:
            self.garbage(key, error)
            return
        except EventFormatError as error:
            self.garbage(key, self._payload_error("bad event", str(error)))
            return
        with self._changed:
            self._pending.append(event)
            self._changed.notify_all()

    def _on_executor(self, sample) -> None:
        import zenoh

        with self._changed:
            self.executor_gone = sample.kind == zenoh.SampleKind.DELETE
            self._changed.notify_all()

    def fetch_started(self) -> RunStarted | None:
        from tilebots.bridge.zenoh_adapter.protocol import started_key

        for reply in self.session.get(started_key(self.run), timeout=1.0):
            if reply.ok is not None:
                try:
                    event = event_from_json(json.loads(reply.ok.payload.to_bytes()))
                except (ValueError, EventFormatError):
                    continue
                if isinstance(event, RunStarted):
                    return event
        return None

    def follow(self, deadline: float, progress=None) -> RunView | None:
        """Apply events until the run's ``Finished`` or ``deadline`` (monotonic seconds)."""
        while time.monotonic() < deadline:
            if self.view is None:
                started = self.fetch_started()
                if started is not None:
                    self._apply(started)
            with self._changed:
                if not self._pending:
                    if self.executor_gone and self.view is not None:
                        return self.view  # the executor went away without a last word
                    self._changed.wait(min(0.5, max(deadline - time.monotonic(), 0)))
                events, self._pending = self._pending, []
            for event in events:
                self._apply(event)
                if progress is not None and isinstance(event, TickEnded) and self.view:
                    progress(self.view)
            if self.view is not None and self.view.finished is not None:
                return self.view
        return self.view

    def _apply(self, event: Event) -> None:
        if (
            isinstance(event, RunStarted)
            and self.view is not None
            and event.ticks == self.view.started.ticks
        ):
            return  # a resumed run's new start: what we have is further along
        if isinstance(event, RunStarted):
            self.view = apply_event(self.view, event)
        elif isinstance(event, TickEnded | Finished) and self.view is not None:
            # The state comes from the schedule, tick by tick as they end: a dropped event
            # (the stream may drop) leaves no gap, and nothing is applied twice.
            last = event.tick if isinstance(event, TickEnded) else event.makespan
            view = advance_to(self.view, last)
            self.view = view if isinstance(event, TickEnded) else apply_event(view, event)
        for observer in tuple(self.observers):
            try:
                observer(event)
            except Exception as error:  # a viewer that dies must not stop the watch
                self.observers.remove(observer)
                print(f"tilebots: warning: watch: observer dropped: {error}", file=sys.stderr)

    def close(self) -> None:
        for entity in (self._token, self._executor, self._subscriber):
            entity.undeclare()


def view_json(view: RunView) -> dict:
    return {
        "run_id": view.started.run_id,
        "tick": view.tick,
        "makespan": view.started.makespan,
        "status": None if view.finished is None else view.finished.status.value,
        "tiles": sorted(list(c) for c in view.tiles),
        "robots": [list(c) for c in view.robots],
        "carrying": list(view.carrying),
        "goal_reached": view.tiles == frozenset(view.started.goal_tiles),
    }


def run_watch(args: argparse.Namespace) -> int:
    """Follow the run; with Rerun flags, log it as `run` itself would (the same entities)."""
    from tilebots.bridge.cli import viewing

    return follow_run(args, viewing.execution_observers(args))


def follow_run(args: argparse.Namespace, observers: Sequence) -> int:
    deadline = time.monotonic() + args.timeout
    with terminating_on_sigterm():
        try:
            session = _client(args)
        except ConnectionError as error:
            raise CommandError(str(error)) from None
        try:
            follower = RunFollower(session, args.run_id, observers)

            def progress(view: RunView) -> None:
                if not args.quiet and not args.json:
                    goal = frozenset(view.started.goal_tiles)
                    print(
                        f"watch: tick {view.tick}/{view.started.makespan}, "
                        f"{len(view.tiles & goal)}/{len(goal)} goal cells filled",
                        flush=True,
                    )

            view = follower.follow(deadline, progress)
            follower.close()
        finally:
            session.close()
    if view is None:
        print(f"tilebots: watch: no run {args.run_id} seen in {args.timeout:g} s", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(view_json(view)))
    else:
        state = "no end seen" if view.finished is None else view.finished.status.value
        reached = "reached" if view_json(view)["goal_reached"] else "not reached"
        print(f"watch: run {args.run_id}: {state} at tick {view.tick}; goal {reached}")
    finished = view.finished
    return 0 if finished is not None and finished.status is RunStatus.FINISHED else 1
