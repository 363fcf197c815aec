"""What the command line's test files share: a row map and a valid plan of it, to be written
as files (test_cli.py here, and tests/executor/test_run_command.py for `tilebots run`)."""

from __future__ import annotations

ROW_MAP = "; name: row\nssbgg\n"
PLAN = {
    "format": "tilebots-plan/1",
    "map": "row",
    "robot_start": None,
    "moves": [{"pickup": [0, 0], "dropoff": [0, 3]}, {"pickup": [0, 1], "dropoff": [0, 4]}],
}
