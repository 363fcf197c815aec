"""An asynchronous run drawn on the `time` timeline (robots where they really are, between
their cells while they move; each robot's lag behind the plan; the waits in the text log) and
its planned schedule on `tick`: saved to `.rrd`, read back."""

from __future__ import annotations

import dataclasses
import json
import textwrap
from pathlib import Path

import rerun.blueprint as rrb
from tilebots.bridge.cli import main
from tilebots.bridge.rerun_adapter import scene
from tilebots.bridge.rerun_adapter.execution import ExecutionLogger
from tilebots.bridge.rerun_adapter.layout import default_blueprint
from tilebots.executor.core.events import (
    ActionDone,
    DependencyWaited,
    Finished,
    event_from_json,
    event_to_json,
)
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.delays import Delays, parse_delays
from tilebots.executor.dispatch.dispatcher import dispatch
from tilebots.executor.dispatch.graph import build_graph
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.executor.driving import run_started
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never

from tests.bridge.rerun_adapter.recordings import (
    chunks,
    file_recording,
    finish,
    last,
    rows,
    table,
    verify,
)
from tests.conftest import make_problem
from tests.executor.timeline_checker import check_text, planned_steps, world_of_problem

# Two robots share a short job: they wait for each other now and then.
MAP = """
    .......
    .ss....
    .sss.gg
    ....ggg
    .......
    """


def paced_run(tmp_path: Path, seed: int = 3):
    """A run dispatched (ADG) to simulated robots at seeded paces, logged to a file: the
    file, the events and the RunStarted."""
    problem = make_problem(MAP)
    plan = make_planner("glc").solve(problem, Never()).plan
    settings = ExecutionSettings(robots=2)
    schedule = plan_schedule(problem, plan, settings).schedule
    started = run_started(problem, plan, schedule, settings.durations, "paced")
    events: list = [started]
    delays = Delays(parse_delays("lognormal:0.5"), seed, schedule.robots)
    outcome = dispatch(
        build_graph(schedule), SimulatedFleet(schedule.starts, delays.seconds), [events.append]
    )
    assert outcome.finished and isinstance(events[-1], Finished)
    path = tmp_path / "paced.rrd"
    recording = file_recording(path, "paced")
    logger = ExecutionLogger(recording)
    for event in events:
        logger(event_from_json(event_to_json(event)))  # as a viewer elsewhere gets them
    finish(recording)
    return path, events, started


def cells_of(points) -> list[tuple[int, int]]:
    return [(round(y), round(x)) for x, y in points]


def last_positions(events) -> list[tuple[float, float]]:
    """Where the robots end, from the dispatch events alone, as ``(x, y)``."""
    started = events[0]
    cells = list(started.robot_starts)
    for event in events:
        if isinstance(event, ActionDone) and event.action == "move":
            cells[event.robot] = event.cell
    return [(c, r) for r, c in cells]


def test_an_asynchronous_run_is_drawn_on_the_time_timeline_where_the_robots_are(tmp_path):
    path, events, started = paced_run(tmp_path)
    verify(path)
    found = chunks(path)
    done = [e for e in events if isinstance(e, ActionDone)]
    # The robots end where the schedule leaves them, on both timelines.
    final = list(started.robot_starts)
    for actions in started.ticks:
        for action in actions:
            if action.kind.value == "move":
                final[action.robot] = action.cell
    for timeline in (scene.TIME, scene.TICK):
        drawn = last(found[scene.ROBOTS], timeline, "Points2D:positions")
        assert cells_of(drawn) == final, timeline
        tiles = last(found[scene.TILES], timeline, "Boxes2D:centers")
        assert set(cells_of(tiles)) == set(started.goal_tiles), timeline
    # A moving robot is drawn halfway between its cells: some rows have a half coordinate.
    positions = table(found[scene.ROBOTS], scene.TIME, "Points2D:positions")
    halves = [p for _, row in positions for point in row for p in point if abs(p % 1 - 0.5) < 1e-6]
    assert halves
    # The time timeline counts seconds: the last robot row is at the last step's done time.
    last_time = positions[-1][0]
    assert abs(last_time - max(e.done_at for e in done)) < 1e-6
    # Picks and places under way are outlined, and none is left at the end.
    assert last(found[scene.WORKING], scene.TIME, "Boxes2D:centers") == []
    assert rows(found[scene.WORKING], scene.TIME) > 1
    placed = sum(e.action == "place" for e in done)
    assert last(found[scene.PLACED], scene.TIME, "Scalars:scalars") == [float(placed)]


def test_each_robots_lag_is_a_series_of_its_own(tmp_path):
    path, events, started = paced_run(tmp_path)
    found = chunks(path)
    for robot in range(started.robots):
        mine = [e for e in events if isinstance(e, ActionDone) and e.robot == robot]
        series = table(found[scene.lag_of(robot)], scene.TIME, "Scalars:scalars")
        assert [round(value[0], 6) for _, value in series] == [round(e.lag, 6) for e in mine]
        assert [round(t, 6) for t, _ in series] == [round(e.done_at, 6) for e in mine]


def test_the_waits_are_in_the_log_on_both_timelines(tmp_path):
    path, events, _ = paced_run(tmp_path)
    found = chunks(path)
    waits = [e for e in events if isinstance(e, DependencyWaited)]
    assert waits, "the seeded run has robots waiting for each other"
    texts = [text for _, row in table(found[scene.LOG], scene.TIME, "TextLog:text") for text in row]
    ticks = [text for _, row in table(found[scene.LOG], scene.TICK, "TextLog:text") for text in row]
    waited = [t for t in texts if " waits " in t]
    assert len(waited) == len(waits) and set(waited) <= set(ticks)
    first = waits[0]
    assert any(
        t.startswith(f"R{first.robot} waits to ") and f" for R{first.on_robot}'s " in t
        for t in waited
    )
    assert any("own pace" in t for t in texts)


def test_the_asynchronous_blueprint_puts_the_run_plots_in_front_and_keeps_the_planned_ones():
    blueprint = default_blueprint(False, True, 4, 6, asynchronous=True)
    tabs, log = list(blueprint.root_container.contents[0].contents)
    assert isinstance(tabs, rrb.Tabs) and tabs.active_tab == 0
    run, planned = tabs.contents
    assert "time timeline" in str(run.name) and "tick timeline" in str(planned.name)
    assert [str(v.origin) for v in run.contents] == [scene.LAG, scene.PLACED]
    assert [str(v.origin) for v in planned.contents] == [scene.BUSY, scene.WAITING, scene.PLACED]
    assert isinstance(log, rrb.TextLogView)
    assert str(blueprint.time_panel.timeline) == scene.TIME
    assert str(default_blueprint(False, True, 4, 6).time_panel.timeline) == scene.TICK
    both = default_blueprint(True, True, 4, 6, asynchronous=True)
    names = [str(tab.name) for tab in both.root_container.contents[0].contents[0].contents]
    assert len(names) == 3 and "node timeline" in names[2]


def test_tilebots_run_dispatched_with_save_draws_both_timelines_and_logs_good_actions(
    tmp_path, capsys
):
    # The command line end to end: the recording holds the time timeline, and the action log
    # it wrote keeps every rule of the independent checker.
    map_file = tmp_path / "tiny.map"
    map_file.write_text(textwrap.dedent(MAP).strip("\n") + "\n")
    recording, log, written = tmp_path / "run.rrd", tmp_path / "run.log", tmp_path / "s.json"
    code = main(["run", str(map_file), "--planner", "glc", "--robots", "2", "--dispatch", "adg",
                 "--delays", "lognormal:0.5", "--delay-seed", "5", "--save", str(recording),
                 "--action-log", str(log), "--schedule-out", str(written)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    verify(recording)
    found = chunks(recording)
    for entity in (scene.ROBOTS, scene.TILES, scene.lag_of(0), scene.lag_of(1), scene.LOG):
        assert rows(found[entity], scene.TIME) > 0, entity
    assert rows(found[scene.ROBOTS], scene.TICK) > 0  # the planned schedule stays
    problem = make_problem(MAP)
    document = json.loads(written.read_text())
    board = world_of_problem(problem, document)
    assert check_text(log.read_text(), board, planned_steps(document)) == []
    drawn = last(found[scene.TILES], scene.TIME, "Boxes2D:centers")
    assert {(round(y), round(x)) for x, y in drawn} == set(board.goal)


def test_steps_off_the_planned_schedule_are_drawn_as_they_happen_and_told_once(tmp_path):
    # As after a lost robot's work is taken over: the steps go on, numbered on, beyond the
    # schedule that RunStarted carried (here: its first half).
    _, events, started = paced_run(tmp_path)
    half = dataclasses.replace(started, ticks=started.ticks[: started.makespan // 2])
    path = tmp_path / "off.rrd"
    recording = file_recording(path, "off")
    logger = ExecutionLogger(recording)
    for event in [half, *events[1:]]:
        logger(event)
    finish(recording)
    found = chunks(path)
    final = last(found[scene.ROBOTS], scene.TIME, "Points2D:positions")
    assert cells_of(final) == cells_of(last_positions(events))
    texts = [t for _, row in table(found[scene.LOG], scene.TIME, "TextLog:text") for t in row]
    assert sum("the planned schedule does not have" in t for t in texts) == 1
    # The planned timeline ends with the plan it has.
    assert max(t for t, _ in table(found[scene.ROBOTS], scene.TICK, "Points2D:positions")) <= (
        half.makespan
    )


def test_a_resumed_run_draws_the_steps_done_before_it_from_the_first_step_it_sends(tmp_path):
    # A run stopped with some steps done beyond its last whole tick goes on in another
    # process, which tells only the steps it sends: the ones before are caught up with.
    _, events, started = paced_run(tmp_path)
    schedule = Schedule(started.map_name, started.robot_starts, started.ticks)
    graph = build_graph(schedule)

    def state_at(cut: int) -> tuple[frozenset[int], int]:
        done = {(e.robot, e.sequence) for e in events[:cut] if isinstance(e, ActionDone)}
        nodes = frozenset(s.node for s in graph.steps if (s.robot, s.index) in done)
        return nodes, next(s.tick for s in graph.steps if s.node not in nodes)

    def beyond(cut: int) -> list:
        nodes, first_tick = state_at(cut)
        return [graph.steps[n] for n in nodes if graph.steps[n].tick >= first_tick]

    # A moment with a pick or place done beyond the last whole tick.
    cut = next(c for c in range(len(events) // 3, len(events))
               if any(s.action.kind.value != "move" for s in beyond(c)))  # fmt: skip
    nodes, first_tick = state_at(cut)
    cells, carrying = list(started.robot_starts), [False] * started.robots
    for step in graph.steps:
        if step.node in nodes and step.action.kind.value == "move":
            cells[step.robot] = step.cell
        elif step.node in nodes:
            carrying[step.robot] = step.action.kind.value == "pick"
    resumed = dataclasses.replace(started, first_tick=first_tick)
    later: list = [resumed]
    delays = Delays(parse_delays("lognormal:0.5"), 9, started.robots)
    fleet = SimulatedFleet(cells, delays.seconds, carrying=carrying)
    assert dispatch(graph, fleet, [later.append], done=nodes).finished
    path = tmp_path / "resumed.rrd"
    recording = file_recording(path, "resumed")
    logger = ExecutionLogger(recording)
    for event in later:
        logger(event)
    finish(recording)
    found = chunks(path)
    tiles = last(found[scene.TILES], scene.TIME, "Boxes2D:centers")
    assert set(cells_of(tiles)) == set(started.goal_tiles)
    assert cells_of(last(found[scene.ROBOTS], scene.TIME, "Points2D:positions")) == cells_of(
        last_positions(events)
    )
