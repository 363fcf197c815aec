"""What one robot may do in a tick (docs/formats.md, "Schedule"): a move onto a tile, a pick of
a free tile while carrying nothing, a place on a free cell while carrying a tile.

:func:`broken_rule` is the one statement of these rules, over what the action's cell holds
(:class:`Target`) and whether the robot carries a tile; :data:`PERMITTED` is the same rules
tabulated, for the hot paths that ask them for every action: the tick rules of rules.py ask
the table and word a refusal with :func:`broken_rule`; the joint search (joint/search.py)
lists a robot's options from it. That the cell is edge-adjacent to the robot's is the robot
model's rule (``robots.model.adjacent``); the rules between the robots of one tick and the
tiles' connectivity are rules.py's and connectivity.py's.
"""

from __future__ import annotations

import enum

from tilebots.robots.model import ActionKind


class Target(enum.IntEnum):
    """What the cell of a robot's action holds, as the robot finds it in the tick."""

    TILE = 0
    """A tile that no robot stands on at the tick's start and no other robot picks."""
    TAKEN = 1
    """A tile that a robot stands on at the tick's start or another robot picks."""
    FREE = 2
    """A free cell (inside the map, no obstacle, no tile) that no other robot places on."""
    BLOCKED = 3
    """An obstacle, a cell outside the map, or a free cell that another robot places on."""


def broken_rule(kind: ActionKind, carries: bool, target: Target) -> str | None:
    """The rule an action of ``kind`` on a cell holding ``target`` breaks, in the words of a
    :class:`~tilebots.executor.check.rules.ScheduleViolation`, or ``None``: it may be done.
    ``carries``: the robot carries a tile at the tick's start."""
    if kind is ActionKind.MOVE:
        return None if target in (Target.TILE, Target.TAKEN) else "no tile there"
    if kind is ActionKind.PICK:
        if carries:
            return "already carries a tile"
        return None if target is Target.TILE else "no free tile to pick"
    if kind is ActionKind.PLACE:
        if not carries:
            return "carries no tile"
        return None if target is Target.FREE else "the cell is not free"
    return None  # a wait needs nothing


KINDS = (ActionKind.MOVE, ActionKind.PICK, ActionKind.PLACE)
"""The actions on a cell, in the order of :data:`PERMITTED`'s entries."""

PERMITTED: tuple[tuple[tuple[ActionKind, ...], ...], ...] = tuple(
    tuple(
        tuple(kind for kind in KINDS if broken_rule(kind, carries, target) is None)
        for target in Target
    )
    for carries in (False, True)
)
"""``PERMITTED[carries][target]``: the actions of :data:`KINDS` that :func:`broken_rule`
permits on a cell holding ``target`` (in :data:`KINDS` order), for a robot that carries a
tile or not."""
