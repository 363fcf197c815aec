"""A run at the robots' own pace over Zenoh, with real executor and bridge processes: Ctrl-C
stops it once the orders in flight are acknowledged and journalled; `run --resume` goes on
from the steps done; a bridge killed during the resume loses its robot, which stops the run
with one line naming it and its cell, the journal kept; a second resume (the bridge started
again, remembering from its log) finishes the run, every step journalled once and every
order carried out once. Progress is watched over Zenoh, never slept on."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading

from tilebots.bridge.zenoh_adapter.protocol import events_key, free_loopback_port, loopback_endpoint
from tilebots.executor.core.events import ActionDone, event_from_json
from tilebots.executor.core.journal import read_journal

from tests.bridge.zenoh_adapter.harness import client
from tests.bridge.zenoh_adapter.processes import (
    TILEBOTS,
    bridge_processes,
    executed_ids,
    reap,
    resume_command,
)


class StepWatch:
    """Counts the steps acknowledged done, from the run's events over Zenoh."""

    def __init__(self, session, run: str) -> None:
        self.done = 0
        self.changed = threading.Condition()
        self.subscriber = session.declare_subscriber(events_key(run), self.on_event)

    def on_event(self, sample) -> None:
        if isinstance(event_from_json(json.loads(sample.payload.to_bytes())), ActionDone):
            with self.changed:
                self.done += 1
                self.changed.notify_all()

    def wait_beyond(self, count: int, timeout: float = 60) -> int:
        with self.changed:
            assert self.changed.wait_for(lambda: self.done > count, timeout), self.done
            return self.done


def paced_run(folder, map_path, run: str) -> tuple[str, subprocess.Popen]:
    """An executor of a 2-robot run at the robots' own pace on a free loopback port, its two
    bridges spawned with logs (``b0.jsonl``, ``b1.jsonl``), journalled to ``run.journal``."""
    endpoint = loopback_endpoint(free_loopback_port())
    executor = subprocess.Popen(
        [*TILEBOTS, "run", str(map_path), "--planner", "glc", "--robots", "2", "--run-id", run,
         "--zenoh-listen", endpoint, "--bridges", "spawn", "--bridge-latency", "30",
         "--delays", "lognormal:0.3", "--bridge-log", str(folder / "b"),
         "--journal", str(folder / "run.journal")],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    return endpoint, executor


def every_order_once(folder, journal) -> None:
    """The run finished with every step journalled once and every order carried out once."""
    finished = read_journal(journal)
    assert finished.finished == "finished"
    total = sum(1 for tick in finished.schedule.ticks for a in tick if a.kind.value != "wait")
    assert sum(finished.done) == total
    ids = executed_ids(folder / "b0.jsonl", folder / "b1.jsonl")
    assert len(ids) == len(set(ids)) == total


def test_an_interrupted_run_resumes_and_a_robot_lost_in_the_resume_stops_it_kept(world):
    folder, map_path = world
    run = f"paced-{os.getpid()}"
    journal = folder / "run.journal"
    logged = ("--bridge-log", str(folder / "b"))
    endpoint, executor = paced_run(folder, map_path, run)
    processes = [executor]
    try:
        with client(endpoint) as session:
            watch = StepWatch(session, run)
            watch.wait_beyond(5)
            executor.send_signal(signal.SIGINT)
            assert executor.wait(timeout=60) == 130, executor.stderr.read()
            stopped = read_journal(journal)
            assert stopped.finished == "interrupted" and sum(stopped.done) >= 6
            # The resume goes on from the steps done; robot 1's bridge dies under it.
            resumed = subprocess.Popen(
                resume_command(journal, logged), stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            )  # fmt: skip
            processes.append(resumed)
            watch.wait_beyond(watch.done + 3)
            (pid,) = [int(line.split()[0]) for line in bridge_processes(run, with_pid=True)
                      if " --robots 1 " in line]  # fmt: skip
            os.kill(pid, signal.SIGKILL)
            _, err = resumed.communicate(timeout=60)
        assert resumed.returncode == 1, err
        failed = [line for line in err.splitlines() if "robot failed" in line]
        assert len(failed) == 1 and "robot 1: lost" in failed[0], err
        assert "it stands on [" in failed[0] and "Traceback" not in err
        kept = read_journal(journal)
        assert kept.finished == "robot failed" and sum(kept.done) > sum(stopped.done)
        # Robot 1's bridge is back (started again by the resume, remembering from its log).
        last = subprocess.run(
            resume_command(journal, logged), capture_output=True, text=True, timeout=120,
            stdin=subprocess.DEVNULL,
        )  # fmt: skip
        assert last.returncode == 0, last.stderr
        assert read_journal(journal).epoch == 3
        every_order_once(folder, journal)
    finally:
        reap(*processes)


def test_a_killed_executor_is_resumed_with_the_bridges_that_outlived_it(world):
    # The bridges carry on with the orders they hold while no executor is there: the resume
    # takes the robots' states for the steps whose acknowledgements it never saw.
    folder, map_path = world
    run = f"killed-{os.getpid()}"
    journal = folder / "run.journal"
    endpoint, executor = paced_run(folder, map_path, run)
    try:
        with client(endpoint) as session:
            StepWatch(session, run).wait_beyond(7)
            executor.kill()
            executor.wait(timeout=30)
        before = read_journal(journal)
        assert before.finished is None and sum(before.done) >= 8  # journalled before told
        resumed = subprocess.run(
            resume_command(journal, ("--bridge-log", str(folder / "b"))), capture_output=True,
            text=True, timeout=120, stdin=subprocess.DEVNULL,
        )  # fmt: skip
        assert resumed.returncode == 0, resumed.stderr
        assert "bridges still up for robots 0, 1; starting none" in resumed.stderr
        taken = [json.loads(line) for line in journal.read_text().splitlines()
                 if '"epoch":2' in line]  # fmt: skip
        assert len(taken) == 1 and all(
            now >= then for now, then in zip(taken[0]["done"], before.done, strict=True)
        )
        every_order_once(folder, journal)
    finally:
        reap(executor)
