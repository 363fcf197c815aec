"""The executor's Zenoh fleet against reference bridges in this process: lockstep ticks, one
acknowledgement per command, retries over lost acknowledgements, refusals, presence, garbage
on every key, and a follower that rebuilds the run from the event stream."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import threading

import pytest
from tilebots.bridge.zenoh_adapter.fleet import BridgesMissing, EventPublisher, FleetSettings
from tilebots.bridge.zenoh_adapter.follower import RunFollower
from tilebots.bridge.zenoh_adapter.protocol import alive_watcher_key, encode, events_key, robot_key
from tilebots.bridge.zenoh_adapter.reference import BridgeSettings
from tilebots.executor.check.replay import goal_cells
from tilebots.executor.core.events import RunStatus
from tilebots.executor.driving import drive
from tilebots.executor.results import ExecutionStatus
from tilebots.robots.model import Action, ActionKind
from tilebots.robots.port import RobotError

from tests.bridge.rerun_adapter.recordings import chunks
from tests.bridge.zenoh_adapter.harness import UNIT, client, last_cells, rig, scheduled


def test_a_lockstep_run_acknowledges_every_command_once_and_ends_at_the_goal():
    problem, plan, result, started = scheduled(2, "lockstep")
    with rig(started, ((0,), (1,))) as zenoh:
        zenoh.fleet.wait_for_bridges()
        events: list = []
        outcome = drive(
            problem, plan, result, UNIT, [events.append], fleet=zenoh.fleet, run_id="lockstep"
        )
        assert outcome.status is ExecutionStatus.FINISHED
        assert events[-1].status is RunStatus.FINISHED
        ticks = result.schedule.makespan
        assert zenoh.fleet.sent == zenoh.fleet.acknowledged == 2 * ticks  # no retry needed
        assert [b.executed for b in zenoh.bridges] == [ticks, ticks]
        final = {r: s.cell for b in zenoh.bridges for r, s in b.states.items()}
        assert [final[r] for r in range(2)] == last_cells(result.schedule)


def test_lost_acknowledgements_and_latency_are_retried_to_the_same_end():
    problem, plan, result, started = scheduled(2, "lossy")
    noisy = BridgeSettings(latency=3, jitter=2, drop_rate=0.3, seed=7)
    with rig(started, ((0, 1),), FleetSettings(timeout=0.05, retries=30), noisy) as zenoh:
        zenoh.fleet.wait_for_bridges()
        outcome = drive(problem, plan, result, UNIT, fleet=zenoh.fleet, run_id="lossy")
        assert outcome.status is ExecutionStatus.FINISHED
        assert zenoh.fleet.sent > zenoh.fleet.acknowledged  # lost acknowledgements, retried
        # Each id carried out once, however often it was sent.
        assert zenoh.bridges[0].executed == 2 * result.schedule.makespan


def test_an_impossible_action_gets_an_error_acknowledgement():
    _, _, result, started = scheduled(1, "refusal")
    start = result.schedule.starts[0]
    nowhere = (start[0] + 2, start[1])  # not next to the robot
    with rig(started, ((0,),)) as zenoh:
        zenoh.fleet.wait_for_bridges()
        with pytest.raises(RobotError, match=r"robot 0: refused: move \[.*not next to"):
            zenoh.fleet.perform([Action(0, ActionKind.MOVE, nowhere)], 1)


def test_a_missing_bridge_is_named():
    _, _, _, started = scheduled(2, "absent")
    missing = pytest.raises(BridgesMissing, match=r"^no bridge for robot 1 after 0.3 s")
    with rig(started, ((0,),), FleetSettings(presence_timeout=0.3)) as zenoh, missing:
        zenoh.fleet.wait_for_bridges()


def test_garbage_on_every_key_is_logged_once_per_kind_and_ignored(caplog):
    run = "garbage"
    problem, plan, result, started = scheduled(2, run)
    junk = [
        b"{not json",
        json.dumps({"schema": 9}).encode(),
        json.dumps([1, 2]).encode(),
        encode({"schema": 1, "run": "other-run", "id": "x"}),
        encode({"schema": 1, "run": run, "id": f"{run}:1:0", "tick": 1, "robot": 5}),
    ]
    keys = [robot_key(run, r, verb) for r in (0, 1, 7) for verb in ("cmd", "ack")]
    keys.append(events_key(run))
    caplog.set_level(logging.WARNING, logger="tilebots.zenoh")
    with rig(started, ((0, 1),)) as zenoh, client(zenoh.endpoint) as vandal:
        zenoh.fleet.wait_for_bridges()
        publisher = EventPublisher(zenoh.session, run)
        flooded = threading.Event()

        def flood(_event) -> None:
            if not flooded.is_set():
                flooded.set()
                for _ in range(3):  # the same garbage thrice: still one line per kind
                    for key in keys:
                        for payload in junk:
                            vandal.put(key, payload)

        outcome = drive(
            problem, plan, result, UNIT, [flood, publisher], fleet=zenoh.fleet, run_id=run
        )
        publisher.close()
        assert outcome.status is ExecutionStatus.FINISHED
        assert zenoh.bridges[0].executed == 2 * result.schedule.makespan
        assert sum(zenoh.fleet.garbage.seen.values()) > 0
        assert sum(zenoh.bridges[0].garbage.seen.values()) > 0
    lines = [r.getMessage() for r in caplog.records if "ignored" in r.getMessage()]
    assert len(lines) == len(set(lines))  # one line per kind of garbage and key
    kinds = {line.split("ignored ")[1].split(" on ")[0] for line in lines}
    assert {"bad JSON", "wrong schema", "foreign run"} <= kinds


def test_a_follower_rebuilds_the_final_tiles_and_robot_cells_from_the_events():
    run = "followed"
    problem, plan, result, started = scheduled(2, run)
    with rig(started, ((0, 1),)) as zenoh, client(zenoh.endpoint) as watcher:
        follower = RunFollower(watcher, run)
        zenoh.fleet.wait_for_bridges()
        publisher = EventPublisher(zenoh.session, run)
        done = threading.Event()
        views: list = []

        def follow() -> None:
            views.append(follower.follow(1e18))
            done.set()

        threading.Thread(target=follow, daemon=True).start()
        outcome = drive(problem, plan, result, UNIT, [publisher], fleet=zenoh.fleet, run_id=run)
        assert outcome.status is ExecutionStatus.FINISHED
        assert done.wait(20)
        follower.close()
        publisher.close()
    view = views[0]
    assert view.finished is not None and view.finished.status is RunStatus.FINISHED
    assert view.tiles == goal_cells(problem)
    assert list(view.robots) == last_cells(result.schedule)


def test_watch_in_another_process_prints_the_final_state(tmp_path):
    run = "watched"
    problem, plan, result, started = scheduled(2, run)
    with rig(started, ((0, 1),)) as zenoh:
        watch = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "tilebots.bridge.cli",
                "watch",
                "--run",
                run,
                "--connect",
                zenoh.endpoint,
                "--json",
                "--timeout",
                "60",
                "--save",
                str(tmp_path / "watched.rrd"),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            stdin=subprocess.DEVNULL,
        )
        try:
            publisher = EventPublisher(zenoh.session, run)
            listening = threading.Event()
            token = zenoh.session.liveliness().declare_subscriber(
                alive_watcher_key(run, "*"), lambda _sample: listening.set(), history=True
            )
            assert listening.wait(30)  # the watcher listens: nothing is missed
            token.undeclare()
            zenoh.fleet.wait_for_bridges()
            outcome = drive(problem, plan, result, UNIT, [publisher], fleet=zenoh.fleet, run_id=run)
            assert outcome.status is ExecutionStatus.FINISHED
            out, err = watch.communicate(timeout=60)
        finally:
            if watch.poll() is None:
                watch.kill()
                watch.wait()
        publisher.close()
    assert watch.returncode == 0, err
    final = json.loads(out.splitlines()[-1])
    assert final["status"] == "finished" and final["goal_reached"]
    assert sorted(tuple(c) for c in final["tiles"]) == sorted(goal_cells(problem))
    assert [tuple(c) for c in final["robots"]] == last_cells(result.schedule)
    # The remote view: the same recording `run --save` would make, from the stream alone.
    entities = chunks(tmp_path / "watched.rrd")
    assert {"world/map/free", "world/tiles", "world/robots"} <= set(entities)
