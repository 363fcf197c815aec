"""Termination conditions, composable like OMPL's: ``MaxNodes(10_000) | TimeLimit(5.0)``.

A condition is asked ``reason(progress)`` with the planner's current :class:`Progress`: the
:class:`StopReason` it fires with, or ``None``. It is a frozen value, and the clock starts
when the planner calls :meth:`Termination.started`. :class:`Cancel` fires once its
:class:`CancelToken` is set from any thread (OMPL's ``terminate()``).

A planner that runs another planner inside it (RRT* seeding with GLC) hands it
:meth:`Termination.time_part` only: the nested planner counts its own iterations and nodes,
which mean something else than the outer planner's, but it must honour the outer clock and a
cancel. A nested planner that must finish for the outer one to have any plan at all (RRT*'s
first seed) gets :meth:`Termination.cancel_part`: a cancel only, no clock. A search that a
planner runs as a step of its own (the improver's windows) gets the planner's whole condition
:class:`AsOf` the planner's progress: it stops when the planner would.
"""

from __future__ import annotations

import enum
import math
import threading
import time
from dataclasses import dataclass, field


class StopReason(enum.Enum):
    """Why a planner stopped; the value is what plan files show as ``stats.stop``."""

    COMPLETED = "completed"
    """The planner finished by itself (a global planner reached the goal, A* proved)."""
    MAX_NODES = "max_nodes"
    MAX_ITERATIONS = "max_iterations"
    MAX_EXPANDED = "max_expanded"
    TIME = "time"
    TARGET_COST = "target_cost"
    STALL = "stall"
    """An anytime search found nothing new for many iterations in a row."""
    BOUND_MET = "bound_met"
    """The best plan meets the total lower bound: it is proven optimal."""
    CANCELLED = "cancelled"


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

    def reason(self, progress: Progress) -> StopReason | None:
        """The reason this condition stops the planner now, or ``None`` to carry on."""
        return None

    def done(self, progress: Progress) -> bool:
        return self.reason(progress) is not None

    def remaining(self) -> float:
        """Seconds left on its clock before it stops (``inf``: no clock, or not started): a
        caller that runs steps of a known length (the executor's scheduling attempts) asks
        it whether the next one would end past the limit."""
        return math.inf

    def time_part(self) -> Termination:
        """What a nested planner must honour: the clock and a cancel, nothing else."""
        return Never()

    def cancel_part(self) -> Termination:
        """What a nested planner must honour even past the clock: a cancel, nothing else."""
        return Never()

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

    def reason(self, progress: Progress) -> StopReason | None:
        return StopReason.MAX_NODES if progress.nodes >= self.nodes else None

    def describe(self) -> dict:
        return {"max_nodes": self.nodes}


@dataclass(frozen=True)
class MaxIterations(Termination):
    iterations: int

    def reason(self, progress: Progress) -> StopReason | None:
        return StopReason.MAX_ITERATIONS if progress.iterations >= self.iterations else None

    def describe(self) -> dict:
        return {"max_iterations": self.iterations}


@dataclass(frozen=True)
class MaxExpanded(Termination):
    """For search-based planners: a cap on expanded states."""

    states: int

    def reason(self, progress: Progress) -> StopReason | None:
        return StopReason.MAX_EXPANDED if progress.expanded >= self.states else None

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

    def reason(self, progress: Progress) -> StopReason | None:
        return StopReason.TIME if time.perf_counter() >= self.deadline else None

    def remaining(self) -> float:
        """Seconds left on a started clock (``inf`` before :meth:`started`)."""
        return max(0.0, self.deadline - time.perf_counter())

    def time_part(self) -> Termination:
        return self

    def describe(self) -> dict:
        return {"time_limit": self.seconds}


@dataclass(frozen=True)
class TargetCost(Termination):
    """Stop once a solution of at most ``cost`` is known."""

    cost: float

    def reason(self, progress: Progress) -> StopReason | None:
        return StopReason.TARGET_COST if progress.best_cost <= self.cost else None

    def describe(self) -> dict:
        return {"target_cost": self.cost}


class CancelToken:
    """A flag one thread sets and a running planner reads (a :class:`threading.Event`)."""

    __slots__ = ("_event",)

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        self._event.set()

    @property
    def cancelled(self) -> bool:
        return self._event.is_set()


@dataclass(frozen=True)
class Cancel(Termination):
    """Stop as soon as ``token`` is cancelled; the planner returns its best plan so far."""

    token: CancelToken = field(default_factory=CancelToken, compare=False)

    def reason(self, progress: Progress) -> StopReason | None:
        return StopReason.CANCELLED if self.token.cancelled else None

    def time_part(self) -> Termination:
        return self

    def cancel_part(self) -> Termination:
        return self

    def describe(self) -> dict:
        return {"cancel": self.token.cancelled}


@dataclass(frozen=True)
class AsOf(Termination):
    """``condition`` asked with the fixed ``progress``, whatever the caller counts: what a
    planner hands a search it runs as a step of its own (the improver's windows). The search
    stops when the planner would, for the clock or a cancel, and its own counts (expansions,
    which mean something else than the planner's iterations) never fire the planner's
    conditions."""

    condition: Termination
    progress: Progress

    def started(self) -> AsOf:
        return AsOf(self.condition.started(), self.progress)

    def reason(self, progress: Progress) -> StopReason | None:
        return self.condition.reason(self.progress)

    def remaining(self) -> float:
        return self.condition.remaining()

    def time_part(self) -> Termination:
        return self.condition.time_part()

    def cancel_part(self) -> Termination:
        return self.condition.cancel_part()

    def describe(self) -> dict:
        return {"as_of": self.condition.describe()}


def _compact(parts: tuple[Termination, ...]) -> tuple[Termination, ...]:
    return tuple(part for part in parts if not isinstance(part, Never))


@dataclass(frozen=True)
class AnyOf(Termination):
    parts: tuple[Termination, ...]

    def started(self) -> AnyOf:
        return AnyOf(tuple(p.started() for p in self.parts))

    def reason(self, progress: Progress) -> StopReason | None:
        for part in self.parts:
            found = part.reason(progress)
            if found is not None:
                return found
        return None

    def remaining(self) -> float:
        return min((p.remaining() for p in self.parts), default=math.inf)

    def time_part(self) -> Termination:
        parts = _compact(tuple(p.time_part() for p in self.parts))
        return parts[0] if len(parts) == 1 else AnyOf(parts) if parts else Never()

    def cancel_part(self) -> Termination:
        parts = _compact(tuple(p.cancel_part() for p in self.parts))
        return parts[0] if len(parts) == 1 else AnyOf(parts) if parts else Never()

    def describe(self) -> dict:
        return {"any_of": [p.describe() for p in self.parts]}


@dataclass(frozen=True)
class AllOf(Termination):
    """Stops when every part does; the reason given is the first part's."""

    parts: tuple[Termination, ...]

    def started(self) -> AllOf:
        return AllOf(tuple(p.started() for p in self.parts))

    def reason(self, progress: Progress) -> StopReason | None:
        reasons = [part.reason(progress) for part in self.parts]
        if any(found is None for found in reasons):
            return None
        return reasons[0] if reasons else None

    def remaining(self) -> float:
        return max((p.remaining() for p in self.parts), default=math.inf)

    def time_part(self) -> Termination:
        # A nested planner sees only the timed parts: the others (nodes, iterations) would
        # never fire for it, and keeping them would make the clock unreachable.
        parts = _compact(tuple(p.time_part() for p in self.parts))
        return parts[0] if len(parts) == 1 else AllOf(parts) if parts else Never()

    def cancel_part(self) -> Termination:
        parts = _compact(tuple(p.cancel_part() for p in self.parts))
        return parts[0] if len(parts) == 1 else AllOf(parts) if parts else Never()

    def describe(self) -> dict:
        return {"all_of": [p.describe() for p in self.parts]}
