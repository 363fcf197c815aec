"""A reconfiguration instance: workspace, start ``S0``, goal ``G`` and the robot's start cell."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from tilebots.maps.tilemap import Cell, TileMap
from tilebots.planner.bounds import StartBound
from tilebots.planner.configuration import Configuration
from tilebots.planner.workspace import Workspace


class ProblemError(ValueError):
    """An instance that cannot be planned as given (the message says why)."""


@dataclass(frozen=True)
class Problem:
    """``S0 -> G`` in a workspace; ``robot_start`` is a flat cell index or ``None`` (nowhere)."""

    name: str
    workspace: Workspace
    start: Configuration
    goal: Configuration
    robot_start: int | None = None

    @classmethod
    def from_map(cls, tile_map: TileMap, robot_start: Cell | None = None) -> Problem:
        workspace = Workspace.from_map(tile_map)
        start = Configuration.from_cells(workspace, map(workspace.index, tile_map.start))
        goal = Configuration.from_cells(workspace, map(workspace.index, tile_map.goal))
        robot = None
        if robot_start is not None:
            robot_start = (int(robot_start[0]), int(robot_start[1]))
            if not workspace.inside(robot_start) or workspace.index(robot_start) not in start:
                raise ProblemError(
                    f"robot_start {list(robot_start)} is not a start tile of map {tile_map.name!r}"
                )
            robot = workspace.index(robot_start)
        return cls(tile_map.name, workspace, start, goal, robot)

    @property
    def n(self) -> int:
        return len(self.start)

    @cached_property
    def start_bound(self) -> StartBound:
        """The lower bounds from ``S0`` (planner/bounds.py), computed once per problem: the
        planner's optimality check, the self-check of its plan and the plan file all read
        them, and on a 200x200 map with n = 1,000 they take seconds."""
        return StartBound(self)

    def with_robot_start(self, robot_start: int | None) -> Problem:
        moved = Problem(self.name, self.workspace, self.start, self.goal, robot_start)
        if "start_bound" in self.__dict__:  # it does not depend on the robot: keep it
            moved.__dict__["start_bound"] = self.__dict__["start_bound"]
        return moved


def infeasibility(problem: Problem) -> str | None:
    """Why no valid sequence can exist, if a cheap check shows it."""
    if problem.start == problem.goal:
        return None
    if len(problem.start) < 2:
        return "a single tile can never move: its dropoff would touch no other tile (rule 3)"
    component = problem.workspace.component
    if component[problem.start.cells[0]] != component[problem.goal.cells[0]]:
        return "start and goal lie in different free-space components"
    return None
