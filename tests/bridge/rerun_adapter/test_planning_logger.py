"""The planning logger draws the RRT* tree, batched, without changing the search."""

from __future__ import annotations

from tilebots.bridge.rerun_adapter import scene
from tilebots.bridge.rerun_adapter.planning import PlanningLogger, PlanningLogSettings
from tilebots.planner.bounds import total_lower_bound
from tilebots.planner.rrt.parameters import RRTParameters
from tilebots.planner.rrt.planner import RRTStar

from tests.bridge.rerun_adapter.recordings import chunks, file_recording, finish, last, rows, verify
from tests.conftest import make_problem

MAP = """
    ........
    .ss.....
    .ss...gg
    ......gg
    """
PARAMETERS = RRTParameters(max_nodes=400, seed=3, progress_every=10)


def test_the_tree_saved_and_read_back(tmp_path):
    problem = make_problem(MAP)
    planner = RRTStar(PARAMETERS)
    path = tmp_path / "plan.rrd"
    recording = file_recording(path, "plan-test")
    logger = PlanningLogger(recording, problem, planner, PlanningLogSettings(snapshot_every=100))
    result = planner.solve(problem, progress=logger)
    logger.finish()
    finish(recording)
    assert result.status.solved
    verify(path)
    found = chunks(path)
    for entity in (
        scene.FREE, scene.START, scene.GOAL, scene.TILES, scene.TREE_NODES, scene.TREE_EDGES,
        scene.BEST_PATH, scene.BEST_COST, scene.LOWER_BOUND, scene.BIAS, scene.LOG,
    ):
        assert entity in found, entity
    nodes = len(planner.tree)
    # The last snapshot holds the whole tree: one point per node, one edge per non-root node.
    assert len(last(found[scene.TREE_NODES], scene.NODE, "Points2D:positions")) == nodes
    assert len(last(found[scene.TREE_EDGES], scene.NODE, "LineStrips2D:strips")) == nodes - 1
    # Batched: one snapshot per 100 nodes and one at the end, never one per node.
    assert rows(found[scene.TREE_NODES], scene.NODE) <= nodes // 100 + 1
    assert last(found[scene.BEST_COST], scene.NODE, "Scalars:scalars") == [result.cost.total]
    bound = total_lower_bound(problem, problem.robot_start)
    assert last(found[scene.LOWER_BOUND], scene.NODE, "Scalars:scalars") == [bound]
    # The best path runs from the start's centre of mass to the goal's.
    best = last(found[scene.BEST_PATH], scene.NODE, "LineStrips2D:strips")[0]
    assert best[0] == [1.5, 1.5] and best[-1] == [6.5, 2.5]


def test_logging_does_not_change_the_plan(tmp_path):
    problem = make_problem(MAP)
    plain = RRTStar(PARAMETERS).solve(problem)
    planner = RRTStar(PARAMETERS)
    recording = file_recording(tmp_path / "plan.rrd")
    logger = PlanningLogger(recording, problem, planner, PlanningLogSettings(snapshot_every=50))
    logged = planner.solve(problem, progress=logger)
    finish(recording)
    assert logged.plan == plain.plan and logged.stats["nodes"] == plain.stats["nodes"]


def test_snapshots_at_sizes_growing_geometrically(tmp_path):
    # every 50 nodes (6 and the end), or once the tree has doubled as well (50, 100, 200
    # and the end: the run stops at 310 nodes)
    problem = make_problem(MAP)
    counts = {}
    for growth in (0.0, 1.0):
        planner = RRTStar(PARAMETERS)
        path = tmp_path / f"plan-{growth}.rrd"
        recording = file_recording(path)
        settings = PlanningLogSettings(snapshot_every=50, snapshot_growth=growth)
        logger = PlanningLogger(recording, problem, planner, settings)
        planner.solve(problem, progress=logger)
        logger.finish()
        finish(recording)
        found = chunks(path)
        counts[growth] = rows(found[scene.TREE_NODES], scene.NODE)
        nodes = len(planner.tree)
        assert len(last(found[scene.TREE_NODES], scene.NODE, "Points2D:positions")) == nodes
    assert nodes // 50 <= counts[0.0] <= nodes // 50 + 1 and counts[1.0] == 4
