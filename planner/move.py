"""Moves ``(P, D)`` and the three rules a valid move obeys (docs/formats.md, "Model")."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from tilebots.planner.configuration import Configuration, is_connected_bits


@dataclass(frozen=True, slots=True)
class Move:
    """Pick the tile at flat index ``pickup`` (``P``) and drop it at ``dropoff`` (``D``)."""

    pickup: int
    dropoff: int


class MoveRule(enum.Enum):
    """Why a move is invalid; the value is the message shown to the user."""

    PICKUP_OUTSIDE = "rule 1: the pickup cell lies outside the workspace"
    PICKUP_NOT_A_TILE = "rule 1: the pickup cell holds no tile"
    PICKUP_DISCONNECTS = "rule 1: picking up this tile disconnects the structure (not a leaf)"
    DROPOFF_OUTSIDE = "rule 2: the dropoff cell lies outside the workspace"
    DROPOFF_OBSTACLE = "rule 2: the dropoff cell is an obstacle"
    DROPOFF_OCCUPIED = "rule 2: the dropoff cell already holds a tile"
    DROPOFF_DETACHED = (
        "rule 3: the dropoff cell touches no tile of the structure without the pickup"
    )


def check_move(config: Configuration, move: Move, connected: bool = False) -> MoveRule | None:
    """The first rule ``move`` breaks in ``config``, or ``None`` when it is valid.

    ``connected``: the caller knows ``config`` is connected (it was reached by valid moves
    from a connected start), so rule 1 asks only whether the pickup's neighbours stay joined
    (:meth:`Configuration.is_leaf`) instead of walking every tile."""
    workspace = config.workspace
    pickup, dropoff = move.pickup, move.dropoff
    bits = config.bits
    if not bits >> pickup & 1:
        return MoveRule.PICKUP_NOT_A_TILE
    remaining = bits & ~(1 << pickup)
    leaves = config._leaves
    if leaves is not None or connected:
        if not config.is_leaf(pickup):
            return MoveRule.PICKUP_DISCONNECTS
    else:
        rest = tuple(c for c in config.cells if c != pickup)
        if not is_connected_bits(workspace, remaining, rest):
            return MoveRule.PICKUP_DISCONNECTS
    if not workspace.free[dropoff]:
        return MoveRule.DROPOFF_OBSTACLE
    if bits >> dropoff & 1:
        return MoveRule.DROPOFF_OCCUPIED
    if not any(remaining >> nb & 1 for nb in workspace.neighbours[dropoff]):
        return MoveRule.DROPOFF_DETACHED
    return None
