"""The named strategies of the executor's front door: every heuristic that the stages of
:func:`~tilebots.executor.planning.plan_schedule` may try, with the stage that tries it, where
its code is, the settings and module constants that gate it, and what it is for.

This is the one list of them (docs/executor.md, "Stages"). Each can be switched off by name
(``ExecutionSettings(without=...)``, ``tilebots run --without NAME``) to measure what it buys;
none is needed for a correct schedule, since every schedule is checked by the rules whatever
built it. Like the planners' registry, the table names its code as ``module:function`` and
imports nothing, so reading it costs nothing.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Strategy:
    """A strategy of stage ``stage``: its code (``module:function``), the settings fields
    (``ExecutionSettings``, ``scheduler.`` for ``SchedulerSettings``) and module constants
    (``module.NAME``) that gate it, and what it is for."""

    stage: str
    code: str
    parameters: tuple[str, ...]
    summary: str


STAGE_NAMES = ("schedule", "compact", "park", "joint", "handover")
"""The stages of the front door in the order they pass the candidate schedule on."""

STRATEGIES: dict[str, Strategy] = {
    "segments": Strategy(
        "schedule",
        "tilebots.executor.segments:in_segments",
        ("segment_moves", "workers"),
        "several robots' long plans cut into segments scheduled side by side on the cores",
    ),
    "descent": Strategy(
        "schedule",
        "tilebots.executor.descent:own_scheduling",
        ("portfolio", "descent_moves", "scheduler.max_active"),
        "go on to fewer robots acting at once while that shortens the schedule (without it "
        "the descent stops at the first schedule that finishes)",
    ),
    "reorder": Strategy(
        "schedule",
        "tilebots.executor.improve.reorder:scheduled_order",
        ("portfolio", "reorder_moves"),
        "the plan's moves in other valid orders (list scheduling, spread out), the fastest kept",
    ),
    "eager-relays": Strategy(
        "schedule",
        "tilebots.executor.portfolio:with_eager_relays",
        ("portfolio", "eager_relay_moves"),
        "where robots got in each other's way, schedule again with carriers relaying at once",
    ),
    "second-choices": Strategy(
        "schedule",
        "tilebots.executor.portfolio:second_choices",
        ("scheduler.relays",),
        "after a BLOCKED descent: eager relays (with relays on), then spread-out starts (where "
        "the starts were chosen)",
    ),
    "stall-search": Strategy(
        "schedule",
        "tilebots.executor.joint.rescue:rescue",
        ("scheduler.stall_search", "scheduler.stall_search_misses", "scheduler.stall_search_moves"),
        "at a scheduler's stall, before any fallback, a joint search over the robots involved",
    ),
    "retiming": Strategy(
        "compact",
        "tilebots.executor.improve.retiming:retimed",
        ("retime_moves",),
        "every action as early as the actions it depends on allow, kept where shorter (also "
        "the parked schedules' retiming)",
    ),
    "parking": Strategy(
        "park",
        "tilebots.executor.improve.parking:with_parked",
        (
            "portfolio",
            "fewer_robots_moves",
            "fewer.PARKING_TRIES",
            "fewer.PAUSES",
            "fewer.REGAINED",
        ),
        "the best schedules for fewer robots with the others parked: never slower than fewer",
    ),
    "parking-timings": Strategy(
        "park",
        "tilebots.executor.fewer:timings",
        ("retime_moves",),
        "park into the fewer robots' schedules with some robots' actions put off as well",
    ),
    "parking-into-own": Strategy(
        "park",
        "tilebots.executor.fewer:own_of",
        (),
        "park also into the robots' own best schedule where the best for fewer has parked ones",
    ),
    "joint": Strategy(
        "joint",
        "tilebots.executor.joint.rescue:jointly",
        ("joint_budget",),
        "where the scheduler blocked or needed the stall search, a joint search over the plan",
    ),
    "following": Strategy(
        "handover",
        "tilebots.executor.handover:without_following",
        ("handover.REACH", "handover.LONGEST"),
        "a robot that enters a cell on the tick another leaves it put off to its next idle "
        "wait, where that costs no tick (asynchronous execution serialises such moves)",
    ),
}


def strategy_names() -> tuple[str, ...]:
    """The strategies' names, in the order of the table."""
    return tuple(STRATEGIES)


def check_strategies(names: frozenset[str]) -> None:
    """``ValueError`` naming the first unknown strategy of ``names``."""
    for name in sorted(names):
        if name not in STRATEGIES:
            known = ", ".join(STRATEGIES)
            raise ValueError(f"unknown strategy {name!r} (known: {known})")
