"""Task assignment: which robot does which of the plan's moves, with target swapping.

The :class:`TaskBook` holds the tasks (a relay changes a task's pickup to its relay cell, so
the list is not fixed), which are picked and which done, and the log of assignments. The next
tasks not yet picked go to the nearest robots that carry nothing, by tile distance to the
pickup; this is recomputed whenever a tile is picked or placed, so a robot that becomes free
closer to a pickup takes the task over from one still walking to it (a robot already on its
way keeps it unless another is at least two steps closer).

Cells are the workspace's flat indices.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from tilebots.executor.check.pick_rules import valid_in_order
from tilebots.executor.core.records import Assignment
from tilebots.executor.core.tasks import Task, tasks_of
from tilebots.executor.scheduler.ground import Ground
from tilebots.executor.scheduler.runners import Phase, Runner
from tilebots.executor.search.walks import changed_distances, distances_to
from tilebots.planner.configuration import Configuration, cells_of
from tilebots.planner.move import Move

FAR = 1 << 30
"""The distance of a robot that cannot reach a pickup."""

AROUND_TABLES = 16
"""How many pickups' tile distances the assignment keeps across changes of the tiles."""

AROUND_CHANGES = 8
"""A kept table of tile distances is brought up to date cell by cell over at most this many
changed cells; past that it is computed afresh."""


class TaskBook:
    """The tasks of one scheduling run and who does which."""

    def __init__(self, moves: Sequence[Move], swap_targets: bool = True) -> None:
        self.moves = tuple(moves)
        self.tasks: list[Task] = list(tasks_of(self.moves))
        self.done = [False] * len(self.tasks)
        self.done_count = 0
        self.committed = [False] * len(self.tasks)
        self.next_pick = 0  # the lowest task not yet picked
        self.swap_targets = swap_targets
        self.assignments: list[Assignment] = []
        self.order: list[int] = []
        """The tasks in the order they were picked: a valid move sequence (the invariant)."""
        self.reassign = True
        self._reorder_cache: dict[tuple[int, int], bool] = {}
        # Tile distances from pickups (``_around``) by pickup: the cells they were computed
        # over, as bits, and the table; the most recently used last.
        self._around_tables: dict[int, tuple[int, dict[int, int]]] = {}

    def __len__(self) -> int:
        return len(self.tasks)

    @property
    def finished(self) -> bool:
        return self.done_count == len(self.tasks)

    def commit(self, index: int) -> None:
        """Task ``index`` has been picked (its pick decided; again for a relay tile)."""
        if not self.committed[index]:
            self.order.append(index)
        self.committed[index] = True
        while self.next_pick < len(self.tasks) and self.committed[self.next_pick]:
            self.next_pick += 1

    def complete(self, index: int) -> None:
        """Task ``index``'s tile has been placed at its dropoff."""
        self.done[index] = True
        self.done_count += 1

    def uncommitted(self, count: int) -> list[int]:
        """The first ``count`` tasks not yet picked, in plan order."""
        found: list[int] = []
        index = self.next_pick
        while len(found) < count and index < len(self.tasks):
            if not self.committed[index]:
                found.append(index)
            index += 1
        return found

    def upcoming_pickups(self, robots: int) -> set[int]:
        """The pickups of the next ``robots + 1`` tasks not yet picked."""
        return {self.tasks[i].pickup for i in self.uncommitted(robots + 1)}

    def upcoming_dropoffs(self, robots: int) -> set[int]:
        """The dropoffs of the next ``robots + 1`` tasks not yet picked."""
        return {self.tasks[i].dropoff for i in self.uncommitted(robots + 1)}

    def sole_stands(self, ground: Ground, runners: Sequence[Runner]) -> set[int]:
        """The tiles that are the only walkable tile beside the pickup or the dropoff of a
        task soon due or in flight: a robot idling there would bar that pick or place."""
        cache = ground.cached()
        found = cache.get("sole")
        if found is None:
            found = set()
            soon = [self.tasks[i] for i in self.uncommitted(len(runners) + 1)]
            flying = [self.tasks[r.task] for r in runners if r.in_flight and r.task is not None]
            for task in soon:
                stands = ground.stands(task.pickup)
                if len(stands) == 1:
                    found.add(stands[0])
            for task in (*soon, *flying):
                stands = [c for c in ground.stands(task.dropoff) if c != task.pickup]
                if len(stands) == 1:
                    found.add(stands[0])
            cache["sole"] = found
        return found

    def earlier_pickups(self, task: Task) -> set[int]:
        """The pickups of tasks before ``task`` not yet picked."""
        return {
            self.tasks[i].pickup for i in range(self.next_pick, task.index) if not self.committed[i]
        }

    def flying_dropoffs(self, runners: Sequence[Runner]) -> list[int]:
        """The dropoffs of the tiles in flight (relay tiles resting on the ground included)."""
        return [self.tasks[r.task].dropoff for r in runners if r.in_flight]  # type: ignore[index]

    def landing(self, runners: Sequence[Runner]) -> int:
        """The bits of the cells the tiles in flight will land on."""
        bits = 0
        for cell in self.flying_dropoffs(runners):
            bits |= 1 << cell
        return bits

    def pick_stands(self, task: Task, ground: Ground) -> list[int]:
        """The tiles from which to pick ``task``'s tile, but not one an earlier task is about
        to pick, where there is another."""
        stands = ground.stands(task.pickup)
        earlier = self.earlier_pickups(task)
        preferred = [c for c in stands if c not in earlier]
        return preferred or stands

    def may_jump(self, task: Task, ground: Ground, runners: Sequence[Runner]) -> bool:
        """Whether ``task`` may be picked before earlier tasks not yet picked.

        The scheduler keeps one invariant: the picks made so far, followed by the tasks not yet
        picked in plan order, form a valid move sequence. Moving ``task`` to the front of the
        tasks not yet picked keeps it if ``task`` and then the earlier ones are valid from the
        state all tiles in flight lead to: the set of tiles afterwards is the same as in plan
        order, so every later move stays valid. Only tasks close to the front may jump.
        """
        earlier = [i for i in range(self.next_pick, task.index) if not self.committed[i]]
        if len(earlier) > len(runners):
            return False
        key = (task.index, ground.version)
        cached = self._reorder_cache.get(key)
        if cached is not None:
            return cached
        config = Configuration(ground.workspace, ground.walkable | self.landing(runners))
        ok = valid_in_order(config, [self.moves[i] for i in (task.index, *earlier)])
        if len(self._reorder_cache) > 4096:
            self._reorder_cache.clear()
        self._reorder_cache[key] = ok
        return ok

    def assign(
        self,
        tick: int,
        runners: Sequence[Runner],
        active: int,
        ground: Ground,
        stop: Callable[[Runner, int], None],
    ) -> None:
        """Hand the next tasks not yet picked to the nearest robots not carrying, for
        ``active`` robots acting on tasks at most; a robot whose walk led to its old task is
        stopped (``stop``)."""
        self.reassign = False
        flying = sum(r.in_flight for r in runners)
        slots = max(active - flying, 0)
        upcoming = self.uncommitted(slots)
        # A robot coming to take a relayed tile over is spoken for.
        candidates = [
            r for r in runners if r.phase in (Phase.IDLE, Phase.FETCHING) and r.meeting is None
        ]
        # Distances reach across tiles still in flight: they will be there when it matters.
        landing = self.flying_dropoffs(runners)
        chosen: dict[int, int] = {}
        for index in upcoming:
            if not candidates:
                break
            if len(candidates) == 1:
                best = candidates[0]  # no distances needed to choose
            else:
                around = self._around(self.tasks[index].pickup, ground, landing)
                best = min(candidates, key=self._cost(index, around))
            candidates.remove(best)
            chosen[best.robot] = index
        for runner in runners:
            if runner.phase not in (Phase.IDLE, Phase.FETCHING) or runner.meeting is not None:
                continue
            task = chosen.get(runner.robot)
            if task == runner.task:
                continue
            runner.task = task
            runner.phase = Phase.IDLE if task is None else Phase.FETCHING
            if task is not None:
                self._log(tick, runner, task, ground)
            if runner.action is None and runner.track.end >= tick:
                stop(runner, tick)  # its walk led to the old task

    def _around(self, pickup: int, ground: Ground, landing: Sequence[int]) -> dict[int, int]:
        """Tile distances (one per step) from ``pickup`` over the walkable tiles, the cells
        the tiles in flight land on and the pickup: kept across the changes of those cells
        while they are local (``walks.changed_distances``; a place leaves them as they
        are: its cell was a landing one)."""
        bits = ground.walkable | 1 << pickup
        for cell in landing:
            bits |= 1 << cell
        walkable = bytearray(ground.mask)
        for cell in (*landing, pickup):
            walkable[cell] = 1
        kept = self._around_tables.pop(pickup, None)
        table = None
        if kept is not None:
            before, table = kept
            changed = cells_of(before ^ bits)
            if len(changed) > AROUND_CHANGES:
                table = None
            elif changed:
                # Cell by cell from the cells before to the cells now.
                for cell in changed:
                    walkable[cell] ^= 1
                goals = {pickup: 0}
                for cell in changed:
                    walkable[cell] ^= 1
                    table = changed_distances(ground.neighbours, walkable, goals, 1, table, cell)
                    if table is None:
                        break
                for cell in changed:
                    walkable[cell] = bits >> cell & 1  # the cells now, where it broke off
        if table is None:
            table = distances_to(ground.neighbours, walkable, {pickup: 0}, 1)
        self._around_tables[pickup] = (bits, table)  # the most recently used last
        if len(self._around_tables) > AROUND_TABLES:
            del self._around_tables[next(iter(self._around_tables))]
        return table

    def _cost(self, index: int, around: dict[int, int]) -> Callable[[Runner], tuple[int, int]]:
        """How well a robot suits task ``index`` (``around``: tile distances to its pickup)."""

        def cost(runner: Runner) -> tuple[int, int]:
            if runner.passed == index:
                return (1 << 31, runner.robot)
            keep = runner.task == index
            if not self.swap_targets:
                return (0 if keep else 1, around.get(runner.cell, FAR))
            # A robot already on its way keeps the task unless another is clearly closer.
            return (around.get(runner.cell, FAR) - (2 if keep else 0), runner.robot)

        return cost

    def give(
        self,
        runner: Runner,
        index: int,
        phase: Phase,
        tick: int,
        ground: Ground,
        stop: Callable[[Runner, int], None],
    ) -> None:
        """``runner`` takes task ``index`` over, to fetch or collect (``phase``) its tile."""
        runner.task = index  # a task it was fetching goes back to the others
        runner.phase = phase
        runner.blocked = 0
        self.reassign = True
        self._log(tick, runner, index, ground)
        if runner.track.end >= tick:
            stop(runner, tick)

    def _log(self, tick: int, runner: Runner, index: int, ground: Ground) -> None:
        cell = ground.workspace.cell
        task = self.tasks[index]
        self.assignments.append(
            Assignment(tick, runner.robot, index, cell(task.pickup), cell(task.dropoff))
        )
