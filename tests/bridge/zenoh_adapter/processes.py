"""Real processes for the fault and resume tests: an executor (`tilebots run`) listening on a
free loopback port for two external reference bridges that the test starts, watchers of its
commands and events over Zenoh (progress is observed, never slept on), the bridges' logs,
`run --resume`, the processes of a run found in /proc (waited on by their pidfd), and the
reaping of every process on the way out."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import threading
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from tilebots.bridge.cli.spawning import bridge_command
from tilebots.bridge.zenoh_adapter.protocol import (
    alive_executor_key,
    events_key,
    free_loopback_port,
    loopback_endpoint,
    robot_key,
)
from tilebots.executor.core.events import TickEnded, event_from_json
from tilebots.executor.core.journal import read_journal

TILEBOTS = [sys.executable, "-m", "tilebots.bridge.cli"]
EXTERNAL: tuple[str, ...] = ()  # `run --resume` flags: the journal says the bridges are the test's


def start_bridge(run: str, robot: int, endpoint: str, log: Path, latency: float):
    command = bridge_command(run, (robot,), endpoint, "--latency", str(latency),
                             "--log", str(log), "--idle-timeout", "60")  # fmt: skip
    return subprocess.Popen(command, stdin=subprocess.DEVNULL)


def start_run(folder: Path, map_path: Path, run: str):
    """An executor on a free loopback port waiting for external bridges; its journal."""
    endpoint = loopback_endpoint(free_loopback_port())
    journal = folder / "run.journal"
    executor = subprocess.Popen(
        [*TILEBOTS, "run", str(map_path), "--planner", "glc", "--robots", "2", "--run-id", run,
         "--zenoh-listen", endpoint, "--bridges", "external", "--journal", str(journal),
         "--dispatch", "lockstep"],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    return endpoint, journal, executor


@dataclass
class ExternalRun:
    """An executor waiting for two external bridges (:func:`start_run`), the bridges' logs and
    the bridges started so far."""

    run: str
    endpoint: str
    journal: Path
    executor: subprocess.Popen
    logs: list[Path]
    bridges: list[subprocess.Popen] = field(default_factory=list)

    def bridge(self, robot: int, latency: float) -> subprocess.Popen:
        process = start_bridge(self.run, robot, self.endpoint, self.logs[robot], latency)
        self.bridges.append(process)
        return process

    def resumed(self, flags: tuple[str, ...] = EXTERNAL) -> subprocess.Popen:
        """`run --resume` of the journal (``flags``: with external bridges), now the run's
        executor (the last one ended)."""
        assert self.executor.poll() is not None
        self.executor = subprocess.Popen(
            resume_command(self.journal, flags), stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        return self.executor


@contextmanager
def external_run(world, run: str) -> Iterator[ExternalRun]:
    """:class:`ExternalRun` of ``world``; every process it started reaped on the way out."""
    folder, map_path = world
    endpoint, journal, executor = start_run(folder, map_path, run)
    logs = [folder / "b0.jsonl", folder / "b1.jsonl"]
    started = ExternalRun(run, endpoint, journal, executor, logs)
    try:
        yield started
    finally:
        reap(executor, started.executor, *started.bridges)


class TickWatch:
    """Follows a run's events over Zenoh; :meth:`wait_for` blocks until tick ``t`` ended."""

    def __init__(self, session, run: str) -> None:
        self.tick = 0
        self.changed = threading.Condition()
        self.subscriber = session.declare_subscriber(events_key(run), self.on_event)

    def on_event(self, sample) -> None:
        event = event_from_json(json.loads(sample.payload.to_bytes()))
        if isinstance(event, TickEnded):
            with self.changed:
                self.tick = max(self.tick, event.tick)
                self.changed.notify_all()

    def wait_for(self, tick: int, timeout: float = 60) -> None:
        with self.changed:
            assert self.changed.wait_for(lambda: self.tick >= tick, timeout), self.tick


class CommandWatch:
    """Sees every robot's commands as the executor sends them (a re-sent one counted again);
    :meth:`wait_for` blocks until one of tick ``t`` is sent."""

    def __init__(self, session, run: str) -> None:
        self.ticks: set[int] = set()
        self.sent: Counter[str] = Counter()  # command id -> times sent
        self.robots: dict[str, int] = {}  # command id -> its robot
        self.changed = threading.Condition()
        self.subscriber = session.declare_subscriber(robot_key(run, "*", "cmd"), self.on_command)

    def on_command(self, sample) -> None:
        command = json.loads(sample.payload.to_bytes())
        robot = int(str(sample.key_expr).split("/")[-2])
        with self.changed:
            self.ticks.add(command["tick"])
            self.sent[command["id"]] += 1
            self.robots[command["id"]] = robot
            self.changed.notify_all()

    def wait_until(self, seen: Callable[[], bool], timeout: float = 60) -> None:
        with self.changed:
            assert self.changed.wait_for(seen, timeout), (self.ticks, self.sent.most_common(3))

    def wait_for(self, tick: int, timeout: float = 60) -> None:
        self.wait_until(lambda: tick in self.ticks, timeout)


class ExecutorPresence:
    """Counts the times this session has seen the run's executor appear (its liveliness token);
    :meth:`wait_beyond` blocks until it has seen one more than ``count``."""

    def __init__(self, session, run: str) -> None:
        import zenoh  # the tests of the executor's core do not load it

        self.seen = 0
        self.put = zenoh.SampleKind.PUT
        self.changed = threading.Condition()
        self.subscriber = session.liveliness().declare_subscriber(
            alive_executor_key(run), self.on_token, history=True
        )

    def on_token(self, sample) -> None:
        if sample.kind == self.put:
            with self.changed:
                self.seen += 1
                self.changed.notify_all()

    def wait_beyond(self, count: int, timeout: float = 60) -> None:
        with self.changed:
            assert self.changed.wait_for(lambda: self.seen > count, timeout), self.seen


def resumed_under_watch(
    started: ExternalRun, presence: ExecutorPresence, gate: subprocess.Popen,
    flags: tuple[str, ...] = EXTERNAL,
) -> None:  # fmt: skip
    """`run --resume` that drives nothing before this session sees its executor (so hears its
    commands): bridge ``gate`` is held stopped (the run waits for it) until then."""
    with presence.changed:
        count = presence.seen
    gate.send_signal(signal.SIGSTOP)
    try:
        started.resumed(flags)
        presence.wait_beyond(count)
    finally:
        gate.send_signal(signal.SIGCONT)


def executed_lines(*logs: Path) -> list[dict]:
    """What the bridges carried out, from their logs: a JSON object per command."""
    return [json.loads(line) for log in logs if log.exists()
            for line in log.read_text().splitlines()]  # fmt: skip


def executed_ids(*logs: Path) -> list[str]:
    return [line["id"] for line in executed_lines(*logs)]


def reap(*processes) -> None:
    for process in processes:
        if process.poll() is None:
            process.kill()
        process.wait(timeout=30)


def resume_command(journal: Path, flags: tuple[str, ...]) -> list[str]:
    return [*TILEBOTS, "run", "--resume", str(journal), *flags, "--json"]


def resume(journal: Path, flags: tuple[str, ...] = EXTERNAL) -> subprocess.CompletedProcess:
    """`run --resume` of ``journal`` (``flags``: with external bridges), bounded in time."""
    return subprocess.run(
        resume_command(journal, flags), capture_output=True, text=True, timeout=120,
        stdin=subprocess.DEVNULL,
    )  # fmt: skip


def resume_to_the_end(journal: Path, logs: list[Path]) -> dict:
    """A plain `run --resume` of a run with external bridges (the journal says so): it
    finishes at the goal with no command carried out twice; returns its JSON report."""
    resumed = resume(journal)
    assert resumed.returncode == 0, resumed.stderr
    finished = read_journal(journal)
    assert finished.finished == "finished"
    assert finished.last_tick == finished.schedule.makespan
    ids = executed_ids(*logs)
    assert len(ids) == len(set(ids)) == 2 * finished.schedule.makespan  # none twice
    return json.loads(resumed.stdout.splitlines()[-1])


def processes_with(text: str, with_pid: bool = False) -> list[str]:
    """The command lines of this machine's processes that contain ``text`` (``with_pid``: each
    after its pid)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if text in command:
                found.append(f"{entry.name} {command}" if with_pid else command)
    return found


def bridge_processes(run: str, with_pid: bool = False) -> list[str]:
    """The command lines of the bridge processes of ``run`` (``with_pid``: each after its pid)."""
    return processes_with(f"tilebots.bridge.cli bridge --run {run} ", with_pid)


def bridge_pids(run: str) -> list[int]:
    return [int(line.split()[0]) for line in bridge_processes(run, with_pid=True)]


def wait_gone(pid: int, timeout: float = 30) -> bool:
    """Wait for a process that is not our child to end (its pidfd turns readable)."""
    try:
        descriptor = os.pidfd_open(pid)
    except ProcessLookupError:
        return True
    try:
        return bool(select.select([descriptor], [], [], timeout)[0])
    finally:
        os.close(descriptor)
