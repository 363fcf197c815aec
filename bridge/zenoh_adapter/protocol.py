"""The tilebots Zenoh protocol, version 3 (docs/zenoh.md): key expressions, payloads, QoS and
session configuration. Everything both sides (executor and hardware bridge) must agree on
lives here, so a real driver can import it rather than copy it.

Keys, the run id first and the robot id before the verb::

    tilebots/<run>/robot/<id>/cmd       executor -> bridge   a command (reliable, BLOCK, real time)
    tilebots/<run>/robot/<id>/ack       bridge -> executor   its acknowledgement (same QoS)
    tilebots/<run>/robot/<id>/state     bridge -> anyone     the robot's state (DROP); also a
                                                             queryable answering with it
    tilebots/<run>/run                  executor queryable   the run's RunStarted event (JSON)
    tilebots/<run>/events               executor -> anyone   every executor event (DROP)
    tilebots/<run>/alive/robot/<id>/<zid>/<epoch>
                                        bridge token         robot's bridge, session <zid>, is up
                                                             and follows the run's <epoch>
    tilebots/<run>/alive/executor       executor token       the executor is up
    tilebots/<run>/alive/watcher/<zid>  follower token       a follower listens to the events

Every key is built by the functions below, nowhere else.
"""

from __future__ import annotations

import contextlib
import json
import logging
import re
import socket
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh
from tilebots.executor.core.events import Event, EventFormatError, event_from_json
from tilebots.maps.documents import RUN_ID_RULE, is_run_id, nesting
from tilebots.maps.text import one_line
from tilebots.maps.tilemap import Cell
from tilebots.robots.model import Action, ActionKind, RobotState

PROTOCOL = "tilebots-zenoh/3"
ORDERS_VERSION = 3
"""A bridge whose state reply says ``"protocol": 3`` (or more) takes sequenced orders (robots
at their own pace); one that does not say takes lockstep commands only (version 2)."""
QUEUE_LIMIT = 8
"""Sequenced orders a bridge holds for one robot beyond the one it carries out."""
SCHEMA = 1
"""Every payload carries ``"schema": 1``; any other version is garbage to this side."""
ENCODING = zenoh.Encoding.APPLICATION_JSON

MESSAGE_LIMIT = 64 * 1024
"""Bytes a command, acknowledgement, state or event may have (a robot's messages are tiny)."""
RUN_LIMIT = 64 * 1024 * 1024
"""Bytes a ``RunStarted`` may have (it carries the map and the whole schedule)."""
DEPTH_LIMIT = 16
"""Nesting a payload may have; this protocol's deepest (a schedule's cells) is 5."""
TRANSPORT_LIMIT = RUN_LIMIT + 1024 * 1024
"""Bytes a Zenoh message may have when it arrives (a payload, its key and Zenoh's own
fields): a larger one is dropped by Zenoh before it takes memory, the session goes on."""

LOG = logging.getLogger("tilebots.zenoh")


def run_key(run: str) -> str:
    """The prefix of every key of ``run``; the other keys are built on it."""
    return f"tilebots/{run}"


def robot_key(run: str, robot: int | str, verb: str) -> str:
    """``robot``'s ``verb`` (``cmd``, ``ack`` or ``state``); ``robot="*"`` matches them all."""
    return f"{run_key(run)}/robot/{robot}/{verb}"


def alive_robot_key(run: str, robot: int | str, driver: str = "", epoch: int = 0) -> str:
    """The liveliness token of ``robot``'s driver: the Zenoh session id ``driver`` of its
    bridge and the run's ``epoch`` it follows (0 before it has read the run):
    ``tilebots/<run>/alive/robot/<id>/<zid>/<epoch>``. Two drivers of one robot show as two
    sessions. Without ``driver``, the key of a bridge older than driver identity."""
    return f"{run_key(run)}/alive/robot/{robot}" + (f"/{driver}/{epoch}" if driver else "")


def alive_robots_pattern(run: str, robot: int | str = "*") -> str:
    """Every driver token of ``robot`` (``"*"``: of every robot), with or without a session id."""
    return f"{run_key(run)}/alive/robot/{robot}/**"


@dataclass(frozen=True)
class Driver:
    """Who drives a robot: its id, the Zenoh session id of its bridge ('' when the token does
    not say) and the run's epoch that bridge follows (0: not said, or not read yet)."""

    robot: int
    session: str
    epoch: int = 0


def driver_of(run: str, key: str) -> Driver | None:
    """The driver a liveliness key of ``run`` names (``.../alive/robot/<id>[/<zid>/<epoch>]``),
    or ``None`` for any other key; the robot id as :func:`robot_of` reads it."""
    robot = robot_of(key, run)
    prefix = f"{run_key(run)}/alive/robot/"
    if robot is None or not key.startswith(prefix):
        return None
    rest = key[len(prefix) :].split("/")[1:]  # [<zid>[, <epoch>]]
    if len(rest) > 2 or (len(rest) == 2 and not _EPOCH.fullmatch(rest[1])):
        return None
    return Driver(robot, rest[0] if rest else "", int(rest[1]) if len(rest) == 2 else 0)


_EPOCH = re.compile(r"0|[1-9][0-9]{0,18}")


def session_id(session: zenoh.Session) -> str:
    """The Zenoh session id (zid) of ``session``, as a key chunk."""
    return str(session.info.zid())


def alive_executor_key(run: str) -> str:
    return f"{run_key(run)}/alive/executor"


def alive_watcher_key(run: str, watcher: str) -> str:
    """The liveliness token of a follower of the events (its session's id); ``watcher="*"``
    matches every follower's."""
    return f"{run_key(run)}/alive/watcher/{watcher}"


def events_key(run: str) -> str:
    return f"{run_key(run)}/events"


def started_key(run: str) -> str:
    return f"{run_key(run)}/run"


def robot_of(key: str, run: str) -> int | None:
    """The robot id in a key of ``run`` (``tilebots/<run>/robot/<id>/<verb>`` or
    ``tilebots/<run>/alive/robot/<id>...``), or ``None``. The one key parser: it reads from
    the known prefix, so a run id that is itself a verb (``robot``) parses as any other."""
    prefix = run_key(run) + "/"
    if not key.startswith(prefix):
        return None
    parts = key[len(prefix) :].split("/")
    if parts[:1] == ["alive"]:
        parts = parts[1:]
    if len(parts) < 2 or parts[0] != "robot" or not _ROBOT_ID.fullmatch(parts[1]):
        return None
    return int(parts[1])


_ROBOT_ID = re.compile(r"0|[1-9][0-9]{0,8}")


def check_run_id(run: str) -> str:
    if not is_run_id(run):
        raise ValueError(f"run id {run[:40]!r}: expected {RUN_ID_RULE}")
    return run


# -- session configuration -------------------------------------------------------------------


@dataclass(frozen=True)
class SessionSettings:
    """How a session joins the network. ``listen`` / ``connect`` are Zenoh endpoints
    (``tcp/127.0.0.1:7447``); ``config_file`` a Zenoh JSON5 configuration applied first (the
    explicit settings win); multicast scouting stays off unless ``multicast`` is set.
    Nothing listens beyond what ``listen`` names: by default nothing at all."""

    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    multicast: bool = False
    connect_timeout: float = 15.0
    """Seconds a session keeps trying its ``connect`` endpoints when it opens (a bridge may be
    started before its executor listens); then it fails."""
    max_message: int = TRANSPORT_LIMIT
    """Bytes a message received may have; Zenoh drops larger ones."""


RETRY_PERIOD = 0.5
"""The longest a client waits between tries of its endpoints: a bridge that lost its executor
joins the one that listens there again within about this long."""


def open_session(settings: SessionSettings) -> zenoh.Session:
    """A Zenoh session as ``settings`` say; a clear ``ConnectionError`` when it cannot open."""
    try:
        config = (
            zenoh.Config.from_file(settings.config_file) if settings.config_file else zenoh.Config()
        )
        config.insert_json5("mode", json.dumps(settings.mode))
        config.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
        config.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
        config.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast))
        # A peer waits this long for scouting answers when it opens: none will come here.
        config.insert_json5("scouting/delay", "100")
        config.insert_json5("transport/link/rx/max_message_size", str(settings.max_message))
        if settings.connect:
            config.insert_json5("connect/timeout_ms", str(int(settings.connect_timeout * 1000)))
            retry = {"period_init_ms": 50, "period_max_ms": int(RETRY_PERIOD * 1000),
                     "period_increase_factor": 2}  # fmt: skip
            config.insert_json5("connect/retry", json.dumps(retry))
        return zenoh.open(config)
    except zenoh.ZError as error:
        where = ", ".join(settings.listen + settings.connect) or settings.config_file or "zenoh"
        reason = zenoh_reason(error)
        raise ConnectionError(f"{where}: cannot open a Zenoh session: {reason}") from None


_RUST_SOURCE = re.compile(r"\s+at\s+\S+\.rs:\d+\.?")


def zenoh_reason(error: Exception) -> str:
    """Zenoh's error message as one printable line, without the Rust source paths it ends
    its messages with (they say nothing to a user)."""
    return one_line(" ".join(_RUST_SOURCE.sub("", str(error)).split()))


def free_loopback_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def loopback_endpoint(port: int) -> str:
    return f"tcp/127.0.0.1:{port}"


COMMAND_QOS = {
    "congestion_control": zenoh.CongestionControl.BLOCK,
    "priority": zenoh.Priority.REAL_TIME,
    "reliability": zenoh.Reliability.RELIABLE,
    "encoding": ENCODING,
}
"""Commands and acknowledgements: never dropped, sent ahead of everything else."""
STREAM_QOS = {
    "congestion_control": zenoh.CongestionControl.DROP,
    "priority": zenoh.Priority.DATA,
    "encoding": ENCODING,
}
"""State and event streams: may drop under congestion rather than hold the run up."""
ALL_REPLIES = zenoh.ConsolidationMode.NONE
"""Queries take every reply: by default Zenoh keeps one per key, and a stranger answering on
the same key could then hide the real answer."""


# -- payloads --------------------------------------------------------------------------------


class PayloadError(ValueError):
    """A payload that is not a message of this protocol; ``kind`` names the sort of garbage
    (logged once per kind), the message says what."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class Command:
    """``robot`` is to carry out ``action`` on ``tick``. ``id`` is ``<run>:<tick>:<robot>``:
    a retried (or, after a resume, re-sent) command has the same id, and a bridge carries
    out an id once, acknowledging again what it did the first time.

    A *sequenced order* (``sequence`` set: robots at their own pace) is the robot's
    ``sequence``-th action of the run, waits not counted; its id is
    ``<run>:s<sequence>:<robot>`` and ``tick`` the tick the schedule planned it for. A bridge
    carries a robot's orders out in sequence order."""

    run: str
    tick: int
    action: Action
    ticks: int = 1
    """How many ticks the action takes (the run's durations)."""
    epoch: int = 0
    """The epoch of the executor that sent it (``RunStarted.epoch``; 0: not said): a bridge
    ignores commands of an epoch older than the run's it knows (an executor taken over)."""
    sequence: int | None = None
    """The robot's step this order is (sequenced orders), or ``None`` (a lockstep command)."""

    @property
    def id(self) -> str:
        if self.sequence is not None:
            return order_id(self.run, self.action.robot, self.sequence)
        return f"{self.run}:{self.tick}:{self.action.robot}"

    @property
    def robot(self) -> int:
        return self.action.robot

    def to_json(self) -> dict[str, Any]:
        return {
            "schema": SCHEMA,
            "run": self.run,
            "id": self.id,
            "tick": self.tick,
            "robot": self.robot,
            "action": self.action.kind.value,
            "cell": None if self.action.cell is None else list(self.action.cell),
            "ticks": self.ticks,
            "epoch": self.epoch,
        } | ({} if self.sequence is None else {"sequence": self.sequence})


def order_id(run: str, robot: int, sequence: int) -> str:
    """The id of ``robot``'s sequenced order ``sequence``: ``<run>:s<sequence>:<robot>``."""
    return f"{run}:s{sequence}:{robot}"


@dataclass(frozen=True)
class Ack:
    """A bridge's answer to command ``id``: ``ok`` with the robot's state after it, or not
    ``ok`` with ``error`` saying why the bridge refused or failed it."""

    run: str
    id: str
    tick: int
    robot: int
    ok: bool
    state: RobotState
    error: str = ""
    sequence: int | None = None
    """The order's sequence number, for an answer to a sequenced order."""
    done: bool = True
    """``False``: a *receipt*, the answer to an order sent again while the bridge still
    holds it (queued, or being carried out): not done yet, but not lost either."""

    def to_json(self) -> dict[str, Any]:
        return {
            "schema": SCHEMA,
            "run": self.run,
            "id": self.id,
            "tick": self.tick,
            "robot": self.robot,
            "ok": self.ok,
            "state": state_json(self.state),
            "error": self.error or None,
        } | ({} if self.sequence is None else {"sequence": self.sequence}) | (
            {} if self.done else {"done": False}
        )


def state_json(state: RobotState) -> dict[str, Any]:
    return {"robot": state.robot, "cell": list(state.cell), "carrying": state.carrying}


def load_json(payload: bytes, limit: int = MESSAGE_LIMIT) -> Any:
    """The JSON value of an untrusted payload: its size and nesting checked before it is
    parsed, so no payload makes the parser recurse or swell; or :class:`PayloadError`."""
    if len(payload) > limit:
        raise PayloadError("oversized payload", f"{len(payload):,} bytes, at most {limit:,}")
    if nesting(payload) > DEPTH_LIMIT:
        raise PayloadError("too deep payload", f"nested deeper than {DEPTH_LIMIT} levels")
    try:
        return json.loads(payload)
    except (ValueError, UnicodeDecodeError):
        raise PayloadError("bad JSON", "not JSON") from None


def encode(message: Command | Ack | dict[str, Any]) -> bytes:
    data = message if isinstance(message, dict) else message.to_json()
    return json.dumps(data, separators=(",", ":"), allow_nan=False).encode()


def decode_json(payload: bytes, run: str, limit: int = MESSAGE_LIMIT) -> dict[str, Any]:
    """The JSON object of a payload of this protocol and run, or :class:`PayloadError`."""
    data = load_json(payload, limit)
    if not isinstance(data, dict):
        raise PayloadError("bad JSON", "not a JSON object")
    if data.get("schema") != SCHEMA:
        raise PayloadError("wrong schema", f"schema {shorten(data.get('schema'))}, expected 1")
    for field in ("run", "run_id"):  # messages name their run "run", events "run_id"
        if field in data and data[field] != run:
            raise PayloadError("foreign run", f"run {shorten(data[field])}, expected {run}")
    return data


def event_of(
    sample: zenoh.Sample, run: str, garbage: Callable[[str, PayloadError], None]
) -> Event | None:
    """The event a sample on ``events`` of ``run`` carries, or ``None`` where it is garbage
    (told to ``garbage`` with its key)."""
    try:
        return decode_event(sample.payload.to_bytes(), run)
    except PayloadError as error:
        garbage(str(sample.key_expr), error)
        return None


def decode_event(payload: bytes, run: str) -> Event:
    """The executor event of a payload on ``events`` of ``run``, or :class:`PayloadError`."""
    data = decode_json(payload, run, RUN_LIMIT)  # the stream's RunStarted carries the schedule
    try:
        return event_from_json(data)
    except EventFormatError as error:
        raise PayloadError("bad event", str(error)) from None


def command_from_json(data: dict[str, Any], run: str) -> Command:
    try:
        kind = ActionKind(data["action"])
        robot, tick, ticks = data["robot"], data["tick"], data.get("ticks", 1)
        epoch, sequence = data.get("epoch", 0), data.get("sequence")
        if not all(is_count(v) for v in (robot, tick, ticks, epoch)):
            raise ValueError
        if sequence is not None and (not is_count(sequence) or kind is ActionKind.WAIT):
            raise ValueError  # an order is an action: waits are not sent at one's own pace
        cell = None if kind is ActionKind.WAIT else cell_of(data["cell"])
        command = Command(run, tick, Action(robot, kind, cell), ticks, epoch, sequence)
    except (KeyError, ValueError, TypeError):
        raise PayloadError("bad command", f"not a command: {shorten(data)}") from None
    if data.get("id") != command.id:
        raise PayloadError("bad command", f"id {shorten(data.get('id'))}, expected {command.id}")
    return command


def ack_from_json(data: dict[str, Any], run: str) -> Ack:
    try:
        state = data["state"]
        robot = data["robot"]
        if not (is_count(robot) and is_count(data["tick"]) and isinstance(data["ok"], bool)):
            raise ValueError
        if not isinstance(data["id"], str) or not isinstance(state["carrying"], bool):
            raise ValueError
        error, sequence = data.get("error") or "", data.get("sequence")
        done = data.get("done", True)
        if not isinstance(error, str) or not (sequence is None or is_count(sequence)):
            raise ValueError
        if not isinstance(done, bool):
            raise ValueError
        robot_state = RobotState(robot, cell_of(state["cell"]), state["carrying"])
        return Ack(
            run, data["id"], data["tick"], robot, data["ok"], robot_state, error, sequence, done
        )
    except (KeyError, ValueError, TypeError):
        raise PayloadError("bad ack", f"not an acknowledgement: {shorten(data)}") from None


def state_from_json(data: dict[str, Any], robot: int) -> RobotState | None:
    """A bridge's state reply; ``None`` when the bridge does not know the run yet."""
    if data.get("known") is False:
        return None
    try:
        state = RobotState(robot, cell_of(data["cell"]), data["carrying"])
        if data.get("robot") != robot or not isinstance(state.carrying, bool):
            raise ValueError
        return state
    except (KeyError, ValueError, TypeError):
        raise PayloadError("bad state", f"not a robot state: {shorten(data)}") from None


def is_count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def cell_of(value: Any) -> Cell:
    if isinstance(value, list) and len(value) == 2 and all(is_count(v) for v in value):
        return (value[0], value[1])
    raise ValueError(f"not a cell: {value!r}")


def shorten(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class GarbageLog:
    """Logs garbage once per kind (a flood of any size, on any number of keys, is a line per
    kind), every key and message escaped; counts it all, and :meth:`summary` says how much."""

    KEYS_COUNTED = 100_000
    """Distinct keys remembered for the count; beyond, the count says "at least"."""

    def __init__(self, side: str) -> None:
        self.side = side
        self.seen: dict[str, int] = {}
        """Messages ignored, by kind."""
        self.keys: set[str] = set()
        self._lock = threading.Lock()  # zenoh calls from its own threads

    def __call__(self, key: str, error: PayloadError) -> None:
        with self._lock:
            self.seen[error.kind] = self.seen.get(error.kind, 0) + 1
            if len(self.keys) < self.KEYS_COUNTED:
                self.keys.add(key)
            first = self.seen[error.kind] == 1
        if first:
            LOG.warning(
                "tilebots: warning: %s: ignored %s on %s: %s (once per kind)",
                self.side, error.kind, one_line(key[:200]), one_line(str(error)),
            )  # fmt: skip

    @property
    def total(self) -> int:
        return sum(self.seen.values())

    def summary(self) -> None:
        """One line with the counts, when anything was ignored (at the end of a session)."""
        if not self.total:
            return
        keys = len(self.keys)
        more = "at least " if keys >= self.KEYS_COUNTED else ""
        kinds = ", ".join(f"{kind} {count:,}" for kind, count in sorted(self.seen.items()))
        LOG.warning(
            "tilebots: warning: %s: %s garbage message%s on %s%s key%s ignored (%s)",
            self.side, f"{self.total:,}", "s" if self.total > 1 else "",
            more, f"{keys:,}", "s" if keys > 1 else "", kinds,
        )  # fmt: skip


def undeclare_all(entities: list) -> None:
    """Undeclare publishers, subscribers, queryables and tokens, newest first; an entity of a
    session already closed is gone anyway."""
    for entity in reversed(entities):
        with contextlib.suppress(zenoh.ZError):
            entity.undeclare()
    entities.clear()
