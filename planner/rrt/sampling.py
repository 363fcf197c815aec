"""Random configurations for RRT*: a connected polyomino of ``n`` tiles in the start's free
component, grown from a uniform seed cell by adding a uniform frontier cell at a time."""

from __future__ import annotations

import random

from tilebots.planner.configuration import Configuration
from tilebots.planner.workspace import Workspace, mask_of

BIG_WORKSPACE = 4096
"""Above this many cells a sample's mask is built in one numpy pass (an OR per cell into a
big int costs a pass over it); below, the ORs are cheaper."""


class PolyominoSampler:
    """Seeded sampler over one free-space component."""

    def __init__(self, workspace: Workspace, region: tuple[int, ...], n: int, seed: int) -> None:
        if len(region) < n:
            raise ValueError(f"the free region holds {len(region)} cells, fewer than n = {n}")
        self.workspace = workspace
        self.region = region
        self.region_bits = mask_of(region, workspace.size)
        # Flags, not bits of a big int: on a large workspace every bit test or set on one
        # costs a pass over the whole int.
        allowed = bytearray(workspace.size)
        for cell in region:
            allowed[cell] = 1
        self.allowed = bytes(allowed)
        self.n = n
        self.random = random.Random(seed)

    def sample(self) -> Configuration:
        neighbours = self.workspace.neighbours
        allowed = self.allowed
        draw = self.random.random
        # The region is one connected component of at least n cells, so growth never runs
        # out of frontier before n tiles.
        seed = self.region[int(draw() * len(self.region))]
        cells = [seed]
        frontier = [nb for nb in neighbours[seed] if allowed[nb]]
        known = bytearray(len(allowed))
        known[seed] = 1
        for nb in frontier:
            known[nb] = 1
        while len(cells) < self.n and frontier:
            index = int(draw() * len(frontier))
            cell = frontier[index]
            frontier[index] = frontier[-1]
            frontier.pop()
            cells.append(cell)
            for nb in neighbours[cell]:
                if allowed[nb] and not known[nb]:
                    known[nb] = 1
                    frontier.append(nb)
        cells.sort()
        if self.workspace.size > BIG_WORKSPACE:
            bits = mask_of(cells, self.workspace.size)
        else:
            bits = 0
            for cell in cells:
                bits |= 1 << cell
        return Configuration(self.workspace, bits, tuple(cells))
