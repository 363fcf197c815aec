"""`tilebots watch`: follow a run from its Zenoh event stream, from any machine that reaches
the executor: progress lines as ticks end, the final state (``--json``: as JSON), and, with
the Rerun flags, the same recording `run` itself would log.

Exit status 0 when the run finished, 1 when it failed, stopped, or was not seen in time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence

from tilebots.bridge.cli import viewing
from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.network import add_client_arguments, open_client_session
from tilebots.bridge.cli.runs import run_id_argument
from tilebots.bridge.cli.stopping import terminating_on_sigterm
from tilebots.executor.core.events import Observer, RunStatus, RunView
from tilebots.maps.atomic import check_outputs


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
    check_outputs([viewing.saved_recording(args)], [args.zenoh_config])
    return follow_run(args, viewing.execution_observers(args))


def follow_run(args: argparse.Namespace, observers: Sequence[Observer]) -> int:
    # The adapter imports zenoh: only when the command runs (fast --help).
    from tilebots.bridge.zenoh_adapter.follower import RunFollower

    deadline = time.monotonic() + args.timeout
    with terminating_on_sigterm():
        try:
            # The whole watch keeps to --timeout, opening the session included.
            session = open_client_session(args, connect_timeout=args.timeout)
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
