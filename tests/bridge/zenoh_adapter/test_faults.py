"""Faults, nothing lost, through the command line and real processes: a bridge killed with
SIGKILL mid-run, the executor killed with SIGKILL mid-run, the executor sent SIGTERM or SIGINT
mid-tick; each time the journal keeps the acknowledged ticks, `run --resume` finishes at the
goal, and no command id is carried out twice by a bridge. Progress is read from the run's own
event stream, never slept on."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from tilebots.bridge.cli.spawning import bridge_command
from tilebots.bridge.cli.stopping import Stopped, after_the_tick, handling_signals
from tilebots.bridge.zenoh_adapter.protocol import (
    free_loopback_port,
    loopback_endpoint,
    robot_key,
)
from tilebots.executor.core.journal import read_journal

from tests.bridge.zenoh_adapter.harness import client
from tests.bridge.zenoh_adapter.processes import (
    TILEBOTS,
    TickWatch,
    bridge_processes,
    executed_ids,
    reap,
)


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
         "--zenoh-listen", endpoint, "--bridges", "external", "--journal", str(journal)],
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
        reap(executor, *started.bridges)


def resume_to_the_end(journal: Path, logs: list[Path]) -> dict:
    """A plain `run --resume` of a run with external bridges (the journal says so): it
    finishes at the goal with no command carried out twice; returns its JSON report."""
    resumed = subprocess.run(
        [*TILEBOTS, "run", "--resume", str(journal), "--json"],
        capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    finished = read_journal(journal)
    assert finished.finished == "finished"
    assert finished.last_tick == finished.schedule.makespan
    ids = executed_ids(*logs)
    assert len(ids) == len(set(ids)) == 2 * finished.schedule.makespan  # none twice
    return json.loads(resumed.stdout.splitlines()[-1])


def test_a_bridge_killed_mid_run_stops_the_run_cleanly_and_resume_finishes_it(world):
    # A unique run id: the /proc scan below sees the bridges of other tests too.
    with external_run(world, f"bridge-kill-{os.getpid()}") as started:
        with client(started.endpoint) as session:
            watch = TickWatch(session, started.run)
            started.bridge(0, 5)
            dying = started.bridge(1, 300)
            watch.wait_for(3)
            dying.send_signal(signal.SIGKILL)  # mid-tick: it is simulating tick 4
            _, err = started.executor.communicate(timeout=60)
        assert started.executor.returncode == 1
        assert "robot failed: robot 1" in err and "liveliness" in err
        assert f"tilebots run --resume {started.journal}" in err
        stopped = read_journal(started.journal)
        assert stopped.finished == "robot failed" and stopped.last_tick >= 3
        # With robot 1's bridge gone, a resume waits for it, starts none, and gives up.
        waited = subprocess.run(
            [*TILEBOTS, "run", "--resume", str(started.journal), "--presence-timeout", "1"],
            capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
        )  # fmt: skip
        assert waited.returncode == 2
        assert waited.stderr.splitlines()[-1] == (
            f"tilebots: error: run: no bridge for robot 1 after 1 s (run {started.run})"
        )
        alive = [int(c.split()[0]) for c in bridge_processes(started.run, True)]
        assert alive == [started.bridges[0].pid]
        assert read_journal(started.journal).last_tick == stopped.last_tick
        # Robot 1 comes back with its memory (its log): what it did before dying counts.
        started.bridge(1, 0)
        report = resume_to_the_end(started.journal, started.logs)
        assert report["status"] == "finished" and report["run_id"] == started.run


def test_the_executor_killed_mid_run_is_resumed_by_the_bridges_that_kept_running(world):
    with external_run(world, "executor-kill") as started:
        with client(started.endpoint) as session:
            watch = TickWatch(session, started.run)
            bridges = [started.bridge(r, 20) for r in (0, 1)]
            watch.wait_for(3)
            os.kill(started.executor.pid, signal.SIGKILL)
            started.executor.wait(timeout=30)
        stopped = read_journal(started.journal)
        assert stopped.finished is None and stopped.last_tick >= 3
        resume_to_the_end(started.journal, started.logs)
        for bridge in bridges:  # the run's end tells the bridges to stop
            assert bridge.wait(timeout=30) == 0


def test_the_embedded_default_runs_bridges_as_subprocesses_and_reaps_them(world, capsys):
    from tilebots.bridge.cli import main

    folder, map_path = world
    schedule = folder / "s.json"
    run = f"embedded-{os.getpid()}"  # unique: another suite may run at the same time
    args = [str(map_path), "--planner", "glc", "--robots", "2", "--run-id", run,
            "--schedule-out", str(schedule), "--bridge-log", str(folder / "b")]  # fmt: skip
    assert main(["run", *args, "--zenoh"]) == 0
    out = capsys.readouterr().out
    assert f"run id: {run}" in out and f"journal -> {folder / 's.journal'}" in out
    zenoh_schedule = json.loads(schedule.read_text())
    ids = executed_ids(folder / "b0.jsonl", folder / "b1.jsonl")
    assert len(ids) == len(set(ids)) == 2 * zenoh_schedule["makespan"]
    schedule.unlink()
    assert main(["run", *args]) == 0  # the same schedule with simulated robots
    assert json.loads(schedule.read_text()) == zenoh_schedule
    assert not bridge_processes(run)


# A real SIGTERM or SIGINT to a real run while its bridges carry out a tick: the tick at hand
# ends and is journalled before the command exits (143 or 130, one line), so the journal says
# what the robots did; the moment is a command arriving at a bridge, never a sleep.
SIGNALLED_TICK = 4


class CommandWatch:
    """Sees robot 0's commands; :meth:`wait_for` blocks until the one of tick ``t`` is sent."""

    def __init__(self, session, run: str) -> None:
        self.ticks: set[int] = set()
        self.changed = threading.Condition()
        self.subscriber = session.declare_subscriber(robot_key(run, 0, "cmd"), self.on_command)

    def on_command(self, sample) -> None:
        with self.changed:
            self.ticks.add(json.loads(sample.payload.to_bytes())["tick"])
            self.changed.notify_all()

    def wait_for(self, tick: int, timeout: float = 60) -> None:
        with self.changed:
            assert self.changed.wait_for(lambda: tick in self.ticks, timeout), self.ticks


@pytest.mark.parametrize(
    "signum,status,line",
    [
        (signal.SIGTERM, 143, "tilebots: stopped by SIGTERM"),
        (signal.SIGINT, 130, "tilebots: interrupted"),
    ],
)
def test_a_signal_mid_tick_lets_the_tick_end_and_be_journalled(world, signum, status, line):
    with external_run(world, f"stop-{signum}") as started:
        with client(started.endpoint) as session:
            commands = CommandWatch(session, started.run)
            # 50 ms a command: the signal lands while both bridges carry the tick out.
            for robot in (0, 1):
                started.bridge(robot, 50)
            commands.wait_for(SIGNALLED_TICK)
            started.executor.send_signal(signum)
            _, err = started.executor.communicate(timeout=60)
        assert started.executor.returncode == status, err
        assert "Traceback" not in err and err.splitlines()[-1] == line
        stopped = read_journal(started.journal)
        done = {int(i.split(":")[1]) for i in executed_ids(*started.logs)}
        # What the robots did is what the journal says, the tick at hand included (a later
        # one only if this process stalled for a whole tick before its signal went out).
        assert stopped.last_tick == max(done) >= SIGNALLED_TICK
        assert stopped.finished == "interrupted"
        resume_to_the_end(started.journal, started.logs)  # every id once, the goal reached


def test_the_first_signal_is_noted_and_a_second_stops_at_once():
    with handling_signals(), after_the_tick() as poll:  # handling_signals restores them all
        assert poll() is None
        os.kill(os.getpid(), signal.SIGTERM)
        assert str(poll()) == "signal 15"  # raised by the driving loop after the tick
        with pytest.raises(Stopped) as stopped:
            os.kill(os.getpid(), signal.SIGINT)
        assert stopped.value.status == 130
