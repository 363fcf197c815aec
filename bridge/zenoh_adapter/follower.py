"""A follower of a run over Zenoh (what `tilebots watch` shows): it rebuilds the run's state
from the executor's event stream, from any machine that reaches the executor, joining late
or not, and passes every event on to observers (a Rerun view). Keys and payloads:
docs/zenoh.md.

A run in lockstep advances the state as its ticks end; a run at the robots' own pace (no
``TickEnded``) as its steps are acknowledged done: to the last tick every step of which, and
of every earlier tick, is done. Either way the state comes from the schedule, so a dropped
event leaves no gap (a robot's later step done says its earlier ones are)."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Sequence

import zenoh
from tilebots.bridge.zenoh_adapter.protocol import (
    GarbageLog,
    alive_executor_key,
    alive_watcher_key,
    event_of,
    events_key,
)
from tilebots.bridge.zenoh_adapter.senders import ExecutorSender
from tilebots.executor.core.events import (
    ActionDone,
    Event,
    Finished,
    Observer,
    RunStarted,
    RunView,
    TickEnded,
    advance_to,
    apply_event,
)
from tilebots.robots.model import ActionKind

LAST_WORDS = 2.0
"""Seconds a follower still waits for the run's last events once the executor's token is
gone: the token's deletion travels ahead of the data (declarations have a higher priority),
so the ``Finished`` sent just before it may still be on its way."""


class RunFollower:
    """Rebuilds a run from its event stream (and its ``run`` queryable, for a late joiner):
    the static part from ``RunStarted``, the state from the schedule as ticks end; every event
    also goes to ``observers`` (a Rerun view)."""

    def __init__(
        self, session: zenoh.Session, run: str, observers: Sequence[Observer] = ()
    ) -> None:
        self.session = session
        self.run = run
        self.view: RunView | None = None
        self.observers = list(observers)
        self.garbage = GarbageLog("watch")
        self.executor = ExecutorSender(session, run, self.garbage, timeout=1.0)
        self._changed = threading.Condition()
        self._pending: list[tuple[Event, zenoh.Sample]] = []
        self._gone_at: float | None = None
        self._steps: list[list[int]] = []
        """Every robot's steps' ticks in the run's schedule (waits are no steps)."""
        self._done: list[int] = []
        """Every robot's steps known done (a run at the robots' own pace)."""
        self._subscriber = session.declare_subscriber(events_key(run), self._on_event)
        self.executor_gone = False
        self._executor = session.liveliness().declare_subscriber(
            alive_executor_key(run), self._on_executor, history=True
        )
        # Declared after the subscriber: whoever sees the token knows the follower listens.
        self._token = session.liveliness().declare_token(alive_watcher_key(run, str(session.zid())))

    def _on_event(self, sample: zenoh.Sample) -> None:
        event = event_of(sample, self.run, self.garbage)
        if event is None:
            return
        with self._changed:
            # Who sent it is checked in follow(): telling may take a query, never made here.
            self._pending.append((event, sample))
            self._changed.notify_all()

    def _on_executor(self, sample: zenoh.Sample) -> None:
        with self._changed:
            self.executor_gone = sample.kind == zenoh.SampleKind.DELETE
            self._gone_at = time.monotonic() if self.executor_gone else None
            if not self.executor_gone:
                self.executor.executor_changed()
            self._changed.notify_all()

    def _silent_too_long(self) -> bool:
        """The executor is gone and its last words had their time to arrive."""
        gone = self._gone_at
        return gone is not None and time.monotonic() - gone > LAST_WORDS

    def follow(
        self, deadline: float, progress: Callable[[RunView], None] | None = None
    ) -> RunView | None:
        """Apply events until the run's ``Finished`` or ``deadline`` (monotonic seconds)."""
        while time.monotonic() < deadline:
            if self.view is None:
                started = self.executor.learn()
                if started is not None:
                    self._apply(started)
            with self._changed:
                if not self._pending:
                    if self._silent_too_long() and self.view is not None:
                        return self.view  # the executor went away without a last word
                    self._changed.wait(min(0.5, max(deadline - time.monotonic(), 0)))
                events, self._pending = self._pending, []
            for event, sample in events:
                if not self.executor.admits(event, sample):
                    continue
                tick = None if self.view is None else self.view.tick
                self._apply(event)
                moved = isinstance(event, ActionDone) and self.view and self.view.tick != tick
                if progress is not None and self.view and (isinstance(event, TickEnded) or moved):
                    progress(self.view)
            if self.view is not None and self.view.finished is not None:
                return self.view
        return self.view

    def _apply(self, event: Event) -> None:
        if (
            isinstance(event, RunStarted)
            and self.view is not None
            and event.ticks == self.view.started.ticks
        ):
            return  # a resumed run's new start: what we have is further along
        if isinstance(event, RunStarted):
            self.view = apply_event(self.view, event)
            self._count_steps(event)
        elif isinstance(event, ActionDone) and self.view is not None:
            self._step_done(event)
        elif isinstance(event, TickEnded | Finished) and self.view is not None:
            # The state comes from the schedule, tick by tick as they end: a dropped event
            # (the stream may drop) leaves no gap, and nothing is applied twice.
            last = event.tick if isinstance(event, TickEnded) else event.makespan
            view = advance_to(self.view, last)
            self.view = view if isinstance(event, TickEnded) else apply_event(view, event)
        for observer in tuple(self.observers):
            try:
                observer(event)
            except Exception as error:  # a viewer that dies must not stop the watch
                self.observers.remove(observer)
                print(f"tilebots: warning: watch: observer dropped: {error}", file=sys.stderr)

    def _count_steps(self, started: RunStarted) -> None:
        self._steps = [[] for _ in range(started.robots)]
        for tick, actions in enumerate(started.ticks, start=1):
            for action in actions:
                if action.kind is not ActionKind.WAIT and 0 <= action.robot < started.robots:
                    self._steps[action.robot].append(tick)
        # A resumed run goes on after its first tick's earlier ones: their steps are done.
        self._done = [sum(t < started.first_tick for t in ticks) for ticks in self._steps]

    def _step_done(self, done: ActionDone) -> None:
        """A robot's step is done: the state goes to the last tick all of whose steps are."""
        assert self.view is not None
        if not 0 <= done.robot < len(self._done):
            return
        steps = self._steps[done.robot]
        self._done[done.robot] = max(self._done[done.robot], min(done.sequence + 1, len(steps)))
        ahead = [t[d] - 1 for t, d in zip(self._steps, self._done, strict=True) if d < len(t)]
        self.view = advance_to(self.view, min(ahead, default=self.view.started.makespan))

    def close(self) -> None:
        for entity in (self._token, self._executor, self._subscriber):
            entity.undeclare()
        self.garbage.summary()
