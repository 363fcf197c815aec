"""The protocol's key expressions are spelled as docs/zenoh.md's "Keys" table says: outside
drivers build them from that table, not from this code."""

from __future__ import annotations

from tilebots.bridge.zenoh_adapter.protocol import (
    alive_executor_key,
    alive_robot_key,
    alive_watcher_key,
    events_key,
    robot_key,
    run_key,
    started_key,
)


def test_every_key_is_spelled_as_documented():
    assert run_key("r1") == "tilebots/r1"
    assert [robot_key("r1", 7, verb) for verb in ("cmd", "ack", "state")] == [
        "tilebots/r1/robot/7/cmd",
        "tilebots/r1/robot/7/ack",
        "tilebots/r1/robot/7/state",
    ]
    assert started_key("r1") == "tilebots/r1/run"
    assert events_key("r1") == "tilebots/r1/events"
    assert alive_robot_key("r1", 7) == "tilebots/r1/alive/robot/7"
    assert alive_executor_key("r1") == "tilebots/r1/alive/executor"
    assert alive_watcher_key("r1", "a1b2") == "tilebots/r1/alive/watcher/a1b2"


def test_a_star_in_place_of_an_id_matches_them_all():
    assert robot_key("r1", "*", "ack") == "tilebots/r1/robot/*/ack"
    assert alive_robot_key("r1", "*") == "tilebots/r1/alive/robot/*"
    assert alive_watcher_key("r1", "*") == "tilebots/r1/alive/watcher/*"
