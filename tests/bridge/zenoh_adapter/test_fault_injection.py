"""Fault injection against the real distributed run: a `tilebots run` listening on loopback for
two reference bridges started here, a fault of a class from :data:`FAULTS` injected at a tick
drawn from a seeded ``random.Random`` (the moment is the tick's command seen on Zenoh, never a
sleep), for an even seed a second one into the resumed run, then `run --resume` until the
goal. After each case the invariants hold: what the journal says is what the robots did (both
when a fault ended the run and at the end), every command id is carried out exactly once, each
robot's states are the journal's schedule replayed, the goal is reached, and no process is
left."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import pytest
from tilebots.bridge.zenoh_adapter.protocol import events_key, robot_key
from tilebots.executor.core.events import Finished, RunStatus, event_to_json
from tilebots.executor.core.journal import read_journal, seal
from tilebots.robots.model import ActionKind

from tests.bridge.helpers import simulated_journal
from tests.bridge.zenoh_adapter.harness import SMALL_MAP, client
from tests.bridge.zenoh_adapter.processes import (
    EXTERNAL,
    CommandWatch,
    ExecutorPresence,
    ExternalRun,
    bridge_processes,
    executed_lines,
    external_run,
    processes_with,
    reap,
    resume,
    resumed_under_watch,
)

ROBOTS = (0, 1)
LATENCY = 20  # ms a command: a signal or a kill lands while a tick is carried out


@pytest.fixture(scope="module")
def makespan(tmp_path_factory) -> int:
    """The run's length, from the same run on simulated robots: the faults' ticks lie in it."""
    journal = simulated_journal(tmp_path_factory.mktemp("length"), SMALL_MAP, "length")
    return read_journal(journal).schedule.makespan


@dataclass
class Case:
    """A run under test at the moment of its fault: the commands seen so far, the bridge now
    serving each robot, the seeded choices."""

    started: ExternalRun
    session: object
    commands: CommandWatch
    serving: dict[int, subprocess.Popen]
    rng: random.Random
    tick: int
    stderr: str | None = None

    def end(self) -> str:
        """What the executor printed on stderr, once it has ended (read once, kept)."""
        if self.stderr is None:
            _, self.stderr = self.started.executor.communicate(timeout=60)
        return self.stderr


@dataclass(frozen=True)
class Outcome:
    """What a fault left: by how many ticks the robots may be ahead of the journal (a kill
    loses the acknowledgements in flight), a line the resume must print, and its flags."""

    ahead: int
    warning: str | None = None
    resume: tuple[str, ...] = EXTERNAL


def executor_killed(case: Case) -> Outcome:
    executor, journal = case.started.executor, case.started.journal
    ends = journal.read_text().count('{"finished":')  # an earlier run's, if resumed
    executor.send_signal(signal.SIGKILL)
    assert executor.wait(timeout=30) == -signal.SIGKILL
    assert journal.read_text().count('{"finished":') == ends  # a killed run writes no end
    return Outcome(ahead=1)


def signalled(signum: int, status: int, line: str) -> Callable[[Case], Outcome]:
    def inject(case: Case) -> Outcome:
        executor = case.started.executor
        executor.send_signal(signum)
        err = case.end()
        assert executor.returncode == status, err
        assert "Traceback" not in err and err.splitlines()[-1] == line, err
        assert read_journal(case.started.journal).finished == "interrupted"
        return Outcome(ahead=0)  # the tick at hand is journaled before the exit

    return inject


def bridge_killed(case: Case) -> Outcome:
    robot = case.rng.choice(ROBOTS)
    case.serving[robot].send_signal(signal.SIGKILL)
    case.serving[robot].wait(timeout=30)
    executor = case.started.executor
    err = case.end()
    assert executor.returncode == 1, err
    assert f"robot failed: robot {robot}" in err and "Traceback" not in err, err
    assert read_journal(case.started.journal).finished == "robot failed"
    # It comes back with its memory (its log): what it did before dying counts.
    case.serving[robot] = case.started.bridge(robot, LATENCY)
    return Outcome(ahead=1)


def journal_cut(case: Case) -> Outcome:
    """A crash mid-write: the executor SIGKILLed, and the line of the last tick the robots
    carried out cut at a random byte (at least one byte of it kept, its newline lost), as the
    executor writes a tick's line before it sends the next tick. The bridges are stopped first
    (each ends after the command at hand), so their logs say all they did, and come back from
    their logs."""
    executor_killed(case)
    for bridge in case.serving.values():
        bridge.terminate()
        assert bridge.wait(timeout=30) == 0
    journal = case.started.journal
    record = read_journal(journal)
    data = journal.read_bytes()
    done = max(line["tick"] for line in executed_lines(*case.started.logs))
    if done == record.last_tick:  # the last line was being written
        start = data.rstrip(b"\n").rfind(b"\n") + 1
        assert start > 0, "only the header is written"
    else:  # the robots are a tick ahead: its line was being written
        text, _ = seal(json.dumps({"tick": done}, separators=(",", ":")), record.last_sum)
        start, data = len(data), data + text.encode() + b"\n"
    keep = case.rng.randrange(start + 1, len(data) - 1)
    journal.write_bytes(data[:keep])
    for robot in case.serving:
        case.serving[robot] = case.started.bridge(robot, LATENCY)
    line = data.count(b"\n")  # the cut one, counted from 1
    cut = f"tilebots: warning: {journal}:{line}: a line cut short, {keep - start} bytes"
    return Outcome(ahead=1, warning=cut)


def bridge_stalled(case: Case) -> Outcome:
    """A bridge slowed past the executor's acknowledgement timeout (SIGSTOP), let go once the
    executor has sent it a command again: the run goes on, the command carried out once."""
    robot = case.rng.choice(ROBOTS)
    bridge = case.serving[robot]
    sent = case.commands.sent
    with case.commands.changed:
        before = sent.copy()
    bridge.send_signal(signal.SIGSTOP)
    try:  # a command of the robot's sent again after the stop
        case.commands.wait_until(
            lambda: any(
                count > max(before[i], 1) and case.commands.robots[i] == robot
                for i, count in sent.items()
            ),
            timeout=30,
        )
    finally:
        bridge.send_signal(signal.SIGCONT)
    return finishes_by_itself(case)


def finishes_by_itself(case: Case) -> Outcome:
    """The fault was weathered: the run reaches the goal with no resume."""
    err = case.end()
    assert case.started.executor.returncode == 0, err
    return Outcome(ahead=0)


FAULTS: dict[str, Callable[[Case], Outcome]] = {
    "executor-sigkill": executor_killed,
    "executor-sigterm": signalled(signal.SIGTERM, 143, "tilebots: stopped by SIGTERM"),
    "executor-sigint": signalled(signal.SIGINT, 130, "tilebots: interrupted"),
    "bridge-sigkill": bridge_killed,
    "journal-cut": journal_cut,
    "bridge-stalled": bridge_stalled,
}
"""Fault classes by name: one line each to add one."""


def executor_killed_bridges_live(case: Case) -> Outcome:
    """The executor SIGKILLed while its bridges live on, then resumed plainly (the embedded
    default, which spawns bridges): it must drive the live ones, never a second driver."""
    return replace(executor_killed(case), resume=())


def hostile_payloads(case: Case) -> Outcome:
    """Garbage and a ~200 KB deeply nested JSON on a robot's commands and on the run's events,
    from a session of no executor: every peer ignores them and the run goes on."""
    run, robot = case.started.run, case.rng.choice(ROBOTS)
    for key in (robot_key(run, robot, "cmd"), events_key(run)):
        for payload in (b"\xff\x1b[2J garbage\r", b"[" * 100_000 + b"]" * 100_000):
            case.session.put(key, payload)
    return finishes_by_itself(case)


def spoofed_finished(case: Case) -> Outcome:
    """A `Finished` of the run from another session: the bridges take the run's end only from
    the executor's session, and the run goes on."""
    spoof = Finished(case.tick, RunStatus.FINISHED, "the goal configuration is reached")
    case.session.put(events_key(case.started.run), json.dumps(event_to_json(spoof)))
    return finishes_by_itself(case)


FAULTS |= {
    "executor-sigkill-bridges-live": executor_killed_bridges_live,
    "hostile-payloads": hostile_payloads,
    "spoofed-finished": spoofed_finished,
}

SWEEP = int(os.environ.get("TILEBOTS_FAULT_SWEEP", "0"))
"""Seeds more for every class, marked slow (``TILEBOTS_FAULT_SWEEP=10 pytest -m slow``: 60
cases, under two minutes on two shared cores); none unless asked, to keep the default run
fast (slow tests are in it)."""

CASES = [
    # The default run: every class once, every other one with a second fault chained.
    *((fault, 1 + index % 2) for index, fault in enumerate(sorted(FAULTS))),
    *(
        pytest.param(fault, seed, marks=pytest.mark.slow)
        for seed in range(3, 3 + SWEEP)
        for fault in sorted(FAULTS)
    ),
]


def check_journal_against_robots(journal: Path, logs: list[Path], ahead: int) -> None:
    """Every tick the journal records was carried out by every robot, and no robot is more
    than ``ahead`` ticks past it."""
    record = read_journal(journal)
    done: dict[int, set[int]] = {robot: set() for robot in ROBOTS}
    for line in executed_lines(*logs):
        done[line["robot"]].add(line["tick"])
    for robot, ticks in done.items():
        assert set(range(1, record.last_tick + 1)) <= ticks, (robot, record.last_tick)
        assert max(ticks, default=0) <= record.last_tick + ahead, (robot, record.last_tick)
    if ahead == 0:
        assert max(max(ticks, default=0) for ticks in done.values()) == record.last_tick


def check_the_robots_did_the_schedule(journal: Path, logs: list[Path]) -> None:
    """Each command id carried out once, one per robot and tick, and each robot's state after
    it the journal's schedule replayed."""
    schedule = read_journal(journal).schedule
    lines = executed_lines(*logs)
    ids = [line["id"] for line in lines]
    assert len(ids) == len(set(ids)) == len(ROBOTS) * schedule.makespan, len(ids)
    by_turn = {(line["tick"], line["robot"]): line for line in lines}
    for robot in ROBOTS:
        cell, carrying = schedule.starts[robot], False
        for tick, actions in enumerate(schedule.ticks, start=1):
            action = actions[robot]
            if action.kind is ActionKind.MOVE:
                cell = action.cell
            elif action.kind is not ActionKind.WAIT:
                carrying = action.kind is ActionKind.PICK
            line = by_turn[tick, robot]
            assert line["action"] == action.kind.value, (tick, robot, line)
            state = line["state"]
            assert (tuple(state["cell"]), state["carrying"]) == (cell, carrying), (tick, line)


@pytest.mark.parametrize(("fault", "seed"), CASES)
def test_a_fault_at_a_random_tick_loses_nothing(world, makespan, fault, seed):
    """``fault`` at a seeded tick; for an even seed a second one, of a seeded class, at a later
    tick of the resumed run; then the last resume to the goal."""
    rng = random.Random(f"{fault}/{seed}")
    chain = [fault, *(rng.choice(sorted(FAULTS)) for _ in range(1 - seed % 2))]
    run = f"fault-{fault}-{seed}-{os.getpid()}"  # unique: another suite may run at once
    warning, flags = None, EXTERNAL  # what the next resume must report, its flags
    with external_run(world, run) as started:
        with client(started.endpoint) as session:
            commands, presence = CommandWatch(session, run), ExecutorPresence(session, run)
            serving = {robot: started.bridge(robot, LATENCY) for robot in ROBOTS}
            low = 2  # a tick no executor has sent yet, and one still to drive after it
            for name in chain:
                if low > makespan - 3 or started.executor.returncode == 0:
                    break
                if started.executor.returncode is not None:  # the watch hears it all
                    resumed_under_watch(started, presence, serving[ROBOTS[-1]], flags)
                tick = rng.randint(low, makespan - 3)
                commands.wait_for(tick)
                case = Case(started, session, commands, serving, rng, tick)
                outcome = FAULTS[name](case)
                err = case.end()
                assert "Traceback" not in err and (warning or "") in err, (name, tick, err)
                check_journal_against_robots(started.journal, started.logs, outcome.ahead)
                warning, flags = outcome.warning, outcome.resume
                low = max(commands.ticks) + 1
        if started.executor.returncode != 0:
            resumed = resume(started.journal, flags)
            assert resumed.returncode == 0, resumed.stderr
            assert "Traceback" not in resumed.stderr and (warning or "") in resumed.stderr
        record = read_journal(started.journal)
        assert (record.finished, record.last_tick) == ("finished", makespan)
        check_journal_against_robots(started.journal, started.logs, 0)
        check_the_robots_did_the_schedule(started.journal, started.logs)
        for bridge in serving.values():  # the run's end tells the bridges to stop
            assert bridge.wait(timeout=30) == 0
        reap(started.executor, *started.bridges)
        # Nothing of the run is left: no bridge, no executor (run --run-id or run --resume).
        assert not bridge_processes(run) and not processes_with(f" {run} ")
        assert not processes_with(f"--resume {started.journal} ")
