"""Robots that sleep: a robot whose decision changed nothing (it waits for a way, a carrier or
its turn) does not decide again until something that decision read has changed, or until the
tick from which the same decision could come out otherwise (another robot's track ends, a
stuck robot may try again, a relay promise runs out, ...). It goes on counting its ticks
blocked meanwhile and wakes before they reach the relay patience. The schedules are those of
robots deciding every tick (a test compares them tick by tick): this only saves decisions.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from tilebots.executor.scheduler.ground import Ground
from tilebots.executor.scheduler.relays import Relays
from tilebots.executor.scheduler.runners import Runner
from tilebots.executor.scheduler.traffic import Traffic
from tilebots.executor.search.paths import FOREVER


class Sleepers:
    """The sleeping robots of one scheduling run, and what their decisions read."""

    def __init__(
        self,
        ground: Ground,
        traffic: Traffic,
        relays: Relays,
        runners: Sequence[Runner],
        patience: int,
        *,
        enabled: bool = True,
    ) -> None:
        """``enabled``: robots sleep at all (``False``: :meth:`asleep` never says so, and
        every robot decides every tick)."""
        self.ground, self.traffic, self.relays, self.runners = ground, traffic, relays, runners
        self.patience = patience
        self.enabled = enabled
        self.saved = 0
        """Counts the decisions not taken again (a robot :meth:`asleep`)."""
        # By robot: the state when it fell asleep, the tick it may come out otherwise from,
        # and the ticks blocked its decision counted.
        self._sleeping: dict[int, tuple[tuple, int, int]] = {}

    def state(self) -> tuple:
        """What every decision reads besides the tick and the robots' counts of ticks
        blocked (each robot's own, counted apart): the tiles (their versions), the claims,
        the relays and every robot's doings."""
        relays = self.relays
        return (
            self.ground.version,
            self.ground.mask_version,
            self.traffic.claims_version,
            relays.count,
            len(relays.promised),
            len(relays.handovers),
            tuple(
                (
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
                for r in self.runners
            ),
        )

    def decide(self, runner: Runner, tick: int, decide: Callable[[Runner, int], None]) -> None:
        """``decide(runner, tick)``; where it changed nothing (but ``runner``'s count of
        ticks blocked), ``runner`` sleeps until the state changes or the tick comes from
        which the same decision could come out otherwise (:meth:`asleep`)."""
        traffic = self.traffic
        before, blocked, searches = self.state(), runner.blocked, traffic.searches
        traffic.until = FOREVER
        decide(runner, tick)
        counted = runner.blocked - blocked
        if traffic.searches != searches or counted not in (0, 1):
            return  # a search's track depends on the tick
        if self.state() != before:
            return
        wake = traffic.until
        for other in self.runners:
            if other.stuck_until > tick:
                wake = min(wake, other.stuck_until)
                if other.track.end >= tick:
                    return  # a robot stuck on its way: the decision looks at where it is
            if other is not runner and other.action is None and other.track.end >= tick:
                wake = min(wake, other.track.end + 1)  # free from then on
        if wake > tick + 1:
            self._sleeping[runner.robot] = (before, wake, counted)

    def asleep(self, runner: Runner, tick: int) -> bool:
        """Whether ``runner``'s last decision stands on ``tick`` (it would change nothing
        again): nothing it reads changed since, and the tick is before its wake. A decision
        that counted a tick blocked counts one more, while it stays below the patience."""
        if not self.enabled:
            return False
        sleeping = self._sleeping.pop(runner.robot, None)
        if sleeping is None:
            return False
        state, wake, counted = sleeping
        if tick >= wake or runner.blocked + counted >= self.patience:
            return False
        if self.state() != state:
            return False
        runner.blocked += counted
        self._sleeping[runner.robot] = sleeping
        self.saved += 1
        return True
