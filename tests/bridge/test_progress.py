"""The progress drawn on a terminal: the stages of `run` before its first tick."""

from __future__ import annotations

import io
import threading

from tilebots.bridge.cli.progress import StageProgress


def painters() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "stage-progress"]


def test_each_stage_says_which_of_how_many_it_is_and_its_painter_ends_with_it():
    out = io.StringIO()
    stages = StageProgress(True, 2, every=0.001, file=out)
    with stages.stage("checking the plan"):
        assert len(painters()) == 1
    with stages.stage("scheduling 4,093 moves for 4 robots"):
        pass
    text = out.getvalue()
    assert "run: stage 1/2 checking the plan (00:00)" in text
    assert "run: stage 2/2 scheduling 4,093 moves for 4 robots (00:00)" in text
    assert not painters()


def test_stages_off_a_terminal_draw_nothing_and_start_no_thread():
    out = io.StringIO()
    stages = StageProgress(False, 1, file=out)
    with stages.stage("scheduling"):
        assert not painters()
    assert out.getvalue() == ""
