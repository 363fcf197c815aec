"""The map families of ``maps/bench/multi``: what each is, the generator settings and seeds
that made its maps, and the command that writes them again.

Five families, four maps each, 50 to 300 tiles, so that no one kind of map hides another in
``tilebots bench executor``: start and goal blobs that touch with obstacles inside both,
blobs far apart, corridors two cells wide, rooms joined by doors, and large open maps. Each
map's plan sits beside it (``NAME.plan.json``), made by the project's best planner within a
budget (``maps/bench/multi/README.md`` gives the commands).
``tilebots bench executor --write-maps DIR`` writes the maps (the committed files:
``tests/bench/test_families.py`` checks it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.maps.mapfile import read_map, write_map
from tilebots.maps.tilemap import TileMap
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan, PlanDocument, read_plan
from tilebots.planner.problem import Problem

MULTI = Path(__file__).resolve().parents[1] / "maps" / "bench" / "multi"
"""Where the family maps and their plans are kept."""


@dataclass(frozen=True)
class Family:
    """One family: its ``name`` (the maps' name prefix), what it is (``description``), the
    generator ``settings`` shared by its maps, and per map the tile count and the seed
    (``sizes``); ``open_or_apart`` marks the families held to the stricter 4-robot goal."""

    name: str
    description: str
    settings: GeneratorSettings
    sizes: tuple[tuple[int, int], ...]
    open_or_apart: bool = False

    def maps(self) -> list[TileMap]:
        """The family's maps, made by the generator."""
        return [
            generate(replace(self.settings, n=n), seed, f"{self.name}-n{n}-s{seed}")
            for n, seed in self.sizes
        ]


SIZES = ((50, 0), (100, 1), (150, 2), (200, 3))

FAMILIES = (
    Family(
        "touching",
        "40x40, 10 % obstacles, start and goal blobs that touch, obstacles inside both",
        GeneratorSettings(40, 40, obstacle_density=0.1, placement="touching"),
        SIZES,
    ),
    Family(
        "apart",
        "40x40, 5 % obstacles, start near the top-left corner, goal near the bottom-right",
        GeneratorSettings(40, 40, obstacle_density=0.05, placement="apart"),
        SIZES,
        open_or_apart=True,
    ),
    Family(
        "corridors",
        "40x40, corridors two cells wide every 5 rows, joined by one to three across",
        GeneratorSettings(40, 40, obstacle_density=0.0, layout="corridors", spacing=5),
        SIZES,
    ),
    Family(
        "rooms",
        "41x41, 25 rooms of 7x7 with 5 % obstacles, doors two cells wide, disjoint start and goal",
        GeneratorSettings(
            41, 41, obstacle_density=0.05, overlap="disjoint", layout="rooms", spacing=8
        ),
        SIZES,
    ),
    Family(
        "open",
        "50x50, no obstacles, start and goal anywhere",
        GeneratorSettings(50, 50, obstacle_density=0.0),
        ((150, 0), (200, 1), (250, 2), (300, 3)),
        open_or_apart=True,
    ),
)


def write_maps(folder: Path) -> list[Path]:
    """Write every family's maps into ``folder`` (created if missing); the paths written."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for family in FAMILIES:
        for tile_map in family.maps():
            path = folder / f"{tile_map.name}.map"
            write_map(tile_map, path)
            written.append(path)
    return written


def plan_of(problem: Problem, document: PlanDocument) -> Plan:
    """The plan of a plan file of ``problem``'s map (cells to the workspace's indices)."""
    workspace = problem.workspace
    robot = None if document.robot_start is None else workspace.index(document.robot_start)
    moves = tuple(Move(workspace.index(p), workspace.index(d)) for p, d in document.moves)
    return Plan(moves, robot)


def family_instances(family: Family, folder: Path = MULTI) -> list[tuple[Problem, Plan]]:
    """The family's committed maps with the plans beside them."""
    instances = []
    for n, seed in family.sizes:
        stem = folder / f"{family.name}-n{n}-s{seed}"
        problem = Problem.from_map(read_map(stem.with_suffix(".map")))
        instances.append((problem, plan_of(problem, read_plan(f"{stem}.plan.json"))))
    return instances
