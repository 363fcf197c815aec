"""Seeded generator of random instances: obstacles at a given density, start and goal grown as
random polyominoes inside one free component (so every generated map is valid).

Two modes. *Uniform* (``free_region = 0``): every cell is an obstacle with probability
``obstacle_density``, start and goal go into the largest free component. *Region first*
(``free_region = k > 0``, the paper's Sec. VI-C maps): a connected free region of ``k`` cells
is grown first, start and goal are placed inside it, then exactly
``round(obstacle_density * height * width)`` obstacles are drawn among the cells outside it.
Obstacles never enter the region, so it stays connected at any density; uniform obstacles at
90 % leave no 15-cell component on a 30x30 grid (far below the percolation threshold).

Beside those, *layouts* and *placements* make the benchmark families of ``maps/bench/multi``
(uniform mode only; the defaults, ``layout="uniform"`` and ``placement="random"``, draw
exactly what they always drew). A layout walls the grid first: ``"corridors"``, horizontal
corridors ``passage`` cells wide every ``spacing`` rows, each pair of neighbouring corridors
joined by one to three vertical ones at random columns; ``"rooms"``, square rooms of
``spacing - 1`` cells a side inside one-cell walls on every row and column that is a multiple
of ``spacing`` (the outer ones included: height and width are a multiple of ``spacing`` plus
1), every wall between two rooms holed by a door ``passage`` cells wide at a random place.
Uniform obstacles at ``obstacle_density`` then fall on the cells the walls left free. A
placement decides where the goal grows: ``"touching"``, from a free cell beside the start,
never on it (so start and goal touch and are disjoint); ``"apart"``, the start from a cell
among the nearest twentieth of the region to the top-left corner and the goal from the
farthest twentieth, never on the start.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from tilebots.maps.tilemap import Cell, TileMap, components, neighbours


class GenerationError(ValueError):
    """The requested instance does not fit (too many tiles for the free space)."""


@dataclass(frozen=True)
class GeneratorSettings:
    """What to generate.

    ``obstacle_density`` is the share of cells turned into obstacles (0 to 0.95); ``overlap``
    is ``"any"``, ``"disjoint"`` (``S0 & G`` empty) or ``"overlapping"`` (non-empty); ``border``
    surrounds the grid with a wall of obstacles, as the paper's figures do (uniform mode only).
    ``free_region`` selects the mode (module docstring): 0 for uniform obstacles, ``k > 0`` for
    a connected free region of ``k`` cells grown first and an exact obstacle count.
    ``layout`` (``"uniform"``, ``"corridors"``, ``"rooms"``) walls the grid before the uniform
    obstacles, with corridors and doors ``passage`` cells wide, corridors every ``spacing``
    rows and rooms ``spacing`` cells apart; ``placement`` (``"random"``, ``"touching"``,
    ``"apart"``) places the goal against the start (module docstring; the last two ignore
    ``overlap``: start and goal are disjoint).
    """

    height: int = 30
    width: int = 30
    n: int = 15
    obstacle_density: float = 0.3
    overlap: str = "any"
    border: bool = False
    attempts: int = 200
    free_region: int = 0
    layout: str = "uniform"
    placement: str = "random"
    passage: int = 2
    spacing: int = 8


LAYOUTS = ("uniform", "corridors", "rooms")
PLACEMENTS = ("random", "touching", "apart")


def random_polyomino(
    rng: np.random.Generator,
    region: list[Cell],
    n: int,
    avoid: frozenset[Cell] = frozenset(),
    seeds: list[Cell] | None = None,
) -> frozenset[Cell] | None:
    """A random connected set of ``n`` cells of ``region`` (minus ``avoid``), grown from a
    random seed (one of ``seeds`` where given) by adding a uniformly chosen frontier cell at a
    time; ``None`` if it cannot."""
    allowed = set(region) - avoid
    if len(allowed) < n:
        return None
    ordered = sorted(allowed if seeds is None else allowed.intersection(seeds))
    if not ordered:
        return None
    seed = ordered[int(rng.integers(len(ordered)))]
    shape = {seed}
    frontier = sorted(nb for nb in neighbours(seed) if nb in allowed)
    while len(shape) < n:
        if not frontier:
            return None
        pick = frontier.pop(int(rng.integers(len(frontier))))
        shape.add(pick)
        known = set(frontier)
        for nb in neighbours(pick):
            if nb in allowed and nb not in shape and nb not in known:
                frontier.append(nb)
                known.add(nb)
    return frozenset(shape)


def generate(settings: GeneratorSettings, seed: int, name: str | None = None) -> TileMap:
    """A random valid instance; the same settings and seed give the same map."""
    if not 0.0 <= settings.obstacle_density < 1.0:
        raise GenerationError("obstacle density must be in [0, 1)")
    if settings.overlap not in ("any", "disjoint", "overlapping"):
        raise GenerationError(f"unknown overlap mode {settings.overlap!r}")
    if settings.layout not in LAYOUTS or settings.placement not in PLACEMENTS:
        raise GenerationError(
            f"unknown layout {settings.layout!r} or placement {settings.placement!r}"
        )
    rng = np.random.default_rng(seed)
    h, w = settings.height, settings.width
    if settings.free_region > 0:
        return _generate_region_first(settings, rng, seed, name)
    if (settings.layout, settings.placement) != ("uniform", "random"):
        return _generate_laid_out(settings, rng, seed, name)
    for _ in range(settings.attempts):
        blocked = rng.random((h, w)) < settings.obstacle_density
        if settings.border:
            blocked[0, :] = blocked[-1, :] = blocked[:, 0] = blocked[:, -1] = True
        obstacles = frozenset((int(r), int(c)) for r, c in zip(*np.nonzero(blocked), strict=True))
        free = [(r, c) for r in range(h) for c in range(w) if (r, c) not in obstacles]
        parts = components(free)
        if not parts:
            continue
        region = sorted(parts[0])
        need = 2 * settings.n if settings.overlap == "disjoint" else settings.n
        if len(region) < need:
            continue
        start = random_polyomino(rng, region, settings.n)
        if start is None:
            continue
        avoid = start if settings.overlap == "disjoint" else frozenset()
        goal = random_polyomino(rng, region, settings.n, avoid)
        if goal is None or (settings.overlap == "overlapping" and not start & goal):
            continue
        if goal == start:
            continue
        return _instance(settings, seed, name, obstacles, start, goal)
    raise _no_fit(settings)


def _instance(
    settings: GeneratorSettings,
    seed: int,
    name: str | None,
    obstacles: frozenset[Cell],
    start: frozenset[Cell],
    goal: frozenset[Cell],
) -> TileMap:
    h, w = settings.height, settings.width
    label = name or (
        f"random-{h}x{w}-n{settings.n}-p{round(settings.obstacle_density * 100)}-s{seed}"
    )
    return TileMap(label, h, w, obstacles, start, goal, (f"generated with seed {seed}",))


def _no_fit(settings: GeneratorSettings) -> GenerationError:
    return GenerationError(
        f"could not place {settings.n} tiles in a {settings.height}x{settings.width} grid with "
        f"obstacle density {settings.obstacle_density} after {settings.attempts} attempts"
    )


def _generate_region_first(
    settings: GeneratorSettings, rng: np.random.Generator, seed: int, name: str | None
) -> TileMap:
    """The region-first mode (module docstring); the obstacle count is exact."""
    h, w = settings.height, settings.width
    blocked = round(settings.obstacle_density * h * w)
    need = 2 * settings.n if settings.overlap == "disjoint" else settings.n
    if not need <= settings.free_region <= h * w - blocked:
        raise GenerationError(
            f"a free region of {settings.free_region} cells must hold {need} tiles and fit "
            f"beside {blocked} obstacles in a {h}x{w} grid"
        )
    grid = [(r, c) for r in range(h) for c in range(w)]
    for _ in range(settings.attempts):
        region = random_polyomino(rng, grid, settings.free_region)
        if region is None:  # only on a grid too narrow for the region: try another seed cell
            continue
        ordered = sorted(region)
        start = random_polyomino(rng, ordered, settings.n)
        avoid = start if settings.overlap == "disjoint" else frozenset()
        goal = None if start is None else random_polyomino(rng, ordered, settings.n, avoid)
        if start is None or goal is None or goal == start:
            continue
        if settings.overlap == "overlapping" and not start & goal:
            continue
        outside = [cell for cell in grid if cell not in region]
        picks = rng.choice(len(outside), size=blocked, replace=False)
        obstacles = frozenset(outside[int(i)] for i in picks)
        return _instance(settings, seed, name, obstacles, start, goal)
    raise _no_fit(settings)


def _walls(settings: GeneratorSettings, rng: np.random.Generator) -> np.ndarray:
    """The layout's walls as a boolean grid (none for ``"uniform"``)."""
    h, w, passage, spacing = settings.height, settings.width, settings.passage, settings.spacing
    walls = np.zeros((h, w), dtype=bool)
    if settings.layout == "corridors":
        if not 0 < passage < spacing:
            raise GenerationError("corridors need 0 < passage < spacing")
        walls[:, :] = True
        tops = list(range(0, h - passage + 1, spacing))
        for top in tops:
            walls[top : top + passage, :] = False
        for upper, lower in itertools.pairwise(tops):
            for _ in range(1 + int(rng.integers(3))):
                left = int(rng.integers(w - passage + 1))
                walls[upper : lower + passage, left : left + passage] = False
    elif settings.layout == "rooms":
        if not 0 < passage < spacing - 1 or (h - 1) % spacing or (w - 1) % spacing:
            raise GenerationError(
                "rooms need 0 < passage < spacing - 1 and a height and width of a multiple "
                "of spacing plus 1"
            )
        walls[::spacing, :] = True
        walls[:, ::spacing] = True
        for row in range(spacing, h - 1, spacing):  # the walls between two rows of rooms
            for left in range(0, w - 1, spacing):
                door = left + 1 + int(rng.integers(spacing - passage))
                walls[row, door : door + passage] = False
        for column in range(spacing, w - 1, spacing):
            for top in range(0, h - 1, spacing):
                door = top + 1 + int(rng.integers(spacing - passage))
                walls[door : door + passage, column] = False
    return walls


def _placed_goal_seeds(
    settings: GeneratorSettings, region: list[Cell], start: frozenset[Cell]
) -> list[Cell]:
    """Where the goal may grow from: beside the start (touching) or far from it (apart)."""
    if settings.placement == "touching":
        inside = set(region)
        return sorted({nb for cell in start for nb in neighbours(cell)} & inside - start)
    return _corner_share(region, far=True)


def _corner_share(region: list[Cell], far: bool) -> list[Cell]:
    """The twentieth of ``region`` nearest to the top-left corner (``far``: farthest)."""
    ordered = sorted(region, key=lambda cell: (cell[0] + cell[1], cell), reverse=far)
    return ordered[: max(1, len(ordered) // 20)]


def _generate_laid_out(
    settings: GeneratorSettings, rng: np.random.Generator, seed: int, name: str | None
) -> TileMap:
    """Uniform obstacles over a layout's walls, start and goal by the placement."""
    h, w = settings.height, settings.width
    for _ in range(settings.attempts):
        walls = _walls(settings, rng)
        blocked = walls | (rng.random((h, w)) < settings.obstacle_density)
        obstacles = frozenset((int(r), int(c)) for r, c in zip(*np.nonzero(blocked), strict=True))
        free = [(r, c) for r in range(h) for c in range(w) if (r, c) not in obstacles]
        parts = components(free)
        if not parts:
            continue
        region = sorted(max(parts, key=lambda part: (len(part), min(part))))
        if settings.placement == "random":
            start = random_polyomino(rng, region, settings.n)
            avoid = start if settings.overlap == "disjoint" else frozenset()
            goal = None if start is None else random_polyomino(rng, region, settings.n, avoid)
            if goal is not None and settings.overlap == "overlapping" and not start & goal:
                goal = None
        else:
            seeds = _corner_share(region, far=False) if settings.placement == "apart" else None
            start = random_polyomino(rng, region, settings.n, seeds=seeds)
            goal = (
                None
                if start is None
                else random_polyomino(
                    rng, region, settings.n, start, _placed_goal_seeds(settings, region, start)
                )
            )
        if start is None or goal is None or goal == start:
            continue
        return _instance(settings, seed, name, obstacles, start, goal)
    raise _no_fit(settings)
