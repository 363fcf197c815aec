"""`tilebots plan` and `tilebots run` with Rerun sinks: files that are complete and verify,
results that logging never changes, a viewer that dies without taking the run down, and no
recording at all without a sink."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from tilebots.bridge.cli import main
from tilebots.bridge.rerun_adapter import scene
from tilebots.bridge.rerun_adapter.session import (
    RecordingSession,
    SinkOptions,
    ViewerProcess,
    partial_path,
)
from tilebots.executor.core.events import TickEnded
from tilebots.executor.driving import execute
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never

from tests.bridge.rerun_adapter.recordings import chunks, last, rows, verify
from tests.conftest import make_problem

MAP = """
    .......
    .ss....
    .sss.gg
    ....ggg
    .......
    """
# Timings are the one part of a plan file that differs from run to run.
TIMING = re.compile(r'"(seconds|time_to_first_solution)": [0-9.e+-]+')


@pytest.fixture
def map_file(tmp_path):
    path = tmp_path / "tiny.map"
    path.write_text(textwrap.dedent(MAP).strip("\n") + "\n")
    return path


def plan_args(map_file: Path, *extra: str) -> list[str]:
    return [str(map_file), "--planner", "rrt*", "--nodes", "300", "--seed", "4", *extra]


def test_plan_and_run_saved_and_unchanged_by_logging(tmp_path, map_file, capsys):
    out = tmp_path
    assert main(["plan", *plan_args(map_file, "-o", str(out / "a.json"), "--run-id", "r1")]) == 0
    assert main(["plan", *plan_args(map_file, "-o", str(out / "b.json"), "--run-id", "r1",
                                    "--save", str(out / "plan.rrd"))]) == 0  # fmt: skip
    first, second = (TIMING.sub("", (out / n).read_text()) for n in ("a.json", "b.json"))
    assert first == second
    run = ["run", *plan_args(map_file, "--robots", "2", "--run-id", "r2")]
    assert main([*run, "--schedule-out", str(out / "a-s.json")]) == 0
    saved = ["--save", str(out / "run.rrd")]
    assert main([*run, "--schedule-out", str(out / "b-s.json"), *saved]) == 0
    assert (out / "a-s.json").read_bytes() == (out / "b-s.json").read_bytes()
    said = capsys.readouterr()
    assert "warning" not in said.err and f"recording -> {out / 'run.rrd'}" in said.out
    for name in ("plan.rrd", "run.rrd"):
        verify(out / name)
        assert not partial_path(out / name).exists()
    nodes = json.loads((out / "b.json").read_text())["stats"]["nodes"]
    planned = chunks(out / "plan.rrd")
    assert len(last(planned[scene.TREE_NODES], scene.NODE, "Points2D:positions")) == nodes
    executed = chunks(out / "run.rrd")
    makespan = json.loads((out / "b-s.json").read_text())["makespan"]
    assert rows(executed[scene.BUSY], scene.TICK) == makespan
    # `run --planner rrt*` holds both parts, in one recording named after the run.
    assert scene.TREE_NODES in executed and scene.ROBOTS in executed


def test_a_viewer_that_dies_mid_run_costs_one_warning(tmp_path):
    problem = make_problem(MAP)
    plan = make_planner("glc").solve(problem, Never()).plan
    viewer = ViewerProcess.web()
    try:
        viewer.wait_ready()
        warnings: list[str] = []
        save = tmp_path / "run.rrd"
        session = RecordingSession(SinkOptions(connect=viewer.url, save=str(save)), warnings.append)
        logger = session.execution_observer("dies")

        def kill_at_tick_3(event):
            if isinstance(event, TickEnded) and event.tick == 3:
                viewer.stop()  # killed and reaped: gone for good

        settings = ExecutionSettings(robots=2)
        result = execute(problem, plan, settings, [logger, kill_at_tick_3], run_id="dies")
        session.close()
    finally:
        viewer.stop()
    assert result.status is ExecutionStatus.FINISHED and not result.dropped_observers
    assert len(warnings) == 1 and "live view" in warnings[0] and "lost" in warnings[0]
    verify(save)
    assert rows(chunks(save)[scene.BUSY], scene.TICK) == result.schedule.makespan


def test_connect_to_a_viewer_that_is_gone_does_not_fail_the_run(tmp_path, map_file, capsys):
    viewer = ViewerProcess.web()
    viewer.wait_ready()
    url = viewer.url
    viewer.stop()
    save = tmp_path / "run.rrd"
    argv = ["run", str(map_file), "--planner", "glc", "--robots", "2", "--connect", url]
    assert main([*argv, "--save", str(save)]) == 0
    err = capsys.readouterr().err
    assert err.count("tilebots: warning") == 1 and "no live view" in err
    verify(save)
    assert scene.ROBOTS in chunks(save)


def test_no_sink_no_recording(map_file):
    # Without a flag rerun is not even imported (nothing logged, nothing buffered).
    code = (
        "import sys; from tilebots.bridge.cli import main\n"
        f"status = main(['run', {str(map_file)!r}, '--planner', 'glc'])\n"
        "print(status, 'rerun' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.stdout.strip().splitlines()[-1] == "0 False", done.stderr


def test_view_refuses_a_missing_recording(tmp_path, capsys):
    assert main(["view", str(tmp_path / "none.rrd")]) == 2
    assert "no such recording" in capsys.readouterr().err


def test_a_stream_that_stops_without_its_end_keeps_every_tick_seen(tmp_path):
    # As `watch` may see it: events up to some tick, then nothing (no `Finished`).
    problem = make_problem(MAP)
    plan = make_planner("glc").solve(problem, Never()).plan
    save = tmp_path / "cut.rrd"
    session = RecordingSession(SinkOptions(save=str(save)))
    logger = session.execution_observer("cut")
    seen = []

    def until_tick_5(event):
        if not any(isinstance(e, TickEnded) and e.tick == 5 for e in seen):
            seen.append(event)
            logger(event)

    execute(problem, plan, ExecutionSettings(robots=2), [until_tick_5], run_id="cut")
    session.close()
    verify(save)
    assert rows(chunks(save)[scene.BUSY], scene.TICK) == 5


def test_an_interrupted_run_leaves_only_a_partial_file(tmp_path):
    problem = make_problem(MAP)
    plan = make_planner("glc").solve(problem, Never()).plan
    save = tmp_path / "run.rrd"
    warnings: list[str] = []

    def interrupt_at_tick_4(event):
        if isinstance(event, TickEnded) and event.tick == 4:
            raise KeyboardInterrupt

    session = RecordingSession(SinkOptions(save=str(save)), warnings.append)
    # Ctrl-C at tick 4: the executor passes the interrupt on after a `Finished` event, and the
    # session (as `with_view` does) ends the recording as incomplete.
    with pytest.raises(KeyboardInterrupt), session:
        observers = [session.execution_observer("cut"), interrupt_at_tick_4]
        execute(problem, plan, ExecutionSettings(robots=2), observers, run_id="cut")
    assert not save.exists() and len(warnings) == 1 and "partial" in warnings[0]
    verify(partial_path(save))


def test_a_served_viewer_listens_on_loopback_and_is_reaped(tmp_path):
    said: list[str] = []
    session = RecordingSession(SinkOptions(serve=True), say=said.append)
    session.open("served")
    (viewer,) = session.viewers
    assert viewer.alive() and said == [f"web viewer: {viewer.web_url}"]
    assert viewer.web_url.startswith("http://127.0.0.1:")
    session.close(complete=False)  # complete=False: do not wait for the user to close it
    assert viewer.process.poll() is not None
