"""The Rerun flags of `tilebots plan` and `tilebots run`, and `tilebots view FILE.rrd`.

Flag names follow Rerun's own examples (``rr.script_add_args``) where they fit: ``--connect``,
``--serve`` and ``--save PATH`` mean what they mean there; ``--connect`` takes its URL as an
optional value instead of Rerun's separate ``--url``; ``--spawn`` names what Rerun does when no
flag is given (here no flag means no recording at all, so a plain run pays nothing);
``--headless`` and ``--stdout`` are left out. The flags combine freely.

The adapter (and so rerun itself, slow to import) is imported only when a sink is asked for.
"""

from __future__ import annotations

import argparse
import functools
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.runs import new_run_id
from tilebots.bridge.rerun_adapter.files import is_recording, save_output
from tilebots.executor.core.events import Observer
from tilebots.maps.atomic import Output
from tilebots.planner.termination import Progress

if TYPE_CHECKING:  # the planner (numpy, scipy) is not imported to build the parser
    from tilebots.planner.problem import Problem

DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
"""``--connect`` without a URL: a viewer on this machine's default Rerun port."""


def add_viewer_arguments(parser: argparse.ArgumentParser, connect: str = "--connect") -> None:
    """The Rerun flags; ``connect`` renames ``--connect`` for a command that already has one
    (e.g. ``--rerun-connect`` next to a Zenoh ``--connect``). The values land in ``rerun_*``
    attributes, so nothing else on the command line is shadowed."""
    group = parser.add_argument_group("Rerun (live view and recording; any combination)")
    group.add_argument(
        "--spawn",
        dest="rerun_spawn",
        action="store_true",
        help="start a Rerun viewer on 127.0.0.1 and stream to it",
    )
    group.add_argument(
        connect,
        dest="rerun_connect",
        nargs="?",
        const=DEFAULT_URL,
        default=None,
        metavar="URL",
        help=f"stream to a running Rerun viewer (default {DEFAULT_URL})",
    )
    group.add_argument(
        "--serve",
        dest="rerun_serve",
        action="store_true",
        help="start a Rerun web viewer on 127.0.0.1, print its URL and stream to it",
    )
    group.add_argument(
        "--save",
        dest="rerun_save",
        default=None,
        metavar="FILE.rrd",
        help="save the recording (complete runs only; an interrupted one: FILE.partial.rrd)",
    )


def with_view(command: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """``command`` inside the run's recording session, when a Rerun flag asks for one. The
    session opens its sinks with the first logger, so ``command`` checks ``--save`` with its
    other outputs (:func:`saved_recording`) before any file is made."""

    @functools.wraps(command)
    def run(args: argparse.Namespace) -> int:
        from_args = _options(args)
        args.rerun_session = None
        if from_args is None:
            return command(args)
        from tilebots.bridge.rerun_adapter.session import RecordingSession, ViewerError

        try:
            # Opened by the first logger, once the command knows its run id (a resumed run
            # takes the id of its journal).
            with RecordingSession(from_args) as session:
                args.rerun_session = session
                return command(args)
        except ViewerError as error:
            raise CommandError(str(error)) from None

    return run


def saved_recording(args: argparse.Namespace) -> Output | None:
    """``--save``, as an output for the command's checks (maps/atomic.py, ``check_outputs``)."""
    save = getattr(args, "rerun_save", None)
    return None if save is None else save_output(save)


def _options(args: argparse.Namespace) -> Any:
    spawn, serve = getattr(args, "rerun_spawn", False), getattr(args, "rerun_serve", False)
    connect, save = getattr(args, "rerun_connect", None), getattr(args, "rerun_save", None)
    if not (spawn or serve or connect is not None or save is not None):
        return None
    from tilebots.bridge.rerun_adapter.session import SinkOptions

    return SinkOptions(spawn=spawn, connect=connect, serve=serve, save=save)


def planning_progress(
    args: argparse.Namespace,
    problem: Problem,
    planner: Any,
    progress: Callable[[Progress], None] | None = None,
) -> Callable[[Progress], None] | None:
    """``progress`` with the planning logger of the run's recording (if any) called after it."""
    session = getattr(args, "rerun_session", None)
    # A planner followed by the improver (`--improve`) draws the tree of the planner it wraps.
    traced = getattr(planner, "planner", planner)
    logger = None if session is None else session.planning_progress(_run_id(args), problem, traced)
    if logger is None or progress is None:
        return logger or progress

    def both(state: Progress) -> None:
        progress(state)
        logger(state)

    return both


def execution_observers(args: argparse.Namespace) -> tuple[Observer, ...]:
    """The execution logger of the run's recording, or nothing without one."""
    session = getattr(args, "rerun_session", None)
    return () if session is None else (session.execution_observer(_run_id(args)),)


def _run_id(args: argparse.Namespace) -> str:
    args.run_id = getattr(args, "run_id", None) or new_run_id()
    return args.run_id


# -- tilebots view ------------------------------------------------------------------------------


def register(commands: argparse._SubParsersAction) -> None:
    view = commands.add_parser("view", help="open a saved .rrd recording in the Rerun viewer")
    view.add_argument("recording", help="a .rrd file (from --save)")
    view.set_defaults(run=run_view)


def run_view(args: argparse.Namespace) -> int:
    path = Path(args.recording)
    if not path.exists():
        raise FileNotFoundError(2, "no such recording", str(path))
    if not path.is_file():  # a folder, a FIFO (reading one would hang), a device
        raise CommandError(f"view: {path}: not a file")
    if not is_recording(path):
        raise CommandError(f"view: {path}: not a Rerun recording (.rrd from --save)")
    from tilebots.bridge.rerun_adapter.session import ViewerError, ViewerProcess

    try:
        viewer = ViewerProcess.native((str(path),))
    except ViewerError as error:
        raise CommandError(str(error)) from None
    try:
        print(f"tilebots: viewing {path}; close the viewer (or press Ctrl-C) to exit", flush=True)
        status = viewer.wait()
    except KeyboardInterrupt:
        status = 0
    finally:
        last_words = viewer.last_words()
        viewer.stop()
    if status in (0, -signal.SIGTERM):
        return 0
    print(f"tilebots: view: the viewer exited with status {status}: {last_words}",
          file=sys.stderr)  # fmt: skip
    return 1
