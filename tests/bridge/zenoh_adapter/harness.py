"""Real Zenoh sessions on 127.0.0.1 (multicast off) for the adapter's tests: an executor peer
listening on a free port, bridges and followers connecting to it as clients."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass

from tilebots.bridge.zenoh_adapter.fleet import FleetSettings, ZenohFleet
from tilebots.bridge.zenoh_adapter.protocol import (
    SessionSettings,
    free_loopback_port,
    loopback_endpoint,
    open_session,
)
from tilebots.bridge.zenoh_adapter.reference import BridgeSettings, ReferenceBridge
from tilebots.executor.core.events import RunStarted
from tilebots.executor.driving import run_started
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.maps.mapfile import parse_map
from tilebots.planner.problem import Problem
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never
from tilebots.robots.model import ActionKind, Durations

from tests.executor.checker import problems_of

# Two bars of tiles to swap over a free row: a few moves, a few dozen ticks.
SMALL_MAP = """
; name: swap
sss....
sss....
.......
....ggg
....ggg
"""


def small_instance():
    problem = Problem.from_map(parse_map(SMALL_MAP, "swap.map"))
    plan = make_planner("glc").solve(problem, Never()).plan
    assert plan is not None
    return problem, plan


UNIT = Durations()


def last_cells(schedule) -> list:
    """Every robot's cell at the schedule's end."""
    cells = list(schedule.starts)
    for tick in schedule.ticks:
        for action in tick:
            if action.kind is ActionKind.MOVE:
                cells[action.robot] = action.cell
    return cells


def scheduled(robots: int, run: str):
    """The small instance scheduled for ``robots`` robots, checked, and its ``RunStarted``."""
    problem, plan = small_instance()
    result = plan_schedule(problem, plan, ExecutionSettings(robots=robots))
    assert result.finished and problems_of(problem, result.schedule) == []
    return problem, plan, result, run_started(problem, plan, result.schedule, UNIT, run)


@contextmanager
def executor_session() -> Iterator[tuple[object, str]]:
    endpoint = loopback_endpoint(free_loopback_port())
    session = open_session(SessionSettings("peer", listen=(endpoint,)))
    try:
        yield session, endpoint
    finally:
        session.close()


@contextmanager
def client(endpoint: str) -> Iterator[object]:
    session = open_session(SessionSettings("client", connect=(endpoint,)))
    try:
        yield session
    finally:
        session.close()


@contextmanager
def bridge_thread(
    endpoint: str, run: str, robots: tuple[int, ...], settings: BridgeSettings | None = None
) -> Iterator[ReferenceBridge]:
    """A reference bridge serving in a thread of this process, stopped on exit."""
    settings = settings or BridgeSettings()
    with client(endpoint) as session:
        bridge = ReferenceBridge(session, run, robots, settings)
        thread = threading.Thread(target=bridge.serve, daemon=True)
        thread.start()
        try:
            yield bridge
        finally:
            bridge.stop()
            thread.join(timeout=10)
            bridge.close()


@dataclass
class Rig:
    session: object
    endpoint: str
    fleet: ZenohFleet
    bridges: list[ReferenceBridge]


@contextmanager
def rig(
    started: RunStarted,
    groups: tuple[tuple[int, ...], ...],
    fleet_settings: FleetSettings | None = None,
    bridge_settings: BridgeSettings | None = None,
) -> Iterator[Rig]:
    """An executor session with its fleet for ``started``, and one bridge thread per group of
    robots; everything closed on exit."""
    with executor_session() as (session, endpoint), ExitStack() as stack:
        fleet = stack.enter_context(ZenohFleet(session, started, fleet_settings or FleetSettings()))
        bridges = [
            stack.enter_context(bridge_thread(endpoint, started.run_id, group, bridge_settings))
            for group in groups
        ]
        yield Rig(session, endpoint, fleet, bridges)
