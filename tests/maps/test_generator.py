"""The region-first generator (the paper's Sec. VI-C maps, 90 % obstacles included) and the
committed random set it made."""

from __future__ import annotations

import hashlib

import pytest
from tilebots.bench.paper.experiments import (
    DENSITIES,
    OBSTACLE_MAPS,
    obstacle_map_settings,
    obstacle_maps,
)
from tilebots.maps.generator import GenerationError, GeneratorSettings, generate
from tilebots.maps.mapfile import read_map, render_map
from tilebots.maps.tilemap import components

NINETY = GeneratorSettings(30, 30, 15, 0.9, overlap="disjoint", free_region=45)


@pytest.mark.parametrize("seed", range(5))
def test_ninety_percent_has_exact_density_and_start_and_goal_in_one_free_component(seed):
    tile_map = generate(NINETY, seed)
    assert len(tile_map.obstacles) == 810  # exactly 90 % of 900
    assert len(tile_map.start) == len(tile_map.goal) == 15
    assert not tile_map.start & tile_map.goal
    free = [(r, c) for r in range(30) for c in range(30) if (r, c) not in tile_map.obstacles]
    holding = [part for part in components(free) if tile_map.start <= part]
    assert len(holding) == 1 and tile_map.goal <= holding[0]
    assert len(components(tile_map.start)) == len(components(tile_map.goal)) == 1


def test_the_same_seed_gives_the_same_map_and_another_seed_another():
    assert render_map(generate(NINETY, 3)) == render_map(generate(NINETY, 3))
    assert generate(NINETY, 3) != generate(NINETY, 4)


@pytest.mark.parametrize("density", [0.0, 0.1, 0.5, 0.9])
def test_every_density_is_exact(density):
    settings = GeneratorSettings(10, 12, 4, density, free_region=8)
    assert len(generate(settings, 1).obstacles) == round(density * 120)


def test_a_region_that_cannot_fit_is_refused():
    with pytest.raises(GenerationError, match="free region of 45 cells"):
        generate(GeneratorSettings(30, 30, 15, 0.96, free_region=45), 0)
    with pytest.raises(GenerationError, match="must hold 30 tiles"):
        generate(GeneratorSettings(30, 30, 15, 0.5, overlap="disjoint", free_region=20), 0)


def test_the_committed_random_set_is_what_the_generator_makes():
    made = obstacle_maps()
    committed = sorted(OBSTACLE_MAPS.glob("*.map"))
    assert [p.stem for p in committed] == [m.name for m in made]
    assert len(made) == 10 * len(DENSITIES)
    for path, tile_map in zip(committed, made, strict=True):
        assert path.read_text() == render_map(tile_map), path.name
        density = int(path.stem[1:3])
        assert read_map(path) == tile_map
        assert len(tile_map.obstacles) == round(
            obstacle_map_settings(density).obstacle_density * 900
        )


EARLIER_OUTPUTS = "37fd723811e904fec1ab6c44c875c9a3e308dd5b5709892949bf5aa11c6627a1"
"""The SHA-256 of the maps below as the generator drew them before it had layouts and
placements (the 40x40 bench instances, the 30x30 default, a bordered disjoint one, 90 %)."""


def test_the_default_layout_and_placement_draw_what_they_always_drew():
    cases = [
        GeneratorSettings(40, 40, 150, 0.1, overlap="overlapping"),
        GeneratorSettings(30, 30, 15, 0.3),
        GeneratorSettings(20, 20, 10, 0.2, overlap="disjoint", border=True),
        NINETY,
    ]
    digest = hashlib.sha256()
    for settings in cases:
        for seed in range(3):
            digest.update(render_map(generate(settings, seed)).encode())
    assert digest.hexdigest() == EARLIER_OUTPUTS


@pytest.mark.parametrize("seed", range(3))
def test_touching_blobs_are_disjoint_and_touch(seed):
    tile_map = generate(GeneratorSettings(20, 20, 30, 0.1, placement="touching"), seed)
    start, goal = tile_map.start, tile_map.goal
    assert len(start) == len(goal) == 30 and not start & goal
    assert any(
        (r + dr, c + dc) in goal for r, c in start for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
    )
    assert len(components(start)) == len(components(goal)) == 1


def test_apart_blobs_grow_from_opposite_corners():
    tile_map = generate(GeneratorSettings(30, 30, 20, 0.0, placement="apart"), 0)
    # Seeds among the twentieth of 900 cells nearest to a corner: row + column <= 8 or >= 50.
    assert min(r + c for r, c in tile_map.start) <= 8
    assert max(r + c for r, c in tile_map.goal) >= 50
    assert not tile_map.start & tile_map.goal


def test_corridors_are_the_only_free_cells():
    settings = GeneratorSettings(12, 10, 10, 0.0, layout="corridors", spacing=4, passage=2)
    tile_map = generate(settings, 0)
    free = {(r, c) for r in range(12) for c in range(10)} - tile_map.obstacles
    corridor_rows = {0, 1, 4, 5, 8, 9}
    # Every free cell off the corridors belongs to a connector two cells wide.
    for r, c in free - {(r, c) for r in corridor_rows for c in range(10)}:
        assert (r, c - 1) in free or (r, c + 1) in free
    assert {(r, c) for r in corridor_rows for c in range(10)} <= free
    assert len(components(free)) == 1


def test_rooms_have_walls_on_the_multiples_and_a_door_in_every_inner_wall():
    settings = GeneratorSettings(13, 13, 10, 0.0, layout="rooms", spacing=6, passage=2)
    tile_map = generate(settings, 4)
    walls = tile_map.obstacles
    assert {(0, c) for c in range(13)} <= walls and {(r, 12) for r in range(13)} <= walls
    for left in (0, 6):  # the wall of row 6 under each room: one door of two cells
        gaps = [c for c in range(left + 1, left + 6) if (6, c) not in walls]
        assert len(gaps) == 2 and gaps[1] == gaps[0] + 1
        gaps = [r for r in range(left + 1, left + 6) if (r, 6) not in walls]
        assert len(gaps) == 2 and gaps[1] == gaps[0] + 1
    # Rows and columns 0, 6, 12 walled (69 cells) but for 4 doors of 2 cells.
    assert len(walls) == 69 - 8
    free = {(r, c) for r in range(13) for c in range(13)} - walls
    assert len(components(free)) == 1


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        (GeneratorSettings(10, 10, 4, 0.0, layout="maze"), "unknown layout 'maze'"),
        (GeneratorSettings(10, 10, 4, 0.0, placement="near"), "placement 'near'"),
        (GeneratorSettings(12, 13, 4, 0.0, layout="rooms", spacing=6), "multiple of spacing"),
        (GeneratorSettings(13, 13, 4, 0.0, layout="rooms", spacing=6, passage=5), "passage"),
        (GeneratorSettings(10, 10, 4, 0.0, layout="corridors", spacing=2, passage=2), "passage"),
    ],
)
def test_a_layout_or_placement_that_cannot_be_made_is_refused(settings, message):
    with pytest.raises(GenerationError, match=message):
        generate(settings, 0)
