"""The executor's side of the protocol for robots at their own pace: an
:class:`~tilebots.robots.port.ActionFleet` whose robots are hardware bridges taking
sequenced orders (docs/zenoh.md, "At their own pace").

An order goes out the moment the dispatcher sends it, as a command with the robot's sequence
number (id ``<run>:s<sequence>:<robot>``); its acknowledgement comes back when the robot has
done it and becomes a :class:`~tilebots.robots.port.Completion` on the wall clock. An order
not answered in ``timeout`` seconds is sent again (same id: the bridge carries it out once);
a bridge that still holds it answers with a receipt, which starts its tries over, so an
action that takes long is never taken for a lost robot, and one that gets no answer at all
after ``retries`` tries is. A robot whose bridge's liveliness token goes away is lost at
once. Acknowledgements are taken only from the session that drives the robot, as in lockstep
(fleet.py); one of the wrong sequence, or ahead of an earlier order of its robot, is garbage.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import zenoh
from tilebots.bridge.zenoh_adapter.fleet import FleetSettings, ZenohFleet
from tilebots.bridge.zenoh_adapter.protocol import (
    ORDERS_VERSION,
    Ack,
    Command,
    PayloadError,
    encode,
)
from tilebots.bridge.zenoh_adapter.senders import stamp
from tilebots.executor.core.events import RunStarted
from tilebots.maps.text import one_line
from tilebots.robots.model import Action, ActionKind, RobotState
from tilebots.robots.port import Completion, Order, RobotError


class LockstepBridge(ConnectionError):
    """A robot's bridge takes lockstep commands only (it does not say it takes orders)."""


@dataclass
class _Pending:
    """An order sent and not yet done: its command, when it was last sent, tries so far."""

    order: Order
    command: Command
    sent: float
    tries: int = 1


class ZenohActionFleet(ZenohFleet):
    """The robots of run ``started.run_id`` at their own pace, driven over ``session``; the
    rest (presence, one driver per robot, the run's queryable) as :class:`ZenohFleet`."""

    def __init__(
        self, session: zenoh.Session, started: RunStarted, settings: FleetSettings | None = None
    ) -> None:
        super().__init__(session, started, settings or FleetSettings())
        self._steps: list[list[tuple[int, Action]]] = [[] for _ in range(self.robots)]
        """Every robot's steps with their planned ticks (a command carries its step's tick)."""
        for tick, actions in enumerate(started.ticks, start=1):
            for action in actions:
                if action.kind is not ActionKind.WAIT:
                    self._steps[action.robot].append((tick, action))
        self._order_sequence = 0
        self._pending: dict[str, _Pending] = {}
        self._completions: list[Completion] = []
        self._reported: set[int] = set()
        """Lost robots already raised: each is told once."""
        self._clock: float | None = None
        self.receipts = 0
        """Receipts: answers to an order sent again that the bridge still held."""

    def states(self) -> Sequence[RobotState]:
        states = super().states()
        self.check_orders()
        return states

    def check_orders(self) -> None:
        """Raise :class:`LockstepBridge` when a robot's bridge does not take sequenced orders
        (a bridge of protocol version 2: run it with ``--dispatch lockstep``)."""
        for robot in range(self.robots):
            if self.protocols.get(robot, 0) < ORDERS_VERSION:
                raise LockstepBridge(
                    f"robot {robot}: its bridge takes lockstep commands only (tilebots-zenoh/2): "
                    "run with --dispatch lockstep, or update the bridge"
                )

    def now(self) -> float:
        return 0.0 if self._clock is None else time.monotonic() - self._clock

    def send(self, orders: Sequence[Order]) -> None:
        if self._clock is None:
            self._clock = time.monotonic()
        commands = []
        with self._lock:
            for order in orders:
                if order.robot in self._reported:
                    continue  # a lost robot's order is never done (it was told lost)
                tick = self._tick_of(order)
                command = Command(
                    self.run, tick, order.action, order.ticks, self.epoch, order.sequence
                )
                self._pending[command.id] = _Pending(order, command, time.monotonic())
                self._waiting.add(command.id)
                commands.append(command)
        for command in commands:
            self._put(command)

    def _tick_of(self, order: Order) -> int:
        """The tick the run's schedule planned ``order`` for; 0 for one it does not hold (of
        a schedule that took a lost robot's work over, numbered on)."""
        steps = self._steps[order.robot]
        if order.sequence < len(steps) and steps[order.sequence][1] == order.action:
            return steps[order.sequence][0]
        return 0

    def _put(self, command: Command) -> None:
        # Stamped with this session: a bridge takes orders from the executor's session only.
        publisher = self._publishers[command.robot]
        with self._lock:
            self._order_sequence += 1
            info = stamp(publisher, self._order_sequence)
        publisher.put(encode(command), source_info=info)
        self.sent += 1

    def wait(self, timeout: float | None = None) -> Sequence[Completion]:
        deadline = None if timeout is None else time.monotonic() + timeout
        # An acknowledgement that came in while the executor was sending is told at the
        # earliest when it asked: its events keep the order of their times (the action log).
        asked = self.now()
        while True:
            again: list[Command] = []
            with self._lock:
                self._raise_lost_once()
                if self._completions:
                    done, self._completions = self._completions, []
                    return [c if c.at >= asked else replace(c, at=asked) for c in done]
                now = time.monotonic()
                wake = deadline
                for pending in self._pending.values():
                    due = pending.sent + self.settings.timeout
                    if due <= now:
                        if pending.tries > self.settings.retries:
                            robot = pending.order.robot
                            self._forget(robot)
                            self._reported.add(robot)
                            raise RobotError(
                                f"robot {robot}: no acknowledgement of its order "
                                f"{pending.order.sequence} after {pending.tries} tries of "
                                f"{self.settings.timeout:g} s",
                                robot,
                            )
                        pending.tries += 1
                        pending.sent = now
                        again.append(pending.command)
                        due = now + self.settings.timeout
                    wake = due if wake is None else min(wake, due)
                if not again:
                    if deadline is not None and now >= deadline:
                        return []
                    self._lock.wait(None if wake is None else max(wake - now, 0.0))
            for command in again:
                self._put(command)

    def _raise_lost_once(self) -> None:
        for robot, reason in sorted(self._lost.items()):
            if robot not in self._reported:
                self._reported.add(robot)
                self._forget(robot)
                raise RobotError(f"robot {robot}: {reason}", robot)

    def _forget(self, robot: int) -> None:
        """A lost robot's orders are not awaited any more (nor sent again)."""
        for command_id in [i for i, p in self._pending.items() if p.order.robot == robot]:
            del self._pending[command_id]
            self._waiting.discard(command_id)

    def _accept(self, key: str, ack: Ack) -> None:
        pending = self._pending.get(ack.id)
        if pending is None or ack.sequence != pending.order.sequence:
            self.garbage(
                key, PayloadError("wrong sequence", f"ack {ack.id} of sequence {ack.sequence}")
            )
            return
        if not ack.done:  # a receipt: the bridge holds the order, the robot is at work
            pending.tries, pending.sent = 1, time.monotonic()
            self.receipts += 1
            self._lock.notify_all()
            return
        robot, sequence = ack.robot, ack.sequence
        earlier = [p for p in self._pending.values() if p.order.robot == robot]
        if any(p.order.sequence < sequence for p in earlier):
            self.garbage(
                key, PayloadError("out of order", f"ack {ack.id} before the robot's earlier order")
            )
            return
        del self._pending[ack.id]
        self._waiting.discard(ack.id)
        self.acknowledged += 1
        # The reason comes from the network: printable, and short, before it is shown.
        error = "" if ack.ok else f"refused: {one_line(ack.error) or 'no reason given'}"
        self._completions.append(Completion(robot, sequence, ack.state, self.now(), error))
        self._lock.notify_all()
