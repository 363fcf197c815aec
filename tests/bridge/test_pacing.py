"""`run --journal --dispatch adg` on simulated robots (bridge/cli/pacing.py): every step done
journalled, and a resume of a journal cut after some of them goes on from exactly those
steps to the goal, each step journalled once; a resume told another dispatch, or other
delays, than its journal's is refused with one line and the journal left as it was."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tilebots.bridge.cli import main
from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.pacing import (
    NOT_RESUMABLE,
    Pacing,
    Work,
    dispatched,
    states_after,
    steps_done,
)
from tilebots.bridge.cli.zenoh_run import _resume_hint
from tilebots.executor.core.events import Finished, RunStatus
from tilebots.executor.core.journal import Journal, journal_header, read_journal
from tilebots.executor.core.observers import Observers
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.delays import NO_DELAYS
from tilebots.executor.dispatch.graph import build_graph
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.executor.driving import run_started
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.maps.mapfile import parse_map
from tilebots.planner.problem import Problem
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never
from tilebots.robots.model import Action, ActionKind, Durations, RobotState

SWAP = "; name: swap\nsss....\nsss....\n.......\n....ggg\n....ggg\n"


@pytest.fixture(scope="module")
def paced_journal(tmp_path_factory) -> tuple[Path, list[str]]:
    """The map and the lines of the whole journal of a 2-robot run at the robots' own pace."""
    folder = tmp_path_factory.mktemp("paced")
    (folder / "swap.map").write_text(SWAP)
    journal = folder / "run.journal"
    argv = ["run", str(folder / "swap.map"), "--planner", "glc", "--robots", "2",
            "--run-id", "paced", "--journal", str(journal), "--dispatch", "adg",
            "--delays", "lognormal:0.5,stops:5", "--delay-seed", "3", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    return folder / "swap.map", journal.read_text().splitlines(keepends=True)


def steps(lines: list[str]) -> list[tuple[int, int]]:
    return [(d["robot"], d["step"]) for d in map(json.loads, lines) if "step" in d]


def test_a_run_at_its_own_pace_journals_every_step_once(paced_journal):
    _, lines = paced_journal
    header = json.loads(lines[0])
    assert (header["format"], header["delays"], header["delay_seed"]) == (
        "tilebots-journal/3", "lognormal:0.5,stops:5", 3,
    )  # fmt: skip
    done = steps(lines)
    assert len(done) == len(set(done))
    assert json.loads(lines[-1])["finished"] == "finished"
    for robot in (0, 1):  # a robot's steps in their order
        assert [s for r, s in done if r == robot] == list(range(sum(r == robot for r, _ in done)))


def test_a_resume_goes_on_from_the_steps_the_journal_holds_done(tmp_path, paced_journal, capsys):
    _, lines = paced_journal
    total = len(steps(lines))
    cut = tmp_path / "cut.journal"
    cut.write_text("".join(lines[:11]))  # the header, the first epoch, 9 steps: a killed run
    assert main(["run", "--resume", str(cut)]) == 0
    out = capsys.readouterr().out
    assert f"run paced: resuming with 9 of {total} steps done" in out
    assert "dispatch: adg, delays lognormal:0.5,stops:5 (seed 3)" in out
    record = read_journal(cut)
    assert record.finished == "finished" and record.epoch == 2
    resumed = cut.read_text().splitlines(keepends=True)
    assert sorted(steps(resumed)) == sorted(steps(lines))  # every step once, none again
    assert json.loads(resumed[11])["epoch"] == 2


def test_a_lockstep_journal_resumed_told_adg_is_refused(tmp_path, paced_journal, capsys):
    map_path, _ = paced_journal
    journal = tmp_path / "lockstep.journal"
    argv = ["run", str(map_path), "--planner", "glc", "--robots", "2", "--journal",
            str(journal), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    lines = journal.read_text().splitlines(keepends=True)
    journal.write_text("".join(lines[:5]))  # stopped after tick 3
    assert main(["run", "--resume", str(journal), "--dispatch", "adg"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--dispatch adg contradicts the journal" in err, err
    assert "(lockstep)" in err


@pytest.mark.parametrize(
    ("flags", "error"),
    [
        (["--dispatch", "lockstep"], "run: --dispatch lockstep contradicts the journal"),
        (["--delays", "none"], "run: --delays is not taken with --resume"),
    ],
)
def test_a_resume_told_another_pace_than_its_journal_is_refused(
    tmp_path, paced_journal, capsys, flags, error
):
    _, lines = paced_journal
    cut = tmp_path / "cut.journal"
    cut.write_text("".join(lines[:11]))
    before = cut.read_bytes()
    assert main(["run", "--resume", str(cut), *flags]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and error in err, err
    assert cut.read_bytes() == before


def test_a_resumed_robots_reported_state_decides_the_steps_done_in_flight():
    move = ActionKind.MOVE
    schedule = Schedule("m", ((0, 0), (2, 0)), (
        (Action(0, move, (0, 1)), Action(1, move, (2, 1))),
        (Action(0, move, (0, 2)), Action(1, move, (2, 2))),
        (Action(0, move, (0, 3)), Action(1, ActionKind.WAIT)),
    ))  # fmt: skip
    graph = build_graph(schedule)
    after = states_after(graph)
    assert after[0] == [((0, 0), False), ((0, 1), False), ((0, 2), False), ((0, 3), False)]
    # The journal holds one step each; robot 0 stands where two more leave it (their
    # acknowledgements were on their way), robot 1 where the journal has it.
    states = [RobotState(0, (0, 3)), RobotState(1, (2, 1))]
    assert steps_done(graph, [1, 1], states, queue=2) == [3, 1]
    wrong = (r"^run: robot 1 reports \[0, 3\] carrying nothing, the journal has it on "
             r"\[2, 1\] carrying nothing after its 1 steps done")  # fmt: skip
    with pytest.raises(CommandError, match=wrong):
        steps_done(graph, [1, 1], [states[0], RobotState(1, (0, 3))], queue=2)
    with pytest.raises(CommandError, match=r"^run: robot 0 reports"):  # beyond the queue
        steps_done(graph, [0, 1], states, queue=2)


@pytest.mark.parametrize("dispatch", ["adg", "lockstep"])
def test_delays_for_a_robot_the_run_lacks_are_refused_before_anything_is_written(
    tmp_path, paced_journal, capsys, dispatch
):
    map_path, _ = paced_journal
    journal = tmp_path / "run.journal"
    schedule = tmp_path / "s.json"
    argv = ["run", str(map_path), "--planner", "glc", "--robots", "2", "--zenoh",
            "--dispatch", dispatch, "--delays", "slow:5:2", "--journal", str(journal),
            "--schedule-out", str(schedule)]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--delays: slow:5: no robot 5 (the run has 2 robots" in err
    assert not journal.exists() and not schedule.exists()


def test_a_run_that_reorders_at_run_time_is_resumed_reordering(tmp_path, paced_journal, capsys):
    map_path, _ = paced_journal
    journal = tmp_path / "run.journal"
    argv = ["run", str(map_path), "--planner", "glc", "--robots", "2", "--journal",
            str(journal), "--dispatch", "adg", "--reorder", "--delays", "stops:5",
            "--quiet"]  # fmt: skip
    assert main(argv) == 0
    lines = journal.read_text().splitlines(keepends=True)
    assert json.loads(lines[0])["reorder"] is True
    journal.write_text("".join(lines[:8]))  # 6 steps done
    capsys.readouterr()
    assert main(["run", "--resume", str(journal), "--json"]) == 0
    report = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert report["dispatch"]["mode"] == "adg" and report["dispatch"]["delays"] == "stops:5"
    record = read_journal(journal)
    assert record.finished == "finished" and sorted(steps(lines)) == sorted(
        steps(journal.read_text().splitlines())
    )


@pytest.mark.parametrize(
    ("flags", "error"),
    [
        (["--zenoh", "--dispatch", "lockstep", "--action-log", "a.jsonl"],
         "run: --action-log needs --dispatch adg over Zenoh"),
        (["--zenoh", "--dispatch", "lockstep", "--reorder"],
         "run: --reorder needs --dispatch adg over Zenoh"),
        (["--dispatch", "lockstep", "--delays", "stops:5"],
         "run: --delays needs --dispatch adg with --journal"),
    ],
)  # fmt: skip
def test_what_only_a_dispatched_run_has_is_refused_in_a_journalled_lockstep_run(
    tmp_path, paced_journal, capsys, flags, error
):
    map_path, _ = paced_journal
    journal = tmp_path / "run.journal"
    log, schedule = tmp_path / "a.jsonl", tmp_path / "s.json"
    flags = [str(log) if flag == "a.jsonl" else flag for flag in flags]
    argv = ["run", str(map_path), "--planner", "glc", "--robots", "2", "--journal",
            str(journal), "--schedule-out", str(schedule), *flags]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and error in err, err
    assert not journal.exists() and not log.exists() and not schedule.exists()


def test_a_resume_of_a_run_that_went_past_a_takeover_is_refused_in_one_line(
    tmp_path, paced_journal, capsys
):
    _, lines = paced_journal
    cut = tmp_path / "cut.journal"
    cut.write_text("".join(lines[:11]))
    record = read_journal(cut)
    journal = Journal(cut, record=record, done=list(record.done or ()))
    journal.take_over(1, (1, 1), "rescheduled", "robot 1 lost at [1, 1]: the rest rescheduled")
    journal(Finished(9, RunStatus.ROBOT_FAILED, "robot 0: lost as well"))
    journal.close()
    before = cut.read_bytes()
    assert main(["run", "--resume", str(cut)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"run: {cut}: the run went past a takeover" in err, err
    assert "cannot be resumed; plan a new run" in err and "(robot 1 lost at [1, 1]:" in err
    assert cut.read_bytes() == before


BAR = "; name: bar\nssbbbbbbgg\nssbbbbbbgg\n"
"""GLC's plan for 2 robots: robot 1's step 11 places a tile on [1, 8], its steps 12-16 walk
back along row 1 carrying nothing."""


@pytest.mark.parametrize(
    ("lose", "finished"),
    [({1: 13}, "finished"), ({1: 13, 0: 22}, "robot failed"), ({1: 13}, "interrupted")],
)
def test_a_new_runs_lost_robot_is_taken_over_and_the_takeover_journalled(
    tmp_path, lose, finished
):
    problem = Problem.from_map(parse_map(BAR, "bar.map"))
    plan = make_planner("glc").solve(problem, Never()).plan
    result = plan_schedule(problem, plan, ExecutionSettings(robots=2))
    schedule = result.schedule
    path = tmp_path / "run.journal"
    header = journal_header("r", BAR, "bar", {}, schedule, (1, 1, 1), None)
    journal = Journal(path, header, done=[0, 0])
    audience = Observers([journal])
    audience.emit(run_started(problem, plan, schedule, Durations(), "r"))
    pacing = Pacing(NO_DELAYS, 0)
    fleet = SimulatedFleet(schedule.starts, pacing.delays(2).seconds, lose_on=lose)
    work = Work(problem, plan, Durations(), journal)
    graph = build_graph(schedule)

    def stop() -> BaseException | None:  # Ctrl-C, once the survivors go on
        return KeyboardInterrupt() if finished == "interrupted" and journal.taken_over else None

    try:
        ended, _, figures = dispatched(graph, fleet, audience, result, [0, 0], pacing, stop,
                                       1.0, work)  # fmt: skip
    except KeyboardInterrupt:
        ended = figures = None
    journal.close()
    record = read_journal(path)
    assert record.finished == finished
    assert record.taken_over is not None and record.taken_over.startswith("robot 1 lost at [1, ")
    if ended is None:
        assert finished == "interrupted"
        return
    assert sorted(figures["lost"]) == sorted(lose) and figures["takeovers"][0]["robot"] == 1
    if finished == "finished":
        assert ended.status is ExecutionStatus.FINISHED and figures["outcome"] == "finished"
        return
    # Robot 0 lost too: no robot left; the journal cannot finish it, and the line says so.
    assert ended.status is ExecutionStatus.ROBOT_FAILED and figures["outcome"] == "stopped"
    assert ended.message.startswith("robot 0 lost at [") and "no robot is left" in ended.message
    assert ended.message.endswith(f"; {NOT_RESUMABLE}") and "once it is back" not in ended.message


def test_an_interrupt_past_a_takeover_is_told_the_run_cannot_be_resumed(tmp_path, capsys):
    path = tmp_path / "run.journal"
    path.write_text("")
    for taken_over, told in ((False, "go on with: tilebots run --resume"), (True, NOT_RESUMABLE)):
        with pytest.raises(KeyboardInterrupt), _resume_hint(str(path), [_Past(taken_over)]):
            raise KeyboardInterrupt
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and told in err, err


class _Past:
    """A journal's part the hint reads: whether it went past a takeover."""

    def __init__(self, taken_over: bool) -> None:
        self.taken_over = taken_over
