"""Cost accounting exactly as docs/formats.md, "Model": pickup (empty travel), carry, total, moves.

``d_P`` is the tile walk from the robot cell to ``P`` over ``S``; ``d_D`` the walk from ``P`` to
``D`` over ``S + {D}`` (``S`` before the pickup). With no robot start the first ``d_P`` is 0.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from tilebots.planner.configuration import Configuration, move_distances
from tilebots.planner.move import Move


@dataclass(frozen=True, slots=True)
class Cost:
    """The cost figures of a move sequence."""

    pickup: int = 0
    carry: int = 0
    moves: int = 0

    @property
    def total(self) -> int:
        return self.pickup + self.carry

    def __add__(self, other: Cost) -> Cost:
        return Cost(self.pickup + other.pickup, self.carry + other.carry, self.moves + other.moves)

    def as_dict(self) -> dict[str, int]:
        return {
            "total": self.total,
            "pickup": self.pickup,
            "carry": self.carry,
            "moves": self.moves,
        }


def step_cost(config: Configuration, robot: int | None, move: Move) -> tuple[int, int]:
    """``(d_P, d_D)`` of a valid move from ``config`` with the robot at ``robot``."""
    return move_distances(config.workspace, config.bits, robot, move.pickup, move.dropoff)


def sequence_cost(start: Configuration, robot: int | None, moves: Iterable[Move]) -> Cost:
    """The cost of applying ``moves`` (assumed valid) from ``start``."""
    config = start
    pickup = carry = count = 0
    for move in moves:
        d_p, d_d = step_cost(config, robot, move)
        pickup += d_p
        carry += d_d
        count += 1
        config = config.moved(move.pickup, move.dropoff)
        robot = move.dropoff
    return Cost(pickup, carry, count)
