"""Reference bridges started by the executor itself (the embedded default of `run --zenoh`):
their command line and the subprocesses, one per robot, stopped and reaped on every way out,
a signal that arrives while one is being started included (it is held back until the child
is registered). Which robots already have a bridge is the fleet's to say (their liveliness
tokens): a resumed run starts bridges only for the others."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence

REJOIN_WINDOW = 2.0
"""Seconds a resumed run waits for the bridges that outlived their executor before it starts
any: they try its endpoint again every half second at most (protocol.RETRY_PERIOD), so four
times that sees every one alive; fewer (a 0.5 s probe) missed them and drove each robot twice."""


def bridge_command(run: str, robots: Sequence[int], endpoint: str, *options: str) -> list[str]:
    """The command line of a reference bridge for ``robots`` of ``run`` at ``endpoint``."""
    ids = ",".join(map(str, robots))
    return [sys.executable, "-m", "tilebots.bridge.cli", "bridge", "--run", run,
            "--robots", ids, "--connect", endpoint, *options]  # fmt: skip


class SpawnedBridges:
    """Reference bridges as subprocesses, one per robot; stopped and reaped on close."""

    def __init__(self) -> None:
        self.processes: list[subprocess.Popen] = []
        self.robots: list[int] = []
        """The robot of each process."""
        self.grace = 0.0

    def start(
        self,
        run: str,
        robots: Sequence[int],
        endpoint: str,
        args: argparse.Namespace,
        options: Sequence[str] = (),
        steps: Mapping[int, int] | None = None,
    ) -> None:
        """Start a bridge per robot of ``robots``, each with ``options`` too (the delay
        model) and, where ``steps`` names its robot, the steps it has done (a resumed run at
        the robots' own pace: the bridge remembers nothing of them)."""
        for robot in robots:
            command = bridge_command(
                run, (robot,), endpoint,
                "--latency", str(args.bridge_latency), "--jitter", str(args.bridge_jitter),
                "--drop-rate", str(args.bridge_drop_rate), "--seed", str(robot),
                "--idle-timeout", "10", "--parent", str(os.getpid()), *options,
            )  # fmt: skip
            if steps and robot in steps:
                command += ["--steps-done", str(steps[robot])]
            if args.bridge_log:
                command += ["--log", f"{args.bridge_log}{robot}.jsonl"]
            # Own process group: a Ctrl-C at the terminal reaches us, and we stop them.
            with signals_deferred():  # a child started is a child registered, then reaped
                self.processes.append(
                    subprocess.Popen(command, stdin=subprocess.DEVNULL, start_new_session=True)
                )
                self.robots.append(robot)

    def check(self, driven: Callable[[], set[int]] = set) -> None:
        """Raise when a bridge started here has already ended (it will never show up), unless
        its robot is ``driven`` by another (one that rejoined late: the new one gave way)."""
        for process, robot in zip(self.processes, self.robots, strict=True):
            if process.poll() is not None and robot not in driven():
                raise ConnectionError(f"a reference bridge ended with status {process.returncode}")

    def close(self) -> None:
        """Stop and reap every bridge. After a finished run they end by themselves (they heard
        its last event): :attr:`grace` gives them the time to before they are asked."""
        deadline = time.monotonic() + self.grace
        for process in self.processes:
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(timeout=max(deadline - time.monotonic(), 0))
        for process in self.processes:
            if process.poll() is None:
                process.terminate()
        for process in self.processes:
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        self.processes.clear()
        self.robots.clear()


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM held back (in Python, not in the kernel's mask, which a child would
    inherit and so ignore our SIGTERM) until the block ends, then delivered as they came: an
    interrupt inside ``Popen`` would otherwise lose the child it had just forked."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers are the main thread's; elsewhere nothing to hold
        return
    arrived: list[int] = []
    signums = (signal.SIGINT, signal.SIGTERM)
    previous = {
        signum: signal.signal(signum, lambda number, _frame: arrived.append(number))
        for signum in signums
    }
    try:
        yield
    finally:
        for signum, handler in previous.items():
            if handler is not None:  # None: a handler not set from Python, left as it is
                signal.signal(signum, handler)
        for signum in dict.fromkeys(arrived):
            signal.raise_signal(signum)
