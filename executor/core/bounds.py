"""A lower bound on the makespan of any schedule of a plan for ``k`` robots.

Every move costs at least its *work*: the pick, the place, and the carry from a tile next to
the pickup to a tile next to the dropoff, at least ``|P - D|_1 - 2`` moves (each stand is one
step from its cell). Some robot does each move's work, so the ``k`` robots together are busy at
least the sum of it: ``makespan >= work / k``. A move whose tile an earlier move brought waits
for that move's place, so a chain of such moves runs one after the other: ``makespan >=`` the
longest chain's work. Relays only add work, so the bound holds for every schedule.

One robot does the moves one after the other in the plan's order, so it also walks between
them: from beside one move's dropoff to beside the next one's pickup, at least
``|D - P'|_1 - 2`` moves (:func:`single_robot_bound`; not a metric, it only tells the
executor that a one-robot schedule cannot beat one it already has).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

from tilebots.executor.core.tasks import tasks_of
from tilebots.planner.move import Move
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import Durations


@dataclass(frozen=True)
class MakespanBound:
    """``work``: the ticks of work of all moves; ``chain``: of the longest chain of moves that
    wait for each other's tile; ``robots``: how many share the work."""

    work: int
    chain: int
    robots: int

    @property
    def value(self) -> int:
        return max(-(-self.work // self.robots), self.chain)

    def gap(self, makespan: int) -> float:
        """How far ``makespan`` is above the bound, as a share of the bound."""
        return (makespan - self.value) / self.value if self.value else 0.0

    def as_dict(self) -> dict[str, int]:
        return {"work": self.work, "chain": self.chain, "value": self.value}


def move_work(workspace: Workspace, move: Move, durations: Durations) -> int:
    """The least ticks any robot spends on ``move``: pick, carry, place."""
    (pr, pc), (dr, dc) = workspace.cell(move.pickup), workspace.cell(move.dropoff)
    carry = max(abs(pr - dr) + abs(pc - dc) - 2, 0)
    return durations.pick + durations.place + carry * durations.move


def makespan_bound(
    workspace: Workspace, moves: Sequence[Move], robots: int, durations: Durations
) -> MakespanBound:
    """The bound for ``robots`` robots carrying out ``moves``."""
    works = [move_work(workspace, m, durations) for m in moves]
    chains: list[int] = []
    for task in tasks_of(tuple(moves)):
        before = 0 if task.waits_for is None else chains[task.waits_for]
        chains.append(before + works[task.index])
    return MakespanBound(sum(works), max(chains, default=0), robots)


def single_robot_bound(workspace: Workspace, moves: Sequence[Move], durations: Durations) -> int:
    """A lower bound on the makespan of one robot carrying out ``moves`` in order: the work
    of every move plus the walks between them (each from a tile next to a dropoff to a tile
    next to the next pickup)."""
    total = sum(move_work(workspace, m, durations) for m in moves)
    for before, after in pairwise(moves):
        (dr, dc), (pr, pc) = workspace.cell(before.dropoff), workspace.cell(after.pickup)
        total += max(abs(dr - pr) + abs(dc - pc) - 2, 0) * durations.move
    return total
