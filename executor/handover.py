"""Fewer following moves at no cost in ticks: a robot that enters a cell on the tick another
leaves it is safe only in perfect lockstep (physical robots cannot share a cell even for part
of a step), so the dependency graph serialises it, and asynchronous execution pays for it
(docs/executor.md, "Asynchronous execution").

:func:`without_following` goes through the schedule tick by tick; at a following move it
puts the entering robot's actions off by one tick up to its next idle wait (a wait that is not
the first tick of a longer action), where that wait is at most ``reach`` ticks on and the
actions put off hold no pick (so the order the tiles are first picked in, the scheduling's
``order``, stays). The shifted ticks are replayed by the tick rules from the world before
them and the change kept only where they hold and have fewer following moves; after the
robot's wait the world is the same as before, so the rest of the schedule holds as it did.
The makespan never changes. Schedules of more than :data:`LONGEST` ticks are left alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from tilebots.executor.check.rules import ScheduleViolation, World, step
from tilebots.executor.core.records import Scheduling
from tilebots.robots.model import Action, ActionKind, Durations

REACH = 8
"""How many ticks on the entering robot's idle wait may be."""
LONGEST = 5_000
"""Schedules of more ticks are left as they are: the pass replays every tick (about 20 us a
tick), and on the longest plans the scheduling time is what counts."""


def following_entries(world: World, actions: Sequence[Action]) -> list[int]:
    """The robots of ``actions`` that step onto, or pick, a cell another robot leaves on
    this tick (what the dependency graph counts as following moves)."""
    leaving = {world.robots[a.robot].cell for a in actions if a.kind is ActionKind.MOVE}
    return [
        a.robot
        for a in actions
        if a.kind in _ENTERING and a.cell in leaving and a.cell != world.robots[a.robot].cell
    ]


_ENTERING = (ActionKind.MOVE, ActionKind.PICK)


def without_following(
    world: World, scheduling: Scheduling, durations: Durations, reach: int = REACH
) -> tuple[Scheduling, int, int]:
    """``scheduling`` (robots in ``world`` before its first tick) with following moves put
    off where that costs nothing; also the following moves before and after."""
    before = count_following(world, scheduling.ticks)
    if not before:
        return scheduling, 0, 0
    handover = _Handover([list(tick) for tick in scheduling.ticks], [world], durations, reach)
    ticks, worlds = handover.ticks, handover.worlds
    for index in range(len(ticks)):
        for robot in following_entries(worlds[index], ticks[index]):
            if robot not in following_entries(worlds[index], ticks[index]):
                continue  # an earlier change of this tick took care of it
            if not handover.put_off(index, robot):
                handover.bring_forward(index, robot)
        worlds.append(step(worlds[index], index + 1, ticks[index], connected=True))
    after = sum(len(following_entries(worlds[k], ticks[k])) for k in range(len(ticks)))
    if after >= before:
        return scheduling, before, before
    return replace(scheduling, ticks=tuple(tuple(t) for t in ticks)), before, after


def count_following(world: World, ticks: Sequence[Sequence[Action]]) -> int:
    """The following moves of ``ticks`` from ``world`` on."""
    count = 0
    for index, actions in enumerate(ticks):
        count += len(following_entries(world, actions))
        world = step(world, index + 1, actions, connected=True)
    return count


@dataclass
class _Handover:
    """The pass's state: the ticks as changed so far, and ``worlds[k]``, the world before
    tick ``k`` (0-based) for the ticks done."""

    ticks: list[list[Action]]
    worlds: list[World]
    durations: Durations
    reach: int

    def put_off(self, index: int, robot: int) -> bool:
        """Put the entering ``robot``'s actions from tick ``index`` off by one tick up to
        its next idle wait, where the tick rules and fewer following moves allow."""
        end = min(len(self.ticks), index + self.reach + 1)
        idle = next((w for w in range(index + 1, end) if self.idle(w, robot)), None)
        return idle is not None and self.shifted(self.worlds[index], index, idle, robot, True)

    def bring_forward(self, index: int, robot: int) -> bool:
        """Bring the actions of the robot that ``robot`` follows forward by one tick, from its
        last idle wait before tick ``index`` up to its exit, where the rules and fewer
        following moves allow (the worlds of the ticks changed are brought up to date)."""
        worlds, ticks = self.worlds, self.ticks
        target = ticks[index][robot].cell
        leaving = next(r.robot for r in worlds[index].robots if r.cell == target)
        start = max(0, index - self.reach)
        idle = next((w for w in range(index - 1, start - 1, -1) if self.idle(w, leaving)), None)
        if idle is None or not self.shifted(worlds[idle], idle, index, leaving, False):
            return False
        for k in range(idle, index):
            worlds[k + 1] = step(worlds[k], k + 1, ticks[k], connected=True)
        return True

    def shifted(self, world: World, first: int, last: int, robot: int, later: bool) -> bool:
        """Move ``robot``'s actions of ticks ``first..last`` (``world`` before ``first``)
        round by one: the wait at ``last`` to ``first`` (``later``) or the wait at ``first``
        to ``last``; kept where the block holds no pick, the rules hold and the window has
        fewer following moves. Whether it was kept."""
        ticks = self.ticks
        column = [ticks[k][robot] for k in range(first, last + 1)]
        turned = [column[-1], *column[:-1]] if later else [*column[1:], column[0]]
        if any(a.kind is ActionKind.PICK for a in column):
            return False
        window = [list(ticks[k]) for k in range(first, last + 1)]
        shifted = [list(tick) for tick in window]
        for offset, action in enumerate(turned):
            shifted[offset][robot] = action
        if _following_in(world, shifted, first) >= _following_in(world, window, first):
            return False
        ticks[first : last + 1] = shifted
        return True

    def idle(self, at: int, robot: int) -> bool:
        """Whether ``robot`` waits on tick ``at`` and the wait is not the first tick of a
        longer action after it."""
        ticks, durations = self.ticks, self.durations
        if ticks[at][robot].kind is not ActionKind.WAIT:
            return False
        for later in range(at + 1, min(len(ticks), at + durations.longest)):
            action = ticks[later][robot]
            if action.kind is not ActionKind.WAIT:
                return later - durations.of(action.kind) + 1 > at
        return True


def _following_in(world: World, window: list[list[Action]], index: int) -> float:
    """The following moves of the ticks ``window`` from tick ``index`` on (0-based), or
    infinity where they break a rule."""
    count = 0
    try:
        for offset, actions in enumerate(window):
            count += len(following_entries(world, actions))
            world = step(world, index + offset + 1, actions, connected=True)
    except ScheduleViolation:
        return float("inf")
    return count
