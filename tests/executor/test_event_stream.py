"""The event stream: a static first event, a stable JSON form, a run rebuilt from the events
alone (as a process elsewhere would), relays marked, and observers that raise detached
without taking the run down."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest
from tilebots.executor.check.replay import goal_cells, replay, world_of
from tilebots.executor.core.events import (
    EventFormatError,
    Finished,
    RunStarted,
    RunStatus,
    TickEnded,
    TickStarted,
    TilePlaced,
    apply_event,
    event_from_json,
    event_to_json,
)
from tilebots.executor.driving import execute
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.robots.model import Durations

from tests.executor.instances import block_instance, paper_instance

UNIT = Durations()
PAPER = Path(__file__).resolve().parents[2] / "maps" / "paper"


paper = paper_instance


def run(problem, plan, robots, observers=(), durations=UNIT):
    settings = ExecutionSettings(robots=robots, durations=durations)
    return execute(problem, plan, settings, observers, run_id="run-1")


def test_the_first_event_carries_everything_static():
    problem, plan = paper(2)
    events: list = []
    result = run(problem, plan, 2, [events.append], Durations(move=1, pick=2, place=3))
    started = events[0]
    assert isinstance(started, RunStarted)
    assert started.run_id == "run-1" and started.map_name == problem.name
    assert (started.height, started.width) == (problem.workspace.height, problem.workspace.width)
    assert set(started.goal_tiles) == goal_cells(problem)
    assert len(started.start_tiles) == len(started.goal_tiles) == len(problem.start)
    assert started.robot_starts == result.schedule.starts
    assert started.ticks == result.schedule.ticks and started.makespan == result.schedule.makespan
    assert started.durations == (1, 2, 3)
    assert len(started.moves) == len(plan.moves)
    free = problem.workspace.free
    assert len(started.obstacles) == problem.workspace.size - sum(free)
    assert sum(isinstance(e, TickEnded) for e in events) == result.schedule.makespan
    assert isinstance(events[-1], Finished) and events[-1].status is RunStatus.FINISHED


@pytest.mark.parametrize("number,robots", [(1, 1), (3, 2), (4, 3)])
def test_the_json_stream_rebuilds_the_final_tiles_and_robot_cells(number, robots):
    problem, plan = paper(number)
    events: list = []
    result = run(problem, plan, robots, [events.append])
    assert result.status is ExecutionStatus.FINISHED
    # What crosses a process boundary: JSON text, one event a message.
    wire = [json.dumps(event_to_json(event)) for event in events]
    decoded = [event_from_json(json.loads(text)) for text in wire]
    assert decoded == events
    view = None
    for event in decoded:
        view = apply_event(view, event)
    final = replay(world_of(problem, result.schedule.starts), result.schedule, goal_cells(problem))
    assert view.tiles == goal_cells(problem) == final.tiles
    assert view.robots == tuple(r.cell for r in final.robots)
    assert not any(view.carrying)
    assert view.finished is not None and view.finished.status is RunStatus.FINISHED
    assert view.placed == len(plan.moves) + result.relays


def test_relayed_tiles_are_marked():
    problem, plan = paper(4)
    events: list = []
    result = run(problem, plan, 2, [events.append])
    assert result.status is ExecutionStatus.FINISHED and result.relays > 0
    relays = [e for e in events if isinstance(e, TilePlaced) and e.relay]
    assert len(relays) == result.relays


def test_a_resumed_run_is_rebuilt_from_its_schedule_before_the_first_tick_it_sends():
    problem, plan = paper(1)
    events: list = []
    result = run(problem, plan, 1, [events.append])
    started = events[0]
    later = RunStarted(**{**event_to_dict(started), "first_tick": 5})
    view = apply_event(None, later)
    assert view.tick == 4
    full = None
    for event in events:
        full = apply_event(full, event)
        if isinstance(event, TickEnded) and event.tick == 4:
            break
    assert (view.tiles, view.robots, view.carrying) == (full.tiles, full.robots, full.carrying)
    assert result.finished


def event_to_dict(event) -> dict:
    return {name: getattr(event, name) for name in event.__dataclass_fields__}


@pytest.mark.parametrize(
    "document,expected",
    [
        ([], "a JSON object"),
        ({"type": "tick_started", "tick": 1}, "schema: expected 1"),
        ({"schema": 2, "type": "tick_started", "tick": 1}, "schema: expected 1, found 2"),
        ({"schema": 1, "type": "teleported"}, "unknown event type 'teleported'"),
        ({"schema": 1, "type": "tick_started"}, "missing field 'tick'"),
        ({"schema": 1, "type": "tick_started", "tick": -3}, "tick: expected an integer >= 0"),
        ({"schema": 1, "type": "tick_started", "tick": True}, "tick: expected an integer"),
        (
            {"schema": 1, "type": "robot_moved", "tick": 1, "robot": 0, "source": [0],
             "target": [0, 1], "carrying": False},
            "source: expected a cell [row, col]",
        ),
        (
            {"schema": 1, "type": "finished", "makespan": 3, "status": "exploded",
             "message": ""},
            "unknown status 'exploded'",
        ),
        (
            {"schema": 1, "type": "tile_placed", "tick": 1, "robot": 0, "cell": [1, 1],
             "task": "x"},
            "task: expected an integer or null",
        ),
    ],
)  # fmt: skip
def test_garbage_is_refused_with_what_and_where(document, expected):
    with pytest.raises(EventFormatError, match=expected.replace("[", r"\[").replace("]", r"\]")):
        event_from_json(document)


def test_a_schedule_with_a_bad_action_is_refused():
    problem, plan = block_instance(1)
    events: list = []
    run(problem, plan, 1, [events.append])
    document = event_to_json(events[0])
    document["ticks"][0][0] = ["jump", 1, 1]
    with pytest.raises(EventFormatError, match=r"run_started.ticks\[0\]\[0\]"):
        event_from_json(document)


def test_an_observer_that_raises_is_dropped_and_the_run_finishes(caplog):
    problem, plan = block_instance(1)
    seen: list = []
    calls = {"n": 0}

    def viewer(event):
        if isinstance(event, TickStarted) and event.tick == 2:
            raise ConnectionError("viewer closed")
        calls["n"] += 1

    with caplog.at_level(logging.WARNING, logger="tilebots.executor"):
        result = run(problem, plan, 2, [viewer, seen.append])
    assert result.status is ExecutionStatus.FINISHED
    assert isinstance(seen[-1], Finished) and seen[-1].status is RunStatus.FINISHED
    assert result.dropped_observers == (
        "test_an_observer_that_raises_is_dropped_and_the_run_finishes.<locals>.viewer: "
        "ConnectionError: viewer closed",
    )
    warnings = [r for r in caplog.records if "observer dropped" in r.getMessage()]
    assert len(warnings) == 1 and "viewer closed" in warnings[0].getMessage()
    before = sum(1 for e in seen if not isinstance(e, TickStarted) or e.tick < 2)
    assert calls["n"] < before  # it heard nothing after it raised


def test_an_interrupt_ends_the_stream_with_the_last_tick_carried_out():
    problem, plan = block_instance(1)
    seen: list = []

    def interrupting(event) -> None:
        seen.append(event)
        if isinstance(event, TickStarted) and event.tick == 3:
            raise KeyboardInterrupt  # as Ctrl-C would, between two ticks

    with pytest.raises(KeyboardInterrupt):
        run(problem, plan, 1, [interrupting])
    assert isinstance(seen[-1], Finished) and seen[-1].status is RunStatus.INTERRUPTED
    assert seen[-1].makespan == 2
