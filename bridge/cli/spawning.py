"""Reference bridges started by the executor itself (the embedded default of `run --zenoh`):
their command line, the subprocesses, one per robot, stopped and reaped on every way out, and
which robots' bridges are already up (a resumed run starts bridges only for the others)."""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # zenoh is imported when a session opens, not to build the parser
    import zenoh


def bridge_command(run: str, robots: Sequence[int], endpoint: str, *options: str) -> list[str]:
    """The command line of a reference bridge for ``robots`` of ``run`` at ``endpoint``."""
    ids = ",".join(map(str, robots))
    return [sys.executable, "-m", "tilebots.bridge.cli", "bridge", "--run", run,
            "--robots", ids, "--connect", endpoint, *options]  # fmt: skip


class SpawnedBridges:
    """Reference bridges as subprocesses, one per robot; stopped and reaped on close."""

    def __init__(self) -> None:
        self.processes: list[subprocess.Popen] = []
        self.grace = 0.0

    def start(
        self, run: str, robots: Sequence[int], endpoint: str, args: argparse.Namespace
    ) -> None:
        for robot in robots:
            command = bridge_command(
                run, (robot,), endpoint,
                "--latency", str(args.bridge_latency), "--jitter", str(args.bridge_jitter),
                "--drop-rate", str(args.bridge_drop_rate), "--seed", str(robot),
                "--idle-timeout", "10",
            )  # fmt: skip
            if args.bridge_log:
                command += ["--log", f"{args.bridge_log}{robot}.jsonl"]
            # Own process group: a Ctrl-C at the terminal reaches us, and we stop them.
            self.processes.append(
                subprocess.Popen(command, stdin=subprocess.DEVNULL, start_new_session=True)
            )

    def check(self) -> None:
        """Raise when a bridge started here has already ended (it will never show up)."""
        for process in self.processes:
            if process.poll() is not None:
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


def alive_robots(session: zenoh.Session, run: str, robots: int, timeout: float = 0.5) -> set[int]:
    """The robots whose bridge is up now (a resumed run starts bridges only for the others)."""
    # The protocol imports zenoh: only when a run over Zenoh starts (fast --help).
    from tilebots.bridge.zenoh_adapter.protocol import alive_robot_key, robot_of

    found: set[int] = set()
    for reply in session.liveliness().get(alive_robot_key(run, "*"), timeout=timeout):
        if reply.ok is not None:
            robot = robot_of(str(reply.ok.key_expr), run)
            if robot is not None and robot < robots:
                found.add(robot)
    return found
