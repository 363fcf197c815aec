"""The RRT* tree over tile configurations, stored for vectorised scans.

A node is a configuration *and* the robot cell (the last dropoff of the edge into it, or the
robot's start at the root). Making the robot cell part of the identity is what lets rewiring
never raise a cost: every edge cost out of a node depends only on its configuration and robot
cell, so lowering a node's cost by ``delta`` lowers every descendant's cost by exactly ``delta``
(the paper's Sec. VI-B weakness, where re-parenting moves the robot and can raise costs below,
cannot happen). The same configuration reached with the robot elsewhere is another node.

Configurations are also kept as rows of 64-bit words in one numpy array, so the scans that
Algorithm 3 does over every node (nearest by the heuristic of Eq. 1, nodes one dropoff away for
choose-parent and rewire) are a handful of vectorised XOR/AND + popcount passes.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from tilebots.planner.configuration import Configuration
from tilebots.planner.cost import sequence_cost, step_cost
from tilebots.planner.move import Move

NO_ROBOT = -1

INDEXED_TILES = 64
"""Up to this many tiles the tree keeps an index of the configurations one tile short of each
node (:meth:`Tree.one_dropoff_away` then reads a few buckets instead of scanning every node);
above it the index would cost ``n`` entries a node and the scan serves."""


@dataclass(frozen=True)
class TreeSnapshot:
    """A read-only copy of the tree for viewers: per node its parent (-1 at the root), cost,
    robot cell (-1: none), centre of mass ``(row, col)`` and overlap with the goal."""

    parents: np.ndarray
    costs: np.ndarray
    robots: np.ndarray
    centres: np.ndarray
    goal_overlap: np.ndarray
    best_goal: int


class Tree:
    """Nodes, their edges and costs; the parent of node ``i`` is ``parent[i]``."""

    def __init__(
        self, root: Configuration, robot: int | None, goal: Configuration, capacity: int = 1024
    ) -> None:
        workspace = root.workspace
        self.workspace = workspace
        self.goal = goal
        self.n = len(root)
        self.word_count = (workspace.size + 63) // 64
        capacity = max(capacity, 16)
        # column-major (word, node): a scan reads only the few words the query touches
        self.words = np.zeros((self.word_count, capacity), dtype=np.uint64)
        # (row, col) of each node's centre of mass; centre_rows and centre_cols view it
        self.centres = np.zeros((2, capacity), dtype=np.float64)
        self.centre_rows, self.centre_cols = self.centres
        self.extended_to_goal = np.zeros(capacity, dtype=bool)
        self.configs: list[Configuration] = []
        self.robots: list[int] = []
        self.parents: list[int] = []
        self.edges: list[tuple[Move, ...]] = []
        self.costs: list[int] = []
        self.children: list[list[int]] = []
        self.goal_overlap: list[int] = []
        self.identity: dict[tuple[int, int], int] = {}
        self.goal_nodes: list[int] = []
        # Zobrist keys: a configuration's key is the XOR of its cells' keys, so "node minus
        # one cell" keys cost an XOR each. Fixed, not seeded: the index only finds nodes, and
        # every hit is checked against the configuration, so collisions change nothing.
        self.indexed = self.n <= INDEXED_TILES
        self.cell_keys = np.random.default_rng(0).integers(
            0, 2**63, size=workspace.size, dtype=np.int64
        ).tolist()
        # key -> the node, or the list of nodes (most keys have one: no list for those)
        self.short_of: dict[int, int | list[int]] = {}
        # The goal never changes, so neither does a node's score toward it (Eq. 1): a heap of
        # (-score, node) gives the best node not yet extended toward the goal, the oldest of
        # equal ones, without a scan. Nodes extended toward it are dropped when they surface.
        self.goal_centre = self.centre(goal)
        self.toward_goal: list[tuple[float, int]] = []
        self.overlap_sum = 0
        self.rewires = 0
        self.add(root, NO_ROBOT if robot is None else robot, -1, (), 0)

    def __len__(self) -> int:
        return len(self.configs)

    # -- storage --------------------------------------------------------------------------

    def as_words(self, bits: int) -> np.ndarray:
        return np.frombuffer(bits.to_bytes(self.word_count * 8, "little"), dtype="<u8")

    def centre(self, config: Configuration) -> tuple[float, float]:
        width = self.workspace.width
        rows = cols = 0
        for cell in config.cells:
            r, c = divmod(cell, width)
            rows += r
            cols += c
        return rows / self.n, cols / self.n

    def key(self, config: Configuration) -> int:
        """The Zobrist key of ``config`` (the XOR of its cells' keys)."""
        keys = self.cell_keys
        key = 0
        for cell in config.cells:
            key ^= keys[cell]
        return key

    def find(self, config: Configuration, robot: int) -> int | None:
        return self.identity.get((config.bits, robot))

    def add(
        self, config: Configuration, robot: int, parent: int, edge: tuple[Move, ...], cost: int
    ) -> int:
        node = len(self.configs)
        if node == self.words.shape[1]:
            grow = self.words.shape[1]
            self.words = np.concatenate([self.words, np.zeros_like(self.words)], axis=1)
            self.centres = np.concatenate([self.centres, np.zeros_like(self.centres)], axis=1)
            self.centre_rows, self.centre_cols = self.centres
            self.extended_to_goal = np.concatenate(
                [self.extended_to_goal, np.zeros(grow, dtype=bool)]
            )
        self.words[:, node] = self.as_words(config.bits)
        row, col = self.centre(config)
        self.centre_rows[node], self.centre_cols[node] = row, col
        self.configs.append(config)
        self.robots.append(robot)
        self.parents.append(parent)
        self.edges.append(edge)
        self.costs.append(cost)
        self.children.append([])
        overlap = config.overlap(self.goal)
        self.goal_overlap.append(overlap)
        self.overlap_sum += overlap
        heapq.heappush(self.toward_goal, (-self.goal_score(row, col, overlap), node))
        self.identity[(config.bits, robot)] = node
        if self.indexed:
            keys = self.cell_keys
            key = self.key(config)
            short_of = self.short_of
            for cell in config.cells:
                short = key ^ keys[cell]
                bucket = short_of.get(short)
                if bucket is None:
                    short_of[short] = node
                elif isinstance(bucket, int):
                    short_of[short] = [bucket, node]
                else:
                    bucket.append(node)
        if parent >= 0:
            self.children[parent].append(node)
        if config.bits == self.goal.bits:
            self.goal_nodes.append(node)
        return node

    # -- costs ----------------------------------------------------------------------------

    def edge_cost(self, parent: int, edge: tuple[Move, ...]) -> int:
        return self.edge_cost_from(self.configs[parent], self.robots[parent], edge)

    @staticmethod
    def edge_cost_from(config: Configuration, robot: int, edge: tuple[Move, ...]) -> int:
        """Cost of ``edge`` from ``config`` with the robot at ``robot`` (``NO_ROBOT``: none)."""
        at = None if robot == NO_ROBOT else robot
        if len(edge) == 1:
            pickup, carry = step_cost(config, at, edge[0])
            return pickup + carry
        return sequence_cost(config, at, edge).total

    def reparent(self, node: int, parent: int, edge: tuple[Move, ...], cost: int) -> None:
        """Give ``node`` a cheaper way in; its whole subtree gets cheaper by the same amount."""
        delta = self.costs[node] - cost
        assert delta > 0
        self.children[self.parents[node]].remove(node)
        self.children[parent].append(node)
        self.parents[node] = parent
        self.edges[node] = edge
        stack = [node]
        costs, children = self.costs, self.children
        while stack:
            current = stack.pop()
            costs[current] -= delta
            stack.extend(children[current])
        self.rewires += 1

    def best_goal(self) -> int | None:
        if not self.goal_nodes:
            return None
        return min(self.goal_nodes, key=lambda node: (self.costs[node], node))

    def path(self, node: int) -> tuple[Move, ...]:
        edges = []
        while node > 0:
            edges.append(self.edges[node])
            node = self.parents[node]
        return tuple(move for edge in reversed(edges) for move in edge)

    # -- scans ----------------------------------------------------------------------------

    def mean_goal_overlap(self) -> float:
        return self.overlap_sum / len(self.configs)

    def overlaps(self, bits: int) -> np.ndarray:
        """``|node & bits|`` for every node, reading only the words where ``bits`` is set."""
        query = self.as_words(bits)
        used = np.flatnonzero(query)
        touched = self.words[used, : len(self.configs)] & query[used, None]
        return np.bitwise_count(touched).sum(axis=0, dtype=np.int32)

    def goal_score(self, row: float, col: float, overlap: int) -> float:
        """Eq. 1's h toward the goal of a node centred at ``(row, col)``, rounded step by
        step as :meth:`nearest`'s numpy passes round it (so both rank nodes alike)."""
        goal_row, goal_col = self.goal_centre
        distance = row - goal_row
        distance = distance * distance
        across = col - goal_col
        distance = distance + across * across
        return (overlap + 1.0) / math.sqrt(max(distance, 0.01))

    def nearest(self, target: Configuration, skip_extended: bool) -> int | None:
        """The node maximising h = (ov + 1) / max(|com_A - com_B|, 0.1) (paper Eq. 1);
        ties go to the oldest node. ``skip_extended``: only nodes not yet extended toward
        the goal (``None`` when there is none)."""
        if skip_extended and target.bits == self.goal.bits:
            heap, extended = self.toward_goal, self.extended_to_goal
            while heap and extended[heap[0][1]]:
                heapq.heappop(heap)
            return heap[0][1] if heap else None
        return self.scan_nearest(target, skip_extended)

    def scan_nearest(self, target: Configuration, skip_extended: bool) -> int | None:
        """:meth:`nearest` by a scan of every node."""
        # Few numpy passes: early in a run their fixed cost, not the nodes, is what counts.
        count = len(self.configs)
        overlap = self.overlaps(target.bits)
        offsets = self.centres[:, :count] - np.array(self.centre(target))[:, None]
        offsets *= offsets
        distance = offsets[0] + offsets[1]
        np.maximum(distance, 0.01, out=distance)  # max(|com_A - com_B|, 0.1), squared
        np.sqrt(distance, out=distance)
        score = overlap + 1.0
        score /= distance
        if skip_extended:
            score[self.extended_to_goal[:count]] = -np.inf
            best = int(np.argmax(score))
            return None if score[best] == -np.inf else best
        return int(np.argmax(score))

    def one_dropoff_away(self, config: Configuration) -> list[int]:
        """Nodes whose configuration differs from ``config`` by one tile moved (all nodes
        have ``n`` tiles, so: an overlap of ``n - 1``), ascending.

        Such a node is ``config`` minus a tile ``p`` plus a cell: it is in the index under
        the key of ``config`` minus ``p``. Without the index, a scan of every node."""
        wanted = self.n - 1
        if not self.indexed:
            return np.flatnonzero(self.overlaps(config.bits) == wanted).tolist()
        keys, short_of, configs = self.cell_keys, self.short_of, self.configs
        bits = config.bits
        key = self.key(config)
        found = set()
        for cell in config.cells:
            bucket = short_of.get(key ^ keys[cell], ())
            for node in (bucket,) if isinstance(bucket, int) else bucket:
                if (configs[node].bits & bits).bit_count() == wanted:
                    found.add(node)
        return sorted(found)

    def snapshot(self) -> TreeSnapshot:
        best = self.best_goal()
        return TreeSnapshot(
            parents=np.asarray(self.parents, dtype=np.int64),
            costs=np.asarray(self.costs, dtype=np.int64),
            robots=np.asarray(self.robots, dtype=np.int64),
            centres=self.centres[:, : len(self.configs)].T.copy(),
            goal_overlap=np.asarray(self.goal_overlap, dtype=np.int64),
            best_goal=-1 if best is None else best,
        )
