"""`tilebots --help` and every command's parser build without importing the heavy modules
(numpy, scipy, networkx, rerun, zenoh): start-up stays fast (timed by `tilebots bench scale`)."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("numpy", "scipy", "networkx", "rerun", "zenoh")


def test_help_imports_nothing_heavy():
    code = (
        "import sys\n"
        "from tilebots.bridge.cli import main\n"
        "try:\n"
        "    main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.splitlines()[-1] == "[]"
    assert "COMMAND" in done.stdout


def test_a_bridge_process_imports_neither_numpy_nor_the_planners_for_its_errors():
    # One reference bridge per robot: its start-up is paid per robot (the demo starts three).
    # A bridge that fails (no such Zenoh configuration file) still says so in one line.
    code = (
        "import sys\n"
        "from tilebots.bridge.cli import main\n"
        "status = main(['bridge', '--run', 'r', '--robots', '0',\n"
        "               '--zenoh-config', '/no/such/zenoh.json5'])\n"
        f"print(status, sorted(m for m in {HEAVY[:4]!r} if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.splitlines()[-1] == "2 []"
    assert done.stderr.startswith("tilebots: error: ") and done.stderr.count("\n") == 1
