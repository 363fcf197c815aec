"""Reordering at run time (switchable dependencies, Berndt et al.): a robot ready to step onto
a cell whose earlier visitor is late passes it first (docs/executor.md, "Asynchronous
execution", "Reordering at run time").

Robot ``B`` is ready for its step ``e_B`` onto cell ``c`` (robot order met, room in its queue)
and waits for one thing only: the exit ``x_A`` from ``c`` of robot ``A``, the visitor before it,
whose step ``e_A`` onto ``c`` has not even been sent, while whatever ``e_A`` waited for at ``c``
(the visitor before ``A`` leaving, or the place of its tile) is done. Then ``B`` goes first:
``e_B`` no longer waits for ``x_A``; ``e_A`` waits for ``B``'s exit ``x_B``; and what waited for
``x_B`` at ``c`` (the next visitor's step onto it, a pick of its tile) waits for ``x_A`` too.
Only walks change places: no tile is placed or picked at ``c`` between the two visits (``e_B``
would then wait for that place, not for ``x_A``), so the tiles' history and their connectivity
stay as they were. The switch is made only where the graph stays acyclic (searched forward from
``e_A`` for ``x_B`` and from each new dependent of ``x_A`` for ``x_A``, within a budget), so
the run still finishes (an acyclic graph with finite delays does). The cells of a switch are
not switched again.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from itertools import pairwise

from tilebots.executor.dispatch.graph import ActionGraph, DependencyKind, Step
from tilebots.robots.model import ActionKind

_AT_CELL = (ActionKind.MOVE, ActionKind.PICK)

BUDGET = 4_000
"""Steps a search for a cycle may visit; past it the switch is not made."""


class Switches:
    """What the switching needs to know of a graph, and the switches made."""

    def __init__(self, graph: ActionGraph) -> None:
        self.graph = graph
        steps = graph.steps
        self.released_by: dict[int, int | None] = {}
        """For every move and pick: the step it waits for at its target cell (the last exit
        from it or the place of its tile), ``None`` for none; also where the graph leaves the
        dependency out (the robot's own step)."""
        self._releases(steps)
        self.released: dict[int, list[int]] = {}
        """The other way round: the moves and picks that wait for each step at its cell."""
        for node, by in self.released_by.items():
            if by is not None:
                self.released.setdefault(by, []).append(node)
        self.exit_of: dict[int, int] = {}
        """For every move: its robot's next move (its exit from the cell), where it has one."""
        self.entry_of: dict[int, int] = {}
        """The other way round: for every exit, the move onto the cell it leaves."""
        for nodes in graph.of_robot:
            moves = [n for n in nodes if steps[n].action.kind is ActionKind.MOVE]
            for entry, exit_ in pairwise(moves):
                self.exit_of[entry] = exit_
                self.entry_of[exit_] = entry
        self.frozen: set[int] = set()
        """Steps a switch involved: not switched again."""
        self.made = 0

    def _releases(self, steps: Sequence[Step]) -> None:
        """``released_by`` as the graph's sweep sees it: per cell, the latest exit from it or
        place onto it before the move, exits of the move's own tick counted before it."""
        latest: dict[tuple[int, int], int] = {}
        index = 0
        while index < len(steps):
            tick = steps[index].tick
            end = index
            while end < len(steps) and steps[end].tick == tick:
                end += 1
            made = steps[index:end]
            for step in made:
                if step.action.kind is ActionKind.MOVE:
                    latest[step.origin] = step.node
            for step in made:
                if step.action.kind in _AT_CELL:
                    self.released_by[step.node] = latest.get(step.cell)
            for step in made:
                if step.action.kind is ActionKind.PLACE:
                    latest[step.cell] = step.node
            index = end

    def switch(
        self,
        node: int,
        done: Collection[int],
        sent: Collection[int],
        missing: list[int],
        dependents: list[list[int]],
    ) -> bool:
        """Let ``node`` (a move, ready but for its wait at its cell) go first, where the
        conditions of the module docstring hold; updates ``missing`` and ``dependents``."""
        graph, steps = self.graph, self.graph.steps
        step = steps[node]
        if step.action.kind is not ActionKind.MOVE or node in self.frozen:
            return False
        waited = [d for d in graph.waits[node] if d.node not in done]
        if len(waited) != 1 or waited[0].kind is not DependencyKind.CELL:
            return False
        exit_a = waited[0].node
        entry_a = self.entry_of.get(exit_a)
        exit_b = self.exit_of.get(node)
        if entry_a is None or exit_b is None or entry_a in sent or entry_a in self.frozen:
            return False
        if steps[entry_a].cell != step.cell or self.released_by.get(node) != exit_a:
            return False
        before = self.released_by.get(entry_a)
        if before is not None and before not in done:
            return False
        later = [d for d in self.released.get(exit_b, ()) if d not in done]
        # The search runs without the dependency the switch removes.
        dependents[exit_a].remove(node)
        if self._reaches(entry_a, exit_b, done, dependents) or any(
            self._reaches(d, exit_a, done, dependents) for d in later
        ):
            dependents[exit_a].append(node)
            return False
        missing[node] -= 1
        dependents[exit_b].append(entry_a)
        missing[entry_a] += 1
        for d in later:
            if d not in dependents[exit_a]:
                dependents[exit_a].append(d)
                missing[d] += 1
        self._release(node, before)
        self._release(entry_a, exit_b)
        for d in later:
            self._release(d, exit_a)
        self.frozen |= {node, entry_a, exit_a, exit_b, *later}
        self.made += 1
        return True

    def _release(self, node: int, by: int | None) -> None:
        """``node`` now waits at its cell for ``by``."""
        old = self.released_by.get(node)
        if old is not None:
            self.released[old].remove(node)
        self.released_by[node] = by
        if by is not None:
            self.released.setdefault(by, []).append(node)

    def _reaches(
        self, start: int, target: int, done: Collection[int], dependents: list[list[int]]
    ) -> bool:
        """Whether ``target`` can be reached from ``start`` along the dependencies and robot
        order through steps not done (``True`` also where the search runs out of budget)."""
        graph = self.graph
        seen = {start}
        stack = [start]
        while stack:
            node = stack.pop()
            if node == target:
                return True
            step = graph.steps[node]
            nodes = graph.of_robot[step.robot]
            following = [*dependents[node]]
            if step.index + 1 < len(nodes):
                following.append(nodes[step.index + 1])
            for later in following:
                if later not in seen and later not in done:
                    seen.add(later)
                    if len(seen) > BUDGET:
                        return True
                    stack.append(later)
        return False
