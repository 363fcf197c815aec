"""What a recording holds, where, and in which colours: entity paths, the palette, the map.

The map view draws cell ``(row, col)`` as a unit square centred at ``x = col, y = row`` (the 2D
view's y axis points down, so the picture reads like the ``.map`` file). A configuration's
centre of mass is then drawn at ``(mean col, mean row)`` with no conversion, which is how the
RRT* tree sits over the map.

Timelines: ``node`` (tree size, during planning), ``tick`` (during execution: the planned
schedule) and ``time`` (an asynchronous run: seconds since it started, where the robots really
are).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import rerun as rr
from tilebots.maps.tilemap import Cell

APPLICATION_ID = "tilebots"

# -- entity paths ---------------------------------------------------------------------------

WORLD = "world"
FREE = "world/map/free"
OBSTACLES = "world/map/obstacles"
START = "world/map/start"
GOAL = "world/map/goal"
TILES = "world/tiles"
"""Tick timeline: the tiles on the ground; node timeline: the configuration just added."""
TREE_EDGES = "world/tree/edges"
TREE_NODES = "world/tree/nodes"
BEST_PATH = "world/tree/best"
ROBOTS = "world/robots"
CARRIED = "world/robots/carried"
WORKING = "world/robots/working"
"""Time timeline: the cells of the picks and places under way, outlined in the robot's colour."""
PATHS = "world/robots/paths"
RELAYS = "world/relays"

PLOTS = "plots"
COST = "plots/cost"
BEST_COST = "plots/cost/best"
LOWER_BOUND = "plots/cost/lower_bound"
BIAS = "plots/bias"
BUSY = "plots/busy"
WAITING = "plots/waiting"
PLACED = "plots/placed"
LAG = "plots/lag"
"""Time timeline: each robot's lag behind the planned schedule (``plots/lag/R<i>``)."""
LOG = "log"

NODE = "node"
TICK = "tick"
TIME = "time"

# -- palette ----------------------------------------------------------------------------------

# A dark board (the viewer's theme is dark, and labels are drawn light): free cells grey;
# obstacles light grey walls (black ones read as holes in the board); tiles and outlines bright.
FREE_COLOUR = (78, 78, 86)
OBSTACLE_COLOUR = (190, 190, 196)
START_COLOUR = (70, 150, 255)
GOAL_COLOUR = (60, 220, 90)
TILE_COLOUR = (205, 155, 85)
BEST_COLOUR = (230, 30, 40)
BOUND_COLOUR = (120, 120, 120)
RELAY_COLOUR = (255, 0, 200)

# Distinct robot colours (Tableau 10 without the browns and greys that the tiles and the map
# use); a robot keeps its colour for the whole recording.
ROBOT_COLOURS: tuple[tuple[int, int, int], ...] = (
    (214, 39, 40),
    (31, 119, 180),
    (44, 160, 44),
    (148, 103, 189),
    (255, 127, 14),
    (23, 190, 207),
    (227, 119, 194),
    (188, 189, 34),
)

# Cost-to-come ramp of the tree, cheap to dear: the ends of "viridis", which stay visible on
# the light map.
_RAMP = np.array(
    [(253, 231, 37), (94, 201, 98), (33, 145, 140), (59, 82, 139), (68, 1, 84)], dtype=np.float64
)

TILE_SIDE = 0.8
CARRIED_SIDE = 0.5
ROBOT_RADIUS = 0.3
CARRIED_OFFSET = np.float32([0.28, -0.28])
"""The carried tile rides at the robot's upper right, so the tile under the robot shows."""

LARGE_MAP_SIDE = 100
"""From this side on (rows or columns) a cell is a few pixels wide in the whole-map view: the
robots are drawn at :data:`LARGE_MAP_ROBOT_POINTS` on the screen, whatever the zoom, and the
start and goal outlines under the tiles instead of over them (outlines of thousands of cells
a pixel or two wide hid the tiles of a 400x400 map)."""

LARGE_MAP_ROBOT_POINTS = 6.0
"""The radius of a robot on a large map, in the viewer's UI points."""


def is_large(height: int, width: int) -> bool:
    return max(height, width) >= LARGE_MAP_SIDE


def robot_radius(height: int, width: int) -> float:
    """A robot's radius: in cells, or on a large map in UI points (Rerun's negative radii)."""
    if is_large(height, width):
        return float(rr.components.Radius.ui_points(LARGE_MAP_ROBOT_POINTS))
    return ROBOT_RADIUS


def robot_colour(robot: int) -> tuple[int, int, int]:
    return ROBOT_COLOURS[robot % len(ROBOT_COLOURS)]


def robot_label(robot: int) -> str:
    return f"R{robot}"


def path_of(robot: int) -> str:
    """The entity of the walk ``robot`` is on (one per robot: a row only when it changes)."""
    return f"{PATHS}/{robot_label(robot)}"


def lag_of(robot: int) -> str:
    """The entity of ``robot``'s lag plot (one series per robot, each on its own times)."""
    return f"{LAG}/{robot_label(robot)}"


def ramp(values: np.ndarray) -> np.ndarray:
    """RGB rows (uint8) for ``values`` scaled from their minimum (yellow) to maximum (purple)."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return np.zeros((0, 3), dtype=np.uint8)
    low, high = float(values.min()), float(values.max())
    scaled = (values - low) / (high - low) if high > low else np.zeros_like(values)
    position = scaled * (len(_RAMP) - 1)
    left = np.minimum(position.astype(np.int64), len(_RAMP) - 2)
    fraction = (position - left)[:, None]
    colours = _RAMP[left] * (1.0 - fraction) + _RAMP[left + 1] * fraction
    return np.rint(colours).astype(np.uint8)


def points(cells: Iterable[Cell]) -> np.ndarray:
    """``(x, y)`` rows for cells ``(row, col)``: the cell's centre."""
    array = np.array(cells if isinstance(cells, Sequence) else list(cells), dtype=np.float32)
    return np.ascontiguousarray(array.reshape(-1, 2)[:, ::-1])


def squares(cells: Sequence[Cell] | np.ndarray, half: float, **style) -> rr.Boxes2D:
    """Square outlines of half side ``half`` around cells (or ``(x, y)`` rows)."""
    centres = cells if isinstance(cells, np.ndarray) else points(cells)
    return rr.Boxes2D(
        centers=centres, half_sizes=np.full((len(centres), 2), half, np.float32), **style
    )


def filled(cells: Sequence[Cell] | np.ndarray, side: float, **style) -> rr.Boxes2D:
    """Filled squares of side ``side``: Rerun draws 2D boxes as outlines only, so the outline's
    stroke is made as wide as half the box, which covers its inside."""
    return squares(cells, side / 4, radii=side / 4, **style)


def log_map(
    recording: rr.RecordingStream,
    height: int,
    width: int,
    obstacles: Iterable[Cell],
    start: Iterable[Cell],
    goal: Iterable[Cell],
) -> None:
    """The map, static: free cells, obstacles, and the start and goal outlines (a cell of
    both shows both outlines, the goal's drawn inside the start's)."""
    blocked = set(obstacles)
    free = [(r, c) for r in range(height) for c in range(width) if (r, c) not in blocked]
    # Free cells are drawn a little smaller than a cell so the grid shows between them.
    recording.log(FREE, filled(free, 0.96, colors=FREE_COLOUR, draw_order=0.0), static=True)
    recording.log(
        OBSTACLES,
        filled(sorted(blocked), 1.0, colors=OBSTACLE_COLOUR, draw_order=1.0),
        static=True,
    )
    above = 0.0 if is_large(height, width) else 20.0  # over the tiles (20) or under them
    recording.log(
        START,
        squares(sorted(start), 0.47, colors=START_COLOUR, radii=0.05, draw_order=10.0 + above),
        static=True,
    )
    recording.log(
        GOAL,
        squares(sorted(goal), 0.36, colors=GOAL_COLOUR, radii=0.05, draw_order=11.0 + above),
        static=True,
    )
    # The tiles' look, static: their rows carry only where they are.
    recording.log(
        TILES,
        rr.Boxes2D.from_fields(colors=TILE_COLOUR, radii=TILE_SIDE / 4, draw_order=20.0),
        static=True,
    )


def send_robots(
    recording: rr.RecordingStream, index: list, positions: np.ndarray, carrying: np.ndarray
) -> None:
    """Rows of the robots and the tiles they carry: ``positions`` ``(rows, robots, 2)`` as
    ``(x, y)``, ``carrying`` ``(rows, robots)``, one row per time of ``index``."""
    rows, robots = carrying.shape
    recording.send_columns(
        ROBOTS,
        indexes=index,
        columns=rr.Points2D.columns(positions=positions.reshape(-1, 2)).partition(
            [robots] * rows
        ),
    )
    boxes = positions[carrying] + CARRIED_OFFSET
    recording.send_columns(
        CARRIED,
        indexes=index,
        columns=rr.Boxes2D.columns(
            centers=boxes, half_sizes=np.full_like(boxes, CARRIED_SIDE / 4)
        ).partition(carrying.sum(axis=1)),
    )


def log_text(recording: rr.RecordingStream, text: str, level: str = "INFO") -> None:
    recording.log(LOG, rr.TextLog(text, level=level))
