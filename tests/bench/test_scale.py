"""`tilebots bench scale`: its independent map maker, its verdicts and its arguments (the
bench itself runs the commands for minutes; it is not run here)."""

from __future__ import annotations

import argparse

import pytest
from tilebots.bench.scale import (
    MAKERS,
    Measured,
    maps_argument,
    row,
    two_blobs,
    verdict,
)
from tilebots.maps.mapfile import parse_map, render_map
from tilebots.maps.tilemap import components
from tilebots.planner.problem import Problem, infeasibility


@pytest.mark.parametrize("seed", range(3))
def test_two_blobs_are_two_disjoint_connected_shapes_in_one_free_component(seed):
    tile_map = two_blobs(40, 30, 0.2, seed)
    assert parse_map(render_map(tile_map), source="blobs") == tile_map  # a valid map file
    assert len(tile_map.start) == len(tile_map.goal) == 30
    assert not tile_map.start & tile_map.goal
    assert len(components(tile_map.start)) == len(components(tile_map.goal)) == 1
    assert infeasibility(Problem.from_map(tile_map)) is None  # one free component
    # Opposite quarters: the start's tiles top left of the goal's.
    assert max(r + c for r, c in tile_map.start) < min(r + c for r, c in tile_map.goal)
    assert two_blobs(40, 30, 0.2, seed) == tile_map


def test_two_blobs_draw_other_obstacles_than_the_generator():
    blobs, generated = MAKERS["blobs"](60, 20, 0.1), MAKERS["generator"](60, 20, 0.1)
    assert blobs.obstacles != generated.obstacles
    assert abs(len(blobs.obstacles) - 360) < 80  # 10 % of 3,600 cells


def test_two_blobs_that_do_not_fit_are_refused():
    with pytest.raises(ValueError, match="two blobs of 10 tiles do not fit a 4x4 map"):
        two_blobs(4, 10, 0.0, 0)


def measured(cpu: float, megabytes: float, status: int | None = 0) -> Measured:
    return Measured(status, seconds=3 * cpu, cpu=cpu, megabytes=megabytes, stdout="")


def test_verdicts_read_cpu_time_and_peak_memory_against_the_targets_of_the_size():
    assert verdict("show", 400, 4_000, measured(9.0, 900)) == "ok"  # wall 27 s: not read
    assert verdict("show", 400, 4_000, measured(11.0, 1_100)) == "MISS > 10 s CPU, > 1000 MB"
    assert verdict("plan glc", 200, 1_000, measured(4.0, 600)) == "MISS > 500 MB"
    assert verdict("run --robots 4", 400, 4_000, measured(1, 1, None)) == "MISS timed out"
    assert verdict("show", 100, 200, measured(99.0, 9_999)) == ""  # no target there
    line = row("blobs", "validate", 400, 4_000, measured(2.5, 512))
    assert line == "| 400 | 4,000 | blobs | `validate` | 2.50 s | 7.50 s | 512 MB | exit 0; ok |"


def test_map_kinds_must_be_known():
    assert maps_argument("blobs,generator") == ("blobs", "generator")
    with pytest.raises(argparse.ArgumentTypeError, match="expected generator or blobs"):
        maps_argument("generator,circles")
