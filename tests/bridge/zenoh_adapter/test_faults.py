"""Faults, nothing lost, through the command line and real processes: a bridge killed with
SIGKILL mid-run, the executor killed with SIGKILL mid-run; each time the journal keeps the
acknowledged ticks, `run --resume` finishes at the goal, and no command id is carried out
twice by a bridge. Progress is read from the run's own event stream, never slept on."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

from tilebots.bridge.cli.spawning import bridge_command
from tilebots.bridge.zenoh_adapter.protocol import (
    free_loopback_port,
    loopback_endpoint,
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
    folder, map_path = world
    run = f"bridge-kill-{os.getpid()}"  # unique: the /proc scan below sees other suites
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
        # With robot 1's bridge gone, a resume waits for it, starts none, and gives up.
        waited = subprocess.run(
            [*TILEBOTS, "run", "--resume", str(journal), "--presence-timeout", "1"],
            capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
        )  # fmt: skip
        assert waited.returncode == 2
        assert waited.stderr.splitlines()[-1] == (
            f"tilebots: error: run: no bridge for robot 1 after 1 s (run {run})"
        )
        assert [int(c.split()[0]) for c in bridge_processes(run, True)] == [bridges[0].pid]
        assert read_journal(journal).last_tick == stopped.last_tick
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
    assert not bridge_processes(run)


