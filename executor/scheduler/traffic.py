"""Traffic: robots routed along space-time tracks, and robots making way for each other.

Every robot has a *track* (its cell at every future tick; it holds the last one). A robot plans
its track with space-time A* (paths.py) against the other tracks as reservations. Before the
search a static check (can the goal be reached around the cells where the others will stand
still?) decides whether the way must be cleared first: robots on the way with less urgent work
are asked to step aside, preferring wide places to dead ends and to pickups soon due; a robot
that cannot get out makes the asker back off its way out; a route being cleared is *claimed*,
so less urgent robots may cross it but not stop on it. Robots with nothing to do keep off the
pickups soon due and off the only tile beside a pickup or dropoff soon due. A robot fetching
its next tile does not walk into a narrow passage that a carrier still has to cross.

Cells are the workspace's flat indices.
"""

from __future__ import annotations

from collections.abc import Sequence
from collections.abc import Set as AbstractSet

from tilebots.executor.core.tasks import Task
from tilebots.executor.scheduler.ground import Ground
from tilebots.executor.scheduler.runners import Phase, Runner, priority, stop
from tilebots.executor.scheduler.task_book import TaskBook
from tilebots.executor.search.paths import FOREVER, Reservations, Track, find_track
from tilebots.executor.search.walks import walk
from tilebots.robots.model import ActionKind, Durations


class Traffic:
    """Routes and way-making of the robots ``runners`` on ``ground``."""

    def __init__(
        self,
        ground: Ground,
        runners: Sequence[Runner],
        book: TaskBook,
        durations: Durations,
        search_budget: int,
        *,
        remember_failed: bool = True,
    ) -> None:
        """``remember_failed``: a search that found for certain that there is no track is
        not run again while that holds (:meth:`search`); ``False``: every search runs."""
        self.ground = ground
        self.runners = runners
        self.book = book
        self.durations = durations
        self.search_budget = search_budget
        # Routes robots have asked others to clear, by robot: robots with less urgent work
        # may cross them but not stop on them, or they would be sent off again and again.
        self.claims: dict[int, set[int]] = {}
        self.claims_version = 0
        """Counts the changes of ``claims``, for the scheduler's check that nothing changed."""
        self.searches = 0
        """Counts the space-time searches (their tracks depend on the tick)."""
        self.remember_failed = remember_failed
        self.saved = 0
        """Counts the searches of :attr:`searches` not run again (:meth:`search`)."""
        self.until = FOREVER
        """The scheduler's deadline for a decision that changed nothing: from this tick on
        the robots moving along their tracks could make it come out otherwise (lowered by
        what looks at them, :meth:`crosses_carriers`)."""

    def priority(self, runner: Runner) -> tuple[int, int, int]:
        return priority(runner, len(self.book))

    def kept_clear(self) -> frozenset[int]:
        """Where robots with nothing to do had better not stand: the pickups soon due, and
        the only tile beside a pickup or dropoff soon due or in flight (a robot parked there
        would bar that pick or place); cached until a tile is picked or placed (which is
        when the tasks soon due change)."""
        cache = self.ground.cached()
        found = cache.get("kept clear")
        if found is None:
            book, runners = self.book, self.runners
            found = cache["kept clear"] = frozenset(
                book.upcoming_pickups(len(runners)) | book.sole_stands(self.ground, runners)
            )
        return found

    def dropoff_stands(self, dropoff: int) -> list[int]:
        """Where a carrier to ``dropoff`` heads: the walkable tiles next to it, or, while its
        tile can only be placed once a tile in flight has landed next to it (the pick rule
        allows that, pick_rules.anchored), the walkable tiles next to that tile's dropoff."""
        ground = self.ground
        stands = ground.stands(dropoff)
        if stands:
            return stands
        flying = set(self.book.flying_dropoffs(self.runners))
        seen, frontier = {dropoff}, [dropoff]
        while frontier:
            frontier = [nb for cell in frontier for nb in ground.neighbours[cell] if nb in flying]
            frontier = [cell for cell in frontier if cell not in seen]
            seen.update(frontier)
            found = sorted({stand for cell in frontier for stand in ground.stands(cell)})
            if found:
                return found
        return []

    def stop(self, runner: Runner, tick: int) -> None:
        """Stop ``runner`` where it stands (and the robots whose tracks then meet it)."""
        stop(self.runners, runner, tick)

    def start(self, runner: Runner, tick: int, kind: ActionKind, cell: int, phase: Phase) -> None:
        """``runner`` starts an action on ``cell``: it stands still and gives up its claim."""
        self._unclaim(runner)
        runner.action = (kind, cell)
        runner.busy_until = tick + self.durations.of(kind) - 1
        runner.phase = phase
        runner.track = Track.hold(tick - 1, runner.cell)

    def route(self, runner: Runner, tick: int, goals: dict[int, int]) -> bool:
        """Give ``runner`` a track to the cheapest goal, or make way for it; ``False`` when
        robots standing still bar every way to the goals (timing alone cannot help)."""
        rank = self.priority(runner)
        claimed = [
            cells
            for robot, cells in self.claims.items()
            if robot != runner.robot and self.priority(self.runners[robot]) < rank
        ]
        if claimed:
            goals = {c: v for c, v in goals.items() if not any(c in cells for cells in claimed)}
        if not goals:
            return False
        others = [r for r in self.runners if r is not runner]
        held = frozenset(r.track.final for r in others)
        # Past every other track the other robots stand still: if the goal cannot be reached
        # around their last cells, no timing helps, and the robots in the way must move.
        key = tuple(sorted(goals.items()))
        table = self.ground.table(key, goals, self.durations.move, lasting=True)
        if not self.ground.reaches(runner.cell, goals, held, table, self.durations.move):
            self.clear_way(runner, tick, goals)
            return False
        track = self.search(runner, tick, goals, others, key, True)
        if track is not None:
            runner.track = track
            self._unclaim(runner)
        return True

    def _unclaim(self, runner: Runner) -> None:
        if self.claims.pop(runner.robot, None) is not None:
            self.claims_version += 1

    def search(
        self,
        runner: Runner,
        tick: int,
        goals: dict[int, int],
        others: list[Runner],
        key: object = None,
        lasting: bool = False,
    ) -> Track | None:
        """A space-time search; ``key`` names ``goals`` to reuse their distance table
        (``lasting``: it is made of the goals themselves, see :meth:`Ground.table`).

        A search that found for certain that there is no track finds none later either, as
        long as the tracks, the goals and the walkable tiles stay and the robot could have
        waited on its cell meanwhile (any track from then on is one from now, after the
        wait): such a search is not run again."""
        self.searches += 1
        ground = self.ground
        tracks = [r.track for r in others]
        cache = ground.cached_walks()
        failed = None
        if key is not None and self.remember_failed:
            failed = ("no track", runner.cell, key, lasting, ground.lifted, *tracks)
            until = cache.get(failed)
            if until is not None and tick - 1 < until:
                self.saved += 1
                return None
        reservations = Reservations(tracks, tick - 1)
        step = self.durations.move
        heuristic = None if key is None else ground.table(key, goals, step, lasting)
        track, settled = find_track(
            ground.adjacent,
            ground.mask,
            runner.cell,
            tick - 1,
            goals,
            reservations,
            step,
            self.search_budget,
            heuristic,
        )
        if track is None and settled and failed is not None:
            cache[failed] = reservations.first_taken(runner.cell, tick)
        return track

    def carry_is_clear(self, runner: Runner, task: Task, tick: int) -> bool:
        """Whether, once the tile is picked, the other robots leave the carrier a way to the
        dropoff; if not, they are asked to clear it first, while the tile still gives them
        room (on a structure that the pick turns into a line they could not pass later)."""
        held = frozenset(r.track.final for r in self.runners if r is not runner)
        stuck = self.stuck(runner, tick)
        ground = self.ground
        key = ("carry", runner.cell, task.pickup, task.dropoff, held, stuck, ground.lifted)
        cache = ground.cached_walks()
        if key not in cache:
            step = self.durations.move
            with ground.without(task.pickup):
                targets = self.dropoff_stands(task.dropoff)
                goals = dict.fromkeys(targets, 0)
                # Mostly the table of the carry's cost (Ground.carry_costs) settles it.
                table = ground.table(tuple(sorted(goals.items())), goals, step, lasting=True)
                clear = ground.reaches(runner.cell, goals, held, table, step)
                route = None
                if not clear:
                    route = ground.walk(runner.cell, targets, stuck) or ground.walk(
                        runner.cell, targets
                    )
            cache[key] = (clear, route)
        clear, route = cache[key]
        if route is not None:
            self.clear_route(runner, tick, set(route) | {task.pickup})
        return clear

    def stuck(self, runner: Runner, tick: int) -> frozenset[int]:
        """Where the robots stand that just failed to step aside: a way around them, when
        there is one, is the way to clear (the others in it can make way)."""
        return frozenset(r.cell for r in self.runners if r is not runner and r.stuck_until > tick)

    def clear_way(self, runner: Runner, tick: int, goals: dict[int, int]) -> None:
        """Ask the robots standing on the way (ignoring robots) to step aside."""
        targets = sorted(goals)
        walk_ = self.ground.walk
        route = walk_(runner.cell, targets, self.stuck(runner, tick)) or walk_(runner.cell, targets)
        if route is not None:
            self.clear_route(runner, tick, set(route))

    def clear_route(self, runner: Runner, tick: int, avoid: set[int]) -> None:
        """Robots on ``avoid`` with less urgent work step off it; ``runner`` backs off
        itself to let out one that cannot."""
        if self.claims.get(runner.robot) != avoid:
            self.claims_version += 1
        self.claims[runner.robot] = avoid
        rank = self.priority(runner)
        for other in sorted(self.runners, key=self.priority, reverse=True):
            # Only robots with less urgent work make way; a carrier is never sent off by a
            # robot fetching a later task.
            if other is runner or not other.free(tick) or other.cell not in avoid:
                continue
            if self.priority(other) < rank:
                continue
            moved = self.step_aside(other, tick, avoid, self.kept_clear())
            if not moved:
                self.yield_to(runner, other, tick, avoid)

    def yield_to(self, runner: Runner, blocked: Runner, tick: int, avoid: set[int]) -> None:
        """``blocked`` cannot leave ``runner``'s way because ``runner`` (or a robot behind it)
        is in its way: ``runner`` backs off the walk ``blocked`` would take out of the way."""
        ground = self.ground
        held = {r.track.final for r in self.runners if r is not runner and r is not blocked}
        outside = [c for c in ground.walkable_cells() if c not in avoid]
        escape = walk(ground.adjacent, ground.mask, blocked.cell, outside, held)
        if escape is None or not runner.free(tick):
            return
        if self.step_aside(runner, tick, set(escape), set()):
            # Now that the way out is opening, the blocked robot can plan to take it.
            blocked.stuck_until = 0
            self.step_aside(blocked, tick, avoid, self.kept_clear())

    def step_aside(
        self, runner: Runner, tick: int, avoid: set[int], rather: AbstractSet[int]
    ) -> bool:
        """Move ``runner`` to the nearest tile outside ``avoid``, preferring tiles outside
        ``rather`` (pickups soon due: standing there would only mean stepping aside again)."""
        if runner.stuck_until > tick:
            return False
        ground = self.ground
        penalty = 2 * ground.bits.bit_count() * self.durations.move
        key = ("aside", frozenset(avoid), frozenset(rather), penalty, ground.lifted)
        cache = ground.cached_walks()
        goals = cache.get(key)
        if goals is None:
            # Dead ends and passages trap robots (and dead ends are the leaves picked next):
            # a few steps more to wait where the tiles are wide are worth it.
            narrow = 6 * self.durations.move
            costs = cache.get(("narrow costs", narrow, ground.lifted))
            if costs is None:
                costs = cache["narrow costs", narrow, ground.lifted] = {
                    c: narrow * max(3 - ground.degree(c), 0) for c in ground.walkable_cells()
                }
            goals = cache[key] = {
                c: cost + penalty if c in rather else cost
                for c, cost in costs.items()
                if c not in avoid
            }
        others = [r for r in self.runners if r is not runner]
        track = self.search(runner, tick, goals, others, key=key)
        if track is None:
            runner.stuck_until = tick + 2
            return False
        runner.track = track
        return True

    def crosses_carriers(self, runner: Runner, tick: int, stands: list[int]) -> bool:
        """Whether walking to a stand would take ``runner`` through a narrow passage (tiles
        with at most two walkable neighbours) that a robot carrying a tile still has to cross.

        Robots cannot pass each other there; a robot fetching its next tile waits outside
        until the carrier is through, rather than meet it head-on in the passage. A robot
        that waits on the way of a carrier with less urgent work (which may not send it off,
        :meth:`clear_route`) steps off that way first: the two would wait for each other.
        """
        carriers = [r for r in self.runners if r.in_flight and r is not runner]
        if not carriers:
            return False
        ground = self.ground
        key = ("narrow", runner.cell, tuple(stands), ground.lifted)
        cache = ground.cached_walks()
        narrow = cache.get(key)
        if narrow is None:
            route = ground.walk(runner.cell, stands) or []
            narrow = {c for c in route[1:] if ground.degree(c) <= 2}
            cache[key] = narrow
        if not narrow:
            return False
        crossed = False
        rank = self.priority(runner)
        for carrier in carriers:
            assert carrier.task is not None
            dropoff = self.book.tasks[carrier.task].dropoff
            # A carrier on its way follows its track; one still waiting, its shortest walk.
            track = carrier.track
            if track.end >= tick:
                ahead = track.cells[max(tick - 1 - track.start, 0) :]
            else:
                ahead = ground.walk(carrier.cell, ground.stands(dropoff)) or []
            if narrow.intersection(ahead):
                crossed = True
                if track.end >= tick:
                    # Past its last narrow cell the carrier no longer crosses.
                    cells = track.cells
                    last = next(i for i in range(len(cells) - 1, -1, -1) if cells[i] in narrow)
                    self.until = min(self.until, track.start + last + 2)
                if runner.cell in ahead and self.priority(carrier) > rank:
                    self.step_aside(runner, tick, set(ahead), self.kept_clear())
                    break
        return crossed
