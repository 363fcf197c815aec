"""What the tests of runs through real processes share: the command line, a follower of
the ticks over Zenoh, the ids the bridges carried out, and the bridge processes of a run
(found in /proc, waited on by their pidfd)."""

from __future__ import annotations

import json
import os
import select
import sys
import threading
from pathlib import Path

from tilebots.bridge.zenoh_adapter.protocol import events_key
from tilebots.executor.core.events import TickEnded, event_from_json

TILEBOTS = [sys.executable, "-m", "tilebots.bridge.cli"]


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
