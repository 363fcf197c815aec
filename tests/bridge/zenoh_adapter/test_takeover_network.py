"""A lost robot's work taken over over Zenoh, with real executor and bridge processes: a
reference bridge SIGKILLed mid-run while its robot carries nothing, and the other robot
finishes the run (the report's takeover, exit 0, the action log replaying clean, the
takeover journalled, a resume told the run finished); killed while its robot carries a tile,
the run stops with one line naming it, its cell and why, the journal kept, and `--resume`
finishes the run once the bridge is back. The moment is taken from the run's events over
Zenoh, never slept on."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
from pathlib import Path

from tilebots.bridge.cli.dispatching import dispatch_line
from tilebots.bridge.zenoh_adapter.protocol import events_key, free_loopback_port, loopback_endpoint
from tilebots.executor.check.instants import check_action_log
from tilebots.executor.core.events import ActionDone, event_from_json
from tilebots.executor.core.journal import read_journal
from tilebots.maps.mapfile import parse_map
from tilebots.planner.problem import Problem

from tests.bridge.zenoh_adapter.harness import client
from tests.bridge.zenoh_adapter.processes import (
    TILEBOTS,
    bridge_processes,
    executed_ids,
    reap,
    resume_command,
)
from tests.executor.timeline_checker import check_text, world_of_problem

# Two robots carry the tiles of a 2-wide bar's left end to its right end, each along its own
# row, and walk back carrying nothing: robot 1's first place (its step 8, on [0, 8]) is
# followed by five moves back along row 0 carrying nothing, its first pick (step 1) by six
# moves carrying the tile. Actions of 100 ms each: the kill lands within those windows even
# when the events take a while to reach the test on a loaded machine.
BAR_MAP = """; name: bar
ssbbbbbbgg
ssbbbbbbgg
"""


class DoneWatch:
    """The steps acknowledged done, from the run's events over Zenoh: (robot, step, action)."""

    def __init__(self, session, run: str) -> None:
        self.done: list[tuple[int, int, str]] = []
        self.changed = threading.Condition()
        self.subscriber = session.declare_subscriber(events_key(run), self.on_event)

    def on_event(self, sample) -> None:
        event = event_from_json(json.loads(sample.payload.to_bytes()))
        if isinstance(event, ActionDone):
            with self.changed:
                self.done.append((event.robot, event.sequence, event.action))
                self.changed.notify_all()

    def wait_for(self, robot: int, action: str, timeout: float = 60) -> None:
        """Until ``robot``'s first ``action`` is acknowledged done."""
        with self.changed:
            seen = lambda: any(d[0] == robot and d[2] == action for d in self.done)  # noqa: E731
            assert self.changed.wait_for(seen, timeout), self.done


def killed_run(folder: Path, run: str, action: str, *flags: str) -> subprocess.CompletedProcess:
    """A 2-robot run at the robots' own pace over Zenoh (and ``flags``), its bridges spawned
    with logs, robot 1's bridge SIGKILLed the moment its first ``action`` is acknowledged
    done; the ended run."""
    (folder / "bar.map").write_text(BAR_MAP)
    endpoint = loopback_endpoint(free_loopback_port())
    executor = subprocess.Popen(
        [*TILEBOTS, "run", str(folder / "bar.map"), "--planner", "glc", "--robots", "2",
         "--run-id", run, "--zenoh-listen", endpoint, "--bridges", "spawn",
         "--bridge-latency", "100", "--bridge-log", str(folder / "b"),
         "--journal", str(folder / "run.journal"), *flags,
         "--schedule-out", str(folder / "schedule.json"),
         "--action-log", str(folder / "actions.jsonl")],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        with client(endpoint) as session:
            DoneWatch(session, run).wait_for(1, action)
            (pid,) = [int(line.split()[0]) for line in bridge_processes(run, with_pid=True)
                      if " --robots 1 " in line]  # fmt: skip
            os.kill(pid, signal.SIGKILL)
            out, err = executor.communicate(timeout=120)
    finally:
        reap(executor)
    return subprocess.CompletedProcess(executor.args, executor.returncode, out, err)


def test_a_robot_killed_carrying_nothing_has_its_work_taken_over_by_the_other(tmp_path):
    ended = killed_run(tmp_path, f"taken-{os.getpid()}", "place", "--json")
    assert ended.returncode == 0, ended.stderr
    assert "Traceback" not in ended.stderr
    figures = json.loads(ended.stdout.splitlines()[-1])["dispatch"]
    assert (figures["outcome"], figures["lost"], figures["clock"]) == ("finished", [1], "wall")
    (taken,) = figures["takeovers"]
    assert (taken["robot"], taken["status"]) == (1, "rescheduled")
    assert taken["message"].startswith("robot 1 lost at [0, ") and taken["cell"][0] == 0
    # The report's line, from the same figures.
    assert f"\ntakeover: {taken['message']}" in dispatch_line(figures)
    # Every action carried out, the lost robot's and the survivor's, replays clean.
    problem = Problem.from_map(parse_map(BAR_MAP, "bar.map"))
    schedule = json.loads((tmp_path / "schedule.json").read_text())
    log = (tmp_path / "actions.jsonl").read_text()
    starts = [tuple(robot["start"]) for robot in schedule["robots"]]
    ws = problem.workspace
    tiles = [ws.cell(c) for c in problem.start.cells]
    goal = [ws.cell(c) for c in problem.goal.cells]
    assert check_action_log(log, starts, tiles, goal) == []
    assert check_text(log, world_of_problem(problem, schedule)) == []
    # The journal holds the steps done up to the takeover and the takeover; the run finished.
    journal = read_journal(tmp_path / "run.journal")
    assert journal.finished == "finished" and journal.taken_over is not None
    assert journal.taken_over.startswith("robot 1 lost at [0, ")
    assert figures["actions"] == len(log.splitlines())
    assert sum(journal.done) < figures["actions"]  # the survivor's steps after it are not
    again = subprocess.run(
        resume_command(tmp_path / "run.journal", ()), capture_output=True, text=True,
        timeout=60, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    assert again.returncode == 0 and "already finished" in again.stdout, again.stderr


def test_a_robot_killed_carrying_a_tile_stops_the_run_in_one_line_journal_kept(tmp_path):
    ended = killed_run(tmp_path, f"carrying-{os.getpid()}", "pick")
    assert ended.returncode == 1, ended.stderr
    failed = [line for line in ended.stderr.splitlines() if "robot failed" in line]
    assert len(failed) == 1 and "Traceback" not in ended.stderr, ended.stderr
    assert "robot 1: lost" in failed[0] and "it stands on [0, " in failed[0]
    assert "carrying a tile; no way on without it: resume once it is back" in failed[0]
    assert "go on with: tilebots run --resume" in ended.stderr
    assert "takeover:" not in ended.stdout
    kept = read_journal(tmp_path / "run.journal")
    assert kept.finished == "robot failed" and kept.taken_over is None
    assert kept.done is not None and kept.done[1] >= 2  # its pick and a move with the tile
    # Robot 1's bridge is back (started again by the resume, remembering from its log).
    last = subprocess.run(
        resume_command(tmp_path / "run.journal", ("--bridge-log", str(tmp_path / "b"))),
        capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    assert last.returncode == 0, last.stderr
    finished = read_journal(tmp_path / "run.journal")
    assert finished.finished == "finished" and finished.epoch == 2
    total = sum(1 for tick in finished.schedule.ticks for a in tick if a.kind.value != "wait")
    assert sum(finished.done) == total
    ids = executed_ids(tmp_path / "b0.jsonl", tmp_path / "b1.jsonl")
    assert len(ids) == len(set(ids)) == total  # every order carried out once
