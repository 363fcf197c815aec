"""Relays (docs/executor.md, "Relays"): a carrier barred for good by a robot that cannot make
way puts its tile down on a free cell beside it, and that robot picks it and carries it on, so
robots get past each other on lines of tiles.

A relay tile is a tile in flight resting on the ground (``Ground.resting``): on the ground, so
the ground stays connected with it, but never walkable. Also here: a robot whose way to a tile
is barred by a robot that can reach the tile itself passes the task on to it, and when no relay
is possible the first robot on the way is pushed on along it, which leaves room behind it.

Cells are the workspace's flat indices.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from tilebots.executor.scheduler.ground import Ground
from tilebots.executor.scheduler.runners import Meeting, Phase, Relay, Runner
from tilebots.executor.scheduler.task_book import FAR, TaskBook
from tilebots.executor.scheduler.traffic import Traffic
from tilebots.planner.configuration import tile_distances
from tilebots.robots.model import ActionKind


class Relays:
    """The relays of one scheduling run; ``patience``: ticks blocked before giving up on a
    way (the relay patience)."""

    def __init__(
        self,
        ground: Ground,
        runners: Sequence[Runner],
        book: TaskBook,
        traffic: Traffic,
        patience: int,
    ) -> None:
        self.ground = ground
        self.runners = runners
        self.book = book
        self.traffic = traffic
        self.patience = patience
        # The robot each relaying robot hands its tile to, by relaying robot.
        self.handovers: dict[int, int] = {}
        self.count = 0
        self.relayed: set[int] = set()  # tasks relayed at least once
        # Relay tiles meant for a robot still placing its own tile when they were put down:
        # that robot and the tick, by task. The robot that put the tile down holds the task
        # meanwhile (so the tile stays in flight) and hands it over once the other is free.
        self.promised: dict[int, tuple[int, int]] = {}

    def _taken(self) -> set[int]:
        """Cells where a tile in flight or resting lands, or rests."""
        return {*self.ground.resting.values(), *self.book.flying_dropoffs(self.runners)}

    def plan(self, runner: Runner, dropoff: int) -> Relay | None:
        """Where ``runner``, carrying (or about to carry) a tile to ``dropoff``, hands it over
        to the robot that bars its way; ``None`` when no relay can help.

        The first robot standing on the way (robots ignored) to the dropoff takes the task
        over if it carries nothing and has no action under way. ``runner`` walks up the way
        to a spot before it and places the tile on a free cell next to that spot; the spot
        and the cell are chosen so that the other robot reaches a tile next to the cell
        soonest, best without ``runner`` having to step back first. The cell must not be where
        a tile in flight or resting lands; cells where the next tasks place come last (their
        picks wait for the relay tile to leave). The ground's mask is the walkable tiles after
        the pick.
        """
        ground = self.ground
        barring = self.barring(runner, self.traffic.dropoff_stands(dropoff), later=True)
        if barring is None:
            return None
        route, blocker, ahead = barring
        mask, neighbours, free = ground.mask, ground.neighbours, ground.workspace.free
        taken = self._taken()
        soon = self.book.upcoming_dropoffs(len(self.runners))
        held = frozenset(r.track.final for r in self.runners if r is not runner and r is not ahead)
        best: tuple[tuple[bool, int, int, int, int], Relay] | None = None
        carry = len(route) - 1  # steps from ``runner`` to a tile next to the dropoff
        ground.spread(ahead.track.final, held)  # for its ways to the cells below
        for step, spot in enumerate(route[:blocker]):
            for cell in neighbours[spot]:
                if not free[cell] or ground.has_tile(cell) or cell in taken:
                    continue
                around = [c for c in neighbours[cell] if mask[c]]
                # Its way with the spot taken is its way with the spot free, where that one
                # does not cross the spot (a cell taken off a walk's way leaves it as it is).
                free_way = ground.walk(ahead.track.final, around, held)
                way = free_way
                if way is not None and spot in way:
                    way = ground.walk(ahead.track.final, around, held | {spot})
                backs = way is None  # only by the spot itself: ``runner`` must step back
                if backs:
                    way = free_way
                    if way is None or not any(
                        mask[c] and c not in way and c not in held for c in neighbours[spot]
                    ):
                        continue  # no tile to step back to
                elif way is None:
                    continue
                # A bucket brigade: ``runner`` is ready for the next tile when it is back
                # where it came from, the other robot when it has come to the cell and
                # carried the tile on; the slower paces the moves, so the spot balances
                # them. (Sharing the rest among the robots further on the way, which take
                # the tile on in turn, measured worse: more and shorter hand-overs.)
                rest = max(len(way) - 1, 2 if backs else 0) + carry - step
                key = (cell in soon, max(rest, 2 * step), rest, step, cell)
                if best is None or key < best[0]:
                    # Where the other robot waits: the tile it picks from, or (when that
                    # is the spot) the tile before it on its way.
                    meet = way[-2] if backs and len(way) > 1 else way[-1]
                    if meet in route[: step + 1]:
                        meet = ahead.track.final  # it would stand in ``runner``'s way
                    best = (key, Relay(spot, cell, ahead.robot, meet))
        return None if best is None else best[1]

    def barring(
        self, runner: Runner, targets: list[int], later: bool = False
    ) -> tuple[list[int], int, Runner] | None:
        """The way (robots ignored) from ``runner`` to one of ``targets``, the index on it of
        the first robot that will stand there, and that robot, if it may take a tile over (a
        robot with a tile of its own moves on, or the stall fallback acts); ``later``: also
        a robot that may once it has placed its own tile (:meth:`will_take`)."""
        route = self.ground.walk(runner.cell, targets)
        if route is None:
            return None
        finals = {r.track.final: r for r in self.runners if r is not runner}
        blocker = next((i for i, c in enumerate(route) if i and c in finals), None)
        if blocker is None:
            return None
        ahead = finals[route[blocker]]
        if not (ahead.may_take or (later and self.will_take(ahead))):
            return None
        return route, blocker, ahead

    def will_take(self, runner: Runner) -> bool:
        """Whether ``runner`` may take a tile over once it has placed its own: it is placing,
        or carrying on a track that ends beside its dropoff (it is not barred itself)."""
        if runner.phase is Phase.PLACING:
            return True
        if runner.phase is not Phase.CARRYING or runner.relay is not None:
            return False
        assert runner.task is not None
        dropoff = self.book.tasks[runner.task].dropoff
        return runner.track.final in self.ground.stands(dropoff)

    def go(self, runner: Runner, tick: int) -> None:
        """Walk to the relay spot and place the tile there, or give the relay up when the
        robot it was meant for took up other work or the cell got taken."""
        relay = runner.relay
        assert relay is not None and runner.task is not None
        receiver = self.runners[relay.to]
        if (
            not (receiver.may_take or self.will_take(receiver))
            or self.ground.has_tile(relay.cell)
            or relay.cell in self._taken()
        ):
            self._give_up(runner)
            return
        if receiver.meeting is None:
            # The robot ahead comes to meet the carrier instead of waiting for it.
            receiver.meeting = Meeting(relay.meet, runner.task)
            if receiver.phase is Phase.FETCHING:
                receiver.task, receiver.phase = None, Phase.IDLE  # back to the others
                self.book.reassign = True
        if runner.cell != relay.spot:
            if self.traffic.route(runner, tick, {relay.spot: 0}):
                runner.blocked = 0
            else:
                runner.blocked += 1
                if runner.blocked >= self.patience:
                    self._give_up(runner)  # the way to the spot is barred too: think again
                    runner.blocked = 0
            return
        runner.relay = None
        self.ground.resting[runner.task] = relay.cell
        self.handovers[runner.robot] = relay.to
        self.relayed.add(runner.task)
        self.count += 1
        runner.blocked = 0
        self.traffic.start(runner, tick, ActionKind.PLACE, relay.cell, Phase.RELAYING)

    def _give_up(self, runner: Runner) -> None:
        """``runner`` gives its relay up: the robot it was meant for no longer waits for it."""
        relay = runner.relay
        assert relay is not None
        runner.relay = None
        receiver = self.runners[relay.to]
        if receiver.meeting is not None and receiver.meeting.task == runner.task:
            receiver.meeting = None
            self.book.reassign = True

    def hand_over(self, runner: Runner, cell: int, tick: int) -> None:
        """``runner`` has placed its tile on relay ``cell``: the robot it relays to (or, if that
        one took up a tile meanwhile, the nearest robot free to) will pick it and carry on."""
        assert runner.task is not None
        index, runner.task = runner.task, None
        ground = self.ground
        ground.rest(cell)
        runner.carrying = False
        runner.phase = Phase.IDLE
        tasks = self.book.tasks
        tasks[index] = replace(tasks[index], pickup=cell, waits_for=None)
        wanted = self.runners[self.handovers.pop(runner.robot)]
        for other in self.runners:
            if other.meeting is not None and other.meeting.task == index:
                other.meeting = None
        if not wanted.may_take and self.will_take(wanted):
            self.promised[index] = (wanted.robot, tick)
            wanted = runner
        elif not wanted.may_take:
            free = [r for r in self.runners if r is not runner and r.may_take]
            around = tile_distances(ground.workspace, ground.walkable | 1 << cell, cell)
            wanted = min(free, key=lambda r: (around.get(r.cell, FAR), r.robot), default=runner)
        # The place took effect on ``tick``, where the robot taking over may have placed its
        # own tile too: it holds this task from the next tick on.
        self._give(wanted, index, Phase.COLLECTING, tick + 1)

    def keep_promise(self, runner: Runner, tick: int) -> bool:
        """``runner``, collecting the relay tile it put down itself, hands the task to the
        robot the tile was meant for once that one has placed its own (within the patience:
        later, ``runner`` has long been on its own way)."""
        assert runner.task is not None
        promise = self.promised.get(runner.task)
        if promise is None:
            return False
        robot, since = promise
        if tick - since > self.patience:
            del self.promised[runner.task]
            return False
        self.traffic.until = min(self.traffic.until, since + self.patience + 1)
        wanted = self.runners[robot]
        if not wanted.may_take:
            return False
        del self.promised[runner.task]
        index, runner.task = runner.task, None
        runner.phase, runner.blocked = Phase.IDLE, 0
        self._give(wanted, index, Phase.COLLECTING, tick)
        # Out of its way at once, or the other robot finds the way barred this tick.
        way = self.ground.walk(wanted.cell, self.ground.stands(self.book.tasks[index].pickup))
        if way is not None and runner.cell in way:
            self.traffic.step_aside(runner, tick, set(way), self.traffic.kept_clear())
        return True

    def _give(self, runner: Runner, index: int, phase: Phase, tick: int) -> None:
        self.book.give(runner, index, phase, tick, self.ground, self.traffic.stop)

    def pass_on(self, runner: Runner, tick: int, targets: list[int]) -> bool:
        """A robot to pick a tile (a plan task's, or a relay tile) whose way to ``targets``
        (the tiles next to the tile, or next to its dropoff) is barred by a robot that can
        reach the tile itself hands the task to that robot (no tile changes place)."""
        assert runner.task is not None
        task = self.book.tasks[runner.task]
        barring = self.barring(runner, targets)
        if barring is None:
            return False
        ahead = barring[2]
        if ahead.passed == task.index:
            return False  # it handed this task over itself: no handing to and fro
        ground = self.ground
        around = ground.stands(task.pickup)
        held = frozenset(r.track.final for r in self.runners if r is not ahead)
        if ground.walk(ahead.track.final, around, held) is None:
            return False
        runner.task = None
        runner.phase = Phase.IDLE
        runner.blocked = 0
        if task.index in ground.resting:
            self._give(ahead, task.index, Phase.COLLECTING, tick)
        else:
            runner.passed = task.index  # the assignment must not give it back
            self._give(ahead, task.index, Phase.FETCHING, tick)
        return True

    def push(self, runner: Runner, tick: int, targets: list[int]) -> None:
        """Send the first robot on ``runner``'s way to ``targets`` (robots ignored) on along
        that way, as far as it gets: a robot at the end of a line of tiles leaves room behind
        it for a relay, where stepping aside found no tile off the way."""
        barring = self.barring(runner, targets)
        if barring is None or not barring[2].free(tick):
            return
        route, at, ahead = barring
        step = self.traffic.durations.move
        goals = {c: (len(route) - j) * step for j, c in enumerate(route) if j > at}
        others = [r for r in self.runners if r is not ahead]
        # The goals name the key of their distance table: the same push, tick after tick.
        key = ("push", tuple(goals.items()))
        track = self.traffic.search(ahead, tick, goals, others, key) if goals else None
        if track is not None and track.final != ahead.cell:
            ahead.track = track
