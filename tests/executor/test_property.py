"""Property test over random small instances, narrow corridors included, for 1 to 4 robots.

Every produced schedule passes the independent checker (tests/executor/checker.py) and ends
in the goal, and finishes within the bound stated here:

- one robot: each move takes at most a walk of ``n - 1`` steps, a pick, a carry of ``n - 1``
  steps and a place, so ``makespan <= moves * 2n``;
- several robots: the scheduler never goes ``stall + 1`` ticks without a pick, a place or a
  fallback to fewer acting robots; there are at most ``2 moves`` picks and places and at most
  ``k - 1 + moves`` fallbacks (the acting count is restored after ``2k`` moves at the
  earliest), so ``makespan <= (3 moves + k) (stall + 1)`` with
  ``stall = 4 (n + k) + 40``.

One robot always finishes. With more robots the executor finishes (relays get a tile past a
robot that cannot make way, see test_relays.py; the joint search finds schedules where the
scheduler gives up, test_joint.py), refuses before any tick (more robots than ``n - 1``), or
reports BLOCKED where the joint search proves that no schedule exists (or its budget runs
out): a line of tiles walled in by obstacles and crossed end to end admits no schedule at all
(test_multi_robot.py), and the "corridor" and "random" families are full of such cases
(one-cell corridors between obstacles, a handful of tiles for up to 4 robots). The test runs
a fixed set of examples (``derandomize``) and pins the share of BLOCKED runs per family
(docs/executor.md, "Fallbacks").

It is the suite's slowest test (marked ``slow``), sized to :data:`EXAMPLES` instances so the
whole suite stays near a minute; it stays in the default run. At 200 instances it took about
110 s: run that size before changing the scheduler with ``TILEBOTS_PROPERTY_EXAMPLES=200``.
"""

from __future__ import annotations

import os
from collections import Counter

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tilebots.executor.planning import plan_schedules
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings

from tests.executor.checker import problems_of
from tests.executor.instances import FAMILIES, block_instance, rooms_instance


def bound(moves: int, n: int, robots: int) -> int:
    if robots == 1:
        return moves * 2 * n
    stall = 4 * (n + robots) + 40
    return (3 * moves + robots) * (stall + 1)


EXAMPLES = int(os.environ.get("TILEBOTS_PROPERTY_EXAMPLES", "20"))
"""Instances per run: 20 by default (about 57 multi-robot runs); more by the variable."""

BLOCKED_AT_MOST = {"block": 0.0, "rooms": 0.01, "corridor": 0.35, "random": 0.5}
"""The largest share of multi-robot runs per family that may end BLOCKED. Measured at 200
instances: block 0 of 132, rooms 1 of 165, corridor 47 of 150 (31%), random 39 of 124 (31%);
at the default 20: block 0 of 9, rooms 0 of 21, corridor 0 of 12, random 6 of 13 (the
examples differ a little as the scheduler changes). A BLOCKED run is one where
neither the scheduler (relays included) nor the joint search found a schedule, and in these
families the joint search proves that none exists (docs/executor.md, "Joint search")."""


runs: Counter[str] = Counter()
blocked: Counter[str] = Counter()


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None)
@given(family=st.sampled_from(sorted(FAMILIES)), seed=st.integers(0, 10**6))
def check_instance(family, seed):
    problem, plan = FAMILIES[family](seed)
    n, moves = problem.n, len(plan.moves)
    # One call for every count: the result for k robots builds on those for fewer.
    results = plan_schedules(problem, plan, (1, 2, 3, 4), ExecutionSettings())
    for robots, result in results.items():
        if robots > (n - 1 if moves else n):
            assert result.status is ExecutionStatus.REFUSED
            continue
        if robots == 1:
            assert result.status is ExecutionStatus.FINISHED
        else:
            runs[family] += 1
        if result.status is ExecutionStatus.BLOCKED:
            assert result.schedule is None
            assert result.message.startswith(f"{robots} robots cannot carry out move ")
            assert "the joint search" in result.message  # a proof, or the budget said
            blocked[family] += 1
            continue
        assert result.status is ExecutionStatus.FINISHED, result.message
        assert problems_of(problem, result.schedule) == []
        assert result.schedule.makespan <= bound(moves, n, robots)
        assert result.metrics.relays == result.relays


@pytest.mark.slow
def test_every_schedule_is_valid_reaches_the_goal_and_is_bounded():
    runs.clear()
    blocked.clear()
    check_instance()
    # robots 2 to 4 where they fit: about 2.8 multi-robot runs per instance
    assert sum(runs.values()) >= 2.5 * EXAMPLES
    for family, most in BLOCKED_AT_MOST.items():
        assert blocked[family] <= most * runs[family], (family, blocked[family], runs[family])


def unfinished(maker, seeds: range) -> dict[int, list[int]]:
    """The seeds whose schedule does not finish, for 2 and for 4 robots. One call per seed
    for both counts: the 4-robot result builds on the 2-robot one (the same results as a
    call per count, in less time)."""
    left: dict[int, list[int]] = {2: [], 4: []}
    for seed in seeds:
        problem, plan = maker(seed)
        results = plan_schedules(problem, plan, tuple(left), ExecutionSettings())
        for robots, result in results.items():
            if result.status is not ExecutionStatus.FINISHED:
                left[robots].append(seed)
    return left


@pytest.mark.parametrize(
    ("maker", "seeds"),
    [
        (block_instance, range(40)),
        (rooms_instance, range(0, 14)),
        (rooms_instance, range(14, 28)),
        (rooms_instance, range(28, 40)),
    ],
    ids=["block", "rooms-0-13", "rooms-14-27", "rooms-28-39"],
)
def test_roomy_structures_finish(maker, seeds: range):
    # On fixed seeds 0 to 39: a full block of tiles, and two full rooms joined by a one-tile
    # corridor, leave room for relays beside the tiles: 2 and 4 robots finish on every seed
    # (without relays: 40/40, 37/40, 39/40, 29/40 for block 2, block 4, rooms 2, rooms 4).
    # The rooms, the slowest, in three parts of similar time, so that the test workers share
    # them out.
    assert unfinished(maker, seeds) == {2: [], 4: []}
