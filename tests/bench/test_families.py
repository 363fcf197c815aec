"""The map families of maps/bench/multi: the committed maps are what the generator makes, the
plans beside them are valid, and the bench's figures per family add up."""

from __future__ import annotations

import pytest
from tilebots.bench.executor import family_runs, glc_plan, held_waits
from tilebots.bench.families import FAMILIES, MULTI, Family, family_instances
from tilebots.bridge.cli import main
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.planning import plan_schedules
from tilebots.executor.scheduler.loop import Hold, Scheduler
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.starts import choose_starts
from tilebots.maps.generator import GeneratorSettings
from tilebots.maps.mapfile import read_map, render_map
from tilebots.planner.plan import PlanDocument, read_plan
from tilebots.planner.problem import Problem
from tilebots.planner.validator import validate_document
from tilebots.robots.model import ActionKind

from tests.executor.checker import problems_of


def test_the_committed_maps_are_what_the_generator_makes():
    names = []
    for family in FAMILIES:
        for tile_map in family.maps():
            path = MULTI / f"{tile_map.name}.map"
            assert path.read_text() == render_map(tile_map), path.name
            names.append(path.name)
    assert sorted(names) == sorted(p.name for p in MULTI.glob("*.map"))
    sizes = [n for family in FAMILIES for n, _ in family.sizes]
    assert min(sizes) == 50 and max(sizes) == 300 and len(FAMILIES) == 5


def test_write_maps_writes_the_committed_maps(tmp_path):
    assert main(["bench", "executor", "--write-maps", str(tmp_path)]) == 0
    written = sorted(tmp_path.glob("*.map"))
    assert [p.name for p in written] == sorted(p.name for p in MULTI.glob("*.map"))
    assert all(p.read_text() == (MULTI / p.name).read_text() for p in written)


@pytest.mark.parametrize("family", FAMILIES, ids=lambda family: family.name)
def test_every_stored_plan_is_valid_for_its_map(family):
    for n, seed in family.sizes:
        stem = MULTI / f"{family.name}-n{n}-s{seed}"
        problem = Problem.from_map(read_map(stem.with_suffix(".map")))
        assert problem.n == n
        validation = validate_document(problem, read_plan(f"{stem}.plan.json"))
        assert validation.valid, validation.message


TINY = Family(
    "tiny",
    "one small map of four rooms",
    GeneratorSettings(13, 13, obstacle_density=0.0, layout="rooms", spacing=6),
    ((8, 1),),
)


def test_family_runs_are_the_schedules_of_every_robot_count(tmp_path):
    for tile_map in TINY.maps():
        problem = Problem.from_map(tile_map)
        (tmp_path / f"{tile_map.name}.map").write_text(render_map(tile_map))
        document = PlanDocument.from_plan(problem, glc_plan(problem))
        (tmp_path / f"{tile_map.name}.plan.json").write_text(document.dumps())
    runs = family_runs(TINY, ExecutionSettings(), tmp_path)
    expected = {k: [] for k in (1, 2, 3, 4)}
    robot_ticks = 0
    for problem, plan in family_instances(TINY, tmp_path):
        results = plan_schedules(problem, plan, (1, 2, 3, 4), ExecutionSettings())
        makespans = {k: result.schedule.makespan for k, result in results.items()}
        one = results[1].schedule.makespan
        for k, result in results.items():
            assert problems_of(problem, result.schedule) == []
            expected[k].append(result.schedule.makespan / one)
        robot_ticks += 4 * results[4].schedule.makespan
    assert runs.ratios == expected and runs.ratios[1] == [1.0]
    assert runs.waits.total == robot_ticks and runs.tiles == [8]
    assert runs.makespans == [(problem.name, len(plan.moves), makespans)]
    assert all(ratio >= 1.0 for k in (2, 3, 4) for ratio in runs.bounds[k])


def test_an_unknown_strategy_is_one_line(capsys):
    try:
        status = main(["bench", "executor", "--families-only", "--without", "teleport"])
    except SystemExit as stop:
        status = int(stop.code)
    assert status == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown strategy 'teleport'" in err


def test_held_waits_tell_every_wait_of_the_first_attempt():
    tile_map = TINY.maps()[0]
    problem = Problem.from_map(tile_map)
    plan = glc_plan(problem)
    held = held_waits(problem, plan, 2)
    starts = choose_starts(problem, 2, tasks_of(plan.moves))
    scheduling = Scheduler(problem, plan.moves, starts).run()
    waits = sum(a.kind is ActionKind.WAIT for tick in scheduling.ticks for a in tick)
    assert sum(held.values()) == waits > 0
    assert set(held) <= set(Hold)
