"""Schedule identity: the scheduler gives the same schedules for the same inputs.

A fixed set of maps (paper maps, a few ``maps/bench/optimality`` maps, generated maps) and
their GLC plans, for 1 to 4 robots, with and without relays, eager relays, fewer acting robots,
no target swapping and longer actions, is scheduled and compared with golden
``tilebots-schedule/1`` files under ``tests/executor/golden/`` (a BLOCKED case pins its message
instead). The plans and generated maps are stored there too, so a change to a planner or the
generator does not show up here. A golden schedule is not only pinned: the independent checker
replays each one to the goal, and the order its moves ran in passes the plan validator.

The goldens change only with a deliberate change of the scheduler's behaviour; regenerate them
with ``python -m tests.executor.test_schedule_identity --write`` and say so in the commit.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import pytest
from tilebots.executor.core.schedule import Schedule, read_schedule, write_schedule
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.joint.rescue import rescue
from tilebots.executor.planning import plan_schedule
from tilebots.executor.scheduler.loop import Scheduler
from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.starts import choose_starts
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.maps.mapfile import write_map
from tilebots.planner.plan import Plan, PlanDocument, write_plan
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never
from tilebots.planner.validator import validate_plan
from tilebots.robots.model import Durations

from tests.executor.checker import problems_of
from tests.executor.helpers import GOLDEN, MAPS, plan_of, problem_of

MANIFEST = GOLDEN / "cases.json"
GENERATED = GeneratorSettings(
    height=20, width=20, n=30, obstacle_density=0.1, overlap="overlapping"
)

SLOW = Durations(move=2, pick=3, place=1)
EAGER = SchedulerSettings(relay_patience=1)
NO_RELAYS = SchedulerSettings(relays=False)


@dataclass(frozen=True)
class Case:
    """Map ``map`` with its golden plan, ``robots`` robots on the chosen starts; ``front``
    goes through ``plan_schedule`` (the portfolio) instead of one scheduler run."""

    map: str
    robots: int
    scheduler: SchedulerSettings = field(default_factory=SchedulerSettings)
    durations: Durations = field(default_factory=Durations)
    front: bool = False

    @property
    def name(self) -> str:
        parts = [self.map, f"k{self.robots}"]
        if self.scheduler != SchedulerSettings():
            changed = {
                k: v
                for k, v in vars(self.scheduler).items()
                if v != getattr(SchedulerSettings(), k)
            }
            parts += [f"{k}-{v}" for k, v in sorted(changed.items())]
        if self.durations != Durations():
            d = self.durations
            parts.append(f"d{d.move}{d.pick}{d.place}")
        if self.front:
            parts.append("front")
        return "_".join(parts)


CASES = (
    *(Case("map1", k) for k in (1, 2, 3, 4)),
    Case("map2", 2),
    Case("map2", 3),
    Case("map2", 2, EAGER),
    Case("map2", 3, SchedulerSettings(max_active=2)),
    Case("map3", 2),
    Case("map4", 2, durations=SLOW),
    Case("map5", 3),
    Case("map5", 2, NO_RELAYS),
    Case("opt02", 2),
    Case("opt07", 2),
    Case("opt07", 3),
    Case("opt11", 2),
    Case("opt19", 2),
    Case("opt19", 3, EAGER),
    Case("gen0", 4),
    Case("gen1", 1),
    *(Case("gen1", k) for k in (2, 3, 4)),
    Case("gen1", 3, SchedulerSettings(swap_targets=False)),
    Case("gen1", 2, durations=SLOW),
    Case("map1", 4, front=True),
    Case("opt19", 2, front=True),
    Case("gen1", 3, front=True),
)


def run(case: Case) -> dict[str, Any]:
    """What the case produces: status, message, fallbacks, relays, the schedule and the
    order the moves were executed in (a plan; ``None`` without a schedule)."""
    problem = problem_of(case.map)
    plan = plan_of(problem, case.map)
    if case.front:
        settings = ExecutionSettings(
            robots=case.robots, durations=case.durations, scheduler=case.scheduler
        )
        result = plan_schedule(problem, plan, settings)
        summary = {"status": result.status.value, "message": result.message}
        summary |= {"fallbacks": result.fallbacks, "relays": result.relays}
        return summary | {"schedule": result.schedule, "executed": result.executed}
    starts = choose_starts(problem, case.robots, tasks_of(plan.moves))
    scheduling = Scheduler(
        problem, plan.moves, starts, case.durations, case.scheduler, on_stall=rescue
    ).run()
    ws = problem.workspace
    schedule = Schedule(problem.name, tuple(ws.cell(c) for c in starts), scheduling.ticks)
    summary = {"status": scheduling.status.value, "message": scheduling.message}
    summary |= {"fallbacks": scheduling.fallbacks, "relays": scheduling.relays}
    summary["assignments"] = len(scheduling.assignments)
    if not scheduling.ticks:
        return summary | {"schedule": None, "executed": None}
    executed = Plan(tuple(plan.moves[i] for i in scheduling.order))
    return summary | {"schedule": schedule, "executed": executed}


def expected() -> dict[str, dict[str, Any]]:
    return json.loads(MANIFEST.read_text())


PINNED = tuple(case for case in CASES if expected()[case.name].get("schedule"))
"""The cases with a golden schedule (the others pin a BLOCKED message)."""


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_the_schedule_is_the_golden_one(case):
    want = expected()[case.name]
    got = run(case)
    schedule, executed = got.pop("schedule"), got.pop("executed")
    assert got == {k: v for k, v in want.items() if k != "schedule"}
    if want.get("schedule") is None:
        assert schedule is None and executed is None
        return
    assert schedule == read_schedule(GOLDEN / want["schedule"])
    # The order the moves ran in is the plan's moves, each once, and a valid plan itself.
    problem = problem_of(case.map)
    assert Counter(executed.moves) == Counter(plan_of(problem, case.map).moves)
    assert validate_plan(problem, executed).valid


@pytest.mark.parametrize("case", PINNED, ids=lambda c: c.name)
def test_every_golden_schedule_keeps_every_rule_and_reaches_the_goal(case):
    # Not only pinned: the independent checker replays each golden file from the map's start.
    problem = problem_of(case.map)
    schedule = read_schedule(GOLDEN / expected()[case.name]["schedule"])
    assert schedule.robots == case.robots and schedule.makespan > 0
    assert problems_of(problem, schedule) == []


def test_every_golden_file_belongs_to_a_case():
    names = {c.name for c in CASES}
    assert set(expected()) == names
    files = {p.name for p in GOLDEN.glob("*.schedule.json")}
    assert files == {w["schedule"] for w in expected().values() if w.get("schedule")}


def write_goldens() -> None:
    """Write the goldens from the current code; maps and plans only where missing."""
    GOLDEN.mkdir(exist_ok=True)
    for seed in (0, 1):
        path = GOLDEN / f"gen{seed}.map"
        if not path.exists():
            write_map(generate(GENERATED, seed, name=f"gen{seed}"), path)
    for name in MAPS:
        path = GOLDEN / f"{name}.plan.json"
        if not path.exists():
            problem = problem_of(name)
            plan = make_planner("glc").solve(problem, Never()).plan
            assert plan is not None
            write_plan(PlanDocument.from_plan(problem, plan, {"name": "glc"}), path)
    for old in GOLDEN.glob("*.schedule.json"):
        old.unlink()
    manifest = {}
    for case in CASES:
        got = run(case)
        schedule = got.pop("schedule")
        got.pop("executed")
        if schedule is not None:
            got["schedule"] = f"{case.name}.schedule.json"
            write_schedule(schedule, GOLDEN / got["schedule"])
        manifest[case.name] = got
    MANIFEST.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m tests.executor.test_schedule_identity --write")
    write_goldens()
