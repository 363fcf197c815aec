"""One driver per robot, in this process on real Zenoh sessions: a bridge's token names its
session, a second bridge for a robot does not start, two bridges that start at once leave
one, and the executor runs nothing while a robot has two drivers."""

from __future__ import annotations

import json
import os
import queue
import subprocess
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from tilebots.bridge.cli.spawning import bridge_command
from tilebots.bridge.zenoh_adapter.fleet import (
    FleetSettings,
    SecondExecutor,
    TwoDrivers,
    ZenohFleet,
)
from tilebots.bridge.zenoh_adapter.protocol import (
    COMMAND_QOS,
    Command,
    Driver,
    alive_robot_key,
    alive_robots_pattern,
    driver_of,
    encode,
    robot_key,
)
from tilebots.bridge.zenoh_adapter.reference import (
    BridgeSettings,
    Orphaned,
    ReferenceBridge,
    SecondDriver,
)
from tilebots.executor.driving import run_started
from tilebots.robots.model import Action, ActionKind, Durations
from tilebots.robots.port import RobotError

from tests.bridge.zenoh_adapter.harness import (
    bridge_thread,
    client,
    executor_session,
    rig,
    scheduled,
)


def test_a_token_names_its_robot_and_its_bridge_session():
    assert alive_robot_key("r1", 7, "ab12", 3) == "tilebots/r1/alive/robot/7/ab12/3"
    assert alive_robots_pattern("r1") == "tilebots/r1/alive/robot/*/**"
    assert driver_of("r1", "tilebots/r1/alive/robot/7/ab12/3") == Driver(7, "ab12", 3)
    assert driver_of("r1", "tilebots/r1/alive/robot/7/ab12") == Driver(7, "ab12", 0)
    assert driver_of("r1", "tilebots/r1/alive/robot/7") == Driver(7, "")  # an older bridge
    # The run id "robot" is a run, not the robot chunk of the key.
    assert driver_of("robot", "tilebots/robot/alive/robot/3/ab/1") == Driver(3, "ab", 1)
    for key in ("tilebots/r2/alive/robot/7/ab/1", "tilebots/r1/alive/robot/x/ab/1",
                "tilebots/r1/alive/robot/7/ab/cd", "tilebots/r1/alive/robot/7/ab/1/2",
                "tilebots/r1/alive/robot/7/ab/" + "9" * 40,
                "tilebots/r1/alive/executor"):  # fmt: skip
        assert driver_of("r1", key) is None


@contextmanager
def driven(
    run: str, robots: tuple[int, ...]
) -> Iterator[tuple[ZenohFleet, ReferenceBridge, object]]:
    """The fleet of a two-robot ``run``, a bridge for ``robots`` and another client session."""
    _, _, _, started = scheduled(2, run)
    with (
        executor_session() as (session, endpoint),
        ZenohFleet(session, started, FleetSettings(presence_timeout=10)) as fleet,
        bridge_thread(endpoint, run, robots) as bridge,
        client(endpoint) as other,
    ):
        yield fleet, bridge, other


def test_a_second_bridge_for_a_robot_does_not_start():
    with driven("second", (0,)) as (fleet, first, other):
        with pytest.raises(SecondDriver) as refused:
            ReferenceBridge(other, "second", (1, 0))
        assert str(refused.value) == (
            f"bridge: robot 0 already has a driver (bridge session {first.session_id}); "
            "not starting a second one"
        )
        assert fleet.wait_for_present(5) == {0}  # robot 1 was not taken either


def test_a_bridge_whose_executor_died_while_it_started_does_not_start():
    # A spawned bridge names its executor (--parent): one still setting up when that executor
    # was killed must not become a second driver beside those a resumed run starts.
    with driven("orphan", (0,)) as (fleet, _first, other):
        with pytest.raises(Orphaned, match=r"the executor that started it \(pid 1\) is gone"):
            ReferenceBridge(other, "orphan", (1,), BridgeSettings(parent=1))
        mine = ReferenceBridge(other, "orphan", (1,), BridgeSettings(parent=os.getppid()))
        try:
            assert fleet.wait_for_present(5) == {0, 1}  # its executor lives: it serves
        finally:
            mine.close()


def test_a_driver_of_an_older_epoch_gives_way_to_one_of_the_newest():
    # A bridge of a killed executor that joins late beside the one its resumed run started:
    # the tokens of the older epoch count for nothing, so no robot has two drivers.
    with driven("epochs-newest", (0, 1)) as (fleet, bridge, other):
        assert fleet.wait_for_present(5) == {0, 1}
        newer = other.liveliness().declare_token(alive_robot_key("epochs-newest", 1, "ffff", 99))
        assert fleet.wait_until(lambda: fleet.drivers()[1] == {"ffff"}, 5), fleet.drivers()
        fleet.check_drivers()  # one driver per robot: no TwoDrivers
        assert fleet.drivers()[0] == {bridge.session_id}
        newer.undeclare()


def test_the_executor_runs_nothing_while_a_robot_has_two_drivers():
    with driven("twice", (0, 1)) as (fleet, bridge, other):
        assert fleet.wait_for_present(5) == {0, 1}
        # A driver that skips the check (an older one, or one started at the same instant):
        # its token is a second one for robot 1.
        token = other.liveliness().declare_token(alive_robot_key("twice", 1, "0"))
        assert fleet.wait_until(lambda: len(fleet.drivers()[1]) == 2, 5)
        with pytest.raises(TwoDrivers) as refused:
            fleet.wait_for_bridges()
        assert str(refused.value) == (
            f"robot 1 has two drivers (bridge sessions 0, {bridge.session_id}): stop all but one"
        )
        # Mid-run, the tick at hand fails that robot before a command goes out.
        waits = [Action(robot, ActionKind.WAIT) for robot in (0, 1)]
        with pytest.raises(RobotError, match=r"^robot 1: it has two drivers \(bridge sessions 0, "):
            fleet.perform(waits, 1)
        assert fleet.sent == 0
        token.undeclare()


def test_of_two_bridges_of_one_robot_the_one_with_the_greater_session_stops_driving():
    with (
        executor_session() as (_session, endpoint),
        client(endpoint) as own,
        client(endpoint) as other,
    ):
        bridge = ReferenceBridge(own, "tie", (0,))
        serving = threading.Thread(target=bridge.serve, daemon=True)
        serving.start()
        try:
            smaller = "0"  # below any session id of Zenoh's (hex digits, and longer)
            token = other.liveliness().declare_token(alive_robot_key("tie", 0, smaller))
            serving.join(timeout=10)
            assert not serving.is_alive()
            assert bridge.conflict == (
                "bridge: robot 0 has another driver (bridge session 0); this bridge stops driving"
            )
            token.undeclare()
        finally:
            bridge.stop()
            serving.join(timeout=10)
            bridge.close()


def test_commands_of_an_executor_taken_over_are_not_carried_out():
    problem, plan, result, _ = scheduled(1, "epochs")
    started = run_started(problem, plan, result.schedule, Durations(), "epochs", epoch=2)
    action = result.schedule.ticks[0][0]
    with rig(started, ((0,),)) as zenoh, client(zenoh.endpoint) as other:
        zenoh.fleet.wait_for_bridges()
        acks: queue.Queue = queue.Queue()
        subscriber = other.declare_subscriber(robot_key("epochs", 0, "ack"), acks.put)
        stale, now = Command("epochs", 1, action, 1, 1), Command("epochs", 1, action, 1, 2)
        # One publisher, one key: the stale command reaches the bridge first.
        publisher = other.declare_publisher(robot_key("epochs", 0, "cmd"), **COMMAND_QOS)
        publisher.put(encode(stale))
        publisher.put(encode(now))
        ack = json.loads(acks.get(timeout=10).payload.to_bytes())
        assert ack["id"] == now.id and ack["ok"] is True
        bridge = zenoh.bridges[0]
        assert bridge.executed == 1 and bridge.started.epoch == 2
        assert bridge.garbage.seen == {"stale epoch": 1}
        assert acks.empty()
        # Its token says it follows epoch 2 now (the one of epoch 0 is taken back).
        tokens = [str(reply.ok.key_expr) for reply in other.liveliness().get(
            alive_robots_pattern("epochs"), timeout=5) if reply.ok is not None]  # fmt: skip
        assert tokens == [alive_robot_key("epochs", 0, bridge.session_id, 2)]
        subscriber.undeclare()
        publisher.undeclare()


def test_a_second_executor_for_a_run_does_not_start():
    _, _, _, started = scheduled(1, "executors")
    with (
        executor_session() as (session, endpoint),
        client(endpoint) as other,
        ZenohFleet(session, started),
    ):
        with pytest.raises(SecondExecutor) as refused:
            ZenohFleet(other, started)
        assert str(refused.value) == (
            "run executors already has an executor (its liveliness token is up): "
            "not starting a second one"
        )


def test_the_bridge_command_for_a_robot_already_driven_says_so_in_one_line():
    with executor_session() as (_session, endpoint), bridge_thread(endpoint, "cli", (0,)) as first:
        refused = subprocess.run(
            bridge_command("cli", (0,), endpoint), capture_output=True, text=True, timeout=60,
            stdin=subprocess.DEVNULL,
        )  # fmt: skip
        assert refused.returncode == 2
        assert refused.stderr == (
            f"tilebots: error: bridge: robot 0 already has a driver (bridge session "
            f"{first.session_id}); not starting a second one\n"
        )
        assert first.conflict == ""  # the first one keeps driving
