"""The rules of an asynchronous run at every instant, replayed from its action log
(docs/formats.md, "Action log") by rules written apart from the dispatcher, on plain sets:
an action lasts from when it was sent, or its robot's previous action was done if that is
later, until it was done; a moving robot holds both its cells all that time. At every
instant no robot enters a cell another holds, a step lands on a resting tile, no tile is
picked under a robot or out of the structure's connectivity, and the tiles stay one piece.

It shares nothing with the dispatcher or the dependency graph (the check stage cannot import
them): the log is read as JSON lines, the map as cell sets. The tests replay every log of
their runs through it, and ``tilebots bench dispatch`` counts the violations it finds.
"""

from __future__ import annotations

import json
from collections.abc import Iterable

from tilebots.maps.tilemap import Cell


def _adjacent(a: Cell, b: Cell) -> bool:
    return abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1


def _connected(cells: set) -> bool:
    if not cells:
        return True
    root = next(iter(cells))
    seen, stack = {root}, [root]
    while stack:
        r, c = stack.pop()
        for near in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if near in cells and near not in seen:
                seen.add(near)
                stack.append(near)
    return len(seen) == len(cells)


def check_action_log(
    text: str, starts: Iterable[Cell], tiles: Iterable[Cell], goal: Iterable[Cell] | None = None
) -> list[str]:
    """Every rule the log ``text`` breaks, robots on ``starts`` and ``tiles`` the start
    structure (``goal``: the tiles it must end as). Empty when it holds."""
    entries = [json.loads(line) for line in text.splitlines() if line.strip()]
    problems: list[str] = []
    # When each action starts: after its robot's previous action is done.
    by_robot: dict[int, list[dict]] = {}
    for entry in sorted(entries, key=lambda e: e["sent"]):
        by_robot.setdefault(entry["robot"], []).append(entry)
    spans = []
    for robot, mine in by_robot.items():
        before = None
        for entry in mine:
            begin = entry["sent_at"] if before is None else max(entry["sent_at"], before["done_at"])
            # The counter orders events at one instant: a start is after what was done before
            # it was sent, or after the robot's previous action.
            order = entry["sent"] if before is None else max(entry["sent"], before["done"])
            if entry["done_at"] < begin or entry["done"] < order:
                problems.append(f"robot {robot}: action {entry['sent']} done before it began")
            spans.append(((begin, order), (entry["done_at"], entry["done"]), robot, entry))
            before = entry
    # Events in time: starts and ends; at one instant they go by the executor's counter (an
    # order sent after an acknowledgement came in starts after it), an end before a start.
    events = []
    for begin, end, robot, entry in spans:
        events.append((begin, 1, robot, entry))
        events.append((end, 0, robot, entry))
    events.sort(key=lambda e: (e[0][0], e[0][1], e[1]))
    cells = {r: tuple(c) for r, c in enumerate(starts)}
    held = {r: {cell} for r, cell in cells.items()}
    carrying = dict.fromkeys(cells, False)
    tiles = set(map(tuple, tiles))
    busy: set = set()
    """Cells a pick or a place is working on (the tile is neither there nor gone). The resting
    tiles (``tiles - busy``) change only when a pick starts or a place ends: the two points
    their connectivity is checked."""
    for _, starting, robot, entry in events:
        kind, cell, where = entry["action"], tuple(entry["cell"]), f"action {entry['sent']}"
        here = cells[robot]
        others = {c for r, cs in held.items() if r != robot for c in cs}
        if starting:
            if not _adjacent(here, cell):
                problems.append(f"{where}: robot {robot} on {here} not next to {cell}")
            if kind == "move":
                if cell in others:
                    problems.append(f"{where}: robot {robot} enters {cell}, held by another")
                if cell not in tiles or cell in busy:
                    problems.append(f"{where}: robot {robot} steps onto {cell}, no resting tile")
                held[robot] = {here, cell}
            elif kind == "pick":
                if cell not in tiles or cell in busy or cell in others or carrying[robot]:
                    problems.append(f"{where}: robot {robot} cannot pick {cell}")
                elif not _connected(tiles - {cell} - busy):
                    problems.append(f"{where}: picking {cell} cuts the structure")
                busy.add(cell)
            else:
                if cell in tiles or cell in others or not carrying[robot]:
                    problems.append(f"{where}: robot {robot} cannot place on {cell}")
                busy.add(cell)
        else:
            if kind == "move":
                cells[robot] = cell
                held[robot] = {cell}
            elif kind == "pick":
                tiles.discard(cell)
                carrying[robot] = True
                busy.discard(cell)
            else:
                tiles.add(cell)
                carrying[robot] = False
                busy.discard(cell)
                if not _connected(tiles - busy):
                    problems.append(f"{where}: the tiles are apart after the place on {cell}")
    if goal is not None and tiles != set(map(tuple, goal)):
        problems.append("the tiles do not end as the goal")
    if any(carrying.values()):
        problems.append("a robot ends carrying a tile")
    return problems
