"""Bad input to the Zenoh commands: one line on stderr, exit 2, nothing written."""

from __future__ import annotations

import time

import pytest
from tilebots.bridge.cli import main
from tilebots.bridge.zenoh_adapter.protocol import free_loopback_port, loopback_endpoint


@pytest.mark.parametrize(
    "argv,message",
    [
        (["bridge", "--run", "a/b", "--robots", "0"], "a run id is 1-64 letters"),
        (["bridge", "--run", "r", "--robots", "0,x"], "expected robot ids like 0,1"),
        (["bridge", "--run", "r", "--robots", "01"], "expected robot ids like 0,1, found '01'"),
        (["bridge", "--run", "r", "--robots", "0,0"], "expected distinct robot ids"),
        (
            ["bridge", "--run", "r", "--robots", "0", "--drop-rate", "1.5"],
            "--drop-rate: expected a finite number from 0 to 0.99",
        ),
        (["watch", "--run", "*"], "a run id is 1-64 letters"),
        (["bridge", "--run", "r", "--robots", "0", "--connect", "garbage"], "expected an endpoint"),
        (["watch", "--run", "r", "--connect", "tcp/127.0.0.1:0"], "found 'tcp/127.0.0.1:0'"),
        (["bridge", "--run", "r", "--robots", "0", "--listen", "tcp/\x1b:1"], "'tcp/\\x1b:1'"),
        (["run"], "run: give a map (or --resume JOURNAL)"),
        (["run", "x.map", "--zenoh-listen", "tcp/127.0.0.1"], "found 'tcp/127.0.0.1'"),
        (["run", "x.map", "--zenoh-connect", "garbage"], "expected an endpoint like"),
        (["bridge", "--run", "r", "--robots", "0", "--delays", "fast:2"], "'fast:2': expected"),
        (["bridge", "--run", "r", "--robots", "0", "--steps-done", "x"], "expected counts of"),
        (
            ["bridge", "--run", "r", "--robots", "0,1", "--steps-done", "3"],
            "bridge: --steps-done: 1 counts for 2 robots",
        ),
    ],
)
def test_bad_options_are_one_line_errors(argv, message, capsys):
    try:
        status = main(argv)
    except SystemExit as exit_:  # argparse's own refusals exit from inside the parser
        status = exit_.code
    assert status == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_a_resume_of_something_that_is_no_journal(tmp_path, capsys):
    bogus = tmp_path / "plan.json"
    bogus.write_text('{"format": "tilebots-plan/1"}\n')
    assert main(["run", "--resume", str(bogus)]) == 2
    err = capsys.readouterr().err
    assert err == f"tilebots: error: {bogus}:1: not a tilebots-journal/2 file\n"


def test_a_resume_takes_nothing_else(tmp_path, capsys):
    assert main(["run", "m.map", "--resume", str(tmp_path / "j")]) == 2
    assert "--resume takes the map, plan and schedule from the journal" in capsys.readouterr().err


def test_watch_with_nothing_listening_gives_up_within_its_timeout(capsys):
    endpoint = loopback_endpoint(free_loopback_port())  # nothing listens there
    began = time.monotonic()
    assert main(["watch", "--run", "r", "--connect", endpoint, "--timeout", "1"]) == 2
    assert time.monotonic() - began < 4  # the session's own connect timeout was 15 s
    err = capsys.readouterr().err
    assert err.startswith(f"tilebots: error: {endpoint}: cannot open a Zenoh session: ")
    assert err.count("\n") == 1 and ".rs:" not in err and "cargo" not in err


def test_a_zenoh_configuration_that_does_not_parse_is_one_line_without_rust_paths(
    tmp_path, capsys
):
    (tmp_path / "m.map").write_text("sbbg\n")
    (tmp_path / "z.json5").write_text("{garbage")
    argv = ["run", str(tmp_path / "m.map"), "--robots", "1", "--plan-out", str(tmp_path / "p.json")]
    assert main([*argv, "--zenoh-config", str(tmp_path / "z.json5")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and ".rs:" not in err and "\\n" not in err
    assert err.startswith(f"tilebots: error: {tmp_path / 'z.json5'}: not a Zenoh configuration: ")
    assert not (tmp_path / "p.json").exists()
