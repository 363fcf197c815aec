"""The execution logger draws a run from its events alone: saved to `.rrd`, read back."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest
from tilebots.bridge.rerun_adapter import scene
from tilebots.bridge.rerun_adapter.execution import ExecutionLogger, tiles_snapshot
from tilebots.executor.core.events import TilePlaced, event_from_json, event_to_json
from tilebots.executor.driving import execute
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never

from tests.bridge.rerun_adapter.recordings import (
    chunks,
    file_recording,
    finish,
    last,
    rows,
    static,
    verify,
)
from tests.conftest import make_problem

# Two robots relay tiles on this one (the relays are drawn).
MAP = """
    .......
    .ss....
    .sss.gg
    ....ggg
    .......
    """


def run_logged(tmp_path: Path, through_json: bool):
    problem = make_problem(MAP)
    plan = make_planner("glc").solve(problem, Never()).plan
    path = tmp_path / "run.rrd"
    recording = file_recording(path, "exec-test")
    logger = ExecutionLogger(recording)
    events = []

    def observer(event):
        # As a process elsewhere gets them: JSON only, no Problem, no Plan.
        events.append(event)
        logger(event_from_json(event_to_json(event)) if through_json else event)

    result = execute(problem, plan, ExecutionSettings(robots=2), [observer], run_id="exec-test")
    finish(recording)
    return result, events, path


def test_a_run_saved_and_read_back(tmp_path):
    result, events, path = run_logged(tmp_path, through_json=True)
    assert result.status is ExecutionStatus.FINISHED and not result.dropped_observers
    verify(path)
    found = chunks(path)
    for entity in (
        scene.FREE, scene.OBSTACLES, scene.START, scene.GOAL, scene.TILES, scene.ROBOTS,
        scene.CARRIED, scene.path_of(0), scene.path_of(1), scene.RELAYS, scene.BUSY,
        scene.WAITING, scene.PLACED,
        scene.LOG,
    ):
        assert entity in found, entity
    makespan = result.schedule.makespan
    for plot in (scene.BUSY, scene.WAITING, scene.PLACED):
        assert rows(found[plot], scene.TICK) == makespan
    # Robot positions at the last tick are the schedule's: replayed from its actions.
    final = list(result.starts)
    for actions in result.schedule.ticks:
        for action in actions:
            if action.kind.value == "move":
                final[action.robot] = action.cell
    drawn = last(found[scene.ROBOTS], scene.TICK, "Points2D:positions")
    assert [(round(y), round(x)) for x, y in drawn] == [tuple(c) for c in final]
    # Labels and colours are static: a robot keeps both for the whole recording.
    assert static(found[scene.ROBOTS], "Points2D:labels") == ["R0", "R1"]
    colours = static(found[scene.ROBOTS], "Points2D:colors")
    assert len(set(colours)) == 2
    tiles = last(found[scene.TILES], scene.TICK, "Boxes2D:centers")
    goal = {tuple(c) for c in events[0].goal_tiles}
    assert {(round(y), round(x)) for x, y in tiles} == goal
    # The relays were marked while a relayed tile lay on the ground.
    assert result.relays > 0 and rows(found[scene.RELAYS], scene.TICK) >= 2
    placed = sum(isinstance(e, TilePlaced) for e in events)
    assert last(found[scene.PLACED], scene.TICK, "Scalars:scalars") == [float(placed)]


def test_a_logger_needs_nothing_but_the_events(tmp_path):
    # The same events, direct or through JSON, give the same recording content.
    (tmp_path / "direct").mkdir()
    (tmp_path / "decoded").mkdir()
    _, _, direct = run_logged(tmp_path / "direct", through_json=False)
    _, _, decoded = run_logged(tmp_path / "decoded", through_json=True)
    a, b = chunks(direct), chunks(decoded)
    assert a.keys() == b.keys()
    for entity, column in (
        (scene.ROBOTS, "Points2D:positions"),
        (scene.TILES, "Boxes2D:centers"),
        (scene.BUSY, "Scalars:scalars"),
    ):
        assert rows(a[entity], scene.TICK) == rows(b[entity], scene.TICK)
        assert last(a[entity], scene.TICK, column) == last(b[entity], scene.TICK, column)


def drawn_sizes(tmp_path: Path, map_text: str) -> tuple[list, float, float, float]:
    """The robots' radii and the draw orders of the start outlines, goal outlines and tiles
    of a logged run of ``map_text``."""
    problem = make_problem(map_text)
    plan = make_planner("glc").solve(problem, Never()).plan
    path = tmp_path / f"run-{problem.workspace.width}.rrd"
    recording = file_recording(path, "sizes-test")
    execute(problem, plan, ExecutionSettings(robots=1), [ExecutionLogger(recording)])
    finish(recording)
    found = chunks(path)
    orders = [
        static(found[entity], "Boxes2D:draw_order")
        for entity in (scene.START, scene.GOAL, scene.TILES)
    ]
    return static(found[scene.ROBOTS], "Points2D:radii"), *(float(o[0]) for o in orders)


def test_on_a_large_map_robots_keep_a_size_on_screen_and_outlines_go_under_the_tiles(tmp_path):
    # 120 columns: a cell is a pixel or two in the whole-map view.
    wide = "ss" + "." * 116 + "gg\n" + "ss" + "." * 116 + "gg"
    radii, start, goal, tiles = drawn_sizes(tmp_path, wide)
    assert radii == [-scene.LARGE_MAP_ROBOT_POINTS]  # negative: UI points, not cells
    assert start < tiles and goal < tiles
    radii, start, goal, tiles = drawn_sizes(tmp_path, MAP)
    assert radii == [pytest.approx(scene.ROBOT_RADIUS)]
    assert start > tiles and goal > tiles


@pytest.mark.parametrize(("height", "width"), [(5, 7), (40, 33), (300, 280)])
def test_tile_snapshots_from_a_grid_are_the_sorted_cells_points(height, width):
    rng = random.Random(height)
    cells = {(rng.randrange(height), rng.randrange(width)) for _ in range(height * width // 3)}
    ground = np.zeros(height * width, dtype=bool)
    for r, c in cells:
        ground[r * width + c] = True
    found = tiles_snapshot(ground, width)
    expected = scene.points(sorted(cells))
    assert found.dtype == expected.dtype and np.array_equal(found, expected)
