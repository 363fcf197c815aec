"""The executor's side of the protocol: a :class:`~tilebots.robots.port.RobotFleet` whose
robots are hardware bridges, and the publisher of the run's events.

A tick's commands go out to every robot at once and their acknowledgements are awaited
together, so a tick costs one round trip, not one per robot. A command not acknowledged in
``timeout`` seconds is sent again (same id: the bridge carries an id out once) up to
``retries`` times; a bridge whose liveliness token goes away fails its robot at once.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import zenoh
from tilebots.bridge.zenoh_adapter.protocol import (
    ALL_REPLIES,
    COMMAND_QOS,
    ENCODING,
    STREAM_QOS,
    Ack,
    Command,
    GarbageLog,
    PayloadError,
    ack_from_json,
    alive_executor_key,
    alive_robots_pattern,
    decode_json,
    driver_of,
    encode,
    events_key,
    is_count,
    robot_key,
    robot_of,
    started_key,
    state_from_json,
    undeclare_all,
)
from tilebots.bridge.zenoh_adapter.senders import sender_of, stamp
from tilebots.executor.core.events import Event, Finished, RunStarted, event_to_json
from tilebots.maps.text import one_line
from tilebots.robots.model import Action, ActionKind, RobotState
from tilebots.robots.port import RobotError


@dataclass(frozen=True)
class FleetSettings:
    """``timeout`` seconds to wait for an acknowledgement before sending a command again,
    ``retries`` times at most; ``presence_timeout`` seconds to wait for every robot's bridge
    before the first tick."""

    timeout: float = 0.5
    retries: int = 5
    presence_timeout: float = 60.0

    def __post_init__(self) -> None:
        if not self.timeout > 0 or self.retries < 0 or not self.presence_timeout > 0:
            raise ValueError("fleet settings: timeout and presence_timeout > 0, retries >= 0")


EDGE_EVENT_QOS = STREAM_QOS | {"congestion_control": zenoh.CongestionControl.BLOCK}
"""A run's first and last events: never dropped, and at the stream's own priority, so they
keep their place in it (a higher priority would overtake the ticks before them)."""


class BridgesMissing(ConnectionError):
    """Some robots' bridges did not show up in time; the message names them."""


class TwoDrivers(ConnectionError):
    """A robot has two drivers at once (two bridge sessions hold its token): nothing runs."""


class SecondExecutor(ConnectionError):
    """The run already has an executor (its token is up): a second one does not start."""


def refuse_second_executor(session: zenoh.Session, run: str) -> None:
    """One executor per run: a resume of a run whose executor still lives (or one started with
    the run id of another) is refused before it declares anything. A killed executor's token
    is gone within milliseconds; a hung one's after Zenoh's lease."""
    for reply in session.liveliness().get(alive_executor_key(run), timeout=2.0):
        if reply.ok is not None:
            raise SecondExecutor(
                f"run {run} already has an executor (its liveliness token is up): "
                "not starting a second one"
            )


class ZenohFleet:
    """The robots of run ``started.run_id``, driven over ``session``.

    It answers ``tilebots/<run>/run`` queries with ``started`` (the bridges read the world
    from it), declares the executor's liveliness token, and follows the bridges' tokens.
    Close it (or use it as a context manager) to undeclare everything.
    """

    def __init__(
        self, session: zenoh.Session, started: RunStarted, settings: FleetSettings = FleetSettings()
    ) -> None:
        refuse_second_executor(session, started.run_id)
        self.session = session
        self.run = started.run_id
        self.robots = started.robots
        self.durations = started.durations
        self.epoch = started.epoch
        self.settings = settings
        self.garbage = GarbageLog("executor")
        self._lock = threading.Condition()
        self._acks: dict[str, Ack] = {}
        self._waiting: set[str] = set()
        self._tokens: dict[int, set[tuple[str, int]]] = {}
        """The (session id, epoch) of every robot's tokens that are up: a bridge that reads a
        newer epoch declares its new token before it takes the old one back."""
        self._lost: dict[int, str] = {}
        self.protocols: dict[int, int] = {}
        """The protocol version every robot's bridge says it speaks (its state reply)."""
        self.sent = 0
        """Commands published, retries included."""
        self.acknowledged = 0
        self._started_json = encode(event_to_json(started))
        self._declared: list = []
        run = self.run
        self._declared.append(session.declare_queryable(started_key(run), self._on_run_query))
        self._declared.append(
            session.liveliness().declare_subscriber(
                alive_robots_pattern(run), self._on_alive, history=True
            )
        )
        self._declared.append(session.declare_subscriber(robot_key(run, "*", "ack"), self._on_ack))
        self._publishers = [
            session.declare_publisher(robot_key(run, r, "cmd"), **COMMAND_QOS)
            for r in range(self.robots)
        ]
        self._declared.extend(self._publishers)
        self._declared.append(session.liveliness().declare_token(alive_executor_key(run)))

    # -- zenoh callbacks (on a zenoh thread: never raise, never block) ------------------------

    def _on_run_query(self, query: zenoh.Query) -> None:
        with contextlib.suppress(zenoh.ZError):  # the asker may have gone away
            query.reply(started_key(self.run), self._started_json, encoding=ENCODING)

    def _on_alive(self, sample: zenoh.Sample) -> None:
        driver = driver_of(self.run, str(sample.key_expr))
        if driver is None or not 0 <= driver.robot < self.robots:
            return
        robot = driver.robot
        with self._lock:
            tokens = self._tokens.setdefault(robot, set())
            if sample.kind == zenoh.SampleKind.PUT:
                tokens.add((driver.session, driver.epoch))
                sessions = _newest(tokens)
                if len(sessions) == 1:
                    self._lost.pop(robot, None)
                else:  # mid-run, a second driver fails the robot: the run stops, kept
                    self._lost[robot] = f"it has {two_drivers(sessions)}"
            else:
                tokens.discard((driver.session, driver.epoch))
                if not tokens:
                    self._lost[robot] = "its bridge went away (liveliness token deleted)"
            self._lock.notify_all()

    def present(self) -> set[int]:
        """The robots whose bridge is up now."""
        with self._lock:
            return {robot for robot, tokens in self._tokens.items() if tokens}

    def drivers(self) -> dict[int, frozenset[str]]:
        """The session ids of every robot's bridges whose token is up now and follows the
        newest epoch among them (one of an older epoch gives way: it drives nothing)."""
        with self._lock:
            return {robot: frozenset(_newest(held)) for robot, held in self._tokens.items()}

    def wait_until(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Wait (at most ``timeout`` s) until ``condition`` holds; it is asked again at each
        change of the bridges' tokens and acknowledgements."""
        with self._lock:
            return self._lock.wait_for(condition, timeout)

    def wait_for_present(self, window: float) -> set[int]:
        """The robots whose bridge is up within ``window`` seconds (sooner when all are):
        a resumed run sees the bridges that outlived their executor before it starts any."""
        self.wait_until(lambda: len(self.present()) == self.robots, window)
        return self.present()

    def _from_driver(self, robot: int, sample: zenoh.Sample) -> bool:
        """Whether ``sample`` comes from the session whose token drives ``robot`` (a token
        without a session id, of an older bridge, vouches for any sender)."""
        sessions = _newest(self._tokens.get(robot, set()))
        return not sessions or "" in sessions or sender_of(sample) in sessions

    def check_drivers(self) -> None:
        """Raise :class:`TwoDrivers` when a robot has two bridges."""
        for robot, sessions in sorted(self.drivers().items()):
            if len(sessions) > 1:
                raise TwoDrivers(f"robot {robot} has {two_drivers(sessions)}")

    def _on_ack(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            ack = ack_from_json(decode_json(sample.payload.to_bytes(), self.run), self.run)
            if robot_of(key, self.run) != ack.robot or not 0 <= ack.robot < self.robots:
                raise PayloadError("unknown robot", f"ack for robot {ack.robot} on {key}")
        except PayloadError as error:
            self.garbage(key, error)
            return
        with self._lock:
            if not self._from_driver(ack.robot, sample):
                sender = sender_of(sample) or "an unstamped sender"
                self.garbage(key, PayloadError("foreign sender", f"ack {ack.id} from {sender}"))
                return
            if ack.id not in self._waiting:
                kind = "duplicate ack" if ack.id in self._acks else "late or unknown ack"
                self.garbage(key, PayloadError(kind, f"ack {ack.id} not awaited"))
                return
            self._accept(key, ack)

    def _accept(self, key: str, ack: Ack) -> None:
        """Take ``ack`` of a command awaited, from the robot's driver (under the lock)."""
        if ack.sequence is not None or not ack.done:
            self.garbage(key, PayloadError("wrong sequence", f"ack {ack.id} of an order"))
            return
        self._waiting.discard(ack.id)
        self._acks[ack.id] = ack
        # Wake the tick up once, when its last acknowledgement is in (or one is a refusal):
        # a wake-up per robot would make a tick with K robots cost K context switches.
        if not self._waiting or not ack.ok:
            self._lock.notify_all()

    # -- RobotFleet ---------------------------------------------------------------------------

    def wait_for_bridges(self, check: Callable[[], None] | None = None) -> None:
        """Block until every robot's bridge is up and listening, or :class:`BridgesMissing`;
        ``check`` (called now and then) may raise to give up sooner."""
        deadline = time.monotonic() + self.settings.presence_timeout
        with self._lock:
            while True:
                self.check_drivers()
                if len(self.present()) == self.robots:
                    break
                if check is not None:
                    check()
                left = deadline - time.monotonic()
                if left <= 0:
                    missing = sorted(set(range(self.robots)) - self.present())
                    raise BridgesMissing(
                        f"no bridge for robot{'s' if len(missing) > 1 else ''} "
                        f"{', '.join(map(str, missing))} after "
                        f"{self.settings.presence_timeout:g} s (run {self.run})"
                    )
                self._lock.wait(min(left, 0.2))
        # A put right after a subscriber's declaration can be lost: wait for the routes too.
        for robot, publisher in enumerate(self._publishers):
            while not publisher.matching_status.matching:
                if time.monotonic() > deadline:
                    raise BridgesMissing(f"robot {robot}'s bridge does not listen to commands")
                with self._lock:
                    self._lock.wait(0.01)

    def states(self) -> Sequence[RobotState]:
        self.wait_for_bridges()
        states = []
        for robot in range(self.robots):
            states.append(self._query_state(robot))
        return states

    def _query_state(self, robot: int) -> RobotState:
        key = robot_key(self.run, robot, "state")
        for _ in range(self.settings.retries + 1):
            timeout = self.settings.timeout
            for reply in self.session.get(key, timeout=timeout, consolidation=ALL_REPLIES):
                if reply.ok is None:
                    continue
                try:
                    data = decode_json(reply.ok.payload.to_bytes(), self.run)
                    state = state_from_json(data, robot)
                except PayloadError as error:
                    self.garbage(key, error)
                    continue
                if state is not None:
                    version = data.get("protocol")
                    self.protocols[robot] = version if is_count(version) else 2
                    return state
        raise RobotError(f"robot {robot}: its bridge does not report a state", robot)

    def perform(self, actions: Sequence[Action], tick: int) -> Sequence[RobotState]:
        commands = [
            Command(self.run, tick, action, self._ticks_of(action), self.epoch)
            for action in actions
        ]
        pending = {c.id: c for c in commands}
        with self._lock:
            self._waiting.update(pending)
        try:
            for _attempt in range(self.settings.retries + 1):
                self._raise_lost(commands)  # a robot already lost (or driven twice) gets nothing
                for command in pending.values():
                    self._publishers[command.robot].put(encode(command))
                    self.sent += 1
                deadline = time.monotonic() + self.settings.timeout
                with self._lock:
                    while True:
                        self._raise_lost(commands)
                        for command_id in [i for i in pending if i in self._acks]:
                            del pending[command_id]
                        left = deadline - time.monotonic()
                        if not pending or left <= 0:
                            break
                        self._lock.wait(left)
                if not pending:
                    break
            if pending:
                robot = min(c.robot for c in pending.values())
                raise RobotError(
                    f"robot {robot}: no acknowledgement after {self.settings.retries + 1} "
                    f"tries of {self.settings.timeout:g} s",
                    robot,
                )
            with self._lock:
                acks = [self._acks.pop(c.id) for c in commands]
        finally:
            with self._lock:
                self._waiting.difference_update(c.id for c in commands)
        for ack in acks:
            if not ack.ok:
                # The reason comes from the network: printable, and short, before it is shown.
                raise RobotError(f"robot {ack.robot}: refused: {one_line(ack.error)}", ack.robot)
        self.acknowledged += len(acks)
        return [ack.state for ack in acks]

    def _raise_lost(self, commands: Sequence[Command]) -> None:
        with self._lock:
            for robot, reason in self._lost.items():
                if any(c.robot == robot for c in commands):
                    raise RobotError(f"robot {robot}: {reason}", robot)

    def _ticks_of(self, action: Action) -> int:
        move, pick, place = self.durations
        return {ActionKind.MOVE: move, ActionKind.PICK: pick, ActionKind.PLACE: place}.get(
            action.kind, 1
        )

    def close(self) -> None:
        undeclare_all(self._declared)
        self.garbage.summary()

    def __enter__(self) -> ZenohFleet:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


class EventPublisher:
    """An executor observer that publishes every event on ``tilebots/<run>/events``.

    The stream may drop under congestion (a slow follower never holds the robots up), except
    the run's first and last events, which are never dropped: a follower heals any other
    gap from the schedule ``RunStarted`` carries. Every event is stamped with the session's
    id (senders.py): followers and bridges take events from this session only."""

    name = "zenoh events"

    def __init__(self, session: zenoh.Session, run: str) -> None:
        self._session = session
        self._key = events_key(run)
        self._publisher = session.declare_publisher(self._key, **STREAM_QOS)
        self._sequence = 0

    def __call__(self, event: Event) -> None:
        payload = encode(event_to_json(event))
        self._sequence += 1
        source = stamp(self._publisher, self._sequence)
        if isinstance(event, RunStarted | Finished):
            self._session.put(self._key, payload, source_info=source, **EDGE_EVENT_QOS)
        else:
            self._publisher.put(payload, source_info=source)

    def close(self) -> None:
        with contextlib.suppress(zenoh.ZError):
            self._publisher.undeclare()


def _newest(tokens: set[tuple[str, int]]) -> set[str]:
    """The sessions of the tokens (session, epoch) that follow the newest epoch among them."""
    if not tokens:
        return set()
    newest = max(epoch for _, epoch in tokens)
    return {session for session, epoch in tokens if epoch == newest}


def two_drivers(sessions: Iterable[str]) -> str:
    names = ", ".join(session or "(no session id)" for session in sorted(sessions))
    return f"two drivers (bridge sessions {names}): stop all but one"
