"""Schedule metrics: makespan, per-robot steps, carry steps, waiting ticks and utilisation,
and the speed-up against one robot. Everything is computed from the schedule and the action
durations alone, so a schedule file can be measured without the executor; the executor adds
the one-robot makespan and the lower bound on the makespan (bounds.py) with its gap."""

from __future__ import annotations

from dataclasses import dataclass, replace

from tilebots.executor.core.bounds import MakespanBound
from tilebots.executor.core.records import busy_ticks
from tilebots.executor.core.schedule import Schedule
from tilebots.robots.model import UNIT_DURATIONS, ActionKind, Durations


@dataclass(frozen=True)
class RobotMetrics:
    """One robot's figures; ``waiting`` counts idle waits, not the first ticks of a longer
    action; ``utilisation`` is the share of the makespan the robot was not idle."""

    robot: int
    steps: int
    carry_steps: int
    picks: int
    places: int
    waiting: int
    utilisation: float

    def as_dict(self) -> dict[str, int | float]:
        return {
            "robot": self.robot,
            "steps": self.steps,
            "carry_steps": self.carry_steps,
            "picks": self.picks,
            "places": self.places,
            "waiting": self.waiting,
            "utilisation": round(self.utilisation, 4),
        }


@dataclass(frozen=True)
class Metrics:
    """A schedule's figures; ``single_robot_makespan`` and ``speedup`` when measured;
    ``relays`` (tiles put down for another robot to carry on: the places beyond one per plan
    move) when the plan's move count is known."""

    makespan: int
    robots: tuple[RobotMetrics, ...]
    single_robot_makespan: int | None = None
    relays: int | None = None
    bound: MakespanBound | None = None
    """The lower bound on the makespan for this many robots (work / k, longest chain)."""

    @property
    def steps(self) -> int:
        return sum(r.steps for r in self.robots)

    @property
    def carry_steps(self) -> int:
        return sum(r.carry_steps for r in self.robots)

    @property
    def waiting(self) -> int:
        return sum(r.waiting for r in self.robots)

    @property
    def utilisation(self) -> float:
        """Mean utilisation over the robots."""
        return sum(r.utilisation for r in self.robots) / len(self.robots) if self.robots else 0.0

    @property
    def speedup(self) -> float | None:
        if self.single_robot_makespan is None or self.makespan == 0:
            return None
        return self.single_robot_makespan / self.makespan

    @property
    def gap(self) -> float | None:
        """How far the makespan is above the lower bound, as a share of the bound."""
        return None if self.bound is None else self.bound.gap(self.makespan)

    @property
    def idle(self) -> tuple[int, ...]:
        """Robots that never pick (parked, or with nothing to do)."""
        return tuple(r.robot for r in self.robots if r.picks == 0)

    def with_single_robot(self, makespan: int) -> Metrics:
        return replace(self, single_robot_makespan=makespan)

    def with_bound(self, bound: MakespanBound) -> Metrics:
        return replace(self, bound=bound)

    def as_dict(self) -> dict:
        speedup = self.speedup
        return {
            "makespan": self.makespan,
            "steps": self.steps,
            "carry_steps": self.carry_steps,
            "waiting": self.waiting,
            "utilisation": round(self.utilisation, 4),
            "single_robot_makespan": self.single_robot_makespan,
            "speedup": None if speedup is None else round(speedup, 4),
            "relays": self.relays,
            "makespan_lower_bound": None if self.bound is None else self.bound.as_dict(),
            "gap": None if self.gap is None else round(self.gap, 4),
            "idle_robots": list(self.idle),
            "robots": [r.as_dict() for r in self.robots],
        }


def measure(
    schedule: Schedule, durations: Durations = UNIT_DURATIONS, moves: int | None = None
) -> Metrics:
    """The figures of ``schedule``; ``moves``, the plan's move count, gives the relays."""
    makespan = schedule.makespan
    move, pick, place, wait = ActionKind.MOVE, ActionKind.PICK, ActionKind.PLACE, ActionKind.WAIT
    robots = []
    for robot in range(schedule.robots):
        column = [tick[robot] for tick in schedule.ticks]
        kinds = [action.kind for action in column]
        # Counted by kind over the whole column (long schedules: most ticks are moves).
        steps, picks, places = kinds.count(move), kinds.count(pick), kinds.count(place)
        waiting = kinds.count(wait)
        if durations.longest > 1:
            waiting -= sum(busy_ticks(column, durations))
        carry = 0
        since: int | None = None  # the tick index of the pick of the tile carried
        for index, kind in enumerate(kinds):
            if kind is pick and since is None:
                since = index
            elif kind is place and since is not None:
                carry += kinds[since + 1 : index].count(move)
                since = None
        if since is not None:
            carry += kinds[since + 1 :].count(move)
        share = (makespan - waiting) / makespan if makespan else 1.0
        robots.append(RobotMetrics(robot, steps, carry, picks, places, waiting, share))
    relays = None if moves is None else sum(r.places for r in robots) - moves
    return Metrics(makespan, tuple(robots), relays=relays)
