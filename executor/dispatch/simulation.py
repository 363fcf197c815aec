"""Simulated robots at their own pace: an :class:`~tilebots.robots.port.ActionFleet` on a
virtual clock, a discrete-event simulation (no sleeping: thousands of runs take seconds).

Every robot carries its orders out one after the other: an order starts when it has arrived
and the robot's previous order is done, whichever is later, and takes the seconds the
``seconds`` function gives it (the delay model, :class:`~.delays.Delays`). :meth:`wait`
advances the clock to the next completion. A robot can be made lost (``lose_at``: at a time;
``lose_on``: instead of finishing the order of that sequence): its unfinished orders are
never done and it stays where its last finished order left it.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Callable, Mapping, Sequence

from tilebots.maps.tilemap import Cell
from tilebots.robots.model import RobotState
from tilebots.robots.port import Completion, Order, RobotError
from tilebots.robots.simulated import SimulatedRobot

Seconds = Callable[[int, int, int], float]
"""How long an order takes: ``(robot, sequence, ticks) -> seconds``."""


def unit_seconds(robot: int, sequence: int, ticks: int) -> float:
    """An order of ``ticks`` planned ticks takes ``ticks`` seconds (no delays)."""
    return float(ticks)


_DONE, _LOST = 0, 1
"""The kinds of the simulation's events; a completion sorts before a loss at the same time."""


class SimulatedFleet:
    """Robots on ``starts`` (carrying nothing unless ``carrying`` says so), each running at
    its own pace on a virtual clock that starts at 0."""

    def __init__(
        self,
        starts: Sequence[Cell],
        seconds: Seconds = unit_seconds,
        *,
        carrying: Sequence[bool] = (),
        lose_at: Mapping[int, float] | None = None,
        lose_on: Mapping[int, int] | None = None,
    ) -> None:
        held = list(carrying) + [False] * (len(starts) - len(carrying))
        self.robots = [SimulatedRobot(r, cell, held[r]) for r, cell in enumerate(starts)]
        self.seconds = seconds
        self.lose_on = dict(lose_on or {})
        self.lost: set[int] = set()
        self._now = 0.0
        self._queues: list[deque[Order]] = [deque() for _ in starts]
        self._free_at = [0.0] * len(starts)
        """When each robot's last started order is (or was) done."""
        self._events: list[tuple[float, int, int, int]] = []
        """(time, kind, robot, sequence) of the coming completions and losses."""
        self._losses: deque[RobotError] = deque()
        """Losses not yet told (one per call of :meth:`wait`)."""
        for robot, at in (lose_at or {}).items():
            heapq.heappush(self._events, (float(at), _LOST, robot, -1))

    def states(self) -> Sequence[RobotState]:
        return [robot.state() for robot in self.robots]

    def now(self) -> float:
        return self._now

    def send(self, orders: Sequence[Order]) -> None:
        for order in orders:
            if order.robot in self.lost:
                continue
            queue = self._queues[order.robot]
            queue.append(order)
            if len(queue) == 1:
                self._start(order, max(self._now, self._free_at[order.robot]))

    def _start(self, order: Order, at: float) -> None:
        robot = order.robot
        if self.lose_on.get(robot) == order.sequence:
            # It gets as far as starting the order, and is never heard of again.
            heapq.heappush(self._events, (at, _LOST, robot, order.sequence))
            return
        done = at + self.seconds(robot, order.sequence, order.ticks)
        self._free_at[robot] = done
        heapq.heappush(self._events, (done, _DONE, robot, order.sequence))

    def wait(self, timeout: float | None = None) -> Sequence[Completion]:
        if self._losses:
            raise self._losses.popleft()
        events = self._events
        while events and events[0][2] in self.lost:
            heapq.heappop(events)
        if not events:
            if timeout is not None:
                self._now += timeout
            return []
        if timeout is not None and events[0][0] > self._now + timeout:
            self._now += timeout
            return []
        self._now = at = events[0][0]
        completions: list[Completion] = []
        while events and events[0][0] == at:
            _, kind, robot, sequence = heapq.heappop(events)
            if robot in self.lost:
                continue
            if kind == _LOST:
                self._lose(robot)
                continue
            completions.append(self._finish(robot, sequence, at))
        if not completions and self._losses:
            raise self._losses.popleft()
        return completions

    def _lose(self, robot: int) -> None:
        self.lost.add(robot)
        self._queues[robot].clear()
        self._losses.append(RobotError(f"robot {robot}: lost (simulated)", robot=robot))

    def _finish(self, robot: int, sequence: int, at: float) -> Completion:
        queue = self._queues[robot]
        order = queue.popleft()
        assert order.sequence == sequence
        try:
            state = self.robots[robot].perform(order.action, order.sequence)
            completion = Completion(robot, sequence, state, at)
        except RobotError as error:
            completion = Completion(robot, sequence, self.robots[robot].state(), at, str(error))
        if queue:
            self._start(queue[0], at)
        return completion
