"""Termination conditions: the reason each gives, composition, what a nested planner gets
(:meth:`Termination.time_part`), what a search run as a planner's step gets (:class:`AsOf`),
and a cancel from another thread."""

from __future__ import annotations

import threading

from tilebots.planner.termination import (
    AllOf,
    AnyOf,
    AsOf,
    Cancel,
    CancelToken,
    MaxExpanded,
    MaxIterations,
    MaxNodes,
    Never,
    Progress,
    StopReason,
    TargetCost,
    TimeLimit,
)


def test_each_condition_names_its_reason():
    busy = Progress(iterations=10, nodes=20, best_cost=30.0, expanded=40)
    assert MaxIterations(10).reason(busy) is StopReason.MAX_ITERATIONS
    assert MaxNodes(20).reason(busy) is StopReason.MAX_NODES
    assert MaxExpanded(40).reason(busy) is StopReason.MAX_EXPANDED
    assert TargetCost(30.0).reason(busy) is StopReason.TARGET_COST
    assert TimeLimit(0.0).started().reason(busy) is StopReason.TIME
    for unmet in (MaxIterations(11), MaxNodes(21), MaxExpanded(41), TargetCost(29.0), Never()):
        assert unmet.reason(busy) is None and not unmet.done(busy)
    assert TimeLimit(0.0).reason(busy) is None  # the clock starts with started()


def test_any_gives_the_first_reason_that_fires_all_needs_every_part():
    busy = Progress(iterations=10, nodes=20)
    either = MaxIterations(99) | MaxNodes(20) | MaxIterations(10)
    assert either.reason(busy) is StopReason.MAX_NODES
    both = MaxIterations(10) & MaxNodes(21)
    assert both.reason(busy) is None
    assert (MaxIterations(10) & MaxNodes(20)).reason(busy) is StopReason.MAX_ITERATIONS


def test_a_nested_planner_gets_only_the_clock_and_the_cancel():
    clock = TimeLimit(5.0).started()
    cancel = Cancel()
    assert (MaxIterations(50) | clock).time_part() is clock
    assert isinstance(MaxNodes(10).time_part(), Never)
    assert (MaxIterations(50) | MaxNodes(10)).time_part() == Never()
    assert (MaxIterations(50) & clock).time_part() is clock
    nested = (MaxNodes(10) | clock | cancel).time_part()
    assert nested == AnyOf((clock, cancel))
    assert (clock & cancel & MaxNodes(3)).time_part() == AllOf((clock, cancel))
    # the clock keeps running: a nested planner never restarts it
    assert clock.time_part().started().deadline == clock.deadline


def test_a_cancel_from_another_thread_fires():
    token = CancelToken()
    condition = MaxIterations(10**9) | Cancel(token)
    assert condition.reason(Progress()) is None
    worker = threading.Thread(target=token.cancel)
    worker.start()
    worker.join()
    assert token.cancelled and condition.reason(Progress()) is StopReason.CANCELLED


def test_the_cancel_part_keeps_only_cancels():
    cancel = Cancel(CancelToken())
    clock = TimeLimit(5.0)
    assert (MaxIterations(50) | clock | cancel).cancel_part() is cancel
    assert (clock | MaxNodes(10)).cancel_part() == Never()
    assert (clock & cancel).cancel_part() is cancel


def test_a_planners_step_is_asked_with_the_planners_progress():
    planner = Progress(iterations=3, best_cost=30.0)
    busy = Progress(iterations=10**6, nodes=10**6, expanded=10**6)
    # the step's own counts never fire the planner's conditions; the planner's do
    assert AsOf(MaxIterations(4) | MaxNodes(1), planner).reason(busy) is None
    assert AsOf(MaxIterations(3), planner).reason(busy) is StopReason.MAX_ITERATIONS
    assert AsOf(TargetCost(30.0) & MaxIterations(4), planner).reason(busy) is None
    token = CancelToken()
    step = AsOf(MaxIterations(4) | Cancel(token), planner)
    token.cancel()
    assert step.reason(busy) is StopReason.CANCELLED and step.cancel_part() == Cancel(token)
    clock = TimeLimit(0.0)
    assert AsOf(clock, planner).started().reason(busy) is StopReason.TIME
    assert AsOf(clock, planner).time_part() is clock
