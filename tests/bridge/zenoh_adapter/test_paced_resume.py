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


def test_an_interrupted_run_resumes_and_a_robot_lost_in_the_resume_stops_it_kept(world):
    folder, map_path = world
    run = f"paced-{os.getpid()}"
    endpoint = loopback_endpoint(free_loopback_port())
    journal, prefix = folder / "run.journal", folder / "b"
    logged = ("--bridge-log", str(prefix))
    executor = subprocess.Popen(
        [*TILEBOTS, "run", str(map_path), "--planner", "glc", "--robots", "2", "--run-id", run,
         "--zenoh-listen", endpoint, "--bridges", "spawn", "--bridge-latency", "30",
         "--delays", "lognormal:0.3", *logged, "--journal", str(journal)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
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
        finished = read_journal(journal)
        assert finished.finished == "finished" and finished.epoch == 3
        total = sum(1 for tick in finished.schedule.ticks for a in tick if a.kind.value != "wait")
        assert sum(finished.done) == total
        ids = executed_ids(folder / "b0.jsonl", folder / "b1.jsonl")
        assert len(ids) == len(set(ids)) == total  # every order carried out once
    finally:
        reap(*processes)
