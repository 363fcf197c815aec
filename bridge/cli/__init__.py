"""The `tilebots` command line: the one place that wires maps, planner, executor and bridges.

Every failure the user can cause (a malformed map or plan, an option out of range, an
unwritable output) ends in one line on stderr, ``tilebots: error: ...``, and exit status 2;
an invalid plan or a planner that fails exits 1; a signal exits ``128 + signal``
(:mod:`tilebots.bridge.cli.stopping`). No traceback, no partial or temporary output file.

Start-up stays fast (``tilebots --help``): the signal handlers come first, and the command
modules import numpy, scipy and the planners only when a command runs; the benchmarks are
imported only for ``tilebots bench``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from tilebots.bridge.cli.stopping import Stopped, handling_signals


class Parser(argparse.ArgumentParser):
    """argparse with the house's one-line errors (no usage block), exit status 2."""

    def error(self, message: str):  # type: ignore[override]
        from tilebots.maps.text import one_line

        line = f"tilebots: error: {self.prog}: {one_line(message)} (see {self.prog} --help)"
        self.exit(2, line + "\n")


def build_parser(benchmarks: bool = True) -> argparse.ArgumentParser:
    """The parser; ``benchmarks=False`` leaves out the benchmarks' own sub-commands (and their
    imports) for every command but ``bench``."""
    from tilebots.bridge.cli import (
        bench,
        bridging,
        demo,
        improving,
        inspect,
        planning,
        running,
        viewing,
        watching,
    )

    parser = Parser(
        prog="tilebots",
        description="Plan and execute connected tile reconfigurations with BILL-E robots.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    inspect.register(commands)
    planning.register(commands)
    improving.register(commands)
    running.register(commands)
    bridging.register(commands)
    watching.register(commands)
    viewing.register(commands)
    demo.register(commands)
    bench.register(commands, benchmarks)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from tilebots.maps.atomic import remove_pending

    try:
        with handling_signals():
            try:
                return _main(sys.argv[1:] if argv is None else list(argv))
            finally:
                remove_pending()
    except Stopped as stop:
        print(f"tilebots: {stop.describe()}", file=sys.stderr)
        return stop.status
    except KeyboardInterrupt as interrupt:
        # A command with its own SIGTERM handler (stopping.terminating_on_sigterm) unwinds here.
        stop = Stopped(_signal_of(interrupt))
        print(f"tilebots: {stop.describe()}", file=sys.stderr)
        return stop.status


def _signal_of(interrupt: KeyboardInterrupt) -> int:
    """SIGINT, or the signal named by a ``KeyboardInterrupt("signal 15")``."""
    words = str(interrupt).split()
    if len(words) == 2 and words[0] == "signal" and words[1].isdigit():
        return int(words[1])
    return 2


def _main(argv: list[str]) -> int:
    parser = build_parser(benchmarks=argv[:1] == ["bench"])
    args = parser.parse_args(argv)
    # what was typed, for the records a command writes (e.g. bench paper's manifest.json)
    args.argv = list(argv)
    from tilebots.bridge.cli.errors import CommandError
    from tilebots.bridge.cli.options import check_ranges
    from tilebots.maps.text import one_line

    try:
        check_ranges(parser, args)
        return int(args.run(args) or 0)
    except BrokenPipeError:
        # The reader went away (e.g. `| head`): not an error of ours; say nothing more.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    # The tuple is built only when an error comes out (the clause is evaluated then).
    except (*_user_errors(), CommandError, OSError) as error:
        message = _os_message(error) if isinstance(error, OSError) else str(error)
        print(f"tilebots: error: {one_line(message)}", file=sys.stderr)
        return 2


USER_ERRORS = (
    ("tilebots.maps.mapfile", "MapError"),
    ("tilebots.planner.plan", "PlanFormatError"),
    ("tilebots.executor.core.schedule", "ScheduleFormatError"),
    ("tilebots.executor.core.journal", "JournalError"),
    ("tilebots.planner.problem", "ProblemError"),
    ("tilebots.maps.generator", "GenerationError"),
    ("tilebots.maps.atomic", "OutputError"),
)
"""The errors of bad input (one line, exit 2) by module and name."""


def _user_errors() -> tuple[type[Exception], ...]:
    """The classes of :data:`USER_ERRORS` whose modules are imported: a module never imported
    raised nothing. So a command that needs neither numpy nor the planners (a reference
    `bridge`, one process per robot) does not import them for its error handling."""
    found = []
    for module, name in USER_ERRORS:
        if module in sys.modules:
            found.append(getattr(sys.modules[module], name))
    return tuple(found)


def _os_message(error: OSError) -> str:
    where = f"{error.filename}: " if error.filename else ""
    return f"{where}{error.strerror or error}"


if __name__ == "__main__":
    sys.exit(main())
