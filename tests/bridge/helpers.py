"""What the command line's test files share: a row map and a valid plan of it, to be written
as files (test_cli.py here, and tests/executor/test_run_command.py for `tilebots run`), and the
journal of a whole run on simulated robots."""

from __future__ import annotations

from pathlib import Path

from tilebots.bridge.cli import main

ROW_MAP = "; name: row\nssbgg\n"
PLAN = {
    "format": "tilebots-plan/1",
    "map": "row",
    "robot_start": None,
    "moves": [{"pickup": [0, 0], "dropoff": [0, 3]}, {"pickup": [0, 1], "dropoff": [0, 4]}],
}


def simulated_journal(folder: Path, map_text: str, run_id: str) -> Path:
    """The journal of a whole 2-robot run (GLC's plan) of ``map_text`` on simulated robots,
    written in ``folder``."""
    (folder / "run.map").write_text(map_text)
    journal = folder / "run.journal"
    argv = ["run", str(folder / "run.map"), "--planner", "glc", "--robots", "2",
            "--run-id", run_id, "--journal", str(journal), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    return journal
