"""`run --zenoh --dispatch adg` and `run --journal --dispatch adg` (and their `--resume`): a
run's robots at their own pace, dispatched on the schedule's action dependency graph, every
step done journalled (``tilebots-journal/3``, docs/formats.md "Journal").

Over Zenoh the robots are reference or real bridges taking sequenced orders
(bridge/zenoh_adapter/action_fleet.py); with ``--journal`` alone they are simulated on a
virtual clock under the delay model. A resumed run goes on from the steps the journal holds
done; where a robot's reported state says it did more (its acknowledgement was on its way
when the executor died), it did. A new run's lost robot has its work taken over by the others
(executor/takeover_run.py) through the same fleet, the takeover journalled (a run that went
past one cannot be resumed: the survivors' schedule is not journalled); where there is no way
on without it, or in a resumed run (whose journal does not hold the order the robots pick the
moves in), it stops the run with one line naming it, its cell and its next step, the journal
kept for ``--resume``. Ctrl-C or SIGTERM stop the sending, the orders in flight are
acknowledged and journalled, then the run stops.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from tilebots.bridge.cli.errors import CommandError
from tilebots.maps.text import one_line

if TYPE_CHECKING:
    from tilebots.executor.core.journal import Journal, JournalRecord
    from tilebots.executor.dispatch.delays import Delays, DelaySpec
    from tilebots.executor.dispatch.dispatcher import DispatchResult, DispatchSettings
    from tilebots.executor.dispatch.graph import ActionGraph
    from tilebots.executor.results import ExecutionResult
    from tilebots.executor.takeover import Takeover
    from tilebots.executor.takeover_run import TakenOver
    from tilebots.planner.plan import Plan
    from tilebots.planner.problem import Problem
    from tilebots.robots.model import Durations, RobotState
    from tilebots.robots.port import ActionFleet

TICK_SECONDS = 1.0
"""Seconds of a planned tick in the simulated fleet's clock (a bridge's is its latency)."""


@dataclass(frozen=True)
class Pacing:
    """How a run at the robots' own pace is dispatched: the delay model's spec and seed (the
    simulated robots' and the spawned bridges'), and how many orders a robot may hold."""

    spec: DelaySpec
    seed: int
    queue: int = 2
    reorder: bool = False
    """Whether a ready robot may pass a late one at a cell (``--reorder``)."""

    def header(self) -> dict[str, Any]:
        """What the journal's header keeps of it (a resume dispatches the same way)."""
        return {"delays": str(self.spec), "delay_seed": self.seed, "reorder": self.reorder}

    def delays(self, robots: int) -> Delays:
        """The draws for a run of ``robots`` robots; one line when the spec names a robot the
        run does not have."""
        from tilebots.executor.dispatch.delays import Delays, DelaySpecError

        try:
            return Delays(self.spec, self.seed, robots, TICK_SECONDS)
        except DelaySpecError as error:
            raise CommandError(str(error)) from None

    def bridge_options(self) -> list[str]:
        """The options a spawned reference bridge takes for it."""
        return ["--delays", str(self.spec), "--delay-seed", str(self.seed)]


@dataclass(frozen=True)
class Work:
    """What a lost robot's work is taken over from: a new run's problem and plan (the
    result's executed order of its moves) and durations, and its journal, which records the
    takeover."""

    problem: Problem
    plan: Plan
    durations: Durations
    journal: Journal


NOT_RESUMABLE = (
    "the run went past a takeover, whose survivors' schedule the journal does not hold: it "
    "cannot be resumed; plan a new run from where the tiles and robots stand"
)
"""Why a journal with a takeover line is not resumed, and what to do."""
"""How a takeover's line without a way on ends (executor/takeover.py)."""


def check_resumable(record: JournalRecord, source: str) -> None:
    """One line when the journal ``source`` went past a takeover (the survivors' schedule is
    not journalled, so going on from its steps done would drive the old schedule)."""
    if record.taken_over is not None:
        raise CommandError(f"run: {source}: {NOT_RESUMABLE} ({one_line(record.taken_over)})")


def wants_adg(args: argparse.Namespace, over_zenoh: bool) -> bool:
    """Whether the run is dispatched on its dependency graph: ``--dispatch``, else ``adg``
    over Zenoh and lockstep on simulated robots."""
    mode = getattr(args, "dispatch", None)
    return (mode or ("adg" if over_zenoh else "lockstep")) == "adg"


def check_lockstep_options(args: argparse.Namespace, over_zenoh: bool) -> None:
    """A journalled lockstep run is driven tick by tick (executor/driving.py): what only a
    dispatched run has is refused with one line rather than left without effect."""
    unused = [
        option
        for option, given in (
            ("--action-log", getattr(args, "action_log", None) is not None),
            ("--reorder", getattr(args, "reorder", False)),
            ("--delays", getattr(args, "delays", None) is not None and not over_zenoh),
        )
        if given
    ]
    if unused:
        where = "over Zenoh" if over_zenoh else "with --journal"
        raise CommandError(
            f"run: {unused[0]} needs --dispatch adg {where} (a lockstep run there is driven "
            "tick by tick)"
        )


def check_run_options(args: argparse.Namespace, over_zenoh: bool) -> None:
    """Before anything is planned or written, a journalled run's options that cannot go
    together (one line): a lockstep run's options of dispatched runs only, delays for a robot
    the run does not have."""
    if not wants_adg(args, over_zenoh):
        check_lockstep_options(args, over_zenoh)
    pacing_of(args).delays(args.robots)


def pacing_of(args: argparse.Namespace) -> Pacing:
    """The pacing of a new run, from its options."""
    from tilebots.executor.dispatch.delays import NO_DELAYS

    spec = getattr(args, "delays", None) or NO_DELAYS
    return Pacing(spec, getattr(args, "delay_seed", 0), reorder=getattr(args, "reorder", False))


def recorded_pacing(args: argparse.Namespace, record: JournalRecord) -> Pacing | None:
    """The pacing a journal of a run at the robots' own pace recorded (``None``: a lockstep
    journal); ``--dispatch`` or ``--delays`` given with ``--resume`` must not contradict it
    (the journal decides)."""
    mode = getattr(args, "dispatch", None)
    if mode is not None and mode != record.dispatch:
        raise CommandError(
            f"run: --dispatch {mode} contradicts the journal {args.resume} "
            f"({record.dispatch}); leave it out to resume"
        )
    typed = getattr(args, "argv", ())
    for option in ("--delays", "--delay-seed", "--reorder"):
        if any(word == option or word.startswith(option + "=") for word in typed):
            raise CommandError(
                f"run: {option} is not taken with --resume (the journal {args.resume} holds "
                "the run)"
            )
    return None if record.done is None else recorded_delays(record, args.resume)


def recorded_delays(record: JournalRecord, source: str) -> Pacing:
    """The delay model the header of the journal ``source`` keeps (none in one written
    before there was any)."""
    from tilebots.executor.dispatch.delays import DelaySpecError, parse_delays

    where = f"{source}:1"
    header = record.header
    spec, seed = header.get("delays", "none"), header.get("delay_seed", 0)
    reorder = header.get("reorder", False)
    if not isinstance(spec, str) or not isinstance(seed, int) or isinstance(seed, bool):
        raise CommandError(f"{where}: delays: expected a spec and an integer delay_seed")
    if not isinstance(reorder, bool):
        raise CommandError(f"{where}: reorder: expected true or false, found {reorder!r:.40}")
    try:
        return Pacing(parse_delays(spec), seed, reorder=reorder)
    except DelaySpecError as error:
        raise CommandError(f"{where}: {error}") from None


def states_after(graph: ActionGraph) -> list[list[tuple[tuple[int, int], bool]]]:
    """Every robot's cell and carrying after each number of its steps (0, 1, ...)."""
    from tilebots.robots.model import ActionKind

    after = [[(cell, False)] for cell in graph.starts]
    for step in graph.steps:
        cell, carrying = after[step.robot][-1]
        if step.action.kind is ActionKind.MOVE:
            cell = step.cell
        else:
            carrying = step.action.kind is ActionKind.PICK
        after[step.robot].append((cell, carrying))
    return after


def steps_done(
    graph: ActionGraph, journalled: Sequence[int], states: Sequence[RobotState], queue: int
) -> list[int]:
    """Every robot's steps done when a resumed run takes over: what the journal holds, or
    up to ``queue`` more where the robot's reported state is where those leave it (their
    acknowledgements were on their way when the executor died); one line when a robot is
    anywhere else."""
    after = states_after(graph)
    counts = []
    for robot, (count, state) in enumerate(zip(journalled, states, strict=True)):
        reachable = after[robot][count : count + queue + 1]
        found = [k for k, seen in enumerate(reachable) if seen == (state.cell, state.carrying)]
        if not found:
            cell, carrying = after[robot][count]
            raise CommandError(
                f"run: robot {robot} reports {list(state.cell)} "
                f"{'carrying' if state.carrying else 'carrying nothing'}, the journal has it "
                f"on {list(cell)} {'carrying' if carrying else 'carrying nothing'} after its "
                f"{count} steps done"
            )
        counts.append(count + found[0])
    return counts


def done_nodes(graph: ActionGraph, counts: Sequence[int]) -> frozenset[int]:
    """The steps ``counts`` say are done: every robot's first ones."""
    return frozenset(n for nodes, count in zip(graph.of_robot, counts, strict=True)
                     for n in nodes[:count])  # fmt: skip


def simulated_fleet(graph: ActionGraph, counts: Sequence[int], delays: Delays) -> ActionFleet:
    """Simulated robots where ``counts`` steps leave them, under the delay model."""
    from tilebots.executor.dispatch.simulation import SimulatedFleet

    after = states_after(graph)
    cells = [after[robot][count][0] for robot, count in enumerate(counts)]
    carrying = [after[robot][count][1] for robot, count in enumerate(counts)]
    return SimulatedFleet(cells, delays.seconds, carrying=carrying)


def dispatched(
    graph: ActionGraph,
    fleet: ActionFleet,
    audience,
    result: ExecutionResult,
    counts: Sequence[int],
    pacing: Pacing,
    stop: Callable[[], BaseException | None],
    tick_seconds: float,
    work: Work | None = None,
) -> tuple[ExecutionResult, DispatchResult, dict[str, Any]]:
    """Dispatch ``graph`` on ``fleet`` from the steps ``counts`` say are done; the run's
    result, the dispatch's and the takeovers' figures for the report. With ``work`` (a new
    run) a lost robot's work is taken over where a way on is found; else a lost robot is a
    failed run, told in one line, the journal kept. An interruption (Ctrl-C, SIGTERM) is
    raised once the orders in flight are done and journalled."""
    from tilebots.executor.core.events import Finished, RunStatus
    from tilebots.executor.dispatch.dispatcher import (
        DispatchMode,
        DispatchSettings,
        DispatchStatus,
        dispatch,
    )
    from tilebots.executor.results import ExecutionStatus

    asked: list[BaseException] = []

    def poll() -> BaseException | None:
        interruption = stop()
        if interruption is not None and not asked:
            asked.append(interruption)
        return interruption

    settings = DispatchSettings(
        DispatchMode.ADG, pacing.queue, tick_seconds, reorder=pacing.reorder
    )
    if work is not None and not any(counts):
        return _taking_over(graph, fleet, audience, result, settings, poll, work, asked)
    outcome = dispatch(
        graph, fleet, audience, settings, done_nodes(graph, counts),
        assignments=result.assignments, stop=poll,
    )  # fmt: skip
    if outcome.status is DispatchStatus.FINISHED:
        return result, outcome, {}
    if outcome.status is DispatchStatus.INTERRUPTED:
        raise asked[0]
    message = outcome.message
    if outcome.status is DispatchStatus.ROBOT_LOST:
        assert outcome.lost is not None
        message = lost_line(graph, outcome)
        audience.emit(Finished(outcome.last_tick, RunStatus.ROBOT_FAILED, message))
    failed = replace(result, status=ExecutionStatus.ROBOT_FAILED, message=message)
    return failed, outcome, {}


def _taking_over(
    graph: ActionGraph,
    fleet: ActionFleet,
    audience,
    result: ExecutionResult,
    settings: DispatchSettings,
    poll: Callable[[], BaseException | None],
    work: Work,
    asked: list[BaseException],
) -> tuple[ExecutionResult, DispatchResult, dict[str, Any]]:
    """A new run dispatched with a lost robot's work taken over (bridge/cli/takeovers.py),
    every takeover that goes on journalled."""
    from tilebots.bridge.cli.takeovers import dispatch_run, takeover_figures
    from tilebots.executor.results import ExecutionStatus
    from tilebots.executor.takeover_run import RunOutcome

    def journalled(takeover: Takeover) -> None:
        work.journal.take_over(
            takeover.lost, takeover.cell, takeover.status.value, takeover.message
        )

    taken = dispatch_run(
        work.problem, work.plan, result, fleet, audience, settings, work.durations,
        result.assignments, stop=poll, on_takeover=journalled,
    )  # fmt: skip
    figures = takeover_figures(taken) if taken.takeovers else {}
    if taken.outcome is RunOutcome.FINISHED:
        return result, taken.dispatched, figures
    if taken.outcome is RunOutcome.INTERRUPTED:
        raise asked[0]
    message = taken.message
    if taken.outcome is RunOutcome.STOPPED and not work.journal.taken_over:
        # The journal holds every step done: a resume finishes the run.
        message = f"{stopped_line(graph, taken)}: {RESUME_LATER}"
    elif taken.outcome is not RunOutcome.GOAL_CHANGED and work.journal.taken_over:
        # Its steps are not all done, and no resume finishes them.
        message = f"{message}; {NOT_RESUMABLE}"
    failed = replace(result, status=ExecutionStatus.ROBOT_FAILED, message=message)
    return failed, taken.dispatched, figures


RESUME_LATER = "resume once it is back"
"""How the line of a journalled run stopped by a lost robot ends (the takeover itself knows
nothing of journals)."""


def stopped_line(graph: ActionGraph, taken: TakenOver) -> str:
    """The one line of a run whose first lost robot leaves no way on: the lost robot, its
    cell and next step (as a resumed run tells it), and why."""
    why = taken.message.partition(": ")[2] or taken.message
    # The lost line says it carries a tile already.
    return f"{lost_line(graph, taken.dispatched)}; {why.removeprefix(CARRIES)}"


CARRIES = "it carries a tile; "
"""How a takeover says why a robot carrying a tile leaves no way on (executor/takeover.py)."""


def lost_line(graph: ActionGraph, outcome: DispatchResult) -> str:
    """The lost robot, its cell and why the run cannot go on without it."""
    robot = outcome.lost
    assert robot is not None
    count = sum(1 for n in graph.of_robot[robot] if n in outcome.done)
    cell, carrying = states_after(graph)[robot][count]
    load = "carrying a tile" if carrying else "carrying nothing"
    return f"{one_line(outcome.message)}; it stands on {list(cell)}, {load}"


def report(
    outcome: DispatchResult, graph: ActionGraph, pacing: Pacing, tick_seconds: float, clock: str
) -> dict[str, Any]:
    """The dispatch's figures for the run's report (as bridge/cli/dispatching.py's, and the
    ``clock`` they were measured on: ``wall`` over Zenoh, ``virtual`` in simulation)."""
    return {
        "mode": "adg",
        "delays": str(pacing.spec),
        "delay_seed": pacing.seed,
        "status": outcome.status.value,
        "seconds": round(outcome.seconds, 6),
        "planned_seconds": graph.makespan * tick_seconds,
        "actions": len(outcome.done),
        "dependency_waits": outcome.waits,
        "following_moves": graph.following,
        "switches": outcome.switches,
        "clock": clock,
    }


def say_resuming(record: JournalRecord) -> None:
    """The line a resume of a run at the robots' own pace starts with."""
    assert record.done is not None
    total = sum(1 for tick in record.schedule.ticks for a in tick if a.kind.value != "wait")
    print(
        f"run {record.run_id}: resuming with {sum(record.done)} of {total} steps done",
        file=sys.stdout,
        flush=True,
    )
