"""Hostile peers against the real thing: `tilebots run` with its spawned bridges and a
`tilebots watch`, each a process, while a vandal on the same network injects every kind of
hostile input at ticks drawn from a seeded generator (a bounded number of messages each).
After the run: every command id carried out exactly once, the goal reached as the watcher
saw it, the warnings a few escaped lines, and no process left."""

from __future__ import annotations

import json
import random
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path

import pytest
import zenoh
from tilebots.bridge.cli.spawning import bridge_command
from tilebots.bridge.zenoh_adapter.protocol import (
    MESSAGE_LIMIT,
    PayloadError,
    alive_executor_key,
    alive_robots_pattern,
    alive_watcher_key,
    decode_event,
    encode,
    events_key,
    free_loopback_port,
    loopback_endpoint,
    robot_key,
    started_key,
)
from tilebots.bridge.zenoh_adapter.senders import sender_of
from tilebots.executor.core.events import Finished, RunStatus, TickEnded, event_to_json

from tests.bridge.zenoh_adapter.harness import SMALL_MAP, client
from tests.bridge.zenoh_adapter.processes import processes_with

TILEBOTS = [sys.executable, "-m", "tilebots.bridge.cli"]
RUN = "robot"  # a verb of the protocol as the run id: its keys still parse
BLOCK = {"congestion_control": zenoh.CongestionControl.BLOCK}
DEEP = b"[" * 100_000 + b"]" * 100_000


class Vandal:
    """A peer that follows the run's ticks (from the executor's stamped events only) and
    injects hostile input on request."""

    def __init__(self, session: zenoh.Session) -> None:
        self.session = session
        self.tick = 0
        self.changed = threading.Condition()
        self.spoofer = session.declare_publisher(events_key(RUN), **BLOCK)
        self.me = str(session.zid())
        self.subscriber = session.declare_subscriber(events_key(RUN), self.on_event)
        self.executor_gone = False
        self.executor = session.liveliness().declare_subscriber(
            alive_executor_key(RUN), self.on_executor, history=True
        )

    def on_executor(self, sample: zenoh.Sample) -> None:
        with self.changed:
            self.executor_gone = sample.kind == zenoh.SampleKind.DELETE
            self.changed.notify_all()

    def on_event(self, sample: zenoh.Sample) -> None:
        try:
            event = decode_event(sample.payload.to_bytes(), RUN)
        except PayloadError:
            return  # its own garbage
        if isinstance(event, TickEnded) and sender_of(sample) not in (None, self.me):
            with self.changed:
                self.tick = max(self.tick, event.tick)
                self.changed.notify_all()

    def wait_for(self, tick: int) -> bool:
        """Whether tick ``tick`` ended (a run may end, or fail, before it)."""
        with self.changed:
            self.changed.wait_for(lambda: self.tick >= tick or self.executor_gone, 60)
            return self.tick >= tick

    def put(self, key: str, payload: bytes) -> None:
        self.session.put(key, payload, **BLOCK)

    def spoof(self, data: dict) -> None:
        self.spoofer.put(encode(data), source_info=zenoh.SourceInfo(self.spoofer.id, 1))

    # -- the kinds of hostile input, each a bounded number of messages -----------------------

    def deep_commands(self, tick: int) -> None:
        for robot in (0, 1):
            self.put(robot_key(RUN, robot, "cmd"), DEEP)

    def deep_acks_and_events(self, tick: int) -> None:
        self.put(robot_key(RUN, 0, "ack"), DEEP)
        self.put(events_key(RUN), DEEP)

    def oversized_flat_command(self, tick: int) -> None:
        self.put(robot_key(RUN, 1, "cmd"), b'"' + b"x" * MESSAGE_LIMIT + b'"')

    def keys_with_control_characters(self, tick: int) -> None:
        for n in range(300):
            self.put(f"tilebots/{RUN}/robot/{n}\x1b[2J\r/ack", b"{garbage\x1b[31m")

    def spoofed_finish(self, tick: int) -> None:
        self.spoof(event_to_json(Finished(tick, RunStatus.FINISHED, "spoofed")))

    def spoofed_tick(self, tick: int) -> None:
        self.spoof(event_to_json(TickEnded(999)))

    def spoofed_starts(self, tick: int) -> None:
        for reply in self.session.get(started_key(RUN), timeout=5):
            if reply.ok is not None:
                started = json.loads(reply.ok.payload.to_bytes())
                self.spoof(started | {"run_id": "other"})
                self.spoof(started | {"ticks": started["ticks"][:1]})

    def forged_ack_of_an_ended_tick(self, tick: int) -> None:
        state = {"robot": 0, "cell": [0, 0], "carrying": False}
        ack = {"schema": 1, "run": RUN, "id": f"{RUN}:{tick}:0", "tick": tick, "robot": 0,
               "ok": True, "state": state, "error": None}  # fmt: skip
        self.put(robot_key(RUN, 0, "ack"), encode(ack))


KINDS: list[Callable[[Vandal, int], None]] = [
    Vandal.deep_commands, Vandal.deep_acks_and_events, Vandal.oversized_flat_command,
    Vandal.keys_with_control_characters, Vandal.spoofed_finish, Vandal.spoofed_tick,
    Vandal.spoofed_starts, Vandal.forged_ack_of_an_ended_tick,
]  # fmt: skip


def wait_for_token(session: zenoh.Session, key: str, count: int) -> None:
    seen: set[str] = set()
    changed = threading.Condition()

    def on_token(sample: zenoh.Sample) -> None:
        with changed:
            seen.add(str(sample.key_expr))
            changed.notify_all()

    subscriber = session.liveliness().declare_subscriber(key, on_token, history=True)
    with changed:
        assert changed.wait_for(lambda: len(seen) >= count, 60), seen
    subscriber.undeclare()


def control_characters(text: str) -> bool:
    return any((ord(c) < 32 and c != "\n") or 0x7F <= ord(c) < 0xA0 for c in text)


def start_bridge(robot: int, endpoint: str, log: Path) -> subprocess.Popen:
    command = bridge_command(RUN, (robot,), endpoint, "--latency", "5", "--log", str(log))
    return subprocess.Popen(command, stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("seed", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_hostile_input_at_random_ticks_changes_nothing(tmp_path, seed):
    (tmp_path / "swap.map").write_text(SMALL_MAP)
    endpoint = loopback_endpoint(free_loopback_port())
    schedule, logs = tmp_path / "s.json", [tmp_path / "b0.jsonl", tmp_path / "b1.jsonl"]
    # External bridges, started once the vandal and the watcher listen: nothing is missed.
    executor = subprocess.Popen(
        [*TILEBOTS, "run", str(tmp_path / "swap.map"), "--planner", "glc", "--robots", "2",
         "--run-id", RUN, "--zenoh-listen", endpoint, "--bridges", "external",
         "--schedule-out", str(schedule), "--dispatch", "lockstep"],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    processes = [executor]
    try:
        with client(endpoint) as session:
            vandal = Vandal(session)
            watch = subprocess.Popen(
                [*TILEBOTS, "watch", "--run", RUN, "--connect", endpoint, "--json",
                 "--timeout", "60"],
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                text=True,
            )  # fmt: skip
            processes.append(watch)
            wait_for_token(session, alive_watcher_key(RUN, "*"), 1)
            bridges = [start_bridge(robot, endpoint, logs[robot]) for robot in (0, 1)]
            processes += bridges
            wait_for_token(session, alive_robots_pattern(RUN), 2)
            rng = random.Random(seed)
            ticks = sorted(rng.sample(range(1, 30), len(KINDS)))
            for tick, kind in zip(ticks, rng.sample(KINDS, len(KINDS)), strict=True):
                if vandal.wait_for(tick):
                    kind(vandal, tick)
            _, err = executor.communicate(timeout=120)
            watched, watch_err = watch.communicate(timeout=60)
            bridge_errs = [bridge.communicate(timeout=60)[1] for bridge in bridges]
    finally:
        for process in processes:
            if process.poll() is None:
                process.kill()
                process.wait()
    assert executor.returncode == 0, err
    makespan = json.loads(schedule.read_text())["makespan"]
    ids = [json.loads(line)["id"] for log in logs for line in log.read_text().splitlines()]
    expected = {f"{RUN}:{tick}:{robot}" for tick in range(1, makespan + 1) for robot in (0, 1)}
    assert len(ids) == len(set(ids)) and set(ids) == expected  # each id once, none forged
    assert watch.returncode == 0, watch_err
    final = json.loads(watched.splitlines()[-1])
    assert final["status"] == "finished" and final["goal_reached"] and final["tick"] == makespan
    assert [bridge.returncode for bridge in bridges] == [0, 0]  # the real end stopped them
    for text in (err, watch_err, *bridge_errs):
        assert "Traceback" not in text and not control_characters(text)
        assert len(text.splitlines()) <= 12  # a line per kind of garbage seen, and the counts
        assert "garbage messages on" in text.splitlines()[-1]  # every side saw some, counted
    assert not processes_with(f"--connect {endpoint}")
