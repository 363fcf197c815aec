"""Hostile peers change nothing: oversized and deeply nested payloads on every key the
executor, a bridge and a follower read; events spoofed by another session; garbage on
thousands of keys with control characters in them; a run id that is itself a verb of the
protocol. Every test uses real Zenoh sessions on 127.0.0.1 and waits on counts, never sleeps."""

from __future__ import annotations

import json
import logging
import threading
from contextlib import closing
from dataclasses import replace

import pytest
import zenoh
from tilebots.bridge.zenoh_adapter.fleet import EventPublisher, FleetSettings, ZenohFleet
from tilebots.bridge.zenoh_adapter.follower import RunFollower
from tilebots.bridge.zenoh_adapter.protocol import (
    DEPTH_LIMIT,
    MESSAGE_LIMIT,
    GarbageLog,
    PayloadError,
    SessionSettings,
    alive_robot_key,
    alive_watcher_key,
    encode,
    events_key,
    free_loopback_port,
    load_json,
    loopback_endpoint,
    nesting,
    open_session,
    robot_key,
    robot_of,
)
from tilebots.executor.core.events import Finished, RunStatus, TickEnded, event_to_json
from tilebots.executor.driving import drive
from tilebots.executor.results import ExecutionStatus
from tilebots.robots.port import RobotError

from tests.bridge.zenoh_adapter.harness import UNIT, client, executor_session, rig, scheduled

DEEP = b"[" * 100_000 + b"]" * 100_000
"""About 200 KB nested 100,000 deep: ``json.loads`` of it raises RecursionError."""
BLOCKING = {"congestion_control": zenoh.CongestionControl.BLOCK}
DEEP_OBJECT = b'{"schema":1,"a":' * 20 + b"1" + b"}" * 20
"""Small, but nested past the limit."""


class CountingLog(GarbageLog):
    """A garbage log a test can wait on."""

    def __init__(self, side: str) -> None:
        super().__init__(side)
        self.changed = threading.Condition()

    def __call__(self, key: str, error: PayloadError) -> None:
        super().__call__(key, error)
        with self.changed:
            self.changed.notify_all()

    def wait_for(self, total: int, timeout: float = 20) -> None:
        with self.changed:
            assert self.changed.wait_for(lambda: self.total >= total, timeout), self.seen


def test_nesting_is_measured_by_a_flat_scan_before_any_parse():
    assert nesting(DEEP) == 100_000
    assert nesting(b'{"a": "[[[[[[[[[[[[[[[[[[[[[[[[[[\\"{{{{"}') == 1  # brackets in strings
    assert nesting(b'[[1], {"b": [2]}]') == 3
    for payload, kind in (
        (DEEP, "oversized payload"),
        (DEEP[:40_000] + DEEP[-40_000:], "oversized payload"),
        (b"[" * 500 + b"]" * 500, "too deep payload"),
        (DEEP_OBJECT, "too deep payload"),
        (b"{not json", "bad JSON"),
        (b"\xff\xfe", "bad JSON"),
    ):
        with pytest.raises(PayloadError) as caught:
            load_json(payload)
        assert caught.value.kind == kind
    assert load_json(b"[" * DEPTH_LIMIT + b"]" * DEPTH_LIMIT) is not None
    assert len(DEEP) > MESSAGE_LIMIT


def wait_for_watcher(session: zenoh.Session, run: str) -> None:
    seen = threading.Event()
    token = session.liveliness().declare_subscriber(
        alive_watcher_key(run, "*"), lambda _sample: seen.set(), history=True
    )
    assert seen.wait(20)
    token.undeclare()


def following(follower: RunFollower) -> tuple[threading.Thread, list]:
    """``follower`` following in a thread; the list gets its view when it ends."""
    views: list = []
    thread = threading.Thread(target=lambda: views.append(follower.follow(1e18)), daemon=True)
    thread.start()
    return thread, views


def test_a_message_past_the_transport_limit_is_dropped_before_it_takes_memory():
    endpoint = loopback_endpoint(free_loopback_port())
    small = SessionSettings("peer", listen=(endpoint,), max_message=1 << 20)
    with closing(open_session(small)) as session, client(endpoint) as vandal:
        sizes: list[int] = []
        changed = threading.Condition()

        def on_sample(sample: zenoh.Sample) -> None:
            with changed:
                sizes.append(len(sample.payload.to_bytes()))
                changed.notify_all()

        subscriber = session.declare_subscriber("tilebots/big/events", on_sample)
        publisher = vandal.declare_publisher("tilebots/big/events", **BLOCKING)
        while not publisher.matching_status.matching:
            with changed:
                changed.wait(0.01)
        publisher.put(b"x" * (2 << 20))
        publisher.put(b"small")  # after the big one on the same route: it arrives after it
        with changed:
            assert changed.wait_for(lambda: sizes, 20)
        subscriber.undeclare()
        publisher.undeclare()
        assert sizes == [5] and not session.is_closed()


def test_one_key_parser_reads_from_the_run_prefix():
    assert robot_of("tilebots/robot/robot/3/ack", "robot") == 3
    assert robot_of("tilebots/robot/alive/robot/2", "robot") == 2
    assert robot_of("tilebots/alive/alive/robot/4/session/epoch", "alive") == 4
    assert robot_of("tilebots/other/robot/3/ack", "robot") is None
    too_long = "tilebots/r/robot/1" + "0" * 12 + "/ack"
    for bad in ("tilebots/r/robot/x/ack", "tilebots/r/robot/07/ack", "tilebots/r/robot/-1/ack",
                "tilebots/r/robot", "tilebots/r/events", too_long):  # fmt: skip
        assert robot_of(bad, "r") is None, bad


def test_garbage_on_two_thousand_keys_is_a_line_per_kind_and_a_count(caplog):
    caplog.set_level(logging.WARNING, logger="tilebots.zenoh")
    log = GarbageLog("bridge 0")
    for n in range(2_000):
        log(f"tilebots/r/robot/\x1b[2J\r{n}/cmd", PayloadError("bad JSON", "not JSON\x1b[31m"))
    log.summary()
    lines = [record.getMessage() for record in caplog.records]
    assert len(lines) == 2
    assert all(not any(ord(c) < 32 or c == "\x7f" for c in line) for line in lines)
    assert "\\x1b[2J\\x0d0" in lines[0]
    assert lines[1] == (
        "tilebots: warning: bridge 0: 2,000 garbage messages on 2,000 keys ignored (bad JSON 2,000)"
    )


def flood(vandal: zenoh.Session, run: str) -> int:
    """Deep, oversized and nested garbage on every key the other sides read; how many."""
    keys = [robot_key(run, 0, "cmd"), robot_key(run, 0, "ack"), events_key(run)]
    for key in keys:
        for payload in (DEEP, DEEP_OBJECT):
            # Blocking: a put that may drop would make the counts below a matter of luck.
            vandal.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)
    return 2 * len(keys)


def test_deep_payloads_and_a_spoofed_finish_leave_the_run_untouched(caplog):
    run = "robot"  # the protocol's own word: its keys still parse
    problem, plan, result, started = scheduled(2, run)
    caplog.set_level(logging.WARNING, logger="tilebots.zenoh")
    with rig(started, ((0,), (1,))) as zenoh_, client(zenoh_.endpoint) as vandal:
        fleet, bridge = zenoh_.fleet, zenoh_.bridges[0]
        fleet.garbage, bridge.garbage = CountingLog("executor"), CountingLog("bridge 0")
        bridge.executor.garbage = bridge.garbage
        # A second answer to every state query, deep garbage: the real one still counts.
        liar = vandal.declare_queryable(
            robot_key(run, 0, "state"), lambda query: query.reply(query.key_expr, DEEP)
        )
        fleet.wait_for_bridges()
        publisher = EventPublisher(zenoh_.session, run)
        spoof = vandal.declare_publisher(events_key(run), **BLOCKING)
        spoofed = encode(event_to_json(Finished(1, RunStatus.FINISHED, "spoofed")))
        spoof.put(spoofed)  # no stamp at all
        spoof.put(spoofed, source_info=zenoh.SourceInfo(spoof.id, 1))  # a stamp, not the executor's
        for other in (replace(started, run_id="other"), replace(started, ticks=started.ticks[:1])):
            spoof.put(encode(event_to_json(other)), source_info=zenoh.SourceInfo(spoof.id, 2))
        sent = flood(vandal, run)
        bridge.garbage.wait_for(4 + 4)  # four spoofs, four deep payloads on cmd and events
        fleet.garbage.wait_for(2)  # the two on ack
        assert fleet.states()[0].cell == started.robot_starts[0]
        outcome = drive(problem, plan, result, UNIT, [publisher], fleet=fleet, run_id=run)
        publisher.close()
        liar.undeclare()
        spoof.undeclare()
        assert outcome.status is ExecutionStatus.FINISHED, outcome
        assert [b.executed for b in zenoh_.bridges] == [result.schedule.makespan] * 2
        assert bridge.garbage.seen["foreign sender"] == 3
        assert bridge.garbage.seen["foreign run"] == 1
        assert fleet.garbage.seen["oversized payload"] >= 1
        assert sent == 6
    assert not [r for r in caplog.records if "Recursion" in r.getMessage()]


def test_a_state_reply_of_deep_garbage_is_no_state_and_no_crash():
    run = "lying-bridge"
    _, _, _, started = scheduled(1, run)
    with (
        rig(started, (), FleetSettings(timeout=0.2, retries=1)) as zenoh_,
        client(zenoh_.endpoint) as vandal,
    ):
        zenoh_.fleet.garbage = CountingLog("executor")
        # What a bridge declares, but its state is 200 KB nested 100,000 deep.
        entities = [
            vandal.declare_subscriber(robot_key(run, 0, "cmd"), lambda _sample: None),
            vandal.declare_queryable(
                robot_key(run, 0, "state"), lambda query: query.reply(query.key_expr, DEEP)
            ),
            vandal.liveliness().declare_token(alive_robot_key(run, 0)),
        ]
        with pytest.raises(RobotError, match="robot 0: its bridge does not report a state"):
            zenoh_.fleet.states()
        for entity in entities:
            entity.undeclare()
        assert zenoh_.fleet.garbage.seen == {"oversized payload": 2}  # one a try


def test_a_refusal_reason_from_the_network_is_shown_escaped_and_short():
    run = "escaped-refusal"
    _, _, result, started = scheduled(1, run)
    with rig(started, ()) as zenoh_, client(zenoh_.endpoint) as vandal:
        reason = "\x1b[2J\rboom " + "x" * 5_000
        state = {"robot": 0, "cell": [0, 0], "carrying": False}

        def refuse(sample: zenoh.Sample) -> None:
            command = json.loads(sample.payload.to_bytes())
            ack = {key: command[key] for key in ("schema", "run", "id", "tick", "robot")}
            ack |= {"ok": False, "state": state, "error": reason}
            vandal.put(robot_key(run, 0, "ack"), encode(ack), **BLOCKING)

        entities = [
            vandal.declare_subscriber(robot_key(run, 0, "cmd"), refuse),
            vandal.liveliness().declare_token(alive_robot_key(run, 0)),
        ]
        zenoh_.fleet.wait_for_bridges()
        with pytest.raises(RobotError) as refused:
            zenoh_.fleet.perform(result.schedule.ticks[0], 1)
        for entity in entities:
            entity.undeclare()
    message = str(refused.value)
    assert message.startswith("robot 0: refused: \\x1b[2J\\x0dboom x")
    assert len(message) < 200 and not any(ord(c) < 32 for c in message)


def test_a_follower_takes_events_from_the_executor_only():
    run = "followed-hostile"
    problem, plan, result, started = scheduled(2, run)
    with rig(started, ((0, 1),)) as zenoh_, client(zenoh_.endpoint) as watcher:
        follower = RunFollower(watcher, run)
        follower.garbage = follower.executor.garbage = CountingLog("watch")
        thread, views = following(follower)
        zenoh_.fleet.wait_for_bridges()
        publisher = EventPublisher(zenoh_.session, run)
        with client(zenoh_.endpoint) as vandal:
            seen = threading.Event()
            token = vandal.liveliness().declare_subscriber(
                alive_watcher_key(run, "*"), lambda _s: seen.set(), history=True
            )
            assert seen.wait(20)
            token.undeclare()
            spoof = vandal.declare_publisher(events_key(run), **BLOCKING)
            for event in (TickEnded(999), Finished(999, RunStatus.ROBOT_FAILED, "spoofed")):
                spoof.put(encode(event_to_json(event)), source_info=zenoh.SourceInfo(spoof.id, 1))
            vandal.put(events_key(run), DEEP, congestion_control=zenoh.CongestionControl.BLOCK)
            follower.garbage.wait_for(3)
            spoof.undeclare()
        outcome = drive(problem, plan, result, UNIT, [publisher], fleet=zenoh_.fleet, run_id=run)
        assert outcome.status is ExecutionStatus.FINISHED
        thread.join(20)
        follower.close()
        publisher.close()
    view = views[0]
    assert view.finished is not None and view.finished.status is RunStatus.FINISHED
    assert view.tick == result.schedule.makespan
    assert follower.garbage.seen == {"foreign sender": 2, "too deep payload": 1}


def test_a_follower_hears_the_finished_event_sent_just_before_the_executor_leaves():
    """The executor's token goes away ahead of its last event (declarations have a higher
    priority than data): the follower waits for that event, not for the token alone."""
    run = "last-word"
    _, _, result, started = scheduled(1, run)
    for _attempt in range(4):
        with executor_session() as (session, endpoint), client(endpoint) as watcher:
            with ZenohFleet(session, started) as fleet:
                follower = RunFollower(watcher, run)
                # It knows the executor before the end: one that joins after cannot tell.
                assert follower.executor.learn() is not None
                thread, views = following(follower)
                publisher = EventPublisher(session, run)
                wait_for_watcher(session, run)
                publisher(started)
                publisher(TickEnded(result.schedule.makespan))
                publisher(Finished(result.schedule.makespan, RunStatus.FINISHED, ""))
                fleet.close()  # the token first, as when the executor's session closes
            thread.join(20)
        assert views[0].finished is not None, _attempt


def test_an_acknowledgement_from_another_session_than_the_robots_driver_is_not_taken():
    # A vandal answers every command of robot 0 at once with a refusal, stamped with its own
    # session or not at all: only the driving bridge's acknowledgements count, so the run
    # finishes as scheduled and the forgeries are counted.
    run = "forged-acks"
    problem, plan, result, started = scheduled(2, run)
    with rig(started, ((0,), (1,))) as zenoh_, client(zenoh_.endpoint) as vandal:
        fleet = zenoh_.fleet
        fleet.garbage = CountingLog("executor")
        forger = vandal.declare_publisher(robot_key(run, 0, "ack"), **BLOCKING)
        forged = [0]

        def refuse(sample: zenoh.Sample) -> None:
            command = json.loads(sample.payload.to_bytes())
            ack = {key: command[key] for key in ("schema", "run", "id", "tick", "robot")}
            ack |= {"ok": False, "state": command_state, "error": "forged"}
            forged[0] += 1
            stamp = zenoh.SourceInfo(forger.id, forged[0]) if forged[0] % 2 else None
            forger.put(encode(ack), source_info=stamp)

        command_state = {"robot": 0, "cell": list(started.robot_starts[0]), "carrying": False}
        listener = vandal.declare_subscriber(robot_key(run, 0, "cmd"), refuse)
        fleet.wait_for_bridges()
        outcome = drive(problem, plan, result, UNIT, fleet=fleet, run_id=run)
        listener.undeclare()
        forger.undeclare()
        assert outcome.status is ExecutionStatus.FINISHED, outcome.message
        assert [b.executed for b in zenoh_.bridges] == [result.schedule.makespan] * 2
        assert forged[0] >= 1 and fleet.garbage.seen["foreign sender"] >= 1
