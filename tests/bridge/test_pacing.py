"""`run --journal --dispatch adg` on simulated robots (bridge/cli/pacing.py): every step done
journalled, and a resume of a journal cut after some of them goes on from exactly those
steps to the goal, each step journalled once; a resume told another dispatch, or other
delays, than its journal's is refused with one line and the journal left as it was."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tilebots.bridge.cli import main
from tilebots.executor.core.journal import read_journal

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
