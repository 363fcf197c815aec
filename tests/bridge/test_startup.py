"""`tilebots --help` and every command's parser build without importing the heavy modules
(numpy, scipy, networkx, rerun, zenoh): start-up stays fast (timed by `tilebots bench scale`)."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("numpy", "scipy", "networkx", "rerun", "zenoh")


def imported_after(call: str, modules: tuple[str, ...]) -> subprocess.CompletedProcess[str]:
    """A fresh interpreter that imports the CLI's ``main``, runs ``call`` (which sets
    ``status``) and prints the status and which of ``modules`` got imported."""
    code = (
        "import sys\n"
        "from tilebots.bridge.cli import main\n"
        f"{call}"
        f"print(status, sorted(m for m in {modules!r} if m in sys.modules))\n"
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)


def test_help_imports_nothing_heavy():
    call = "try:\n    status = main(['--help'])\nexcept SystemExit:\n    status = 0\n"
    done = imported_after(call, HEAVY)
    assert done.stdout.splitlines()[-1] == "0 []"
    assert "COMMAND" in done.stdout


def test_a_bridge_process_imports_neither_numpy_nor_the_planners_for_its_errors():
    # One reference bridge per robot: its start-up is paid per robot (the demo starts three).
    # A bridge that fails (no such Zenoh configuration file) still says so in one line.
    call = (
        "status = main(['bridge', '--run', 'r', '--robots', '0',\n"
        "               '--zenoh-config', '/no/such/zenoh.json5'])\n"
    )
    done = imported_after(call, HEAVY[:4])
    assert done.stdout.splitlines()[-1] == "2 []"
    assert done.stderr.startswith("tilebots: error: ") and done.stderr.count("\n") == 1
