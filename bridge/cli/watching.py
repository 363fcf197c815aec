"""`tilebots watch`: follow a run from its Zenoh event stream, from any machine that reaches
the executor: progress lines as ticks end, the final state (``--json``: as JSON), and, with
the Rerun flags, the same recording `run` itself would log.

Exit status 0 when the run finished, 1 when it failed, stopped, or was not seen in time.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from collections.abc import Sequence

from tilebots.bridge.cli import viewing
from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.network import add_client_arguments, open_client_session
from tilebots.bridge.cli.runs import run_id_argument
from tilebots.bridge.cli.stopping import terminating_on_sigterm
from tilebots.executor.events import (
    Event,
    EventFormatError,
    Finished,
    RunStarted,
    RunStatus,
    RunView,
    TickEnded,
    advance_to,
    apply_event,
    event_from_json,
)


def register(commands: argparse._SubParsersAction) -> None:
    watch = commands.add_parser("watch", help="follow a run from its Zenoh event stream")
    watch.add_argument(
        "--run", dest="run_id", required=True, type=run_id_argument, help="the run id"
    )
    add_client_arguments(watch)
    watch.add_argument(
        "--timeout", type=float, default=600.0, metavar="S", help="give up after this long"
    )
    watch.add_argument("--json", action="store_true", help="print the final state as JSON")
    watch.add_argument("--quiet", action="store_true", help="no progress lines")
    viewing.add_viewer_arguments(watch, connect="--rerun-connect")
    watch.set_defaults(run=viewing.with_view(run_watch))


class RunFollower:
    """Rebuilds a run from its event stream (and its ``run`` queryable, for a late joiner):
    the static part from ``RunStarted``, the state from the schedule as ticks end; every event
    also goes to ``observers`` (a Rerun view)."""

    def __init__(self, session, run: str, observers: Sequence = ()) -> None:
        from tilebots.bridge.zenoh_adapter.protocol import (
            GarbageLog,
            PayloadError,
            alive_executor_key,
            alive_watcher_key,
            decode_json,
            events_key,
        )

        self.session = session
        self.run = run
        self.view: RunView | None = None
        self.observers = list(observers)
        self._decode = decode_json
        self._payload_error = PayloadError
        self.garbage = GarbageLog("watch")
        self._changed = threading.Condition()
        self._pending: list[Event] = []
        self._subscriber = session.declare_subscriber(events_key(run), self._on_event)
        self.executor_gone = False
        self._executor = session.liveliness().declare_subscriber(
            alive_executor_key(run), self._on_executor, history=True
        )
        # Declared after the subscriber: whoever sees the token knows the follower listens.
        self._token = session.liveliness().declare_token(alive_watcher_key(run, str(session.zid())))

    def _on_event(self, sample) -> None:
        key = str(sample.key_expr)
        try:
            event = event_from_json(self._decode(sample.payload.to_bytes(), self.run))
        except self._payload_error as error:
            self.garbage(key, error)
            return
        except EventFormatError as error:
            self.garbage(key, self._payload_error("bad event", str(error)))
            return
        with self._changed:
            self._pending.append(event)
            self._changed.notify_all()

    def _on_executor(self, sample) -> None:
        import zenoh

        with self._changed:
            self.executor_gone = sample.kind == zenoh.SampleKind.DELETE
            self._changed.notify_all()

    def fetch_started(self) -> RunStarted | None:
        from tilebots.bridge.zenoh_adapter.protocol import started_key

        for reply in self.session.get(started_key(self.run), timeout=1.0):
            if reply.ok is not None:
                try:
                    event = event_from_json(json.loads(reply.ok.payload.to_bytes()))
                except (ValueError, EventFormatError):
                    continue
                if isinstance(event, RunStarted):
                    return event
        return None

    def follow(self, deadline: float, progress=None) -> RunView | None:
        """Apply events until the run's ``Finished`` or ``deadline`` (monotonic seconds)."""
        while time.monotonic() < deadline:
            if self.view is None:
                started = self.fetch_started()
                if started is not None:
                    self._apply(started)
            with self._changed:
                if not self._pending:
                    if self.executor_gone and self.view is not None:
                        return self.view  # the executor went away without a last word
                    self._changed.wait(min(0.5, max(deadline - time.monotonic(), 0)))
                events, self._pending = self._pending, []
            for event in events:
                self._apply(event)
                if progress is not None and isinstance(event, TickEnded) and self.view:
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

    def close(self) -> None:
        for entity in (self._token, self._executor, self._subscriber):
            entity.undeclare()


def view_json(view: RunView) -> dict:
    return {
        "run_id": view.started.run_id,
        "tick": view.tick,
        "makespan": view.started.makespan,
        "status": None if view.finished is None else view.finished.status.value,
        "tiles": sorted(list(c) for c in view.tiles),
        "robots": [list(c) for c in view.robots],
        "carrying": list(view.carrying),
        "goal_reached": view.tiles == frozenset(view.started.goal_tiles),
    }


def run_watch(args: argparse.Namespace) -> int:
    """Follow the run; with Rerun flags, log it as `run` itself would (the same entities)."""
    return follow_run(args, viewing.execution_observers(args))


def follow_run(args: argparse.Namespace, observers: Sequence) -> int:
    deadline = time.monotonic() + args.timeout
    with terminating_on_sigterm():
        try:
            session = open_client_session(args)
        except ConnectionError as error:
            raise CommandError(str(error)) from None
        try:
            follower = RunFollower(session, args.run_id, observers)

            def progress(view: RunView) -> None:
                if not args.quiet and not args.json:
                    goal = frozenset(view.started.goal_tiles)
                    print(
                        f"watch: tick {view.tick}/{view.started.makespan}, "
                        f"{len(view.tiles & goal)}/{len(goal)} goal cells filled",
                        flush=True,
                    )

            view = follower.follow(deadline, progress)
            follower.close()
        finally:
            session.close()
    if view is None:
        print(f"tilebots: watch: no run {args.run_id} seen in {args.timeout:g} s", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(view_json(view)))
    else:
        state = "no end seen" if view.finished is None else view.finished.status.value
        reached = "reached" if view_json(view)["goal_reached"] else "not reached"
        print(f"watch: run {args.run_id}: {state} at tick {view.tick}; goal {reached}")
    finished = view.finished
    return 0 if finished is not None and finished.status is RunStatus.FINISHED else 1
