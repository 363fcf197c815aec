"""Plans made backwards: a plan from ``G`` to ``S0``, its moves reversed, is a plan from
``S0`` to ``G`` that takes its moves from the other end.

*Why it is valid.* Let the backward plan go ``T_0 = G, T_1, ..., T_m = S0`` by moves
``(P_i, D_i)``: ``T_{i+1} = T_i - P_i + D_i``. Forwards, from ``T_{i+1}`` the move ``(D_i, P_i)``
leads to ``T_i``: ``D_i`` is a leaf of ``T_{i+1}`` (``T_{i+1} - D_i = T_i - P_i``, connected
since ``P_i`` was a leaf of ``T_i``); ``P_i`` is free, inside the workspace and not in
``T_{i+1}`` (``P_i`` is not ``D_i``); and ``P_i`` touches ``T_i - P_i`` (``T_i`` is connected
and has at least two tiles). So the reversed sequence is valid from ``T_m = S0`` to ``G``.

GLC grows the goal from one side and takes its tiles where the start is farthest from it; the
reversed plan of the reversed problem does the mirror image (the last tiles placed are those
GLC would pick first), so several robots may find their moves in other places.
"""

from __future__ import annotations

from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem


def backwards(problem: Problem) -> Problem:
    """``G -> S0`` in the same workspace, the robot nowhere (a plan for it is reversed)."""
    return Problem(f"{problem.name} (backwards)", problem.workspace, problem.goal, problem.start)


def reversed_plan(plan: Plan) -> Plan:
    """The moves of a plan for :func:`backwards` ``(problem)`` as a plan for ``problem``."""
    return Plan(tuple(Move(m.dropoff, m.pickup) for m in reversed(plan.moves)))
