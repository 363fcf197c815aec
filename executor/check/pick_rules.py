"""The pick rules (docs/executor.md, "The concurrency rule") as pure predicates over tile masks.

- :func:`safe_to_pick`: the physical safety of a pick: after it the walkable tiles stay
  connected, every tile being picked (relay tiles included) stays attached to them, and every
  tile in flight can still be placed;
- :func:`valid_in_order`: a move sequence is valid from a configuration (a task picked before
  earlier ones keeps the scheduler's invariant when it and then those are valid moves from the
  state the tiles in flight lead to);
- :func:`order_allows`: the precedences of a task that has its turn: its tile got there and its
  dropoff is not a resting relay tile.

Cells are the workspace's flat indices; sets of cells are ``int`` bit masks. Whether the
walkable tiles stay one piece and whether a cell touches them are the tick rules' questions,
asked in the same words (connectivity.py: :func:`picks_keep_connected` of a
:class:`MaskGround`).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Sequence

from tilebots.executor.check.connectivity import MaskGround, picks_keep_connected
from tilebots.executor.core.tasks import Task
from tilebots.planner.configuration import Configuration
from tilebots.planner.move import Move, check_move
from tilebots.planner.workspace import Workspace


def safe_to_pick(
    workspace: Workspace,
    walkable: int,
    pickup: int,
    dropoff: int,
    attached: Iterable[int],
    dropoffs: Iterable[int],
    connected: bool = False,
) -> bool:
    """Whether picking ``pickup`` (for ``dropoff``) keeps the executor able to finish.

    After the pick the walkable tiles must stay connected, every tile of ``attached`` (the
    tiles still being picked and the relay tiles resting on the ground) and ``pickup`` itself
    must touch them (so the ground is connected at every tick whatever the order of the picks'
    last ticks), and every dropoff of ``dropoffs`` (the tiles in flight) and ``dropoff`` must
    have a walkable tile next to it (so every tile in flight can always be placed). Places
    only add tiles, so the rule holds until the next pick. ``connected``: the walkable tiles
    are known to be one piece (then a look round the pickup often settles it).
    """
    rest = walkable & ~(1 << pickup)
    if not rest:
        return False
    ground = MaskGround(workspace)
    if not picks_keep_connected(ground, rest, 1 << pickup, connected):
        return False
    # The tiles being picked must stay attached.
    if not all(ground.touches(rest, cell) for cell in (*attached, pickup)):
        return False
    return anchored(ground, rest, (*dropoffs, dropoff))


def anchored(ground: MaskGround, tiles: int, dropoffs: Sequence[int]) -> bool:
    """Whether every dropoff of ``dropoffs`` can be placed on ``tiles`` in some order: it
    touches them, or the dropoff of another tile in flight that can (placed first).

    A crawling structure's next tile lands next to the last one: its pick need not wait for
    that tile to be down, only its place does (a bucket brigade carries both at once).
    """
    waiting = [d for d in dropoffs if not ground.touches(tiles, d)]
    if not waiting:
        return True
    placed = tiles
    for cell in dropoffs:
        if cell not in waiting:
            placed |= 1 << cell
    while waiting:
        ready = [d for d in waiting if ground.touches(placed, d)]
        if not ready:
            return False
        for cell in ready:
            placed |= 1 << cell
            waiting.remove(cell)
    return True


def valid_in_order(config: Configuration, moves: Sequence[Move]) -> bool:
    """Whether ``moves`` are valid one after the other from ``config``."""
    for move in moves:
        if check_move(config, move) is not None:
            return False
        config = config.moved(move.pickup, move.dropoff)
    return True


def order_allows(task: Task, done: Sequence[bool], resting: Collection[int]) -> bool:
    """Whether ``task``'s precedences let it be picked: the task that brought its tile is done
    and no relay tile rests on its dropoff (it will be carried on soon)."""
    if task.waits_for is not None and not done[task.waits_for]:
        return False
    return task.dropoff not in resting
