"""Lower bounds on the cost of any valid sequence.

Every tile's carried path is a free-space path, so the carry time is at least the
minimum-weight perfect matching of ``S`` to ``G`` under geodesic distances (GUIDE section 1).
"""

from __future__ import annotations

from scipy.optimize import linear_sum_assignment

from planner.configuration import Configuration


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
