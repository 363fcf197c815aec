"""Lower bounds on the cost of any valid sequence.

Every tile's carried path is a free-space path, so the carry time is at least the
minimum-weight perfect matching of ``S`` to ``G`` under geodesic distances
(docs/formats.md, "Model").
:class:`RemainingCostBound` bounds the total cost (pickup + carry) from any state; the exact
solver uses it as its heuristic and every plan reports it (docs/optimal.md has the proofs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import linear_sum_assignment
from tilebots.planner.configuration import Configuration, cells_of
from tilebots.planner.workspace import Workspace

if TYPE_CHECKING:  # a Problem holds its StartBound: bounds.py is imported by problem.py
    from tilebots.planner.problem import Problem


def carry_lower_bound(start: Configuration, goal: Configuration) -> int:
    """Geodesic MWPM of the tiles of ``start`` not in ``goal`` to the cells of ``goal`` not in
    ``start`` (equal to the full matching, as geodesic distances obey the triangle inequality)."""
    sources = tuple(c for c in start.cells if c not in goal)
    targets = tuple(c for c in goal.cells if c not in start)
    if not sources:
        return 0
    weights = start.workspace.geodesic_block(sources, targets)
    rows, cols = linear_sum_assignment(weights)
    return int(weights[rows, cols].sum())


Levels = tuple[tuple[int, int, int], ...]
"""Runs ``(low, high, t)``: for every level ``j`` in ``[low, high)``, ``t_j = t != 0``."""


@dataclass(frozen=True, slots=True)
class _ConfigurationParts:
    """What the bounds need of one configuration, independent of the robot cell."""

    carry: int
    vacate: int
    points: tuple[int, ...]
    tree: int
    cuts: tuple[tuple[int, list[int], Levels], ...]


class RemainingCostBound:
    """Admissible lower bounds on the cost still to pay from a state ``(S, robot)`` to ``G``.

    Write ``A = S - G`` (cells to vacate), ``B = G - S`` (cells to fill), ``k = |A| = |B|``,
    ``X = A + B``; ``robot`` is a tile of ``S`` or ``None`` (nowhere: the first pickup is
    free). Every bound below holds for every valid sequence from ``S``; :meth:`total` is
    ``max(carry + pickup, walk)``. Proofs in full: docs/optimal.md.

    * ``carry >= MWPM(A, B)`` (:func:`carry_lower_bound`).
    * **Chain bound** ``pickup >= k - 1 + [robot given, not in A]`` (0 when ``k = 0``). Cut
      the sequence into chains: maximal runs in which each move picks the tile the previous
      one dropped (``d_P = 0`` inside a chain). A chain moves one tile from ``a`` to ``b``;
      counting per cell, every cell of ``A`` starts a chain, so there are ``M >= k`` of them,
      and the walk from one chain's last dropoff to the next chain's first pickup joins two
      different cells: ``pickup >= M - 1``. A robot outside ``A`` either walks to the first
      pickup or starts a chain outside ``A`` (``M >= k + 1``).
    * **Cut bound** ``pickup >= sum_j max(0, |t_j| - 1 + w_j)`` for any integer ``phi`` that
      changes by at most 1 between neighbouring cells (we use the rows, the columns and the
      geodesic distance from each cell of the start's ``X``). With ``R_j = {phi <= j}``,
      ``t_j = |S & R_j| - |G & R_j|`` tiles must leave ``R_j`` (enter it when negative). In
      the sequence of sides ``robot?, P_1, D_1, P_2, ...`` carries leave ``R_j`` ``O`` times
      and enter it ``I`` times, ``O - I = t_j``; sides alternate, so the pickup walks cross
      ``R_j``'s border at least ``t_j - 1`` times, ``t_j`` when the robot starts outside
      (``w_j = 1``). A step changes ``phi`` by at most 1, so it crosses one border at most.
    * **Walk bound** ``total >= d(robot, X) + MST(X)``. Pickup and carry walks join into one
      walk over free cells of length ``total``; it stands on every cell of ``A`` (picked) and
      of ``B`` (dropped on), so after reaching ``X`` it is a path through ``X``.

    Robot-independent parts are memoised per configuration bit mask.
    """

    def __init__(self, workspace: Workspace, start: Configuration, goal: Configuration) -> None:
        self.workspace = workspace
        self.goal = goal
        self._rows: dict[int, list[int]] = {}
        self._parts: dict[int, _ConfigurationParts] = {}
        width = workspace.width
        cells = range(workspace.size)
        levels = [[i // width for i in cells], [i % width for i in cells]]
        levels += [self._row(c) for c in cells_of(start.bits ^ goal.bits)]
        self._levels = levels

    def _row(self, cell: int) -> list[int]:
        row = self._rows.get(cell)
        if row is None:
            row = self._rows[cell] = self.workspace.geodesic_row(cell).tolist()
        return row

    def parts(self, bits: int) -> _ConfigurationParts:
        parts = self._parts.get(bits)
        if parts is None:
            goal = self.goal
            vacate = bits & ~goal.bits
            points = cells_of(bits ^ goal.bits)
            carry = carry_lower_bound(Configuration(self.workspace, bits), goal)
            tree = self._spanning_tree(points)
            parts = _ConfigurationParts(carry, vacate, points, tree, self._cuts(vacate, points))
            self._parts[bits] = parts
        return parts

    def _cuts(self, vacate: int, points: tuple[int, ...]) -> tuple:
        """Per level function, ``(sum_j max(0, |t_j| - 1), phi, runs)``, keeping only those
        that can still beat the best once the robot term (at most one per run level) is in."""
        found = []
        for phi in self._levels:
            events = sorted((phi[p], 1 if vacate >> p & 1 else -1) for p in points)
            runs = []
            base = balance = 0
            previous = events[0][0] if events else 0
            for level, change in events:
                if level > previous and balance:
                    base += (level - previous) * (abs(balance) - 1)
                    runs.append((previous, level, balance))
                balance += change
                previous = level
            if runs:
                found.append((base, sum(high - low for low, high, _ in runs), phi, tuple(runs)))
        if not found:
            return ()
        best = max(base for base, _, _, _ in found)
        return tuple(
            (base, phi, runs)
            for base, spread, phi, runs in found
            if base + spread > best or base == best
        )

    def carry(self, bits: int) -> int:
        return self.parts(bits).carry

    def pickup(self, bits: int, robot: int | None) -> int:
        """The larger of the chain and cut bounds on the remaining pickup distance."""
        parts = self.parts(bits)
        if not parts.points:
            return 0
        if robot is None:
            chain = len(parts.points) // 2 - 1
            return max(chain, max((base for base, _, _ in parts.cuts), default=0))
        chain = len(parts.points) // 2 - 1 + int(not parts.vacate >> robot & 1)
        best = chain
        for base, phi, runs in parts.cuts:
            at = phi[robot]
            extra = 0
            for low, high, balance in runs:
                # Tiles must leave R_j: a robot outside (at > j) walks in first; and mirrored.
                if balance > 0:
                    extra += min(max(at - low, 0), high - low)
                else:
                    extra += min(max(high - max(low, at), 0), high - low)
            if base + extra > best:
                best = base + extra
        return best

    def walk(self, bits: int, robot: int | None) -> int:
        parts = self.parts(bits)
        if robot is None or not parts.points:
            return parts.tree
        row = self._row(robot)
        return parts.tree + min(row[p] for p in parts.points)

    def total(self, bits: int, robot: int | None) -> int:
        return max(self.carry(bits) + self.pickup(bits, robot), self.walk(bits, robot))

    def _spanning_tree(self, points: tuple[int, ...]) -> int:
        """Prim's algorithm on the geodesic distances between ``points``."""
        if len(points) <= 1:
            return 0
        rows = [self._row(p) for p in points]
        outside = list(range(1, len(points)))
        # reach[i]: geodesic from the tree grown so far to points[outside[i]].
        reach = [rows[0][points[i]] for i in outside]
        length = 0
        while outside:
            j = min(range(len(reach)), key=reach.__getitem__)
            length += reach.pop(j)
            row = rows[outside.pop(j)]
            for i, other in enumerate(outside):
                step = row[points[other]]
                if step < reach[i]:
                    reach[i] = step
        return length


def total_lower_bound(problem: Problem, robot: int | None = None) -> int:
    """:meth:`RemainingCostBound.total` from ``S0`` with the robot at ``robot``, computed in
    one vectorised pass (:class:`StartBound`, once per problem: ``Problem.start_bound``): the
    same figure, without the per-state memoisation the exact solver needs."""
    return problem.start_bound.total(robot)


class StartBound:
    """:meth:`RemainingCostBound.total` from the start configuration only, as numpy passes
    over the geodesic distances between the cells of ``X = S0 ^ G`` (and the robot's cell):
    the same chain, cut and walk bounds, the same level functions (rows, columns, geodesic
    distance from each cell of ``X``), evaluated only where they are read."""

    def __init__(self, problem: Problem, batch_cells: int = 4_000_000) -> None:
        workspace = problem.workspace
        self.workspace = workspace
        start, goal = problem.start, problem.goal
        self.points = np.asarray(cells_of(start.bits ^ goal.bits), dtype=np.intp)
        vacate = start.bits & ~goal.bits
        self.vacate = vacate
        self.signs = np.array([1 if vacate >> int(p) & 1 else -1 for p in self.points])
        points = tuple(int(p) for p in self.points)
        self.distances = workspace.geodesic_among(points)
        # Phi rows handled at once: bounds the (phis x points) temporaries.
        self.batch = max(1, batch_cells // max(1, len(points)))
        sources = self.points[self.signs > 0]
        targets = self.points[self.signs < 0]
        index = {int(p): i for i, p in enumerate(self.points)}
        if len(sources):
            weights = self.distances[
                np.ix_([index[int(p)] for p in sources], [index[int(p)] for p in targets])
            ]
            rows, cols = linear_sum_assignment(weights)
            self.carry = int(weights[rows, cols].sum())
        else:
            self.carry = 0
        self.tree = _spanning_tree(self.distances)
        self._totals: dict[int | None, int] = {}

    def total(self, robot: int | None) -> int:
        """The total bound with the robot at ``robot`` (memoised: the cut bound is a pass
        over every level function)."""
        found = self._totals.get(robot)
        if found is None:
            found = self._totals[robot] = max(self.carry + self.pickup(robot), self.walk(robot))
        return found

    def _robot_distances(self, robot: int) -> np.ndarray:
        row = self.workspace.geodesic_row(robot)
        return row[self.points].astype(np.int32)

    def walk(self, robot: int | None) -> int:
        if robot is None or not len(self.points):
            return self.tree
        return self.tree + int(self._robot_distances(robot).min())

    def pickup(self, robot: int | None) -> int:
        count = len(self.points)
        if not count:
            return 0
        chain = count // 2 - 1
        if robot is not None:
            chain += int(not self.vacate >> robot & 1)
        width = self.workspace.width
        levels = [self.points // width, self.points % width]
        at = [robot // width, robot % width] if robot is not None else None
        best = max(chain, self._cuts(np.stack(levels), None if at is None else np.array(at)))
        around = None if robot is None else self._robot_distances(robot)
        for begin in range(0, count, self.batch):
            rows = self.distances[begin : begin + self.batch]
            best = max(
                best, self._cuts(rows, None if around is None else around[begin:][: len(rows)])
            )
        return best

    def _cuts(self, levels: np.ndarray, at: np.ndarray | None) -> int:
        """The best cut bound over the level functions ``levels`` (one row each, read at the
        points) with the robot at level ``at[i]`` of row ``i`` (``None``: no robot)."""
        if levels.size and levels.max() < 2**15:
            levels = levels.astype(np.int16)  # a stable sort of 16-bit ints is a radix sort
        order = np.argsort(levels, axis=1, kind="stable")
        ordered = np.take_along_axis(levels, order, axis=1).astype(np.int64)
        balance = np.cumsum(self.signs[order], axis=1)[:, :-1]
        low, high = ordered[:, :-1], ordered[:, 1:]
        gap = high - low
        active = (gap > 0) & (balance != 0)
        base = np.where(active, gap * (np.abs(balance) - 1), 0).sum(axis=1)
        if at is None:
            return int(base.max())
        robot = at.astype(np.int64)[:, None]
        leaving = np.minimum(np.maximum(robot - low, 0), gap)
        entering = np.minimum(np.maximum(high - np.maximum(low, robot), 0), gap)
        extra = np.where(active, np.where(balance > 0, leaving, entering), 0).sum(axis=1)
        return int((base + extra).max())


def _spanning_tree(distances: np.ndarray) -> int:
    """Prim's algorithm on a symmetric distance matrix (0 for fewer than two points)."""
    count = len(distances)
    if count <= 1:
        return 0
    reach = distances[0].astype(np.int64)
    inside = np.zeros(count, dtype=bool)
    inside[0] = True
    length = 0
    for _ in range(count - 1):
        masked = np.where(inside, np.iinfo(np.int64).max, reach)
        j = int(np.argmin(masked))
        length += int(reach[j])
        inside[j] = True
        np.minimum(reach, distances[j], out=reach)
    return length


def lower_bounds(problem: Problem, robot: int | None = None) -> dict[str, int]:
    """The bounds every plan reports: ``lower_bound`` (carry, the plan format's) and
    ``total_lower_bound`` (on ``total``, never below the carry bound); one
    :class:`StartBound` (the problem's, computed once) gives both."""
    bound = problem.start_bound
    return {"lower_bound": bound.carry, "total_lower_bound": bound.total(robot)}
