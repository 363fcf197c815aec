"""The joint search: an exact, budgeted search over the joint states of several robots, for
the cases where the scheduler's one-robot-at-a-time planning stalls (docs/executor.md,
"Joint search").

A joint state holds every robot's cell, whether it carries a tile and how many ticks it has
waited in a row (an action of ``d`` ticks needs ``d - 1`` waits before it, the schedule
format's convention), the tiles on the ground, how many of the remaining moves have been
started, the dropoffs of the tiles in flight, and the tiles in flight resting on the ground
(relay tiles). Each tick every robot that is not frozen waits, moves to a neighbouring tile,
picks or places, under the tick rules (docs/formats.md, "Schedule"):

- the moves start in the given order: a pick of a new tile is one at the pickup of the next
  moves not yet started (several in one tick in order);
- a carrier places on the dropoff of any tile in flight (tiles are identical, so which robot
  carries which one does not matter), or, as a relay, on any free cell that is no dropoff of
  a move not yet started; any robot may pick a relay tile again and carry it on;
- after the picks the tiles are connected, at the end of the tick too, robots stand on tiles,
  no two share a cell and none swap.

The rules are the tick rules' own (executor/check/): a robot's options are those that
check/actions.py permits (:data:`PERMITTED`), and the tiles stay one piece as
check/connectivity.py says (a :class:`FloodGround` of masks). Only the rules between the
robots of a tick (no two pick one tile or place on one cell, none ends where another ends or
picks, none swap) are checked here, on bit masks as the joint choices are built: a fast form
of those of check/rules.py, whose :class:`TickRules` replays every schedule found.

The search is A* on the ticks (the heuristic: the work left shared among the robots), with
states that differ only in which robot is where counted once. It either finds a schedule, or
explores every state reachable under these rules (then no schedule exists that starts the
moves in this order), or stops at its budget of states. Every schedule it finds goes through
the tick rules' check like any other (planning.py). Where the scheduler and the front
door call it: rescue.py.
"""

from __future__ import annotations

import enum
import heapq
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations, count

from tilebots.executor.check.actions import PERMITTED, Target
from tilebots.executor.check.connectivity import (
    FloodGround,
    picks_keep_connected,
    places_keep_connected,
)
from tilebots.planner.configuration import cells_of
from tilebots.planner.move import Move
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import UNIT_DURATIONS, Action, ActionKind, Durations


class JointStatus(enum.Enum):
    FOUND = "found"
    NONE = "none"
    """Every state reachable under the search's rules was explored: no schedule exists."""
    BUDGET = "budget"
    """The budget of states was spent before a schedule was found."""


@dataclass(frozen=True)
class Situation:
    """Where a joint search starts (flat cells).

    ``cells``, ``carrying`` and ``waited`` are per robot (``waited``: waits in a row just
    before); ``tiles`` is the mask of the tiles on the ground; ``moves`` are the moves still
    to start, in the order they must start; ``dropoffs`` the mask of the dropoffs of the tiles
    in flight (carried or resting); ``resting`` the mask of the relay tiles on the ground.
    """

    cells: tuple[int, ...]
    carrying: tuple[bool, ...]
    waited: tuple[int, ...]
    tiles: int
    moves: tuple[Move, ...]
    dropoffs: int = 0
    resting: int = 0


@dataclass(frozen=True)
class JointResult:
    """What a joint search found: ``ticks`` (actions with ``(row, col)`` cells) only when
    FOUND; ``states`` is how many distinct states it reached; ``started`` how many of the
    situation's moves the found ticks start."""

    status: JointStatus
    ticks: tuple[tuple[Action, ...], ...]
    states: int
    started: int = 0
    starts: tuple[int, ...] = ()
    """The robots' cells before the found ticks (flat): the situation's, or those chosen."""
    cells: tuple[int, ...] = ()
    """The robots' cells after the found ticks (flat)."""
    tiles: int = 0
    """The tiles after the found ticks (mask)."""


def start_situation(tiles: int, starts: Sequence[int], moves: Sequence[Move]) -> Situation:
    """Robots on ``starts`` carrying nothing, before the first tick; every move to do."""
    robots = len(starts)
    return Situation(tuple(starts), (False,) * robots, (0,) * robots, tiles, tuple(moves))


def situation_after(
    workspace: Workspace,
    tiles: int,
    starts: Sequence[int],
    moves: Sequence[Move],
    ticks: Sequence[Sequence[Action]],
) -> tuple[Situation, tuple[int, ...]]:
    """The situation after ``ticks`` of a schedule of ``moves`` from ``tiles`` (a valid one:
    the scheduler's), with the indices of the moves started, in the order they started
    (:func:`situation_from` the start).
    """
    return situation_from(workspace, start_situation(tiles, starts, moves), ticks)


def situation_from(
    workspace: Workspace, start: Situation, ticks: Sequence[Sequence[Action]]
) -> tuple[Situation, tuple[int, ...]]:
    """The situation after ``ticks`` from ``start``, with the indices of its moves started,
    in the order they started.

    A pick on a resting relay tile takes it up again; any other pick starts the first move not
    yet started whose pickup it is; a place on the dropoff of a tile in flight lands it, any
    other place is a relay.
    """
    index = workspace.index
    moves = start.moves
    cells = list(start.cells)
    carrying = list(start.carrying)
    waited = list(start.waited)
    waiting = list(range(len(moves)))
    started: list[int] = []
    tiles, dropoffs, resting = start.tiles, start.dropoffs, start.resting
    for tick in ticks:
        fresh = 0  # the tiles of new moves picked this tick: they start in plan order
        for action in tick:
            robot = action.robot
            if action.kind is ActionKind.WAIT:
                waited[robot] += 1
                continue
            waited[robot] = 0
            assert action.cell is not None
            cell = index(action.cell)
            bit = 1 << cell
            if action.kind is ActionKind.MOVE:
                cells[robot] = cell
            elif action.kind is ActionKind.PICK:
                carrying[robot] = True
                tiles &= ~bit
                if resting & bit:
                    resting &= ~bit
                else:
                    fresh |= bit
            else:
                carrying[robot] = False
                tiles |= bit
                if dropoffs & bit:
                    dropoffs &= ~bit
                else:
                    resting |= bit
        for move in list(waiting):
            bit = 1 << moves[move].pickup
            if fresh & bit:
                fresh &= ~bit
                waiting.remove(move)
                started.append(move)
                dropoffs |= 1 << moves[move].dropoff
    situation = Situation(
        tuple(cells),
        tuple(carrying),
        tuple(waited),
        tiles,
        tuple(moves[m] for m in waiting),
        dropoffs,
        resting,
    )
    return situation, tuple(started)


WEIGHT = 4
"""How much the estimate of the ticks left counts against the ticks so far: above 1 the
search finds a schedule sooner, not always the shortest (it is compared with the scheduler's
anyway, and where the scheduler found none any schedule is a gain)."""


# Options of one robot in one tick: (kind, target cell, offset of the new move it starts or
# -1); kinds as small ints for speed.
_WAIT, _MOVE, _PICK_NEW, _PICK_RELAY, _PLACE, _RELAY = range(6)

# The rules' actions and targets (check/actions.py), bound once: an enum's members are slow to
# look up for every option.
_MOVE_KIND, _PICK_KIND = ActionKind.MOVE, ActionKind.PICK
_TILE, _TAKEN, _FREE = Target.TILE, Target.TAKEN, Target.FREE


def joint_search(
    workspace: Workspace,
    situation: Situation,
    durations: Durations = UNIT_DURATIONS,
    budget: int = 20_000,
    frozen: frozenset[int] = frozenset(),
    until: int | None = None,
    starts: Sequence[int] | None = None,
    shorter_than: int | None = None,
) -> JointResult:
    """A schedule from ``situation`` until ``until`` of its moves (``None``: all) have started
    and every tile in flight is placed, with the robots of ``frozen`` only waiting; at most
    ``budget`` distinct states. With ``starts`` (tiles, carrying nothing) the robots may start
    on any of those instead of the situation's cells.

    With ``shorter_than`` only schedules of fewer ticks are of use (the caller has one that
    long): a state whose ticks so far plus the estimate (a lower bound of the ticks left)
    reach it leads to none, so it is not searched on, and ``NONE`` then means "none shorter".
    A schedule the search finds without the bound it also finds with it."""
    moves = situation.moves
    goal_started = len(moves) if until is None else until
    robots = len(situation.cells)
    neighbours = workspace.neighbours
    ground = FloodGround(workspace)
    # Every tick the search takes keeps the tiles one piece: if the start's are, every state's are.
    joined = ground.connected(situation.tiles)
    wait_cap = durations.longest - 1
    need_move, need_pick, need_place = durations.move - 1, durations.pick - 1, durations.place - 1
    # Dropoffs of the moves from the i-th on: no relay tile may rest there.
    later_dropoffs = [0] * (len(moves) + 1)
    for i in range(len(moves) - 1, -1, -1):
        later_dropoffs[i] = later_dropoffs[i + 1] | 1 << moves[i].dropoff
    width = workspace.width

    def distance(a: int, b: int) -> int:
        return abs(a // width - b // width) + abs(a % width - b % width)

    unit = (durations.pick + durations.place, durations.move)
    move_work = [unit[0] + unit[1] * max(distance(m.pickup, m.dropoff) - 2, 0) for m in moves]
    work_from = [0] * (len(moves) + 1)
    for i in range(len(moves) - 1, -1, -1):
        work_from[i] = work_from[i + 1] + move_work[i]
    acting = [r for r in range(robots) if r not in frozen] or [0]

    def estimate(cells, carrying, started, dropoffs, resting) -> int:
        """A lower bound of the ticks left if the acting robots shared the work evenly."""
        targets = cells_of(dropoffs)
        work = work_from[started] - work_from[goal_started] if started < goal_started else 0
        longest = 0
        for cell, carries in zip(cells, carrying, strict=True):
            if carries:
                near = min(distance(cell, t) for t in targets) if targets else 1
                own = durations.place + durations.move * max(near - 1, 0)
                work += own
                longest = max(longest, own)
        for cell in cells_of(resting):
            near = min(distance(cell, t) for t in targets) if targets else 2
            work += unit[0] + unit[1] * max(near - 2, 0)
        return max(-(-work // len(acting)), longest)

    def options(r, here, carries, ready, tiles, standing, started, dropoffs, resting) -> list:
        """Robot ``r``'s options this tick, with what each adds to a joint choice: (kind,
        target, cell it ends on, pick, place, landing, relay tile taken, new move's offset,
        dropoff added, carries after)."""
        here_bit = 1 << here
        own: list[tuple] = [(_WAIT, here, here_bit, 0, 0, 0, 0, 0, 0, carries)]
        if r in frozen:
            return own
        permitted = PERMITTED[carries]
        for nb in neighbours[here]:
            bit = 1 << nb
            # What the cell holds at the tick's start (the workspace's neighbours are free
            # cells); the robots' picks and places among themselves are the joint choice's.
            target = (_TAKEN if standing & bit else _TILE) if tiles & bit else _FREE
            for kind in permitted[target]:
                if kind is _MOVE_KIND:
                    if ready >= need_move:
                        own.append((_MOVE, nb, bit, 0, 0, 0, 0, 0, 0, carries))
                elif kind is _PICK_KIND:
                    if ready < need_pick:
                        continue
                    if resting & bit:
                        own.append((_PICK_RELAY, nb, here_bit, bit, 0, 0, bit, 0, 0, True))
                        continue
                    for offset in range(min(robots, goal_started - started)):
                        move = moves[started + offset]
                        if move.pickup == nb:
                            new = 1 << move.dropoff
                            option = (_PICK_NEW, nb, here_bit, bit, 0, 0, 0, 1 << offset, new)
                            own.append((*option, True))
                            break
                elif ready >= need_place:
                    if dropoffs & bit:
                        own.append((_PLACE, nb, here_bit, 0, bit, bit, 0, 0, 0, False))
                    elif not later_dropoffs[started] & bit:
                        own.append((_RELAY, nb, here_bit, 0, bit, 0, 0, 0, 0, False))
        return own

    start = (
        situation.cells,
        situation.carrying,
        tuple(min(w, wait_cap) for w in situation.waited),
        situation.tiles,
        0,
        situation.dropoffs,
        situation.resting,
    )

    def key(cells, carrying, waited, rest) -> tuple:
        # Robots are alike: which one stands where does not matter (frozen ones never move,
        # so their cells tell them apart), hence cell masks.
        ends = carried = 0
        for cell, carries in zip(cells, carrying, strict=True):
            ends |= 1 << cell
            if carries:
                carried |= 1 << cell
        timing = tuple(sorted(zip(cells, waited, strict=True))) if wait_cap else ()
        return (ends, carried, timing, *rest)

    # Several roots when the starts are free to choose: robots are alike, so every set of
    # distinct start tiles (the robots on them in ascending order) is one root.
    roots = [start[0]] if starts is None else list(combinations(sorted(starts), robots))
    seen: set[tuple] = set()
    states: list[tuple] = []
    parents: list[int] = []
    actions: list[tuple[tuple[int, int], ...]] = []
    tie = count()
    heap = []
    for cells in roots:
        root = (cells, *start[1:])
        identity = key(cells, start[1], start[2], start[3:])
        if identity in seen:
            continue
        seen.add(identity)
        states.append(root)
        parents.append(-1)
        actions.append(())
        heapq.heappush(heap, (estimate(*_summary(root)), 0, next(tie), len(states) - 1))

    while heap:
        _, negative_g, _, node = heapq.heappop(heap)
        state = states[node]
        cells, carrying, waited, tiles, started, dropoffs, resting = state
        if started >= goal_started and not dropoffs:
            first = node
            while parents[first] >= 0:
                first = parents[first]
            return JointResult(
                JointStatus.FOUND,
                _ticks(workspace, node, parents, actions),
                len(seen),
                started,
                states[first][0],
                cells,
                tiles,
            )
        standing = loaded = 0
        for cell, carries in zip(cells, carrying, strict=True):
            standing |= 1 << cell
            if carries:
                loaded |= 1 << cell
        who = {cell: r for r, cell in enumerate(cells)}
        # Partial joint choices, robot by robot: the masks of the cells the robots so far end
        # on, pick, place (on a dropoff / as a relay), take up again (relay tiles), the new
        # moves they start, the dropoffs those add, the cells of carriers at the end, and
        # the choice itself.
        partial = [(0, 0, 0, 0, 0, 0, 0, 0, ())]
        last = robots - 1
        for r in range(last):
            here = cells[r]
            own = options(
                r, here, carrying[r], waited[r], tiles, standing, started, dropoffs, resting
            )
            grown = []
            for ends, picks, places, lands, taken, offsets, adds, carried, choice in partial:
                for kind, target, end, pick, place, land, take, offset, add, after in own:
                    if ends & end or picks & pick or places & place or offsets & offset:
                        continue
                    if kind == _MOVE:
                        other = who.get(target)
                        if other is not None and other < r and choice[other] == (_MOVE, here):
                            continue  # the two would swap cells
                    grown.append(
                        (
                            ends | end,
                            picks | pick,
                            places | place,
                            lands | land,
                            taken | take,
                            offsets | offset,
                            adds | add,
                            carried | (end if after else 0),
                            (*choice, (kind, target)),
                        )
                    )
            partial = grown
        # The last robot's options complete the joint choices: each one is checked as it is
        # made (most lead to a state seen before, so nothing more is built for those).
        here = cells[last]
        own = options(
            last, here, carrying[last], waited[last], tiles, standing, started, dropoffs, resting
        )
        g = -negative_g + 1
        for ends0, picks0, places0, lands0, taken0, offsets0, adds0, carried0, choice0 in partial:
            for kind, target, end, pick, place, land, take, offset, add, after in own:
                if ends0 & end or picks0 & pick or places0 & place or offsets0 & offset:
                    continue
                if kind == _MOVE:
                    other = who.get(target)
                    if other is not None and other < last and choice0[other] == (_MOVE, here):
                        continue  # the two would swap cells
                offsets = offsets0 | offset
                if offsets & (offsets + 1):
                    continue  # the new moves must be the next ones, none left out
                ends, picks = ends0 | end, picks0 | pick
                if ends & picks:
                    continue  # a robot walks onto a tile being picked
                places = places0 | place
                carried = carried0 | (end if after else 0)
                if not (picks or places or wait_cap) and ends == standing and carried == loaded:
                    continue  # the same state (robots are alike)
                lands = lands0 | land
                after_picks = tiles & ~picks
                after_places = after_picks | places
                if wait_cap:
                    choice = (*choice0, (kind, target))
                    new_cells = _cells_after(cells, choice)
                    new_waited = tuple(
                        min(waited[r] + 1, wait_cap) if kind == _WAIT else 0
                        for r, (kind, _) in enumerate(choice)
                    )
                    timing = tuple(sorted(zip(new_cells, new_waited, strict=True)))
                else:
                    new_waited, timing = waited, ()
                identity = (
                    ends,
                    carried,
                    timing,
                    after_places,
                    started + offsets.bit_length(),
                    (dropoffs & ~lands) | adds0 | add,
                    (resting & ~(taken0 | take)) | (places & ~lands),
                )
                if identity in seen:
                    continue
                # No look round a single pick: most picks tried here part the tiles, which only
                # a search tells, and the flood of a few tiles is quick.
                if picks and not picks_keep_connected(ground, after_picks, picks, False):
                    continue
                # The tiles after the picks are one piece: the check above found them so, or
                # there were none, and every state's are when the start's are.
                if places and not places_keep_connected(
                    ground, after_picks, after_places, places, bool(picks) or joined
                ):
                    continue
                if len(seen) >= budget:
                    return JointResult(JointStatus.BUDGET, (), len(seen))
                seen.add(identity)
                if not wait_cap:
                    choice = (*choice0, (kind, target))
                    new_cells = _cells_after(cells, choice)
                new_carrying = tuple(bool(carried >> cell & 1) for cell in new_cells)
                successor = (new_cells, new_carrying, new_waited, *identity[3:])
                left = estimate(*_summary(successor))
                if shorter_than is not None and g + left >= shorter_than:
                    continue  # it stays seen: reached again, it is skipped, as before
                states.append(successor)
                parents.append(node)
                actions.append(choice)
                f = g + WEIGHT * left
                heapq.heappush(heap, (f, -g, next(tie), len(states) - 1))
    return JointResult(JointStatus.NONE, (), len(seen))


def _cells_after(cells: tuple[int, ...], choice: tuple) -> tuple[int, ...]:
    """The robots' cells after a joint choice: a robot that moves ends on its target."""
    return tuple(target if kind == _MOVE else cells[r] for r, (kind, target) in enumerate(choice))


def _summary(state: tuple) -> tuple:
    cells, carrying, _, _, started, dropoffs, resting = state
    return cells, carrying, started, dropoffs, resting


def _ticks(workspace: Workspace, node: int, parents: list[int], actions: list) -> tuple:
    """The ticks from the start to ``node``, as actions on ``(row, col)`` cells."""
    kinds = {
        _MOVE: ActionKind.MOVE,
        _PICK_NEW: ActionKind.PICK,
        _PICK_RELAY: ActionKind.PICK,
        _PLACE: ActionKind.PLACE,
        _RELAY: ActionKind.PLACE,
    }
    ticks = []
    while parents[node] >= 0:
        tick = []
        for robot, (kind, target) in enumerate(actions[node]):
            if kind == _WAIT:
                tick.append(Action.wait(robot))
            else:
                tick.append(Action(robot, kinds[kind], workspace.cell(target)))
        ticks.append(tuple(tick))
        node = parents[node]
    return tuple(reversed(ticks))
