"""The output writer: atomic regular files, devices and FIFOs written into, symlinks followed,
refusals before writing, no temporary file ever left or named (maps/atomic.py).

Device nodes are made with mknod in a temporary folder (tests run as root); the system's own
/dev/null and /dev/full are never touched.
"""

from __future__ import annotations

import errno
import json
import os
import stat
import subprocess
import sys
import threading

import pytest
from tilebots.bridge.cli import main
from tilebots.bridge.cli.stopping import Stopped
from tilebots.maps import atomic
from tilebots.maps.atomic import (
    Output,
    OutputError,
    check_outputs,
    check_writable,
    write_text_atomically,
)

MAP = "; name: row\nssbgg\n"


def device(folder, name: str, minor: int) -> str:
    path = folder / name
    os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, minor))
    return str(path)


def entries(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_null_device_is_written_into_not_replaced(tmp_path):
    null = device(tmp_path, "null", 3)
    write_text_atomically(null, "plan\n")
    status = os.stat(null)
    assert stat.S_ISCHR(status.st_mode) and status.st_rdev == os.makedev(1, 3)
    assert entries(tmp_path) == ["null"]


def test_full_device_says_no_space_left(tmp_path):
    full = device(tmp_path, "full", 7)
    with pytest.raises(OutputError) as caught:
        write_text_atomically(full, "plan\n")
    assert str(caught.value) == f"{full}: no space left on device"
    assert stat.S_ISCHR(os.stat(full).st_mode) and entries(tmp_path) == ["full"]


def test_cli_full_device_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "row.map").write_text(MAP)
    full = device(tmp_path, "full", 7)
    assert main(["plan", str(tmp_path / "row.map"), "--planner", "glc", "-o", full]) == 2
    captured = capsys.readouterr()
    assert captured.err == f"tilebots: error: {full}: no space left on device\n"
    assert captured.out == "" and entries(tmp_path) == ["full", "row.map"]


def test_fifo_is_written_into(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()))
    reader.start()
    write_text_atomically(fifo, "through the pipe\n")
    reader.join(timeout=10)
    assert received == [b"through the pipe\n"] and stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_symlink_is_followed(tmp_path):
    target = tmp_path / "real.json"
    target.write_text("old\n")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    write_text_atomically(link, "new\n")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() == "new\n" and entries(tmp_path) == ["link.json", "real.json"]


def test_read_only_file_is_refused(tmp_path):
    target = tmp_path / "kept.json"
    target.write_text("keep me\n")
    target.chmod(0o444)
    with pytest.raises(OutputError, match="is read-only"):
        write_text_atomically(target, "new\n")
    assert target.read_text() == "keep me\n"


def test_new_file_honours_the_umask(tmp_path):
    previous = os.umask(0o027)
    try:
        write_text_atomically(tmp_path / "new.json", "x\n")
    finally:
        os.umask(previous)
    assert stat.S_IMODE(os.stat(tmp_path / "new.json").st_mode) == 0o640


def test_replaced_file_keeps_its_mode(tmp_path):
    target = tmp_path / "old.json"
    target.write_text("old\n")
    target.chmod(0o604)
    write_text_atomically(target, "new\n")
    assert target.read_text() == "new\n" and stat.S_IMODE(os.stat(target).st_mode) == 0o604


def test_an_input_is_never_overwritten(tmp_path, capsys):
    source = tmp_path / "row.map"
    source.write_text(MAP)
    link = tmp_path / "alias.map"
    link.symlink_to(source)
    for target in (source, link):
        assert main(["plan", str(source), "--planner", "glc", "-o", str(target)]) == 2
        err = capsys.readouterr().err
        assert err == (
            f"tilebots: error: -o {target}: is an input of this command; refusing to overwrite it\n"
        )
    assert source.read_text() == MAP


def test_dash_is_standard_output(tmp_path, capsys):
    (tmp_path / "row.map").write_text(MAP)
    assert main(["plan", str(tmp_path / "row.map"), "--planner", "glc", "-o", "-"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["format"] == "tilebots-plan/1"
    assert captured.err.startswith("glc: total ")  # the summary moves out of the way
    assert entries(tmp_path) == ["row.map"]


def test_empty_name_is_refused(tmp_path, capsys):
    (tmp_path / "row.map").write_text(MAP)
    assert main(["plan", str(tmp_path / "row.map"), "--planner", "glc", "-o", ""]) == 2
    err = capsys.readouterr().err
    assert err == "tilebots: error: -o: the file name is empty (use - for standard output)\n"


@pytest.mark.parametrize("kind", ["directory", "missing directory"])
def test_directories_are_refused(tmp_path, kind):
    target = tmp_path if kind == "directory" else tmp_path / "nowhere" / "x.json"
    with pytest.raises(OutputError):
        check_writable(target)


def test_failed_write_names_the_target_not_the_temporary_file(tmp_path, monkeypatch):
    def no_space(descriptor, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(atomic, "_write_all", no_space)
    target = tmp_path / "plan.json"
    with pytest.raises(OutputError) as caught:
        write_text_atomically(target, "x\n")
    assert str(caught.value) == f"{target}: no space left on device"
    assert entries(tmp_path) == []


def test_a_signal_while_writing_leaves_no_temporary_file(tmp_path, monkeypatch):
    def terminated(descriptor, data):
        raise Stopped(15)

    monkeypatch.setattr(atomic, "_write_all", terminated)
    target = tmp_path / "plan.json"
    target.write_text("old\n")
    with pytest.raises(Stopped):
        write_text_atomically(target, "new\n")
    assert entries(tmp_path) == ["plan.json"] and target.read_text() == "old\n"


@pytest.mark.parametrize("into", ["pipe", "file"])
def test_dev_stdout_is_standard_output(tmp_path, into):
    # /dev/stdout names a pipe or the file `>` opened: written through, never replaced, and
    # the summary line moves to stderr so that stdout holds the plan alone.
    (tmp_path / "row.map").write_text(MAP)
    argv = [sys.executable, "-m", "tilebots.bridge.cli", "plan", str(tmp_path / "row.map")]
    argv += ["--planner", "glc", "-o", "/dev/stdout"]
    if into == "pipe":
        done = subprocess.run(argv, capture_output=True, text=True, timeout=120)
        out = done.stdout
    else:
        with open(tmp_path / "out.json", "w") as stream:
            done = subprocess.run(argv, stdout=stream, stderr=subprocess.PIPE, text=True)
        out = (tmp_path / "out.json").read_text()
    assert done.returncode == 0 and json.loads(out)["format"] == "tilebots-plan/1"
    assert done.stderr.startswith("glc: total ")


def test_outputs_named_differently_are_one_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a.json").write_text("kept\n")
    (tmp_path / "link.json").symlink_to(tmp_path / "a.json")
    for other in ("./a.json", str(tmp_path / "a.json"), "link.json", "sub/../a.json"):
        (tmp_path / "sub").mkdir(exist_ok=True)
        with pytest.raises(OutputError) as caught:
            check_outputs([Output("-o", "a.json"), Output("--plan-out", other)])
        assert (
            str(caught.value) == f"--plan-out {other}: is also -o a.json; one file cannot hold both"
        )
    # Not there yet: the same real path is the same file all the same.
    with pytest.raises(OutputError, match=r"is also -o new\.json"):
        check_outputs([Output("-o", "new.json"), Output("--save", "./new.json", stream=False)])
    assert (tmp_path / "a.json").read_text() == "kept\n"


def test_standard_output_twice_is_refused_and_a_discarding_device_is_not(tmp_path):
    with pytest.raises(OutputError, match=r"^--plan-out -: is also -o -"):
        check_outputs([Output("-o", "-"), Output("--plan-out", "-")])
    null = device(tmp_path, "null", 3)
    check_outputs([Output("-o", null), Output("--plan-out", null)])


def test_a_file_output_refuses_streams_that_a_text_output_takes(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    null = device(tmp_path, "null", 3)
    for target in (str(fifo), null):
        check_outputs([Output("-o", target)])
        with pytest.raises(OutputError, match="is a device, FIFO or socket, not a file"):
            check_outputs([Output("--journal", target, stream=False)])
    with pytest.raises(OutputError, match=r"^--journal -: must be a file, not standard output$"):
        check_outputs([Output("--journal", "-", stream=False)])
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and stat.S_ISCHR(os.stat(null).st_mode)


def test_a_file_beside_an_output_is_checked_too(tmp_path):
    source = tmp_path / "in.partial.rrd"
    source.write_text("input\n")
    save = Output("--save", str(tmp_path / "in.rrd"), stream=False, beside=(str(source),))
    with pytest.raises(OutputError) as caught:
        check_outputs([save], [source])
    assert str(caught.value) == (
        f"--save {tmp_path}/in.rrd (its {source}): is an input of this command; refusing to "
        "overwrite it"
    )


def test_every_refusal_names_the_option(tmp_path):
    cases = {
        Output("-o", ""): "-o: the file name is empty (use - for standard output)",
        Output("--journal", "", stream=False): "--journal: the file name is empty",
        Output("--journal", str(tmp_path)): f"--journal {tmp_path}: is a folder, not a file",
        Output("-o", f"{tmp_path}/no/x"): f"-o {tmp_path}/no/x: its folder does not exist",
    }
    for output, message in cases.items():
        with pytest.raises(OutputError) as caught:
            check_outputs([None, output])
        assert str(caught.value) == message
