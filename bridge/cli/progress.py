"""Progress on the terminal for long work: planning (nodes, best cost, the bound), the stages
of `run` before the first tick (checking the plan, scheduling, writing the schedule: minutes
at 400x400 with n = 4,000) and execution (ticks, tiles placed). Drawn with tqdm on stderr,
only when stdout and stderr are a terminal and ``--quiet`` is not given, so pipes, files and
CI logs get the results alone."""

from __future__ import annotations

import math
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import IO, Any

from tilebots.executor.core.events import Event, Finished, RunStarted, TickEnded, TilePlaced


def wanted(quiet: bool) -> bool:
    return not quiet and sys.stdout.isatty() and sys.stderr.isatty()


class PlanningProgress:
    """A planner progress callback: nodes so far, the best cost and the total lower bound."""

    def __init__(self, bound: int | None, total: int | None, enabled: bool) -> None:
        self.bar: Any = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total,
                desc="planning",
                unit="node",
                leave=False,
                dynamic_ncols=True,
                file=sys.stderr,
            )
        self.bound = bound

    def __call__(self, progress) -> None:
        if self.bar is None:
            return
        self.bar.n = progress.nodes or progress.iterations
        best = "-" if not math.isfinite(progress.best_cost) else f"{progress.best_cost:g}"
        self.bar.set_postfix_str(f"best {best}, bound {self.bound}", refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class StageProgress:
    """The stages of a run before its first tick, one at a time: ``run: stage i/k NAME`` and
    the time it has taken so far, redrawn every ``every`` seconds while the stage works (the
    executor's stages report nothing on the way)."""

    def __init__(
        self, enabled: bool, stages: int, every: float = 1.0, file: IO[str] | None = None
    ) -> None:
        self.enabled = enabled
        self.stages = stages
        self.every = every
        self.file = file
        self.done = 0

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        self.done += 1
        if not self.enabled:
            yield
            return
        from tqdm import tqdm

        bar = tqdm(
            desc=f"run: stage {self.done}/{self.stages} {name}",
            bar_format="{desc} ({elapsed})",
            leave=False,
            dynamic_ncols=True,
            file=self.file or sys.stderr,
        )
        finished = threading.Event()

        def redraw() -> None:
            # Event.wait is the clock here: it returns at once when the stage ends.
            while not finished.wait(self.every):
                bar.refresh()

        painter = threading.Thread(target=redraw, name="stage-progress", daemon=True)
        painter.start()
        try:
            yield
        finally:
            finished.set()
            painter.join()
            bar.close()


class ExecutionProgress:
    """An executor observer: ticks carried out and tiles placed."""

    name = "progress"

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.bar: Any = None
        self.placed = 0

    def __call__(self, event: Event) -> None:
        if not self.enabled:
            return
        if isinstance(event, RunStarted):
            from tqdm import tqdm

            self.close()
            self.bar = tqdm(
                total=event.makespan,
                initial=event.first_tick - 1,
                desc="executing",
                unit="tick",
                leave=False,
                dynamic_ncols=True,
                file=sys.stderr,
            )
        elif isinstance(event, TilePlaced):
            self.placed += 1
        elif isinstance(event, Finished):
            self.close()
        elif isinstance(event, TickEnded) and self.bar is not None:
            self.bar.update(event.tick - self.bar.n)
            self.bar.set_postfix_str(f"{self.placed} tiles placed", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
