"""Every output of a command is checked with all the others before any work starts: no input
clobbered (`plan m.map --save m.map`, `run --resume J --save J`), no two outputs in one file,
no recording, journal or bridge log on a device or FIFO, no missing folder; each refusal is
one line naming the option and the path, exit 2, with nothing written and nothing planned.

Device nodes are made with mknod in a temporary folder (tests run as root); the system's
/dev/null is only ever checked, never written.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys

import pytest
from tilebots.bridge.cli import main, planning, running
from tilebots.bridge.rerun_adapter.files import is_recording, save_output
from tilebots.bridge.rerun_adapter.session import ViewerError, ViewerProcess
from tilebots.maps.atomic import Output, OutputError, check_outputs

MAP = "; name: row\nssbgg\n"


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A folder with a map, the current folder; planning in it fails the test."""
    (tmp_path / "row.map").write_text(MAP)
    monkeypatch.chdir(tmp_path)

    def planned(*_args, **_kwargs):
        raise AssertionError("planned although an output was refused")

    monkeypatch.setattr(planning, "plan_problem", planned)
    monkeypatch.setattr(running, "plan_for_command", planned)
    return tmp_path


def entries(path) -> list[str]:
    return sorted(p.name for p in path.iterdir())


def refused(capsys, argv: list[str], message: str) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err == f"tilebots: error: {message}\n" and captured.out == ""


def device(folder, name: str, minor: int) -> str:
    path = folder / name
    os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, minor))
    return str(path)


PLAN = ["plan", "row.map", "--planner", "glc"]
RUN = ["run", "row.map", "--planner", "glc", "--robots", "1"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            [*PLAN, "-o", "p.json", "--save", "row.map"],
            "--save row.map: is an input of this command",
        ),
        ([*PLAN, "-o", "./row.map"], "-o ./row.map: is an input of this command"),
        (
            [*RUN, "--schedule-out", "row.map"],
            "--schedule-out row.map: is an input of this command",
        ),
        (
            [*RUN, "--zenoh", "--journal", "row.map"],
            "--journal row.map: is an input of this command",
        ),
    ],
)
def test_an_input_is_never_an_output(folder, capsys, argv, message):
    refused(capsys, argv, f"{message}; refusing to overwrite it")
    assert entries(folder) == ["row.map"] and (folder / "row.map").read_text() == MAP


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([*PLAN, "-o", "x.rrd", "--save", "x.rrd"], "--save x.rrd: is also -o x.rrd"),
        ([*PLAN, "-o", "x.partial.rrd", "--save", "x.rrd"],
         "--save x.rrd (its {folder}/x.partial.rrd): is also -o x.partial.rrd"),
        ([*RUN, "--schedule-out", "s.json", "--save", "s.json"],
         "--save s.json: is also --schedule-out s.json"),
        ([*RUN, "--schedule-out", "./s.json", "--plan-out", "s.json"],
         "--plan-out s.json: is also --schedule-out ./s.json"),
        ([*RUN, "--schedule-out", "-", "--executed-plan-out", "-"],
         "--executed-plan-out -: is also --schedule-out -"),
        ([*RUN, "--schedule-out", "s.json", "--journal", "s.json"],
         "--journal s.json: is also --schedule-out s.json"),
        ([*RUN, "--robots", "2", "--zenoh", "--bridge-log", "log", "--plan-out", "log1.jsonl"],
         "--bridge-log log1.jsonl: is also --plan-out log1.jsonl"),
    ],
)  # fmt: skip
def test_two_outputs_are_never_one_file(folder, capsys, argv, message):
    refused(capsys, argv, message.format(folder=folder) + "; one file cannot hold both")
    assert entries(folder) == ["row.map"]


def test_a_link_to_another_output_is_the_same_file(folder, capsys):
    (folder / "s.json").write_text("old\n")
    (folder / "link.json").symlink_to(folder / "s.json")
    argv = [*RUN, "--schedule-out", "s.json", "--plan-out", "link.json"]
    refused(
        capsys,
        argv,
        "--plan-out link.json: is also --schedule-out s.json; one file cannot hold both",
    )
    assert (folder / "s.json").read_text() == "old\n"


def test_run_resume_never_logs_over_its_journal(folder, capsys):
    (folder / "log0.jsonl").write_text('{"format": "tilebots-journal/1"}\n')
    argv = ["run", "--resume", "log0.jsonl", "--bridge-log", "log"]
    message = "--bridge-log log0.jsonl: is an input of this command; refusing to overwrite it"
    refused(capsys, argv, message)


def test_run_resume_never_saves_over_its_journal(folder, capsys):
    (folder / "run.journal").write_text('{"format": "tilebots-journal/1"}\n')
    argv = ["run", "--resume", "run.journal", "--save", "run.journal"]
    refused(
        capsys, argv, "--save run.journal: is an input of this command; refusing to overwrite it"
    )
    assert (folder / "run.journal").read_text() == '{"format": "tilebots-journal/1"}\n'


@pytest.mark.parametrize("kind", ["fifo", "device"])
@pytest.mark.parametrize("option", ["--save", "--journal", "--bridge-log"])
def test_a_file_output_is_never_a_device_or_fifo(folder, capsys, kind, option):
    target = folder / "target0.jsonl"
    if kind == "fifo":
        os.mkfifo(target)
    else:
        device(folder, target.name, 3)
    given = "target" if option == "--bridge-log" else "target0.jsonl"
    argv = [*RUN, "--zenoh", option, given]
    refused(capsys, argv, f"{option} target0.jsonl: is a device, FIFO or socket, not a file")
    mode = os.stat(target).st_mode
    assert (stat.S_ISFIFO if kind == "fifo" else stat.S_ISCHR)(mode)
    assert entries(folder) == ["row.map", "target0.jsonl"]


def test_dev_null_is_refused_as_a_recording_and_stays_a_device():
    # Only checked: the refusal comes before any sink exists, so nothing ever writes it.
    with pytest.raises(OutputError, match=r"^--save /dev/null: is a device, FIFO or socket"):
        check_outputs([save_output("/dev/null")])
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_save_to_standard_output_is_refused(folder, capsys):
    refused(capsys, [*PLAN, "--save", "-"], "--save -: must be a file, not standard output")


def test_discarding_devices_may_take_several_outputs(folder):
    null = device(folder, "null", 3)
    check_outputs([Output("--schedule-out", null), Output("--plan-out", null)])


@pytest.mark.parametrize("option", ["-o", "--save"])
def test_plan_refuses_a_missing_folder_before_planning(folder, capsys, option):
    argv = [*PLAN, option, "nowhere/x.rrd"]
    refused(capsys, argv, f"{option} nowhere/x.rrd: its folder does not exist")
    assert entries(folder) == ["row.map"]


def test_run_refuses_a_missing_journal_folder_before_planning(folder, capsys):
    argv = [*RUN, "--zenoh", "--schedule-out", "s.json", "--journal", "nowhere/run.journal"]
    refused(capsys, argv, "--journal nowhere/run.journal: its folder does not exist")
    assert entries(folder) == ["row.map"]


def test_journal_that_is_a_folder(folder, capsys):
    (folder / "runs").mkdir()
    refused(
        capsys, [*RUN, "--zenoh", "--journal", "runs"], "--journal runs: is a folder, not a file"
    )


def test_journal_with_an_empty_name(folder, capsys):
    refused(capsys, [*RUN, "--journal", ""], "--journal: the file name is empty")
    assert entries(folder) == ["row.map"]


def test_journal_already_there_is_said_before_planning(folder, capsys):
    (folder / "s.journal").write_text("kept\n")
    argv = [*RUN, "--zenoh", "--schedule-out", "s.json"]  # the default journal: s.journal
    refused(capsys, argv, "s.journal: a journal is already there (resume it with --resume, "
                          "or name another with --journal)")  # fmt: skip
    assert entries(folder) == ["row.map", "s.journal"]
    assert (folder / "s.journal").read_text() == "kept\n"


def test_improve_refuses_its_inputs_before_reading_them(folder, capsys):
    (folder / "p.json").write_text("not even json")
    argv = ["improve", "row.map", "p.json", "-o", "p.json"]
    refused(capsys, argv, "-o p.json: is an input of this command; refusing to overwrite it")
    assert (folder / "p.json").read_text() == "not even json"


def test_bridge_log_on_a_fifo_is_refused_before_any_session(folder, capsys):
    os.mkfifo(folder / "memory.jsonl")
    argv = ["bridge", "--run", "r1", "--robots", "0", "--log", "memory.jsonl"]
    argv += ["--connect", "tcp/127.0.0.1:9"]  # never reached: nothing listens there
    refused(capsys, argv, "--log memory.jsonl: is a device, FIFO or socket, not a file")


def test_watch_refuses_its_recording_before_any_session(folder, capsys):
    (folder / "zenoh.json5").write_text("{}\n")
    argv = ["watch", "--run", "r1", "--zenoh-config", "zenoh.json5", "--save", "zenoh.json5"]
    refused(
        capsys, argv, "--save zenoh.json5: is an input of this command; refusing to overwrite it"
    )
    assert (folder / "zenoh.json5").read_text() == "{}\n"


@pytest.fixture
def no_viewer(monkeypatch):
    def launched(*_args, **_kwargs):
        raise AssertionError("a viewer was started")

    monkeypatch.setattr(ViewerProcess, "native", launched)


def test_view_refuses_a_file_that_is_not_a_recording(folder, capsys, no_viewer):
    refused(capsys, ["view", "row.map"], "view: row.map: not a Rerun recording (.rrd from --save)")


def test_view_refuses_a_folder_or_fifo(folder, capsys, no_viewer):
    os.mkfifo(folder / "pipe.rrd")
    (folder / "runs.rrd").mkdir()
    for name in ("pipe.rrd", "runs.rrd"):
        refused(capsys, ["view", name], f"view: {name}: not a file")


def test_saved_through_a_link_keeps_the_link_and_the_mode(folder, monkeypatch):
    monkeypatch.undo()  # this one plans
    monkeypatch.chdir(folder)
    real = folder / "real.rrd"
    real.write_bytes(b"RRF2 old")
    real.chmod(0o640)
    (folder / "link.rrd").symlink_to(real)
    assert main([*PLAN, "--save", "link.rrd"]) == 0
    assert (folder / "link.rrd").is_symlink() and is_recording(real)
    assert real.read_bytes() != b"RRF2 old" and stat.S_IMODE(os.stat(real).st_mode) == 0o640
    assert entries(folder) == ["link.rrd", "real.rrd", "row.map"]


def test_view_hands_a_recording_to_the_viewer(folder, capsys, monkeypatch):
    (folder / "run.rrd").write_bytes(b"RRF2\x00recorded")

    def started(files):
        raise ViewerError(f"viewer asked for {files[0]}")

    monkeypatch.setattr(ViewerProcess, "native", started)
    refused(capsys, ["view", "run.rrd"], "viewer asked for run.rrd")


def test_standard_output_under_two_names_is_one_output(folder):
    # Only a real process has a descriptor 1 that /dev/stdout names (not pytest's capture).
    argv = [sys.executable, "-m", "tilebots.bridge.cli", *RUN]
    argv += ["--schedule-out", "-", "--plan-out", "/dev/stdout"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == (
        "tilebots: error: --plan-out /dev/stdout: is also --schedule-out -; one file cannot "
        "hold both\n"
    )
