"""What several of the planner's test files share: generated problems."""

from __future__ import annotations

from hypothesis import assume
from tilebots.maps.generator import GenerationError, GeneratorSettings, generate
from tilebots.planner.problem import Problem


def random_problem(side: int, n: int, density: float, seed: int, robot: int) -> Problem:
    """A generated instance (rejected when it does not fit); ``robot >= 0`` picks a start
    tile for the robot."""
    try:
        tile_map = generate(GeneratorSettings(side, side, n, density), seed)
    except GenerationError:
        assume(False)
    problem = Problem.from_map(tile_map)
    if robot >= 0:
        problem = problem.with_robot_start(problem.start.cells[robot % n])
    return problem
