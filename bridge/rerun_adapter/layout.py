"""The default blueprint sent with every recording: the map view on the right (tiles, robots
and the tree, each an entity that can be toggled), the plots and the text log on the left.

Plots are titled with their units. Planning plots run over the ``node`` timeline, execution
plots over ``tick``; a recording of ``tilebots run --planner rrt*`` holds both, and the time
panel opens on the timeline of the last phase. A view cannot pin its own timeline in rerun
0.41 (rerun-io/rerun#6828, open), so plots of the other timeline would look empty: with both
phases the two kinds of plots sit in tabs named after their timeline, the last phase's tab in
front. An asynchronous run adds the ``time`` timeline (where the robots really are, and each
robot's lag behind the plan): its plots get a tab of their own, in front, and the time panel
opens on it; the planned schedule's plots stay in the ``tick`` tab.
"""

from __future__ import annotations

import rerun.blueprint as rrb
from tilebots.bridge.rerun_adapter import scene

# The plots show the whole run, not the viewer's default window around the cursor.
_WHOLE_RUN = rrb.TimeAxis(
    view_range=rrb.TimeRange(
        start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite()
    )
)


def _plot(origin: str, name: str) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(origin=origin, name=name, axis_x=_WHOLE_RUN)


def default_blueprint(
    planning: bool, execution: bool, height: int, width: int, asynchronous: bool = False
) -> rrb.Blueprint:
    """The layout for a recording with a planning part, an execution part, or both, of a
    ``height`` x ``width`` map (the map view opens framed on it); ``asynchronous``: the
    execution ran its robots at their own pace, on the ``time`` timeline too."""
    planning_plots = [
        _plot(scene.COST, "Best plan cost vs tree nodes (cost = robot steps; grey: lower bound)"),
        _plot(scene.BIAS, "Goal bias, Eq. 2 (probability of sampling G)"),
    ]
    execution_plots = [
        _plot(scene.BUSY, "Busy ticks per robot (cumulative, ticks)"),
        _plot(scene.WAITING, "Waiting ticks per robot (cumulative, ticks)"),
        _plot(scene.PLACED, "Tiles placed so far (count)"),
    ]
    plots: list[rrb.View | rrb.Container] = []
    if execution and asynchronous:
        tabs = [
            rrb.Vertical(
                _plot(scene.LAG, "Lag behind the planned schedule per robot (s, done - planned)"),
                _plot(scene.PLACED, "Tiles placed so far (count)"),
                name="Run plots (time timeline)",
            ),
            rrb.Vertical(*execution_plots, name="Planned schedule plots (tick timeline)"),
        ]
        if planning:
            tabs.append(rrb.Vertical(*planning_plots, name="Planning plots (node timeline)"))
        plots.append(rrb.Tabs(*tabs, active_tab=0))
    elif planning and execution:
        plots.append(
            rrb.Tabs(
                rrb.Vertical(*execution_plots, name="Execution plots (tick timeline)"),
                rrb.Vertical(*planning_plots, name="Planning plots (node timeline)"),
                active_tab=0,
            )
        )
    else:
        plots += planning_plots if planning else execution_plots if execution else []
    plots.append(rrb.TextLogView(origin=scene.LOG, name="Events and warnings"))
    legend = ["tiles tan", "obstacles light grey", "start blue", "goal green"]
    if planning:
        legend.append("tree: yellow cheap -> purple dear")
    if execution:
        legend.append("robots R0, R1, ... and the path each walks next")
    if execution and asynchronous:
        legend.append("on time a moving robot sits between its cells, a pick or place is outlined")
    # Latest-at in the map view: every entity shows its last state at the time cursor, so
    # scrubbing `node` replays the tree snapshot by snapshot and `tick` the robots tick by tick.
    map_view = rrb.Spatial2DView(
        origin=scene.WORLD,
        name="Map: " + ", ".join(legend),
        visual_bounds=rrb.VisualBounds2D(x_range=[-0.6, width - 0.4], y_range=[-0.6, height - 0.4]),
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*plots), map_view, column_shares=[2, 3]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(
            state="collapsed",
            timeline=(scene.TIME if asynchronous else scene.TICK) if execution else scene.NODE,
            play_state="following",  # live: keep up with the run; a file: open at its end
        ),
    )
