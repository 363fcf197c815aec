"""Termination conditions, composable like OMPL's: ``MaxNodes(10_000) | TimeLimit(5.0)``.

A condition is asked ``done(progress)`` with the planner's current :class:`Progress`; it is a
frozen value, and the clock starts when the planner calls :meth:`Termination.started`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Progress:
    """A read-only snapshot of a planner's progress, passed to conditions and callbacks."""

    iterations: int = 0
    nodes: int = 0
    best_cost: float = math.inf
    elapsed: float = 0.0
    bias: float = 0.0
    expanded: int = 0


class Termination:
    """Base of all conditions: never done. ``a | b`` stops when either does, ``a & b`` when both."""

    def started(self) -> Termination:
        """A copy whose clock (if any) starts now."""
        return self

    def done(self, progress: Progress) -> bool:
        return False

    def __or__(self, other: Termination) -> Termination:
        return AnyOf((self, other))

    def __and__(self, other: Termination) -> Termination:
        return AllOf((self, other))

    def describe(self) -> dict:
        return {"kind": type(self).__name__}


@dataclass(frozen=True)
class Never(Termination):
    """Run until the planner finishes by itself."""


@dataclass(frozen=True)
class MaxNodes(Termination):
    nodes: int

    def done(self, progress: Progress) -> bool:
        return progress.nodes >= self.nodes

    def describe(self) -> dict:
        return {"max_nodes": self.nodes}


@dataclass(frozen=True)
class MaxIterations(Termination):
    iterations: int

    def done(self, progress: Progress) -> bool:
        return progress.iterations >= self.iterations

    def describe(self) -> dict:
        return {"max_iterations": self.iterations}


@dataclass(frozen=True)
class MaxExpanded(Termination):
    """For search-based planners: a cap on expanded states."""

    states: int

    def done(self, progress: Progress) -> bool:
        return progress.expanded >= self.states

    def describe(self) -> dict:
        return {"max_expanded": self.states}


@dataclass(frozen=True)
class TimeLimit(Termination):
    seconds: float
    deadline: float = field(default=math.inf, compare=False)

    def started(self) -> TimeLimit:
        if math.isfinite(self.deadline):
            return self  # already running: a nested planner must not restart the clock
        return TimeLimit(self.seconds, time.perf_counter() + self.seconds)

    def done(self, progress: Progress) -> bool:
        return time.perf_counter() >= self.deadline

    def describe(self) -> dict:
        return {"time_limit": self.seconds}


@dataclass(frozen=True)
class TargetCost(Termination):
    """Stop once a solution of at most ``cost`` is known."""

    cost: float

    def done(self, progress: Progress) -> bool:
        return progress.best_cost <= self.cost

    def describe(self) -> dict:
        return {"target_cost": self.cost}


@dataclass(frozen=True)
class AnyOf(Termination):
    parts: tuple[Termination, ...]

    def started(self) -> AnyOf:
        return AnyOf(tuple(p.started() for p in self.parts))

    def done(self, progress: Progress) -> bool:
        return any(p.done(progress) for p in self.parts)

    def describe(self) -> dict:
        return {"any_of": [p.describe() for p in self.parts]}


@dataclass(frozen=True)
class AllOf(Termination):
    parts: tuple[Termination, ...]

    def started(self) -> AllOf:
        return AllOf(tuple(p.started() for p in self.parts))

    def done(self, progress: Progress) -> bool:
        return all(p.done(progress) for p in self.parts)

    def describe(self) -> dict:
        return {"all_of": [p.describe() for p in self.parts]}
