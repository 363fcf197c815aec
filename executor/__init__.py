"""Turns a plan into a checked tick-by-tick schedule for one or several BILL-E robots and
carries it out through robot ports (docs/executor.md).

The stages are sub-packages whose imports run one way: ``core`` (the shared records) <-
``search`` (walks and space-time tracks) and ``check`` (the rules) <- ``scheduler`` (the tick
loop) <- ``joint`` (the joint search, the scheduler's stall hook) and ``improve`` (retiming,
reorders, parking) <- the front door, the modules here (settings, results, the stages of
:func:`plan_schedule`, segments, workers, driving).

The public API is below. It is looked up on first use (PEP 562), so that importing a record
of ``core`` (a bridge process does) does not import the scheduler and scipy with it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "ExecutionSettings": "tilebots.executor.settings",
    "ExecutionResult": "tilebots.executor.results",
    "ExecutionStatus": "tilebots.executor.results",
    "SchedulerSettings": "tilebots.executor.scheduler.settings",
    "plan_schedule": "tilebots.executor.planning",
    "plan_schedules": "tilebots.executor.planning",
    "execute": "tilebots.executor.driving",
    "drive": "tilebots.executor.driving",
    "RobotFailure": "tilebots.executor.driving",
    "Schedule": "tilebots.executor.core.schedule",
    "Metrics": "tilebots.executor.core.metrics",
    "ScheduleViolation": "tilebots.executor.check.rules",
}

__all__ = [
    "ExecutionResult",
    "ExecutionSettings",
    "ExecutionStatus",
    "Metrics",
    "RobotFailure",
    "Schedule",
    "ScheduleViolation",
    "SchedulerSettings",
    "drive",
    "execute",
    "plan_schedule",
    "plan_schedules",
]

if TYPE_CHECKING:
    from tilebots.executor.check.rules import ScheduleViolation
    from tilebots.executor.core.metrics import Metrics
    from tilebots.executor.core.schedule import Schedule
    from tilebots.executor.driving import RobotFailure, drive, execute
    from tilebots.executor.planning import plan_schedule, plan_schedules
    from tilebots.executor.results import ExecutionResult, ExecutionStatus
    from tilebots.executor.scheduler.settings import SchedulerSettings
    from tilebots.executor.settings import ExecutionSettings


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'tilebots.executor' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
