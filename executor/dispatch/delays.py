"""The seeded delay model of simulated robots (and of the reference bridges): how long each
robot action really takes (docs/executor.md, "Asynchronous execution").

A spec (``--delays``) is a comma-separated list of parts:

- ``lognormal:SIGMA``: every action's duration is multiplied by a factor ``exp(N(0, SIGMA))``
  (median 1), drawn per action;
- ``stops:K``: Berndt's model: the actions of every robot are cut into windows of ``K``
  actions (its actions ``0..K-1``, ``K..2K-1``, ...); for every window a random 20 % of the
  robots (at least one) stop for ``K`` actions' time (``K`` ticks) before the window's first
  action;
- ``slow:ROBOT:FACTOR``: every action of robot ``ROBOT`` takes ``FACTOR`` times as long;
- ``none``: no delays (the same as an empty spec).

Every draw is indexed by ``(robot, step index)`` (the robot's ``index``-th action, waits not
counted) and made from the seed and that index alone, never from the order things are asked
in: lockstep and ADG dispatch of one schedule see the very same durations.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

STOPPED_SHARE = 0.2
"""Berndt's share of the robots that stop in a window of ``stops:K``."""


class DelaySpecError(ValueError):
    """A ``--delays`` spec that does not parse; the message names the part and what is wrong."""


@dataclass(frozen=True, slots=True)
class Lognormal:
    """Per-action duration factors ``exp(N(0, sigma))``."""

    sigma: float


@dataclass(frozen=True, slots=True)
class Stops:
    """Every ``every`` actions, a random 20 % of the robots stop for ``every`` ticks."""

    every: int


@dataclass(frozen=True, slots=True)
class Slow:
    """Robot ``robot`` takes ``factor`` times as long for everything."""

    robot: int
    factor: float


DelayPart = Lognormal | Stops | Slow


@dataclass(frozen=True, slots=True)
class DelaySpec:
    """A parsed ``--delays`` spec: its parts, in the spec's order."""

    parts: tuple[DelayPart, ...] = ()

    def __str__(self) -> str:
        return ",".join(_spelling(part) for part in self.parts) or "none"

    @property
    def robots_named(self) -> tuple[int, ...]:
        """The robots the spec names (``slow:ROBOT:...``)."""
        return tuple(part.robot for part in self.parts if isinstance(part, Slow))


NO_DELAYS = DelaySpec()


def _spelling(part: DelayPart) -> str:
    if isinstance(part, Lognormal):
        return f"lognormal:{part.sigma:g}"
    if isinstance(part, Stops):
        return f"stops:{part.every}"
    return f"slow:{part.robot}:{part.factor:g}"


def parse_delays(text: str) -> DelaySpec:
    """The spec ``text`` (see the module docstring), or :class:`DelaySpecError`."""
    text = text.strip()
    if text in ("", "none"):
        return NO_DELAYS
    parts: list[DelayPart] = []
    for raw in text.split(","):
        part = raw.strip()
        name, _, rest = part.partition(":")
        fields_ = rest.split(":") if rest else []
        if name == "lognormal" and len(fields_) == 1:
            sigma = _number(part, "SIGMA", fields_[0])
            if not 0 <= sigma <= 5:
                raise DelaySpecError(f"--delays: {part!r}: SIGMA must be in [0, 5]")
            parts.append(Lognormal(sigma))
        elif name == "stops" and len(fields_) == 1:
            parts.append(Stops(_whole(part, "K", fields_[0], 1)))
        elif name == "slow" and len(fields_) == 2:
            robot = _whole(part, "ROBOT", fields_[0], 0)
            factor = _number(part, "FACTOR", fields_[1])
            if not 0 < factor <= 1000:
                raise DelaySpecError(f"--delays: {part!r}: FACTOR must be in (0, 1000]")
            parts.append(Slow(robot, factor))
        else:
            raise DelaySpecError(
                f"--delays: {part!r}: expected lognormal:SIGMA, stops:K, slow:ROBOT:FACTOR "
                "or none, comma-separated"
            )
    return DelaySpec(tuple(parts))


def _number(part: str, name: str, value: str) -> float:
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not math.isfinite(number):
        raise DelaySpecError(f"--delays: {part!r}: {name} must be a number, found {value!r}")
    return number


def _whole(part: str, name: str, value: str, least: int) -> int:
    if not value.isdigit() or int(value) < least or int(value) > 10**6:
        raise DelaySpecError(
            f"--delays: {part!r}: {name} must be a whole number >= {least}, found {value!r}"
        )
    return int(value)


@dataclass
class Delays:
    """The draws of ``spec`` for a run of ``robots`` robots under ``seed``: :meth:`seconds`
    of every action. Draws are made on demand and kept, each from its own index."""

    spec: DelaySpec
    seed: int
    robots: int
    tick_seconds: float = 1.0
    _factors: dict[int, list[float]] = field(default_factory=dict, repr=False)
    _stopped: dict[tuple[int, int], frozenset[int]] = field(default_factory=dict, repr=False)
    _streams: dict[int, random.Random] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for robot in self.spec.robots_named:
            if robot >= self.robots:
                raise DelaySpecError(
                    f"--delays: slow:{robot}: no robot {robot} (the run has {self.robots} "
                    f"robot{'s' if self.robots != 1 else ''}: 0 to {self.robots - 1})"
                )
        self._sigma = sum(p.sigma**2 for p in self.spec.parts if isinstance(p, Lognormal)) ** 0.5
        self._slow = [1.0] * self.robots
        for part in self.spec.parts:
            if isinstance(part, Slow):
                self._slow[part.robot] *= part.factor
        self._stops = [p.every for p in self.spec.parts if isinstance(p, Stops)]

    def factor(self, robot: int, index: int) -> float:
        """The duration factor of robot ``robot``'s ``index``-th action (lognormal and slow)."""
        factor = self._slow[robot]
        if self._sigma:
            drawn = self._factors.setdefault(robot, [])
            if len(drawn) <= index:
                # One stream per robot, drawn in index order and kept: the draw of an index
                # never depends on which indices were asked for before.
                stream = self._streams.setdefault(
                    robot, random.Random(f"{self.seed}:lognormal:{robot}")
                )
                while len(drawn) <= index:
                    drawn.append(stream.lognormvariate(0.0, self._sigma))
            factor *= drawn[index]
        return factor

    def pause(self, robot: int, index: int) -> float:
        """Seconds robot ``robot`` stands still before its ``index``-th action (stops)."""
        pause = 0.0
        for every in self._stops:
            if index % every == 0 and robot in self.stopped(every, index // every):
                pause += every * self.tick_seconds
        return pause

    def stopped(self, every: int, window: int) -> frozenset[int]:
        """The robots that stop before window ``window`` of ``stops:every``."""
        key = (every, window)
        if key not in self._stopped:
            count = max(1, round(STOPPED_SHARE * self.robots))
            rng = random.Random(f"{self.seed}:stops:{every}:{window}")
            self._stopped[key] = frozenset(rng.sample(range(self.robots), count))
        return self._stopped[key]

    def seconds(self, robot: int, index: int, ticks: int = 1) -> float:
        """How long robot ``robot``'s ``index``-th action of ``ticks`` planned ticks takes."""
        return self.pause(robot, index) + ticks * self.tick_seconds * self.factor(robot, index)
