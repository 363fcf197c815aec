"""A lost robot's work taken over on the command line (docs/executor.md, "A lost robot's work
taken over"): `tilebots run ... --lose ROBOT:STEP` makes a simulated robot lost at one of its
steps (for trying and measuring takeovers), the run dispatched through
:func:`~tilebots.executor.takeover_run.dispatch_taking_over` on any fleet, and what became of
a lost robot's work in the report: one line per takeover, its outcome in the figures.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from tilebots.bridge.cli.errors import CommandError

if TYPE_CHECKING:
    from tilebots.executor.core.observers import Observers
    from tilebots.executor.core.records import Assignment
    from tilebots.executor.core.schedule import Schedule
    from tilebots.executor.dispatch.dispatcher import DispatchSettings
    from tilebots.executor.results import ExecutionResult
    from tilebots.executor.takeover import Takeover
    from tilebots.executor.takeover_run import TakenOver
    from tilebots.planner.plan import Plan
    from tilebots.planner.problem import Problem
    from tilebots.robots.model import Durations
    from tilebots.robots.port import ActionFleet

MOST_LOSSES = 64
"""At most this many ``--lose`` parts (a run has at most as many robots as tiles)."""


def add_lose_argument(group: argparse._ArgumentGroup) -> None:
    group.add_argument(
        "--lose",
        type=lose_argument,
        default=None,
        metavar="ROBOT:STEP",
        help="simulated robots: robot ROBOT is lost at its STEP-th action (0-based, waits not "
        "counted), never finishing it; the others take its work over (comma-separated for "
        "several robots)",
    )


def lose_argument(text: str) -> dict[int, int]:
    """``ROBOT:STEP[,ROBOT:STEP...]`` as robot -> step; argparse's one-line error else."""
    losses: dict[int, int] = {}
    parts = text.split(",")
    if len(parts) > MOST_LOSSES:
        raise argparse.ArgumentTypeError(f"at most {MOST_LOSSES} robots can be lost")
    for part in parts:
        robot, colon, step = part.strip().partition(":")
        if not colon or not robot.isdigit() or not step.isdigit():
            raise argparse.ArgumentTypeError(
                f"{part.strip()!r}: expected ROBOT:STEP, two whole numbers >= 0 (e.g. 1:12)"
            )
        if int(robot) in losses:
            raise argparse.ArgumentTypeError(f"{part.strip()!r}: robot {int(robot)} twice")
        losses[int(robot)] = int(step)
    return losses


def check_run_flags(args: argparse.Namespace, zenoh: bool) -> None:
    """Refuse, before any work, a ``--lose`` the run cannot honour: with robots over Zenoh (a
    real robot is lost by itself), on a resumed run, or naming a robot the run does not have;
    and ``--reorder`` with lockstep dispatch (it would do nothing), or spawned bridges' jitter
    above their latency."""
    latency, jitter = getattr(args, "bridge_latency", 0.0), getattr(args, "bridge_jitter", 0.0)
    if zenoh and jitter > latency:
        # The spawned bridges would refuse it, after the planning and with files written.
        raise CommandError(
            f"--bridge-jitter {jitter:g}: at most the --bridge-latency ({latency:g} ms)"
        )
    # (Over Zenoh or with a journal the run's own checks say it.)
    lockstep = getattr(args, "dispatch", None) == "lockstep"
    if not zenoh and getattr(args, "reorder", False) and lockstep:
        raise CommandError("--reorder: it reorders ADG dispatch only, not --dispatch lockstep")
    lose = getattr(args, "lose", None)
    if lose is None:
        return
    if zenoh or getattr(args, "resume", None):
        raise CommandError(
            "--lose: simulated robots only (not with --zenoh, --journal or --resume)"
        )
    unfit = check_losses(lose, args.robots)
    if unfit is not None:
        raise CommandError(unfit)


def check_lost_steps(args: argparse.Namespace, schedule: Schedule) -> None:
    """Refuse, before any file is written, a ``--lose`` past its robot's last step."""
    lose = getattr(args, "lose", None)
    if lose is None:
        return
    steps = [0] * schedule.robots
    for tick in schedule.ticks:
        for action in tick:
            steps[action.robot] += action.kind.value != "wait"
    unfit = check_losses(lose, schedule.robots, steps)
    if unfit is not None:
        raise CommandError(unfit)


def check_losses(
    losses: dict[int, int] | None, robots: int, steps: Sequence[int] | None = None
) -> str | None:
    """Why ``--lose`` does not fit the run (``None``: it does); ``steps``: each robot's
    number of steps in the schedule, once it is known."""
    for robot, step in sorted((losses or {}).items()):
        if robot >= robots:
            return (
                f"--lose: no robot {robot} (the run has {robots} robot"
                f"{'s' if robots != 1 else ''}: 0 to {robots - 1})"
            )
        if steps is not None and step >= steps[robot]:
            return (
                f"--lose {robot}:{step}: robot {robot} has {steps[robot]} step"
                f"{'s' if steps[robot] != 1 else ''} in the schedule (0 to {steps[robot] - 1})"
            )
    return None


def dispatch_run(
    problem: Problem,
    plan: Plan,
    result: ExecutionResult,
    fleet: ActionFleet,
    audience: Observers,
    settings: DispatchSettings,
    durations: Durations,
    assignments: tuple[Assignment, ...],
    stop: Callable[[], BaseException | None] | None = None,
    on_takeover: Callable[[Takeover], None] | None = None,
) -> TakenOver:
    """Dispatch ``result``'s schedule on ``fleet``, a lost robot's work taken over
    (``stop`` and ``on_takeover`` as :func:`~tilebots.executor.takeover_run.dispatch_taking_over`
    takes them)."""
    from tilebots.executor.settings import ExecutionSettings
    from tilebots.executor.takeover import TakeoverSettings
    from tilebots.executor.takeover_run import dispatch_taking_over

    schedule: Schedule | None = result.schedule
    assert schedule is not None
    moves = plan.moves if result.executed is None else result.executed.moves
    execution = ExecutionSettings(robots=schedule.robots, durations=durations)
    return dispatch_taking_over(
        problem,
        schedule,
        moves,
        fleet,
        audience,
        settings,
        TakeoverSettings(execution=execution),
        assignments=assignments,
        stop=stop,
        on_takeover=on_takeover,
    )


def takeover_figures(taken: TakenOver) -> dict:
    """The takeovers in the report's figures (``dispatch``): the outcome, who was lost, what
    became of their work, the goal cells left empty."""
    return {
        "outcome": taken.outcome.value,
        "actions": taken.actions,
        "lost": list(taken.lost),
        "takeovers": [
            {"robot": t.lost, "cell": list(t.cell), "status": t.status.value, "message": t.message}
            for t in taken.takeovers
        ],
        "goal_cells_left_empty": [list(c) for c in taken.dropped],
    }


def takeover_lines(figures: dict) -> list[str]:
    """The report's lines of the takeovers of a dispatched run."""
    return [f"takeover: {t['message']}" for t in figures.get("takeovers", ())]
