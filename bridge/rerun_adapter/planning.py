"""The planning logger: a planner progress callback that draws the RRT* search.

On the ``node`` timeline (the tree's size): the best cost so far with the lower bound as a
line, the goal bias of Eq. 2, the configuration of the node just added (on the tiles entity),
and the tree itself: every node at its configuration's centre of mass, every edge as a line
strip, coloured by cost-to-come, with the best plan's path highlighted.

The tree is logged as a whole snapshot once it has grown by ``snapshot_every`` nodes or by
``snapshot_growth`` times its size at the last one, whichever is more (and once at the end),
never node by node: rewiring changes old edges and every cost below them, so only a snapshot
is right, and snapshots at sizes growing geometrically keep a tree of n nodes at O(n)
instances in all (every k nodes would be O(n^2 / k): 55,000 points and edges for 10,000
nodes, against 27,000 now). The tree is only read, never changed, so logging cannot change
the plan.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import rerun as rr
from tilebots.bridge.rerun_adapter import layout, scene
from tilebots.bridge.rerun_adapter.columns import Rows
from tilebots.planner.bounds import total_lower_bound
from tilebots.planner.problem import Problem
from tilebots.planner.rrt.tree import Tree
from tilebots.planner.termination import Progress


@dataclass(frozen=True)
class PlanningLogSettings:
    """``snapshot_every``, ``snapshot_growth``: log the whole tree again once it has grown
    by ``snapshot_every`` nodes and by ``snapshot_growth`` times its size at the last
    snapshot (0: every ``snapshot_every`` nodes); ``blueprint``: send the default blueprint
    (map and planning plots) first; the plots, the text log and the configuration just
    added are sent as columns at least every ``live_seconds`` seconds (and at every
    snapshot and at the end)."""

    snapshot_every: int = 1000
    snapshot_growth: float = 0.5
    blueprint: bool = True
    live_seconds: float = 1.0

    def __post_init__(self) -> None:
        if self.snapshot_every < 1:
            raise ValueError(f"snapshot_every must be at least 1, got {self.snapshot_every}")
        if not self.snapshot_growth >= 0:
            raise ValueError(f"snapshot_growth must be >= 0, got {self.snapshot_growth}")


def problem_cells(problem: Problem) -> tuple[list[scene.Cell], list[scene.Cell]]:
    workspace = problem.workspace
    return (
        [workspace.cell(i) for i in problem.start.cells],
        [workspace.cell(i) for i in problem.goal.cells],
    )


class PlanningLogger:
    """``logger(progress)`` is a progress callback for ``planner.solve(problem, termination,
    logger)``; ``planner`` is read for its tree (an RRT* ``planner.tree``; a planner without
    one gets the plots only). Call :meth:`finish` after ``solve`` for the last snapshot."""

    def __init__(
        self,
        recording: rr.RecordingStream,
        problem: Problem,
        planner: Any,
        settings: PlanningLogSettings | None = None,
    ) -> None:
        self.recording = recording
        self.problem = problem
        self.planner = planner
        self.settings = settings or PlanningLogSettings()
        self.bound = total_lower_bound(problem, problem.robot_start)
        self._tree: Tree | None = None
        self._snapshot_nodes = 0
        self._best = math.inf
        self._started = False
        self._rows = {
            path: Rows(path, kind, scene.NODE)
            for path, kind in (
                (scene.LOWER_BOUND, rr.Scalars),
                (scene.BIAS, rr.Scalars),
                (scene.BEST_COST, rr.Scalars),
                (scene.TILES, rr.Boxes2D),
                (scene.LOG, rr.TextLog),
            )
        }
        self._sent_at = time.monotonic()

    def _start(self) -> None:
        rec = self.recording
        workspace = self.problem.workspace
        start, goal = problem_cells(self.problem)
        obstacles = [workspace.cell(i) for i in range(workspace.size) if not workspace.free[i]]
        if self.settings.blueprint:
            rec.send_blueprint(
                layout.default_blueprint(
                    hasattr(self.planner, "tree"), False, workspace.height, workspace.width
                )
            )
        scene.log_map(rec, workspace.height, workspace.width, obstacles, start, goal)
        rec.log(
            scene.BEST_COST,
            rr.SeriesLines(colors=scene.BEST_COLOUR, names="best plan cost", widths=2.0),
            static=True,
        )
        rec.log(
            scene.LOWER_BOUND,
            rr.SeriesLines(colors=scene.BOUND_COLOUR, names="lower bound", widths=1.5),
            static=True,
        )
        rec.log(
            scene.BIAS,
            rr.SeriesLines(colors=(31, 119, 180), names="goal bias (Eq. 2)", widths=2.0),
            static=True,
        )
        self._at(0)
        scene.log_text(
            rec,
            f"planning {self.problem.name} with {getattr(self.planner, 'name', 'a planner')}: "
            f"n = {self.problem.n}, lower bound on the total cost {self.bound}",
        )
        self._started = True

    def _at(self, nodes: int) -> None:
        # Time is sticky per stream and thread; the execution logger uses `tick`.
        self.recording.reset_time()
        self.recording.set_time(scene.NODE, sequence=nodes)

    def __call__(self, progress: Progress) -> None:
        if not self._started:
            self._start()
        tree = getattr(self.planner, "tree", None)
        if tree is not self._tree:  # a new solve() grows a new tree
            self._tree, self._snapshot_nodes = tree, 0
        nodes = len(tree) if tree is not None else progress.nodes
        rows = self._rows
        rows[scene.LOWER_BOUND].add(nodes, scalars=[float(self.bound)])
        rows[scene.BIAS].add(nodes, scalars=[progress.bias])
        improved = progress.best_cost < self._best
        if math.isfinite(progress.best_cost):
            rows[scene.BEST_COST].add(nodes, scalars=[float(progress.best_cost)])
        if improved:
            self._best = progress.best_cost
            rows[scene.LOG].add(
                nodes,
                text=[
                    f"node {nodes}: best plan cost {progress.best_cost:g} "
                    f"(lower bound {self.bound}, gap {progress.best_cost - self.bound:g})"
                ],
                level=["INFO"],
            )
        if tree is not None:
            cells = scene.points(self.problem.workspace.cell(i) for i in tree.configs[-1].cells)
            rows[scene.TILES].add(
                nodes, centers=cells, half_sizes=np.full_like(cells, scene.TILE_SIDE / 4)
            )
            settings = self.settings
            grown = max(settings.snapshot_every, settings.snapshot_growth * self._snapshot_nodes)
            if nodes - self._snapshot_nodes >= grown:
                self._at(nodes)
                self._snapshot(tree)
            elif improved:
                self._at(nodes)
                self._best_path(tree)
        if time.monotonic() - self._sent_at >= self.settings.live_seconds:
            self.send()

    def send(self) -> None:
        """Send the plot and text rows kept so far (done every ``live_seconds`` and at the
        end)."""
        for rows in self._rows.values():
            rows.send(self.recording)
        self._sent_at = time.monotonic()

    def finish(self) -> None:
        """The tree as it ends (every node), once, and every row kept; nothing more to do
        when no tree grew."""
        if not self._started:
            self._start()
        tree = self._tree
        if tree is not None and len(tree) != self._snapshot_nodes:
            self._at(len(tree))
            self._snapshot(tree)
        self.send()

    def _snapshot(self, tree: Tree) -> None:
        rec = self.recording
        count = len(tree)
        # (row, col) -> (x, y); only what is drawn is copied (not a whole Tree.snapshot)
        xy = tree.centres[::-1, :count].T.astype(np.float32)
        colours = scene.ramp(np.asarray(tree.costs, dtype=np.float64))
        rec.log(
            scene.TREE_NODES,
            rr.Points2D(xy, colors=colours, radii=-2.5, draw_order=25.0),
        )
        parents = np.asarray(tree.parents, dtype=np.int64)
        children = np.flatnonzero(parents >= 0)
        segments = np.stack([xy[parents[children]], xy[children]], axis=1)
        rec.log(
            scene.TREE_EDGES,
            rr.LineStrips2D(segments, colors=colours[children], radii=-1.0, draw_order=24.0),
        )
        self._snapshot_nodes = count
        self._best_path(tree)

    def _best_path(self, tree: Tree) -> None:
        best = tree.best_goal()
        if best is None:
            return
        chain = [best]
        while tree.parents[chain[-1]] >= 0:
            chain.append(tree.parents[chain[-1]])
        chain.reverse()
        xy = np.stack([tree.centre_cols[chain], tree.centre_rows[chain]], axis=1)
        self.recording.log(
            scene.BEST_PATH,
            rr.LineStrips2D(
                [xy.astype(np.float32)],
                colors=scene.BEST_COLOUR,
                radii=-3.0,
                draw_order=26.0,
                labels="best plan",
            ),
        )
