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

import pytest
from tilebots.bridge.cli.stopping import Stopped, after_the_tick, handling_signals
from tilebots.executor.check.instants import check_action_log
from tilebots.executor.core.journal import read_journal
from tilebots.maps.mapfile import read_map
from tilebots.planner.problem import Problem

from tests.bridge.zenoh_adapter.harness import client
from tests.bridge.zenoh_adapter.processes import (
    TILEBOTS,
    CommandWatch,
    TickWatch,
    bridge_processes,
    executed_ids,
    external_run,
    resume_to_the_end,
)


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
    log = folder / "actions.jsonl"
    assert main(["run", *args, "--zenoh", "--action-log", str(log)]) == 0
    out = capsys.readouterr().out
    assert f"run id: {run}" in out and f"journal -> {folder / 's.journal'}" in out
    zenoh_schedule = json.loads(schedule.read_text())
    ids = executed_ids(folder / "b0.jsonl", folder / "b1.jsonl")
    # At the robots' own pace (the default over Zenoh): every step once, no waits sent.
    steps = [a for tick in zenoh_schedule["ticks"] for a in tick if a["action"] != "wait"]
    assert len(ids) == len(set(ids)) == len(steps)
    # The actions as the bridges carried them out, replayed instant by instant: safe.
    problem = Problem.from_map(read_map(map_path))
    starts = [tuple(robot["start"]) for robot in zenoh_schedule["robots"]]
    tiles = [problem.workspace.cell(i) for i in problem.start.cells]
    goal = [problem.workspace.cell(i) for i in problem.goal.cells]
    assert check_action_log(log.read_text(), starts, tiles, goal) == []
    assert len(log.read_text().splitlines()) == len(steps)
    schedule.unlink()
    assert main(["run", *args]) == 0  # the same schedule with simulated robots
    assert json.loads(schedule.read_text()) == zenoh_schedule
    assert not bridge_processes(run)


# A real SIGTERM or SIGINT to a real run while its bridges carry out a tick: the tick at hand
# ends and is journalled before the command exits (143 or 130, one line), so the journal says
# what the robots did; the moment is a command arriving at a bridge, never a sleep.
SIGNALLED_TICK = 4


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
