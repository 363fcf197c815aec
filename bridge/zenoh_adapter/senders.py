"""Who sent a message: the executor's session, known by its Zenoh id.

The executor stamps every event it publishes with its session's id (Zenoh's ``source_info``),
and Zenoh itself names the session that answers the run's ``run`` queryable
(``reply.replier_id``). A consumer learns the executor's id from that answer and takes
``RunStarted``, ``Finished`` (a bridge) or any event (a follower) only from that session: a
peer that publishes on the run's keys cannot start, end or advance the run for it. When the
executor's liveliness token comes up again (a resumed run: a new session), the id is learnt
anew the next time a message from another session arrives.
"""

from __future__ import annotations

from dataclasses import dataclass

import zenoh
from tilebots.bridge.zenoh_adapter.protocol import (
    ALL_REPLIES,
    GarbageLog,
    PayloadError,
    decode_event,
    started_key,
)
from tilebots.executor.core.events import Event, RunStarted


def sender_of(sample: zenoh.Sample) -> str | None:
    """The Zenoh id of the session that stamped ``sample``, or ``None`` (not stamped)."""
    info = sample.source_info
    return None if info is None else str(info.source_id.zid)


def stamp(publisher: zenoh.Publisher, sequence: int) -> zenoh.SourceInfo:
    """The ``source_info`` an executor's event carries: its publisher (and session) id."""
    return zenoh.SourceInfo(publisher.id, sequence)


@dataclass(frozen=True)
class Announced:
    """The run's ``RunStarted`` as its ``run`` queryable answered it, and who answered."""

    started: RunStarted
    executor: str


def fetch_started(
    session: zenoh.Session, run: str, garbage: GarbageLog, timeout: float
) -> Announced | None:
    """Ask the run's ``run`` queryable (the executor's) for the run's static event."""
    key = started_key(run)
    for reply in session.get(key, timeout=timeout, consolidation=ALL_REPLIES):
        if reply.ok is None or reply.replier_id is None:
            continue
        try:
            event = decode_event(reply.ok.payload.to_bytes(), run)
        except PayloadError as error:
            garbage(key, error)
            continue
        if isinstance(event, RunStarted) and event.run_id == run:
            return Announced(event, str(reply.replier_id.zid))
        garbage(key, PayloadError("bad run", f"a {type(event).__name__}, not run {run}'s start"))
    return None


class ExecutorSender:
    """Tells the executor's messages from anyone else's on run ``run``'s keys. Not thread
    safe: call it from one thread (it may ask the ``run`` queryable, which a Zenoh callback
    must never do)."""

    def __init__(
        self, session: zenoh.Session, run: str, garbage: GarbageLog, timeout: float = 2.0
    ) -> None:
        self.session = session
        self.run = run
        self.garbage = garbage
        self.timeout = timeout
        self.executor: str | None = None
        self._stale = True

    def learn(self) -> RunStarted | None:
        """Ask who the executor is now; its ``RunStarted``, or ``None`` when none answers."""
        announced = fetch_started(self.session, self.run, self.garbage, self.timeout)
        # Asked once per token change (and while no executor has answered yet): a flood of
        # strangers does not make a query each.
        self._stale = False
        if announced is None:
            return None
        self.executor, self._stale = announced.executor, False
        return announced.started

    def executor_changed(self) -> None:
        """The executor's token came (back) up: its session may be a new one."""
        self._stale = True

    def accepts(self, sample: zenoh.Sample) -> bool:
        """Whether the executor's session sent ``sample``."""
        sender = sender_of(sample)
        if sender is None:
            return False
        if sender != self.executor and (self._stale or self.executor is None):
            self.learn()
        return sender == self.executor

    def admits(self, event: Event, sample: zenoh.Sample) -> bool:
        """Whether the executor's session sent ``event``; if not, it is garbage, counted."""
        if self.accepts(sample):
            return True
        name = type(event).__name__
        error = PayloadError("foreign sender", f"{name} not from the executor's session")
        self.garbage(str(sample.key_expr), error)
        return False
