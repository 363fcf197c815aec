"""The world a lost robot leaves behind (docs/executor.md, "A lost robot's work taken over"):
from a schedule's dependency graph, the situation the schedule started from and the set of
its steps done, where every robot stands, who carries, the tiles on the ground and in flight
and the moves not yet started; and the cells the lost robot holds.

The steps done are folded in the graph's order (by tick, then robot), each on its tick, as
the joint search folds the first ticks of a schedule (:func:`situation_from`: a pick on a
resting relay tile takes it up again, any other pick starts the first move not yet started
whose pickup it is; a place on the dropoff of a tile in flight lands it, any other place is a
relay). The set is closed under the graph's dependencies (a step is done only after those it
waits for), so every cell sees a first part of its own events, and the fold gives the world
the robots really left, whatever order they did the steps in.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, replace

from tilebots.executor.dispatch.graph import ActionGraph, Step
from tilebots.executor.joint.search import Situation, situation_from
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import Action, ActionKind


@dataclass(frozen=True)
class Remains:
    """The world when robot ``lost`` was lost: ``situation`` (flat cells; every robot's last
    cell done, waits in a row reset: a robot starts its next action afresh), the moves of the
    start situation ``started`` so far in the order they started, the cells the lost robot
    ``holds`` (its cell; lost during a move, also the cell it was moving to: whether it got
    there is unknown) and the step it was lost in (``in_flight``: sent, never reported done)."""

    situation: Situation
    started: tuple[int, ...]
    lost: int
    holds: tuple[int, ...]
    in_flight: Step | None

    @property
    def carrying(self) -> bool:
        """The lost robot carries a tile (or may: lost while picking or placing)."""
        step = self.in_flight
        busy = step is not None and step.action.kind is not ActionKind.MOVE
        return busy or self.situation.carrying[self.lost]


def remains(
    workspace: Workspace,
    graph: ActionGraph,
    start: Situation,
    done: Collection[int],
    lost: int,
    in_flight: int | None = None,
) -> Remains:
    """The world after the steps ``done`` of ``graph`` (a schedule that began in ``start``,
    whose ``moves`` are those the schedule starts, in order) with robot ``lost`` lost in step
    ``in_flight`` (``None``: between steps)."""
    # The steps done, each on its tick of the schedule: a schedule's ticks as far as they
    # were carried out, folded as the joint search folds a schedule's first ticks.
    by_tick: dict[int, list[Action]] = {}
    for step in graph.steps:
        if step.node in done:
            by_tick.setdefault(step.tick, []).append(step.action)
    situation, started = situation_from(workspace, start, [by_tick[t] for t in sorted(by_tick)])
    situation = replace(situation, waited=(0,) * len(situation.cells))
    step = None if in_flight is None else graph.steps[in_flight]
    return Remains(situation, started, lost, holding(workspace, situation, lost, step), step)


def holding(
    workspace: Workspace, situation: Situation, robot: int, step: Step | None
) -> tuple[int, ...]:
    """The cells a lost robot holds: its cell, and where it was lost moving (``step``), the
    cell it was moving to: whether it got there is unknown."""
    holds = (situation.cells[robot],)
    if step is not None and step.action.kind is ActionKind.MOVE:
        holds += (workspace.index(step.cell),)
    return holds


def drained(graph: ActionGraph, done: Collection[int], lost: Collection[int]) -> frozenset[int]:
    """The steps the survivors can still do of ``graph`` with the robots ``lost`` gone: every
    step of another robot whose robot-order predecessor and dependencies are done or drained
    (the lost robots' steps never are), so that carrying them out keeps every guarantee of
    the graph: a lost robot stopping for good is one more delay."""
    finished = set(done)
    more: set[int] = set()
    for step in graph.steps:
        node = step.node
        if node in finished or step.robot in lost:
            continue
        before = graph.previous(node)
        if before is not None and before not in finished:
            continue
        if all(d.node in finished for d in graph.waits[node]):
            finished.add(node)
            more.add(node)
    return frozenset(more)


def drain_ticks(
    graph: ActionGraph, drained_steps: Collection[int], longest: int
) -> tuple[tuple[Action, ...], ...]:
    """The drained steps as ticks, each on its tick of the schedule (their order and
    simultaneity are the schedule's, so its rules hold), from ``longest - 1`` ticks before
    the first, and no run of ticks where every robot waits longer than ``longest - 1`` (an
    action of ``d`` ticks still follows ``d - 1`` waits of its robot)."""
    by_tick: dict[int, list[Action]] = {}
    for node in sorted(drained_steps):
        step = graph.steps[node]
        by_tick.setdefault(step.tick, []).append(step.action)
    ticks: list[tuple[Action, ...]] = []
    idle = longest - 1  # the waits before the first: the robots start afresh
    last = None
    for tick in sorted(by_tick):
        gap = 0 if last is None else tick - last - 1
        quiet = idle if last is None else min(gap, idle)
        waits = tuple(Action.wait(r) for r in range(graph.robots))
        ticks += [waits] * quiet
        acting = {a.robot: a for a in by_tick[tick]}
        ticks.append(tuple(acting.get(r, Action.wait(r)) for r in range(graph.robots)))
        last = tick
    return tuple(ticks)
