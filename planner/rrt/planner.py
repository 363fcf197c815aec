"""RRT* over tile configurations (paper Algorithm 3, Sec. V-B to V-D).

Each iteration draws ``Q`` (the goal with the dynamic bias of Eq. 2, else a random polyomino),
takes the tree node nearest to ``Q`` by the heuristic of Eq. 1 (for the goal: one not yet
extended toward it), and extends it with the local planner by up to ``rad`` dropoffs. The new
node picks the cheapest parent among the nodes one valid dropoff away, then every node one
valid dropoff away from it (or from an intermediate configuration of its edge) is rewired
through it when that is cheaper. Costs never rise (see :mod:`planner.rrt.tree`), so the best
cost only falls; the best plan so far is available from the tree at any moment.
"""

from __future__ import annotations

import math
import time
from typing import Any

from tilebots.planner.bounds import total_lower_bound
from tilebots.planner.configuration import Configuration
from tilebots.planner.interface import (
    PlannerBase,
    PlannerResult,
    PlannerStatus,
    ProgressCallback,
)
from tilebots.planner.iterated import IteratedPlanner
from tilebots.planner.move import Move, check_move
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.registry import make_local_planner
from tilebots.planner.rrt.parameters import RRTParameters
from tilebots.planner.rrt.sampling import PolyominoSampler
from tilebots.planner.rrt.tree import NO_ROBOT, Tree
from tilebots.planner.termination import Progress, StopReason, Termination


def single_bit(bits: int) -> int:
    return bits.bit_length() - 1


class RRTStar(PlannerBase):
    """The anytime RRT* planner; ``solve`` may be called repeatedly (each call starts anew)."""

    name = "rrt*"

    def __init__(self, parameters: RRTParameters | None = None) -> None:
        self.parameters = parameters or RRTParameters()
        self.local = make_local_planner(self.parameters.local)
        self.tree: Tree | None = None

    def settings(self) -> dict[str, Any]:
        return self.parameters.as_dict()

    def best_plan(self) -> Plan | None:
        """The cheapest plan in the tree right now (callable from a progress callback while
        ``solve`` runs, or after it); ``None`` before the goal is reached."""
        tree = self.tree
        node = None if tree is None else tree.best_goal()
        if node is None:
            return None
        root_robot = tree.robots[0]
        return Plan(tree.path(node), None if root_robot == NO_ROBOT else root_robot)

    # -- tree growth --------------------------------------------------------------------

    def insert(
        self,
        tree: Tree,
        dad: int,
        config: Configuration,
        edge: tuple[Move, ...],
        edge_cost: int | None = None,
    ) -> tuple[int, bool]:
        """Add the configuration reached from ``dad`` by ``edge`` (or improve its node);
        returns the node and whether the tree changed. ``edge_cost`` when already known."""
        robot = edge[-1].dropoff
        if edge_cost is None:
            edge_cost = tree.edge_cost(dad, edge)
        cost = tree.costs[dad] + edge_cost
        existing = tree.find(config, robot)
        if existing is not None:
            if cost >= tree.costs[existing]:
                return existing, False
            tree.reparent(existing, dad, edge, cost)
            near = tree.one_dropoff_away(config)
            self.rewire(tree, existing, config, robot, (), tree.costs[existing], near)
            return existing, True
        near = tree.one_dropoff_away(config)
        parent, parent_edge, parent_cost = dad, edge, cost
        configs, costs = tree.configs, tree.costs
        for other in near:
            other_config = configs[other]
            if single_bit(config.bits & ~other_config.bits) != robot:
                continue  # the move from there would leave the robot elsewhere
            move = Move(single_bit(other_config.bits & ~config.bits), robot)
            # Tree configurations are reached by valid moves from S0: connected.
            if check_move(other_config, move, connected=True) is not None:
                continue
            candidate = costs[other] + tree.edge_cost(other, (move,))
            if candidate < parent_cost:
                parent, parent_edge, parent_cost = other, (move,), candidate
        node = tree.add(config, robot, parent, parent_edge, parent_cost)
        self.rewire(tree, node, config, robot, (), parent_cost, near)
        return node, True

    def rewire(
        self,
        tree: Tree,
        parent: int,
        config: Configuration,
        robot: int,
        prefix: tuple[Move, ...],
        base: int,
        near: list[int],
    ) -> bool:
        """Re-parent every node one valid dropoff from ``config`` that is cheaper through it.

        ``config`` is reached from node ``parent`` by the moves ``prefix`` (empty when it is
        the parent's own configuration) with the robot at ``robot``, at total cost ``base``."""
        changed = False
        configs, robots, costs = tree.configs, tree.robots, tree.costs
        for other in near:
            other_config = configs[other]
            dropoff = single_bit(other_config.bits & ~config.bits)
            if dropoff != robots[other]:
                continue
            move = Move(single_bit(config.bits & ~other_config.bits), dropoff)
            # Tree configurations are reached by valid moves from S0: connected.
            if check_move(config, move, connected=True) is not None:
                continue
            candidate = base + tree.edge_cost_from(config, robot, (move,))
            if candidate < costs[other]:
                tree.reparent(other, parent, (*prefix, move), candidate)
                changed = True
        return changed

    def extend(self, tree: Tree, dad: int, target: Configuration) -> bool:
        """Apply the local planner from node ``dad`` toward ``target`` up to ``rad`` times."""
        config = tree.configs[dad]
        robot = tree.robots[dad]
        seen = {config.bits}
        moves: list[Move] = []
        # (configuration after each move, cost of the moves so far from dad)
        reached: list[tuple[Configuration, int]] = []
        walked = 0
        for _ in range(self.parameters.rad):
            if config.bits == target.bits:
                break
            move = self.local.step(config, target)
            if move is None:
                break  # a stuck local planner ends the extension
            following = config.moved(move.pickup, move.dropoff)
            if following.bits in seen:
                break
            seen.add(following.bits)
            walked += tree.edge_cost_from(config, robot, (move,))
            moves.append(move)
            reached.append((following, walked))
            config, robot = following, move.dropoff
        if not moves:
            return False
        _, changed = self.insert(tree, dad, config, tuple(moves), walked)
        # intermediate configurations of a multi-dropoff edge take part in rewiring too
        for i, (partial, prefix_cost) in enumerate(reached[:-1]):
            near = tree.one_dropoff_away(partial)
            base = tree.costs[dad] + prefix_cost  # dad may have got cheaper meanwhile
            prefix = tuple(moves[: i + 1])
            changed |= self.rewire(tree, dad, partial, moves[i].dropoff, prefix, base, near)
        return changed

    def seed(self, tree: Tree, problem: Problem, termination: Termination) -> dict[str, Any]:
        """Insert the better of the GLC and MWPMexpand global plans (paper Sec. VI-B).

        The global planners do not get RRT*'s budgets: they count moves as iterations, so an
        RRT* budget (``MaxIterations(50)``) must not cut them short. While there is no seed
        plan yet, a seed planner gets only the cancel of ``termination`` and runs to its end
        even past the clock, so that a seeded RRT* under a time limit always returns at least
        its seed (``seed_past_clock`` in the statistics says when the clock ran out first);
        once one plan is in hand the next seed planner gets the clock too."""
        found = []
        for name in ("glc", "mwpm"):
            local = make_local_planner(name)
            nested = termination.time_part() if found else termination.cancel_part()
            result = IteratedPlanner(local).solve(problem, nested)
            if result.status.solved:
                found.append((result.cost.total, local.name, result.plan.moves))
        past_clock = termination.time_part().reason(Progress()) is StopReason.TIME
        if not found:
            return {"seed": None} | ({"seed_past_clock": True} if past_clock else {})
        cost, name, moves = min(found, key=lambda item: item[0])
        node = 0
        config = problem.start
        for move in moves:
            config = config.moved(move.pickup, move.dropoff)
            node, _ = self.insert(tree, node, config, (move,))
        stats: dict[str, Any] = {"seed": name, "seed_cost": cost}
        return stats | ({"seed_past_clock": True} if past_clock else {})

    # -- the loop -----------------------------------------------------------------------

    def _solve(
        self, problem: Problem, termination: Termination, progress: ProgressCallback | None
    ) -> PlannerResult:
        params = self.parameters
        began = time.perf_counter()
        workspace, goal, n = problem.workspace, problem.goal, len(problem.start)
        tree = Tree(problem.start, problem.robot_start, goal, capacity=params.max_nodes + 64)
        self.tree = tree
        label = workspace.component
        region = tuple(
            c
            for c in range(workspace.size)
            if workspace.free[c] and label[c] == label[problem.start.cells[0]]
        )
        sampler = PolyominoSampler(workspace, region, n, params.seed)
        coin = sampler.random
        stats: dict[str, Any] = {}
        if params.init_solution:
            stats |= self.seed(tree, problem, termination)

        # A plan that meets the total lower bound is optimal: nothing left to search for.
        proven = total_lower_bound(problem, problem.robot_start)
        history: list[list[float]] = []
        first: dict[str, Any] = {}
        best = math.inf
        iterations = stall = 0
        bias = params.bias_base
        stop = StopReason.MAX_NODES

        def note_best() -> bool:
            nonlocal best
            node = tree.best_goal()
            if node is not None and tree.costs[node] < best:
                best = tree.costs[node]
                history.append([iterations, len(tree), best])
                if not first:
                    first.update(
                        nodes_to_first_solution=len(tree),
                        iterations_to_first_solution=iterations,
                        time_to_first_solution=round(time.perf_counter() - began, 6),
                    )
                return True
            return False

        note_best()
        while len(tree) < params.max_nodes:
            if best <= proven:
                stop = StopReason.BOUND_MET
                break
            state = Progress(
                iterations,
                len(tree),
                best,
                time.perf_counter() - began,
                bias,
            )
            reason = termination.reason(state)
            if reason is not None:
                stop = reason
                break
            if stall >= params.max_stall:
                stop = StopReason.STALL
                break
            iterations += 1
            bias = params.bias_base + (params.bias_max - params.bias_base) * (
                tree.mean_goal_overlap() / n
            )
            dad = None
            target = goal
            if coin.random() < bias:
                dad = tree.nearest(goal, skip_extended=True)
                if dad is not None:
                    tree.extended_to_goal[dad] = True
            if dad is None:
                target = sampler.sample()
                dad = tree.nearest(target, skip_extended=False)
            changed = self.extend(tree, dad, target)
            improved = note_best()
            stall = 0 if changed else stall + 1
            if progress is not None and (improved or iterations % params.progress_every == 0):
                progress(Progress(iterations, len(tree), best, time.perf_counter() - began, bias))

        elapsed = time.perf_counter() - began
        stats |= first
        stats |= {
            "nodes": len(tree),
            "iterations": iterations,
            "rewires": tree.rewires,
            "seconds": round(elapsed, 6),
            "best_cost_history": history,
        }
        if progress is not None:
            progress(Progress(iterations, len(tree), best, elapsed, bias))
        node = tree.best_goal()
        if node is None:
            return PlannerResult(
                PlannerStatus.TIMEOUT,
                None,
                None,
                f"no plan found in {iterations} iterations ({len(tree)} nodes, stop: {stop.value})",
                self.settings(),
                stats,
                stop,
            )
        plan = self.best_plan()
        assert plan is not None
        return PlannerResult(
            PlannerStatus.OPTIMAL if best <= proven else PlannerStatus.SOLVED,
            plan,
            plan.cost(problem),
            "",
            self.settings(),
            stats,
            stop,
        )
