"""Progress on the terminal for long work: planning (nodes, best cost, the bound) and
execution (ticks, tiles placed). Drawn with tqdm on stderr, only when stdout and stderr are a
terminal and ``--quiet`` is not given, so pipes, files and CI logs get the results alone."""

from __future__ import annotations

import math
import sys
from typing import Any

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
