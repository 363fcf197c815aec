"""Lower bounds on the makespan of any schedule of a plan for ``k`` robots.

Distances are *real*: geodesic (free-space breadth-first) steps between the cells a robot may
stand on, obstacles respected; a robot stands on a tile, so on a free cell, and beside what it
picks or places. The terms (docs/executor.md, "Lower bound and gap", gives each argument):

- ``work``: every move costs at least a pick, a place and the carry from beside the pickup to
  beside the dropoff, a relay saving at most two steps of it for a place and a pick more;
- ``walking``: the ticks all robots together spend, the work and the walks to the pickups (a
  least-cost assignment of a predecessor to every move: a robot's start or another move's
  dropoff), relays allowed for; ``makespan >= walking / k``;
- ``chain``: the earliest tick each move's tile can be placed, from the walk of the nearest
  start to its pickup, the move that brought its tile (the longest chain of dependent moves)
  and, for an executed order, the picks taking place in that order.

One robot does the moves one after the other in the plan's order, so it also walks between
them: from beside one move's dropoff to beside the next one's pickup, at least
``|D - P'|_1 - 2`` moves (:func:`single_robot_bound`; not a metric, it only tells the
executor that a one-robot schedule cannot beat one it already has).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from scipy.optimize import linear_sum_assignment
from tilebots.executor.core.tasks import tasks_of
from tilebots.planner.move import Move
from tilebots.planner.workspace import UNREACHABLE, Workspace
from tilebots.robots.model import Durations

WALKING_MOVES = 1_500
"""Plans up to this many moves get the ``walking`` term (an assignment over the moves, cubic
in their number at worst); longer ones only the others."""

FAR = 1 << 40
"""A distance no walk takes (an unreachable cell, a move as its own predecessor)."""


@dataclass(frozen=True)
class MakespanBound:
    """``work``: the ticks of work of all moves; ``chain``: the earliest tick the last tile can
    be placed (the longest chain of moves that wait for each other's tile, with the walks to
    their pickups); ``robots``: how many share the work; ``walking``: the ticks of work and
    walks to the pickups all robots spend together (0 when not computed)."""

    work: int
    chain: int
    robots: int
    walking: int = 0

    @property
    def value(self) -> int:
        return max(-(-max(self.work, self.walking) // self.robots), self.chain)

    def gap(self, makespan: int) -> float:
        """How far ``makespan`` is above the bound, as a share of the bound."""
        return (makespan - self.value) / self.value if self.value else 0.0

    def as_dict(self) -> dict[str, int]:
        return {
            "work": self.work,
            "walking": self.walking,
            "chain": self.chain,
            "value": self.value,
        }


def move_work(workspace: Workspace, move: Move, durations: Durations) -> int:
    """The least ticks any robot spends on ``move`` on a map without obstacles: pick, carry
    (``|P - D|_1 - 2`` steps), place. :func:`makespan_bound` uses the geodesic carry."""
    (pr, pc), (dr, dc) = workspace.cell(move.pickup), workspace.cell(move.dropoff)
    carry = max(abs(pr - dr) + abs(pc - dc) - 2, 0)
    return durations.pick + durations.place + carry * durations.move


def relayed_span(steps: int, durations: Durations) -> int:
    """The least ticks from a tile's pick to its place ``steps`` steps (at least) away: the
    carry, each relay a place and a pick at least a tick later (the next carrier may have done
    its waits before) that lets the tile skip at most two steps (the two robots stand on either
    side of the relay cell), and the place."""
    return int(relayed_spans(np.asarray(steps, dtype=np.int64), durations))


def makespan_bound(
    workspace: Workspace,
    moves: Sequence[Move],
    robots: int,
    durations: Durations,
    starts: Sequence[int] = (),
    start_tiles: Sequence[int] = (),
    ordered: bool = False,
) -> MakespanBound:
    """The bound for ``robots`` robots carrying out ``moves`` from ``starts`` (flat cells), or,
    without them, from any ``robots`` of ``start_tiles`` (neither: the walks from the starts
    count nothing). ``ordered``: ``moves`` is the order of the picks (an executed order, a
    joint search's), so no pick comes before the one before it.

    Tiles are identical: a carrier may place its tile on the dropoff of any tile in flight
    (the joint search does), so which pickup's tile lands on which dropoff is not the plan's
    pairing. Every term holds for any pairing: the carries are a least-cost assignment of
    dropoffs to pickups, and a dropoff's place comes no earlier than the earliest tile could
    get there."""
    moves = tuple(moves)
    if not moves:
        return MakespanBound(0, 0, robots)
    origins = tuple(starts) or tuple(start_tiles)
    distances = Distances(workspace, moves, origins, each=bool(starts))
    carry = distances.least_carries()
    chain = _chain(moves, distances.carries, distances.reach(origins), durations, ordered)
    walking = 0
    if len(moves) <= WALKING_MOVES:
        walks = distances.least_walks(origins, robots, bool(starts))
        walking = _shared(len(moves), carry, walks, durations)
    return MakespanBound(_shared(len(moves), carry, 0, durations), chain, robots, walking)


def _chain(
    moves: tuple[Move, ...],
    carries: np.ndarray,
    reach: Sequence[int],
    durations: Durations,
    ordered: bool,
) -> int:
    """The earliest tick the last tile is placed. A pick at a pickup comes no earlier than a
    robot walks from a start to beside it (``reach`` steps) and picks, nor than a tick after a
    tile was placed there (the move that brought it), nor (``ordered``) than the pick before.
    A dropoff's place comes no earlier than its own move's pick (only then is it a dropoff in
    flight), nor than the span of the carry after the earliest pick of any tile
    (``carries[h, i]``: beside pickup ``h`` to beside dropoff ``i``)."""
    count = len(moves)
    tasks = tasks_of(moves)
    base = np.asarray(reach, dtype=np.int64) * durations.move + durations.pick
    spans = relayed_spans(carries, durations)
    brought = np.array([-1 if t.waits_for is None else t.waits_for for t in tasks])
    picks = base.copy()
    placed = np.zeros(count, dtype=np.int64)
    for task in tasks:
        i = task.index
        if task.waits_for is not None:
            picks[i] = max(picks[i], placed[task.waits_for] + 1)
        if ordered and i:
            picks[i] = max(picks[i], picks[i - 1])
        # The later picks: at least their base, a tick after the place that brings their tile
        # when it is known, never before this pick when the picks are ordered; a tile this
        # move's place brings cannot be the one placed here.
        earliest = picks.copy()
        later = earliest[i + 1 :]
        known = (brought[i + 1 :] >= 0) & (brought[i + 1 :] < i)
        later[known] = np.maximum(later[known], placed[brought[i + 1 :][known]] + 1)
        if ordered:
            np.maximum(later, picks[i], out=later)
        later[brought[i + 1 :] == i] = FAR
        placed[i] = max(int(picks[i]), int((earliest + spans[:, i]).min()))
    return int(placed.max())


def relayed_spans(steps: np.ndarray, durations: Durations) -> np.ndarray:
    """:func:`relayed_span` of every entry of ``steps``."""
    handover, move = durations.place + 1, durations.move
    if handover >= 2 * move:
        carry = steps * move
    else:
        carry = (steps // 2) * handover + (steps % 2) * min(move, handover)
    return carry + durations.place


def _shared(moves: int, carry: int, walks: int, durations: Durations) -> int:
    """The least ticks all robots spend together on ``moves`` moves of ``carry`` carry steps
    and ``walks`` steps of walking to the pickups, relays allowed for: ``r`` relays cost ``r``
    places and picks and save at most ``2 r`` carry steps and ``2 r`` walking steps. The cost
    is convex and piecewise linear in ``r``, so its least value is at a breakpoint (computed
    doubled, ``x = 2 r``, to stay in integers)."""
    handover, move = durations.pick + durations.place, durations.move
    doubled = min(
        2 * moves * handover + x * handover + 2 * move * (max(0, carry - x) + max(0, walks - x))
        for x in {0, carry, walks}
    )
    return -(-doubled // 2)


class Distances:
    """The geodesic steps between the cells beside the moves' pickups and dropoffs:
    ``carries[h, i]`` from beside pickup ``h`` to beside dropoff ``i``, ``walks[i, j]`` from
    beside dropoff ``i`` to beside pickup ``j``, and from ``origins`` (flat cells) to beside
    each pickup (``each``: from each origin; else from the nearest, all that a bound from
    any start tiles needs).

    The steps depend on the moves only through their cells, so they are worked out among the
    distinct cells (:class:`AnchorDistances`) once for all the bounds of one call of the
    executor, which asks for several orders of the same moves."""

    def __init__(
        self,
        workspace: Workspace,
        moves: tuple[Move, ...],
        origins: Sequence[int] = (),
        each: bool = True,
    ) -> None:
        self.workspace = workspace
        self.moves = moves
        pickups = [m.pickup for m in moves]
        dropoffs = [m.dropoff for m in moves]
        anchors = tuple(sorted(set(pickups) | set(dropoffs)))
        row = {cell: i for i, cell in enumerate(anchors)}
        known = anchor_distances(workspace, anchors, tuple(origins), each)
        at_pickups = np.asarray([row[c] for c in pickups], dtype=np.intp)
        at_dropoffs = np.asarray([row[c] for c in dropoffs], dtype=np.intp)
        self.carries = _wide(known.beside[np.ix_(at_pickups, at_dropoffs)])
        self.walks = _wide(known.beside[np.ix_(at_dropoffs, at_pickups)])
        self.from_origins = _wide(known.origins[at_pickups])
        """``[j, s]``: from ``origins[s]`` (``each``; else one column: from the nearest) to
        beside pickup ``j``."""

    def least_carries(self) -> int:
        """The least carry steps of any pairing of the pickups with the dropoffs."""
        rows, cols = linear_sum_assignment(self.carries)
        return int(self.carries[rows, cols].sum())

    def reach(self, origins: Sequence[int]) -> list[int]:
        """Each move's steps from the nearest of ``origins`` (those given when built) to
        beside its pickup (0 without origins)."""
        if not origins:
            return [0] * len(self.moves)
        return self.from_origins.min(axis=1).tolist()

    def least_walks(self, origins: Sequence[int], robots: int, given: bool) -> int:
        """The least walking steps to the pickups over all ways of giving every pickup a
        predecessor of its own: one of the ``robots`` starts (``given``: ``origins``, those
        given when built, are the robots' own; else each may be any of them) or a dropoff.
        Every schedule is one such way (a robot's first pick follows its start, every other
        one its last place), whatever the order and the pairing, so the least is a lower
        bound."""
        count = len(self.moves)
        if origins:
            from_starts = self.from_origins  # [j, s]
            if not given:
                from_starts = np.repeat(from_starts.min(axis=1, keepdims=True), robots, axis=1)
        else:
            from_starts = np.zeros((count, robots), dtype=np.int64)
        cost = np.concatenate([from_starts, self.walks.T], axis=1)
        rows, cols = linear_sum_assignment(cost)
        return int(cost[rows, cols].sum())


@dataclass(frozen=True)
class AnchorDistances:
    """The steps among distinct cells (``anchors``, sorted): ``beside[a, b]`` from the nearest
    free neighbour of ``anchors[a]`` to the nearest free neighbour of ``anchors[b]``, and
    ``origins[a, s]`` from the nearest free neighbour of ``anchors[a]`` to the origin cell
    ``s`` (``each``; else one column, to the nearest origin), as int32 (the planner's
    ``UNREACHABLE`` where no walk leads): on a large map they are hundreds of megabytes."""

    workspace: Workspace
    anchors: tuple[int, ...]
    starts: tuple[int, ...]
    """The origin cells."""
    each: bool
    beside: np.ndarray
    origins: np.ndarray


ANCHOR_BATCH = 256
"""Anchors whose steps are worked out at once from the distances among their neighbours:
four rows of those distances each, so memory stays small on large maps."""

_last: list[AnchorDistances] = []
"""The distances last worked out: the executor's bounds of one plan ask for the same cells
several times over (the attempts' floors, the result's bound)."""


def anchor_distances(
    workspace: Workspace, anchors: tuple[int, ...], origins: tuple[int, ...], each: bool = True
) -> AnchorDistances:
    """:class:`AnchorDistances` of ``anchors`` and ``origins``, the last ones again when they
    are asked for again.

    The steps between two cells' neighbourhoods are the least of those between their free
    neighbours, so the searches run among the neighbours and the origins only (the planner's
    compiled searches, each stopping once it has reached them all: planner/workspace.py,
    ``geodesic_among``), not from every anchor to every cell."""
    for known in _last:
        same = known.anchors == anchors and known.starts == origins and known.each == each
        if known.workspace is workspace and same:
            return known
    points = sorted({c for a in anchors for c in workspace.neighbours[a]} | set(origins))
    among = workspace.geodesic_among(tuple(points))
    position = {cell: i for i, cell in enumerate(points)}
    # Each anchor's free neighbours as rows of ``among``; a missing one is the column past
    # the points, where nothing leads.
    besides = np.full((len(anchors), 4), len(points), dtype=np.intp)
    for a, anchor in enumerate(anchors):
        around = [position[c] for c in workspace.neighbours[anchor]]
        besides[a, : len(around)] = around
    columns = np.asarray([position[c] for c in origins], dtype=np.intp)
    count = len(anchors)
    beside = np.empty((count, count), dtype=np.int32)
    from_origins = np.empty((count, len(origins) if each else 1), dtype=np.int32)
    for first in range(0, count, ANCHOR_BATCH):
        rows = besides[first : first + ANCHOR_BATCH]
        missing = rows == len(points)
        near = among[np.where(missing, 0, rows)]  # [a, 4, point]
        near[missing] = UNREACHABLE
        # [a, point]: from the anchor's nearest free neighbour; the last column the padding.
        nearest = np.concatenate(
            [near.min(axis=1), np.full((len(rows), 1), UNREACHABLE, dtype=near.dtype)], axis=1
        )
        beside[first : first + len(rows)] = nearest[:, besides].min(axis=2)
        to_origins = nearest[:, columns]
        if not each:
            to_origins = to_origins.min(axis=1, keepdims=True, initial=UNREACHABLE)
        from_origins[first : first + len(rows)] = to_origins
    known = AnchorDistances(workspace, anchors, origins, each, beside, from_origins)
    _last[:] = [known]
    return known


def _wide(steps: np.ndarray) -> np.ndarray:
    """int32 steps as int64, :data:`FAR` where no walk leads."""
    out = steps.astype(np.int64)
    out[out >= UNREACHABLE] = FAR
    return out


def single_robot_bound(workspace: Workspace, moves: Sequence[Move], durations: Durations) -> int:
    """A lower bound on the makespan of one robot carrying out ``moves`` in order: the work
    of every move plus the walks between them (each from a tile next to a dropoff to a tile
    next to the next pickup)."""
    total = sum(move_work(workspace, m, durations) for m in moves)
    for before, after in pairwise(moves):
        (dr, dc), (pr, pc) = workspace.cell(before.dropoff), workspace.cell(after.pickup)
        total += max(abs(dr - pr) + abs(dc - pc) - 2, 0) * durations.move
    return total
