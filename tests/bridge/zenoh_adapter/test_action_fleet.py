"""The Zenoh fleet of robots at their own pace against reference bridges in this process:
sequenced orders carried out once each and in order, receipts for an order still held,
retries over lost acknowledgements, a lost robot told once, a bridge of lockstep commands
only refused, orders out of sequence or not the schedule's refused, and garbage
acknowledgements of every kind (wrong sequence, unknown robot, out of order, another
session) ignored, counted and told in one line each. Real Zenoh sessions on 127.0.0.1."""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, replace

import pytest
from tilebots.bridge.zenoh_adapter.action_fleet import LockstepBridge, ZenohActionFleet
from tilebots.bridge.zenoh_adapter.fleet import EventPublisher, FleetSettings
from tilebots.bridge.zenoh_adapter.follower import RunFollower
from tilebots.bridge.zenoh_adapter.protocol import (
    ENCODING,
    Ack,
    Command,
    alive_robot_key,
    encode,
    order_id,
    robot_key,
    session_id,
)
from tilebots.bridge.zenoh_adapter.reference import BridgeSettings, ReferenceBridge
from tilebots.executor.core.events import RunStarted, RunStatus
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.dispatcher import DispatchSettings, dispatch
from tilebots.executor.dispatch.graph import ActionGraph, build_graph
from tilebots.robots.model import Action, RobotState
from tilebots.robots.port import Completion, Order, RobotError

from tests.bridge.zenoh_adapter.harness import (
    bridge_thread,
    client,
    executor_session,
    last_cells,
    scheduled,
)


@dataclass
class Paced:
    fleet: ZenohActionFleet
    bridges: list[ReferenceBridge]
    graph: ActionGraph
    endpoint: str
    schedule: Schedule
    started: RunStarted


@contextmanager
def paced_rig(
    run: str, settings: tuple[BridgeSettings, ...], fleet_settings: FleetSettings | None = None
) -> Iterator[Paced]:
    """The small instance for ``len(settings)`` robots: an executor session with its action
    fleet, one bridge thread per robot (each with its own settings), the dependency graph."""
    _, _, result, started = scheduled(len(settings), run)
    with executor_session() as (session, endpoint), ExitStack() as stack:
        fleet = stack.enter_context(ZenohActionFleet(session, started, fleet_settings))
        bridges = [
            stack.enter_context(bridge_thread(endpoint, run, (robot,), each))
            for robot, each in enumerate(settings)
        ]
        fleet.wait_for_bridges()
        graph = build_graph(result.schedule)
        yield Paced(fleet, bridges, graph, endpoint, result.schedule, started)


def order_of(graph: ActionGraph, node: int) -> Order:
    step = graph.steps[node]
    return Order(step.robot, step.index, step.action, step.ticks)


def carried_out(fleet: ZenohActionFleet, graph: ActionGraph, queue: int = 2) -> list[Completion]:
    """A small dispatcher of the tests' own: every robot is sent its next steps (at most
    ``queue`` at a time) as soon as the other robots' steps they wait for are done."""
    done: set[int] = set()
    sent = [0] * graph.robots
    completions: list[Completion] = []
    while len(done) < len(graph):
        orders = []
        for robot, nodes in enumerate(graph.of_robot):
            finished = sum(1 for n in nodes if n in done)
            while sent[robot] < len(nodes) and sent[robot] - finished < queue:
                node = nodes[sent[robot]]
                if not all(d.node in done for d in graph.waits[node]):
                    break
                orders.append(order_of(graph, node))
                sent[robot] += 1
        fleet.send(orders)
        for completion in fleet.wait(30):
            assert completion.ok, completion.error
            done.add(graph.of_robot[completion.robot][completion.sequence])
            completions.append(completion)
    return completions


def test_orders_at_their_own_pace_are_done_once_each_in_order_and_reach_the_goal():
    slow, fast = BridgeSettings(latency=4, jitter=2, seed=1), BridgeSettings(latency=1)
    with paced_rig("paced", (slow, fast)) as rig:
        fleet, bridges, graph = rig.fleet, rig.bridges, rig.graph
        completions = carried_out(fleet, graph)
        for robot, bridge in enumerate(bridges):
            sequences = [c.sequence for c in completions if c.robot == robot]
            assert sequences == list(range(len(graph.of_robot[robot])))
            assert bridge.executed == len(graph.of_robot[robot])
        assert fleet.sent == fleet.acknowledged == len(graph)  # no retry was needed
        times = [c.at for c in completions]
        assert times == sorted(times) and times[0] > 0
        final = [bridge.states[robot].cell for robot, bridge in enumerate(bridges)]
        assert final == last_cells(rig.schedule)


def test_lost_acknowledgements_are_retried_and_each_order_carried_out_once():
    lossy = BridgeSettings(latency=1, drop_rate=0.3, seed=5)
    fleet_settings = FleetSettings(timeout=0.05, retries=30)
    with paced_rig("lossy-paced", (lossy, replace(lossy, seed=6)), fleet_settings) as rig:
        fleet, bridges, graph = rig.fleet, rig.bridges, rig.graph
        carried_out(fleet, graph)
        assert fleet.sent > fleet.acknowledged == len(graph)
        assert [b.executed for b in bridges] == [len(nodes) for nodes in graph.of_robot]


def test_an_order_that_takes_longer_than_every_try_is_held_with_receipts_not_lost():
    # Each action takes 600 ms; two tries of 200 ms would give the robot up without receipts.
    slow = BridgeSettings(latency=600)
    with paced_rig("held", (slow,), FleetSettings(timeout=0.2, retries=1)) as rig:
        fleet, bridges, graph = rig.fleet, rig.bridges, rig.graph
        nodes = graph.of_robot[0][:2]
        fleet.send([order_of(graph, n) for n in nodes])
        completions: list[Completion] = []
        while len(completions) < 2:
            completions += fleet.wait(30)
        assert [c.sequence for c in completions] == [0, 1] and all(c.ok for c in completions)
        assert fleet.receipts > 0 and bridges[0].executed == 2


def test_a_lost_robot_is_raised_once_naming_it_and_the_others_go_on():
    with paced_rig("lost-paced", (BridgeSettings(), BridgeSettings())) as rig:
        fleet, bridges, graph = rig.fleet, rig.bridges, rig.graph
        bridges[1].stop()
        bridges[1].close()
        bridges[1].session.close()  # its liveliness token goes with its session
        with pytest.raises(RobotError, match=r"^robot 1: its bridge went away") as lost:
            while True:
                fleet.wait(30)
        assert lost.value.robot == 1
        first = graph.of_robot[0][0]
        fleet.send([order_of(graph, first)])
        (completion,) = fleet.wait(30)  # robot 1 is not raised again
        assert completion.robot == 0 and completion.ok


@contextmanager
def mute_bridge(run: str, protocol: dict) -> Iterator[tuple[ZenohActionFleet, ActionGraph]]:
    """An action fleet of one robot whose "bridge" is a bare session: it holds the robot's
    token, answers state queries (with ``protocol`` in the reply) and acknowledges nothing."""
    _, _, result, started = scheduled(1, run)
    with executor_session() as (session, endpoint), client(endpoint) as bare, ExitStack() as stack:
        fleet = stack.enter_context(
            ZenohActionFleet(session, started, FleetSettings(timeout=0.05, retries=2))
        )
        start = started.robot_starts[0]
        reply = {"schema": 1, "run": run, "robot": 0, "cell": list(start), "carrying": False}

        def answer(query) -> None:
            query.reply(robot_key(run, 0, "state"), encode(reply | protocol), encoding=ENCODING)

        entities = [
            bare.declare_queryable(robot_key(run, 0, "state"), answer),
            bare.declare_subscriber(robot_key(run, 0, "cmd"), lambda _sample: None),
            bare.liveliness().declare_token(alive_robot_key(run, 0, session_id(bare), 0)),
        ]
        try:
            yield fleet, build_graph(result.schedule)
        finally:
            for entity in reversed(entities):
                entity.undeclare()


def test_a_bridge_of_lockstep_commands_only_is_refused_with_one_line():
    refused = pytest.raises(LockstepBridge, match=r"^robot 0: its bridge takes lockstep")
    with mute_bridge("old-bridge", {}) as (fleet, _), refused:
        fleet.states()


def test_an_order_never_answered_loses_its_robot_once_its_tries_are_used_up():
    with mute_bridge("mute", {"protocol": 3}) as (fleet, graph):
        fleet.states()  # it says it takes orders
        fleet.send([order_of(graph, graph.of_robot[0][0])])
        pattern = r"^robot 0: no acknowledgement of its order 0 after 3 tries of 0.05 s"
        with pytest.raises(RobotError, match=pattern) as lost:
            while True:
                fleet.wait(30)
        assert lost.value.robot == 0 and fleet.sent == 3


def test_orders_out_of_sequence_or_out_of_the_robots_reach_are_refused_with_the_reason():
    with paced_rig("refused-orders", (BridgeSettings(),)) as rig:
        fleet, graph = rig.fleet, rig.graph
        second = order_of(graph, graph.of_robot[0][1])
        fleet.send([second])
        (completion,) = fleet.wait(30)
        assert not completion.ok
        assert "order 1 out of order: the robot's next order is 0" in completion.error
        first = order_of(graph, graph.of_robot[0][0])
        elsewhere = (first.action.cell[0] + 5, first.action.cell[1])
        fleet.send([replace(first, action=Action(0, first.action.kind, elsewhere))])
        (completion,) = fleet.wait(30)
        assert not completion.ok and "not next to the robot" in completion.error
        assert rig.bridges[0].executed == 0


class Told:
    """A bridge's garbage log a test can wait on (the bridge's own log still counts)."""

    def __init__(self, log) -> None:
        self.log, self.changed = log, threading.Condition()

    def __call__(self, key, error) -> None:
        self.log(key, error)
        with self.changed:
            self.changed.notify_all()

    def summary(self) -> None:
        self.log.summary()

    def wait_for(self, kind: str) -> None:
        with self.changed:
            assert self.changed.wait_for(lambda: kind in self.log.seen, 30), self.log.seen


def test_an_order_from_another_session_than_the_executors_is_not_carried_out():
    run = "forged-order"
    with paced_rig(run, (BridgeSettings(),)) as rig, client(rig.endpoint) as vandal:
        bridge = rig.bridges[0]
        told = bridge.garbage = Told(bridge.garbage)
        first = order_of(rig.graph, rig.graph.of_robot[0][0])
        forged = Command(run, 1, first.action, 1, 1, 0)  # the very order the executor would send
        vandal.put(robot_key(run, 0, "cmd"), encode(forged))
        told.wait_for("foreign sender")
        assert bridge.executed == 0 and bridge.states[0].cell == rig.graph.starts[0]
        rig.fleet.send([first])  # the executor's own is carried out, once
        (completion,) = rig.fleet.wait(30)
        assert completion.ok and bridge.executed == 1


def garbage_ack(kind: str, run: str, state: RobotState) -> tuple[bool, Ack]:
    """An acknowledgement of garbage ``kind`` for robot 0's orders 0 and 1 (in flight), and
    whether it comes from the robot's own driver (else from a session that drives nothing)."""
    first, second = (order_id(run, 0, s) for s in (0, 1))
    if kind == "wrong sequence":  # the first order's id, another order's sequence
        return True, Ack(run, first, 1, 0, True, state, "", sequence=7)
    if kind == "out of order":  # the second order's, while the first is awaited
        return True, Ack(run, second, 1, 0, True, state, "", sequence=1)
    if kind == "unknown robot":  # for robot 5, on robot 0's key
        return False, Ack(run, order_id(run, 5, 0), 1, 5, True, state, "", sequence=0)
    return False, Ack(run, first, 1, 0, False, state, "forged", sequence=0)  # foreign sender


@pytest.mark.parametrize("kind", ["wrong sequence", "out of order", "unknown robot",
                                  "foreign sender"])  # fmt: skip
def test_a_garbage_acknowledgement_is_ignored_counted_and_told_once(caplog, kind):
    caplog.set_level(logging.WARNING, logger="tilebots.zenoh")
    run = "bad-acks"
    slow = BridgeSettings(latency=150)  # the orders stay in flight while the garbage comes
    with paced_rig(run, (slow,), FleetSettings(timeout=5)) as rig:
        fleet, graph = rig.fleet, rig.graph
        fleet.send([order_of(graph, n) for n in graph.of_robot[0][:2]])
        from_driver, ack = garbage_ack(kind, run, RobotState(0, graph.starts[0]))
        with client(rig.endpoint) as vandal:
            for _ in range(2):  # twice: still one line
                if from_driver:
                    rig.bridges[0]._acknowledge(ack)
                else:
                    vandal.put(robot_key(run, 0, "ack"), encode(ack))
            completions: list[Completion] = []
            while len(completions) < 2 or fleet.garbage.seen.get(kind, 0) < 2:
                completions += fleet.wait(30)
        # Nothing lost: both orders done as the robot did them.
        assert [c.sequence for c in completions] == [0, 1] and all(c.ok for c in completions)
        assert fleet.garbage.seen == {kind: 2}
    lines = [r.getMessage() for r in caplog.records if "executor: ignored" in r.getMessage()]
    assert len(lines) == 1 and f"ignored {kind} on tilebots/{run}/robot/0/ack" in lines[0]


def test_a_follower_follows_a_run_at_the_robots_own_pace_to_its_end():
    run = "followed-paced"
    rig_of = paced_rig(run, (BridgeSettings(latency=2), BridgeSettings()))
    with rig_of as rig, client(rig.endpoint) as watcher:
        follower = RunFollower(watcher, run)
        publisher = EventPublisher(rig.fleet.session, run)
        ticks: list[int] = []
        views: list = []
        thread = threading.Thread(
            target=lambda: views.append(follower.follow(1e18, lambda v: ticks.append(v.tick))),
            daemon=True,
        )
        thread.start()
        publisher(rig.started)
        assert dispatch(rig.graph, rig.fleet, [publisher], DispatchSettings()).finished
        thread.join(30)
        follower.close()
        publisher.close()
    (view,) = views
    assert view.finished is not None and view.finished.status is RunStatus.FINISHED
    goal = frozenset(rig.started.goal_tiles)
    assert view.tiles == goal and list(view.robots) == last_cells(rig.schedule)
    # The state went on step by step, not only at the end (no tick ends in such a run).
    assert len(ticks) > 1 and ticks == sorted(ticks)


def test_an_acknowledgement_in_before_it_is_asked_for_is_told_at_the_asking():
    # The dispatcher numbers a completion when it takes it in: a time before that of an
    # order it sent meanwhile would put the action log's events out of order.
    with paced_rig("asked", (BridgeSettings(latency=1),)) as rig:
        fleet, graph = rig.fleet, rig.graph
        fleet.send([order_of(graph, graph.of_robot[0][0])])
        with fleet._lock:  # the acknowledgement is in, not yet asked for
            assert fleet._lock.wait_for(lambda: fleet._completions, 30)
            came = fleet._completions[0].at
        asked = fleet.now()
        (completion,) = fleet.wait(30)
        assert completion.at >= asked > came
