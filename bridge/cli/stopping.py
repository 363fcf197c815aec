"""Signals: SIGINT, SIGTERM and the other terminating signals end a command with one line, exit
status ``128 + signal`` and no temporary file left behind.

The handler raises :class:`Stopped`, which unwinds through the output writer (it removes its
temporary file) to :func:`tilebots.bridge.cli.main`. Inside :func:`soft_stop` (an anytime
planner at work) the first SIGINT or SIGTERM only sets a flag the planner polls between
iterations, so it stops cleanly with its best plan; a second signal stops at once. Inside
:func:`terminating_on_sigterm` (a run over Zenoh, a watch) SIGTERM unwinds like Ctrl-C; inside
:func:`after_the_tick` (robots being driven) the first SIGINT or SIGTERM lets the tick at hand
end, and be journalled, before the run stops; a second stops at once.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

SIGNALS = tuple(
    getattr(signal, name)
    for name in (
        "SIGINT",
        "SIGTERM",
        "SIGHUP",
        "SIGQUIT",
        "SIGALRM",
        "SIGUSR1",
        "SIGUSR2",
        "SIGXCPU",
        "SIGXFSZ",
    )
    if hasattr(signal, name)
)

# The signals that ask an anytime planner to stop with its plan rather than at once.
SOFT = (signal.SIGINT, signal.SIGTERM)


class Stopped(BaseException):
    """A terminating signal arrived; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum

    @property
    def status(self) -> int:
        return 128 + self.signum

    def describe(self) -> str:
        if self.signum == signal.SIGINT:
            return "interrupted"
        return f"stopped by {signal.Signals(self.signum).name}"


class _State:
    request: Callable[[], None] | None = None
    signum: int | None = None


def _handle(signum: int, _frame) -> None:
    request = _State.request
    if request is not None and _State.signum is None and signum in SOFT:
        _State.signum = signum
        request()
        return
    # From here on the command is unwinding (and cleaning up); a second signal must not
    # interrupt the cleanup half-way.
    for other in SIGNALS:
        signal.signal(other, signal.SIG_IGN)
    raise Stopped(signum)


@contextlib.contextmanager
def handling_signals() -> Iterator[None]:
    """Install the handlers for the duration of a command (restored after, for tests that call
    :func:`main` in-process)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {signum: signal.signal(signum, _handle) for signum in SIGNALS}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


@contextlib.contextmanager
def soft_stop(request: Callable[[], None]) -> Iterator[None]:
    """Call ``request`` (a planner's cancel) on the first SIGINT/SIGTERM instead of stopping
    at once."""
    _State.request, _State.signum = request, None
    try:
        yield
    finally:
        _State.request = None


def requested_signal() -> int | None:
    """The signal that made the last :func:`soft_stop` request a stop."""
    return _State.signum


@contextlib.contextmanager
def terminating_on_sigterm() -> Iterator[None]:
    """SIGTERM unwinds like Ctrl-C, so every `finally` (bridges, sessions, files) runs."""

    def interrupt(signum: int, _frame: object) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def after_the_tick() -> Iterator[Callable[[], BaseException | None]]:
    """The first SIGINT or SIGTERM is noted rather than raised, so the robots finish the tick
    at hand and the journal records it (else a resume would send it again, and robots that
    carried it out would be told it once more); the poll this yields returns the interruption
    to raise once that tick has ended. A second signal stops at once."""
    noted: list[int] = []

    def note(signum: int, _frame: object) -> None:
        if noted:
            for other in SIGNALS:
                signal.signal(other, signal.SIG_IGN)  # the cleanup is not interrupted
            raise Stopped(signum)
        noted.append(signum)

    def poll() -> BaseException | None:
        # "signal N": how bridge.cli.main tells SIGTERM (143) from Ctrl-C (130).
        return KeyboardInterrupt(f"signal {noted[0]}") if noted else None

    if threading.current_thread() is not threading.main_thread():
        yield poll
        return
    previous = {signum: signal.signal(signum, note) for signum in SOFT}
    try:
        yield poll
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
