"""The default blueprint: a recording with both phases puts each timeline's plots in a tab
of its own (a view cannot pin its timeline in rerun 0.41), the execution tab in front; one
phase shows its plots directly."""

from __future__ import annotations

import rerun.blueprint as rrb
from tilebots.bridge.rerun_adapter import scene
from tilebots.bridge.rerun_adapter.layout import default_blueprint


def plots_column(blueprint: rrb.Blueprint) -> list:
    return list(blueprint.root_container.contents[0].contents)


def origins(views) -> list[str]:
    return [str(view.origin) for view in views]


def test_both_phases_put_each_timelines_plots_in_a_tab_execution_first():
    tabs, log = plots_column(default_blueprint(True, True, 4, 6))
    assert isinstance(tabs, rrb.Tabs) and tabs.active_tab == 0
    execution, planning = tabs.contents
    assert "tick timeline" in str(execution.name) and "node timeline" in str(planning.name)
    assert origins(execution.contents) == [scene.BUSY, scene.WAITING, scene.PLACED]
    assert origins(planning.contents) == [scene.COST, scene.BIAS]
    assert isinstance(log, rrb.TextLogView)


def test_one_phase_shows_its_plots_without_tabs():
    planning = plots_column(default_blueprint(True, False, 4, 6))
    assert origins(planning) == [scene.COST, scene.BIAS, scene.LOG]
    execution = plots_column(default_blueprint(False, True, 4, 6))
    assert origins(execution) == [scene.BUSY, scene.WAITING, scene.PLACED, scene.LOG]
