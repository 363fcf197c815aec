"""The ranges of every numeric option of the command line, checked right after parsing.

One table, :data:`RANGES`, keyed by the option's ``dest``: whichever command (or benchmark)
defines ``--nodes`` gets the same check, and the tests walk the parser and reject each option
just outside its range. A value out of range, NaN or infinite is a usage error (exit 2) that
states the range; nothing has been read or written yet.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass
from typing import Any

from tilebots.bridge.cli.errors import CommandError
from tilebots.maps.limits import MAX_ACTION_TICKS, MAX_CELLS, MAX_SIDE
from tilebots.maps.text import shorten


@dataclass(frozen=True)
class Range:
    """Allowed values ``low <= v <= high`` (``low < v`` when ``open_low``); whole numbers when
    ``integer``. Floats must be finite."""

    low: float
    high: float
    integer: bool = True
    open_low: bool = False

    def allows(self, value: float) -> bool:
        if isinstance(value, float) and not math.isfinite(value):
            return False
        above = value > self.low if self.open_low else value >= self.low
        return above and value <= self.high

    def describe(self) -> str:
        kind = "an integer" if self.integer else "a finite number"
        if self.open_low:
            return f"{kind} greater than {_number(self.low)} and at most {_number(self.high)}"
        return f"{kind} from {_number(self.low)} to {_number(self.high)}"

    def outside(self) -> tuple[Any, ...]:
        """Values just outside the range (what the tests feed each option)."""
        if self.integer:
            return (self.low - 1, self.high + 1)
        below = self.low if self.open_low else math.nextafter(self.low, -math.inf)
        return (below, math.nextafter(self.high, math.inf), math.nan, math.inf, -math.inf)


def _number(value: float) -> str:
    if float(value).is_integer() and abs(value) <= 1e15:
        return f"{int(value):,}"
    return f"{value:g}"


TICKS = Range(1, MAX_ACTION_TICKS)
RANGES: dict[str, Range] = {
    # planning (plan, run)
    "nodes": Range(1, 10_000_000),
    "rad": Range(1, 1_000),
    "bias_base": Range(0.0, 1.0, integer=False),
    "bias_max": Range(0.0, 1.0, integer=False),
    "seed": Range(0, 2**63 - 1),
    "time_limit": Range(0.0, 604_800.0, integer=False, open_low=True),
    "target_cost": Range(0.0, 1e15, integer=False),
    "max_expanded": Range(1, 100_000_000),
    "improve": Range(0.0, 604_800.0, integer=False, open_low=True),
    # execution (run); a tick count scales every schedule, so it stays small
    "robots": Range(1, 1_000),
    "move_ticks": TICKS,
    "pick_ticks": TICKS,
    "place_ticks": TICKS,
    "schedule_budget": Range(0.0, 86_400.0, integer=False, open_low=True),
    "segment_moves": Range(0, 1_000_000),
    "delay_seed": Range(0, 2**63 - 1),
    # benchmarks
    "seeds": Range(1, 1_000),
    "size": Range(2, MAX_SIDE),
    "n": Range(2, MAX_CELLS),
    "obstacles": Range(0.0, 0.95, integer=False),
    "runs": Range(1, 1_000),
    "violation_runs": Range(1, 1_000_000),
    "large_maps": Range(0, 100),
    "lost_runs": Range(0, 1_000_000),
    "maps_per_density": Range(1, 1_000),
    "checkpoint_every": Range(1, 10_000_000),
    "per_density": Range(1, 1_000),
    "workers": Range(1, 64),
    "rrt_nodes": Range(1, 10_000_000),
    "repeat": Range(1, 1_000),
    # the Zenoh run and its bridges (bridge/cli/network.py, bridging.py, watching.py)
    "ack_timeout": Range(0.0, 3_600.0, integer=False, open_low=True),
    "retries": Range(0, 1_000),
    "presence_timeout": Range(0.0, 86_400.0, integer=False, open_low=True),
    "bridge_latency": Range(0.0, 3_600.0, integer=False),
    "bridge_jitter": Range(0.0, 3_600.0, integer=False),
    "bridge_drop_rate": Range(0.0, 0.99, integer=False),
    "latency": Range(0.0, 3_600.0, integer=False),
    "jitter": Range(0.0, 3_600.0, integer=False),
    "drop_rate": Range(0.0, 0.99, integer=False),
    "idle_timeout": Range(0.0, 86_400.0, integer=False, open_low=True),
    "parent": Range(1, 4_194_304),  # a pid (Linux pid_max at most 2**22)
    "timeout": Range(0.0, 86_400.0, integer=False, open_low=True),
    "ticks": Range(10, 1_000_000),
    "rrt_seconds": Range(0.0, 3_600.0, integer=False, open_low=True),
}
LISTS = ("rrt_nodes",)
"""Options whose value is a tuple of numbers (each is checked); any other option is checked
only when argparse converts it with ``int`` or ``float`` (``bridge --robots`` is a list of
robot ids, not the ``run --robots`` count)."""


def option_name(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def seconds_or_none(text: str) -> float | None:
    """An option of seconds that also takes ``none`` (no limit); a number is checked by the
    table like any float."""
    if text.strip().lower() == "none":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds or none, found {text!r}") from None


def checked(action: argparse.Action) -> bool:
    """Whether the table covers ``action`` (see :data:`LISTS`)."""
    numbers = (int, float, seconds_or_none)
    return bool(action.option_strings) and (action.type in numbers or action.dest in LISTS)


def command_actions(parser: argparse.ArgumentParser, args: argparse.Namespace):
    """The actions of the command (and sub-command) that ``args`` was parsed for."""
    while True:
        yield from parser._actions
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        chosen = getattr(args, subs[0].dest, None) if subs else None
        if chosen is None:
            return
        parser = subs[0].choices[chosen]


def check_ranges(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Raise a :class:`CommandError` for the first option outside its range."""
    for action in command_actions(parser, args):
        if not checked(action) or action.dest not in RANGES:
            continue
        dest, allowed = action.dest, RANGES[action.dest]
        value = getattr(args, dest, None)
        values = value if isinstance(value, tuple) else (value,)
        for item in values:
            if isinstance(item, int | float) and not allowed.allows(item):
                raise CommandError(
                    f"{option_name(dest)}: expected {allowed.describe()}, "
                    f"found {shorten(repr(item))}"
                )
    nodes, size = getattr(args, "nodes", None), getattr(args, "size", None)
    if nodes is not None and size is not None:
        check_tree_memory(nodes, size * size, getattr(args, "rad", 1))


def rrt_bytes(nodes: int, cells: int, rad: int = 1) -> int:
    """A generous estimate of an RRT* tree's memory: per node, the configuration twice (a
    bitset row in the scan array and a Python integer), its edge of ``rad`` moves and the
    bookkeeping lists and dict entries."""
    words = (cells + 63) // 64
    return nodes * (2 * 8 * words + 400 + 120 * rad)


def available_memory() -> int:
    """Bytes of memory available now (Linux ``MemAvailable``; physical memory elsewhere)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def check_tree_memory(nodes: int, cells: int, rad: int = 1) -> None:
    """Refuse a node budget whose tree would not fit in memory, before allocating it."""
    need, have = rrt_bytes(nodes, cells, rad), available_memory()
    if need > have:
        raise CommandError(
            f"--nodes {nodes:,}: an RRT* tree that size needs about {need / 2**30:.1f} GiB "
            f"on a {cells:,}-cell map, more than the {have / 2**30:.1f} GiB available"
        )
