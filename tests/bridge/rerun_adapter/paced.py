"""A seeded asynchronous event stream for the Rerun tests: a schedule's dependency graph carried
out with every step lasting its ticks times a random factor, each step sent the moment its
robot's previous step and every step it waits for are done (virtual seconds, no clock)."""

from __future__ import annotations

import random

from tilebots.executor.core.events import (
    ActionDone,
    ActionSent,
    DependencyWaited,
    Event,
    RobotMoved,
    RunStarted,
    TilePicked,
    TilePlaced,
)
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.graph import build_graph
from tilebots.robots.model import ActionKind, Durations


def paced_events(
    started: RunStarted, schedule: Schedule, seed: int, sigma: float = 0.5
) -> list[Event]:
    """The dispatch events of ``schedule`` run at random paces (lognormal factors of
    ``sigma``), with the lockstep observers' events after each step done, in time order."""
    graph = build_graph(schedule, Durations(*started.durations))
    rng = random.Random(seed)
    count = len(graph)
    sent_at, done_at, ready_at = [0.0] * count, [0.0] * count, [0.0] * count
    binding: list[int | None] = [None] * count  # the other robot's step it waited for last
    # Schedule order but for following moves (an entry waits for a later robot's exit in its
    # tick): each round takes every step whose dependencies are done.
    left, finished = list(range(count)), set()
    while left:
        ready = [n for n in left if _needs(graph, n) <= finished]
        assert ready, "the graph has a cycle"
        for node in ready:
            previous = graph.previous(node)
            ready_at[node] = 0.0 if previous is None else done_at[previous]
            latest = max(
                ((done_at[d.node], d.node) for d in graph.waits[node]), default=(0.0, None)
            )
            binding[node] = latest[1] if latest[0] > ready_at[node] else None
            sent_at[node] = max(ready_at[node], latest[0])
            done_at[node] = sent_at[node] + graph.steps[node].ticks * rng.lognormvariate(0, sigma)
        finished.update(ready)
        left = [n for n in left if n not in finished]
    # At one instant: a done, then the wait it shows, then the sends it allows.
    order = sorted(
        [(sent_at[n], 2, n) for n in range(count)]
        + [(done_at[n], 0, n) for n in range(count)]
        + [(ready_at[n], 1, n) for n in range(count) if binding[n] is not None]
    )
    numbers = {
        (n, kind): i for i, (_, kind, n) in enumerate((o for o in order if o[1] != 1), start=1)
    }
    carrying = [False] * started.robots
    events: list[Event] = []
    for at, kind, node in order:
        step = graph.steps[node]
        action = step.action.kind.value
        if kind == 1:
            other = graph.steps[binding[node]]
            why = next(d.kind.value for d in graph.waits[node] if d.node == other.node)
            events.append(
                DependencyWaited(step.tick, step.robot, step.index, other.robot, other.index, why,
                                 at)
            )  # fmt: skip
        elif kind == 2:
            events.append(
                ActionSent(step.tick, step.robot, step.index, action, step.cell,
                           numbers[(node, 2)], at)
            )  # fmt: skip
        else:
            events.append(
                ActionDone(
                    step.tick, step.robot, step.index, action, step.cell, numbers[(node, 2)],
                    numbers[(node, 0)], sent_at[node], at, float(step.tick),
                )
            )  # fmt: skip
            events.append(_effect(step, carrying))
    return events


def _needs(graph, node: int) -> set[int]:
    previous = graph.previous(node)
    needs = {d.node for d in graph.waits[node]}
    return needs if previous is None else needs | {previous}


def _effect(step, carrying: list[bool]) -> Event:
    """The lockstep observers' event of a step done."""
    if step.action.kind is ActionKind.MOVE:
        return RobotMoved(step.tick, step.robot, step.origin, step.cell, carrying[step.robot])
    carrying[step.robot] = step.action.kind is ActionKind.PICK
    if step.action.kind is ActionKind.PICK:
        return TilePicked(step.tick, step.robot, step.cell, None)
    return TilePlaced(step.tick, step.robot, step.cell, None)
