"""Robots that sleep: a robot whose decision changed nothing (it waits for a way, a carrier or
its turn) does not decide again until something that decision read has changed, or until the
tick from which the same decision could come out otherwise (another robot's track ends, a
stuck robot may try again, a relay promise runs out, ...). It goes on counting its ticks
blocked meanwhile and wakes before they reach the relay patience. The schedules are those of
robots deciding every tick (a test compares them tick by tick): this only saves decisions.

A decision says what it read (:class:`Reads`): most read every robot's doings, but a robot
fetching its tile that waits outside a passage a carrier crosses reads only the carriers'
tracks, and one that waits on its stand for its turn to pick only which tiles are in flight;
they sleep on while the other robots come and go.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence

from tilebots.executor.ground import Ground
from tilebots.executor.paths import FOREVER
from tilebots.executor.relays import Relays
from tilebots.executor.runners import Runner
from tilebots.executor.traffic import Traffic


class Reads(enum.Enum):
    """What a decision read besides the tiles (their versions), the relays and the deciding
    robot's own doings: what must stay for the decision to stand."""

    EVERYTHING = "everything"
    """The claims and every robot's doings; it may come out otherwise once another robot's
    track ends or a stuck robot may try again."""
    CARRIERS = "carriers"
    """The tracks of the robots with a tile in flight; it may come out otherwise once one of
    those tracks ends."""
    FLYING = "flying"
    """Which robots have which tiles in flight."""


class Sleepers:
    """The sleeping robots of one scheduling run, and what their decisions read."""

    def __init__(
        self,
        ground: Ground,
        traffic: Traffic,
        relays: Relays,
        runners: Sequence[Runner],
        patience: int,
    ) -> None:
        self.ground, self.traffic, self.relays, self.runners = ground, traffic, relays, runners
        self.patience = patience
        # By robot: what its decision read, that state when it fell asleep, the tick it may
        # come out otherwise from, and the ticks blocked its decision counted.
        self._sleeping: dict[int, tuple[Reads, tuple, int, int]] = {}

    def state(self, reads: Reads = Reads.EVERYTHING, runner: Runner | None = None) -> tuple:
        """What a decision of ``runner`` that read ``reads`` reads besides the tick and the
        robots' counts of ticks blocked (each robot's own, counted apart): the tiles (their
        versions), the relays and every robot's doings, and the claims; or for the other
        reads, the walkable tiles, the tasks' progress, the relays, the doings of ``runner``
        and of the robots ``reads`` names."""
        relays, ground = self.relays, self.ground
        if reads is Reads.EVERYTHING:
            return (
                ground.version,
                ground.mask_version,
                relays.count,
                len(relays.promised),
                len(relays.handovers),
                self.traffic.claims_version,
                *map(doings, self.runners),
            )
        assert runner is not None
        # Which robot has which tile in flight, not what it does with it (picks it, carries
        # it, relays it...): the carriers' ways are their tracks.
        if reads is Reads.CARRIERS:
            flying = tuple((r.robot, r.task, r.track) for r in self.runners if r.in_flight)
        else:
            flying = tuple((r.robot, r.task) for r in self.runners if r.in_flight)
        book = relays.book
        return (
            # Not the ground's version: the ends of picks and the relay tiles put down do not
            # change what a robot waiting to fetch its tile reads, the relay tiles on the
            # ground and the tasks picked (first) and done do.
            ground.mask_version,
            len(ground.resting),
            relays.count,
            len(relays.promised),
            len(relays.handovers),
            book.next_pick,
            len(book.order),
            book.done_count,
            # Not its own stuck_until, which the others set when it cannot make way for them:
            # such a decision does not step aside.
            (runner.track, runner.phase, runner.task, runner.action, runner.relay),
            (runner.meeting, runner.passed),
            flying,
        )

    def decide(self, runner: Runner, tick: int, decide: Callable[[Runner, int], Reads]) -> None:
        """``decide(runner, tick)`` (which says what it read); where it changed nothing (but
        ``runner``'s count of ticks blocked), ``runner`` sleeps until what it read changes or
        the tick comes from which the same decision could come out otherwise
        (:meth:`asleep`)."""
        traffic = self.traffic
        before, blocked, searches = self.state(), runner.blocked, traffic.searches
        traffic.until = FOREVER
        reads = decide(runner, tick)
        counted = runner.blocked - blocked
        if traffic.searches != searches or counted not in (0, 1):
            return  # a search's track depends on the tick
        if self.state() != before:
            return
        wake = traffic.until
        if reads is Reads.EVERYTHING:
            for other in self.runners:
                if other.stuck_until > tick:
                    wake = min(wake, other.stuck_until)
                    if other.track.end >= tick:
                        return  # a robot stuck on its way: the decision looks at where it is
                if other is not runner and other.action is None and other.track.end >= tick:
                    wake = min(wake, other.track.end + 1)  # free from then on
        elif reads is Reads.CARRIERS:
            for other in self.runners:
                if other.in_flight and other.action is None and other.track.end >= tick:
                    wake = min(wake, other.track.end + 1)  # waiting from then on
        if wake > tick + 1:
            state = before if reads is Reads.EVERYTHING else self.state(reads, runner)
            self._sleeping[runner.robot] = (reads, state, wake, counted)

    def sleeps_on(self, runner: Runner) -> Reads | None:
        """What the decision ``runner`` sleeps on read (``None``: it is awake)."""
        sleeping = self._sleeping.get(runner.robot)
        return None if sleeping is None else sleeping[0]

    def asleep(self, runner: Runner, tick: int) -> bool:
        """Whether ``runner``'s last decision stands on ``tick`` (it would change nothing
        again): nothing it reads changed since, and the tick is before its wake. A decision
        that counted a tick blocked counts one more, while it stays below the patience."""
        sleeping = self._sleeping.pop(runner.robot, None)
        if sleeping is None:
            return False
        reads, state, wake, counted = sleeping
        if tick >= wake or runner.blocked + counted >= self.patience:
            return False
        if self.state(reads, runner) != state:
            return False
        runner.blocked += counted
        self._sleeping[runner.robot] = sleeping
        return True


def doings(runner: Runner) -> tuple:
    """What a robot is doing, as far as decisions read it (its count of ticks blocked aside)."""
    r = runner
    return (
        r.track,
        r.phase,
        r.task,
        r.action,
        r.busy_until,
        r.relay,
        r.meeting,
        r.passed,
        r.stuck_until,
    )
