"""Faults, nothing lost, through the command line and real processes: a bridge killed with
SIGKILL mid-run, the executor killed with SIGKILL mid-run; each time the journal keeps the
acknowledged ticks, `run --resume` finishes at the goal, and no command id is carried out
twice by a bridge. Progress is read from the run's own event stream, never slept on."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from tilebots.bridge.cli.spawning import bridge_command
from tilebots.bridge.zenoh_adapter.protocol import (
    events_key,
    free_loopback_port,
    loopback_endpoint,
)
from tilebots.executor.core.events import TickEnded, event_from_json
from tilebots.executor.core.journal import read_journal

from tests.bridge.zenoh_adapter.harness import SMALL_MAP, client, processes_with

TILEBOTS = [sys.executable, "-m", "tilebots.bridge.cli"]


@pytest.fixture
def world(tmp_path: Path):
    path = tmp_path / "swap.map"
    path.write_text(SMALL_MAP)
    return tmp_path, path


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


def executed_ids(*logs: Path) -> list[str]:
    return [json.loads(line)["id"] for log in logs if log.exists()
            for line in log.read_text().splitlines()]  # fmt: skip


def reap(*processes) -> None:
    for process in processes:
        if process.poll() is None:
            process.kill()
        process.wait(timeout=30)


def resume_to_the_end(journal: Path, logs: list[Path]) -> dict:
    """`run --resume` with external bridges: it finishes at the goal with no command carried
    out twice; returns its JSON report."""
    resumed = subprocess.run(
        [*TILEBOTS, "run", "--resume", str(journal), "--bridges", "external", "--json"],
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
    folder, map_path = world
    run = "bridge-kill"
    endpoint, journal, executor = start_run(folder, map_path, run)
    logs = [folder / "b0.jsonl", folder / "b1.jsonl"]
    bridges = []
    try:
        with client(endpoint) as session:
            watch = TickWatch(session, run)
            bridges = [start_bridge(run, 0, endpoint, logs[0], 5),
                       start_bridge(run, 1, endpoint, logs[1], 300)]  # fmt: skip
            watch.wait_for(3)
            bridges[1].send_signal(signal.SIGKILL)  # mid-tick: it is simulating tick 4
            _, err = executor.communicate(timeout=60)
        assert executor.returncode == 1
        assert "robot failed: robot 1" in err and "liveliness" in err
        assert f"tilebots run --resume {journal}" in err
        stopped = read_journal(journal)
        assert stopped.finished == "robot failed" and stopped.last_tick >= 3
        # Robot 1 comes back with its memory (its log): what it did before dying counts.
        bridges.append(start_bridge(run, 1, endpoint, logs[1], 0))
        report = resume_to_the_end(journal, logs)
        assert report["status"] == "finished" and report["run_id"] == run
    finally:
        reap(executor, *bridges)


def test_the_executor_killed_mid_run_is_resumed_by_the_bridges_that_kept_running(world):
    folder, map_path = world
    run = "executor-kill"
    endpoint, journal, executor = start_run(folder, map_path, run)
    logs = [folder / "b0.jsonl", folder / "b1.jsonl"]
    bridges = []
    try:
        with client(endpoint) as session:
            watch = TickWatch(session, run)
            bridges = [start_bridge(run, r, endpoint, logs[r], 20) for r in (0, 1)]
            watch.wait_for(3)
            os.kill(executor.pid, signal.SIGKILL)
            executor.wait(timeout=30)
        stopped = read_journal(journal)
        assert stopped.finished is None and stopped.last_tick >= 3
        resume_to_the_end(journal, logs)
        for bridge in bridges:  # the run's end tells the bridges to stop
            assert bridge.wait(timeout=30) == 0
    finally:
        reap(executor, *bridges)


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
    assert not _bridge_processes(run)


def _bridge_processes(run: str) -> list[str]:
    return processes_with(f"tilebots.bridge.cli bridge --run {run} ")
