"""An asynchronous run on the ``time`` timeline: where the robots really are.

Under asynchronous dispatch (docs/executor.md, "Asynchronous execution") every robot goes at its
own pace, so the planned schedule, which the execution logger draws on the ``tick`` timeline,
no longer says where a robot is at a given moment. The dispatch events do:
:class:`~tilebots.executor.core.events.ActionSent` (a robot is sent a step; it begins at once
if the robot is idle, else when its previous step is done, since a robot carries its queue out
in order), :class:`~tilebots.executor.core.events.ActionDone` (the step took effect) and
:class:`~tilebots.executor.core.events.DependencyWaited` (a robot ready for a step waits for
another robot's).

On the ``time`` timeline (seconds since the run started; virtual seconds in simulation), with a
row at every event that changes something:

- the robots: on their cell at rest; while a move is under way halfway between its two cells
  (it holds both until the move is done); the tile a robot carries at its upper right;
- the tiles on the ground, and the cells of the picks and places under way outlined in the
  robot's colour (such a tile is neither surely there nor surely gone until it is done);
- ``plots/lag/R<i>``: each robot's lag behind the planned schedule at every step it is done
  with (its done time less the planned one, seconds), one series per robot;
- ``plots/placed``: the tiles placed so far.

The execution logger owns this drawing's rows with its own and sends them with its batches.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import rerun as rr
from tilebots.bridge.rerun_adapter import scene
from tilebots.bridge.rerun_adapter.columns import Rows, time_column
from tilebots.executor.core.events import (
    ActionDone,
    ActionSent,
    DependencyWaited,
    RunStarted,
    start_view,
)
from tilebots.maps.tilemap import Cell
from tilebots.robots.model import ActionKind

WORKING_HALF = 0.42
"""Half the side of the outline around a tile being picked or placed."""

_WHY = {"cell": "cell hand-over", "tile": "tile presence", "connected": "the tiles stay connected"}


def planned_steps(started: RunStarted) -> list[list[tuple[str, Cell, Cell]]]:
    """Each robot's steps in the schedule (waits left out), as ``(action, from, cell)``: the
    ``sequence`` of the dispatch events counts them from 0."""
    cells = list(started.robot_starts)
    steps: list[list[tuple[str, Cell, Cell]]] = [[] for _ in cells]
    for actions in started.ticks:
        for action in actions:
            if action.kind is ActionKind.WAIT or action.cell is None:
                continue
            steps[action.robot].append((action.kind.value, cells[action.robot], action.cell))
            if action.kind is ActionKind.MOVE:
                cells[action.robot] = action.cell
    return steps


def log_static(recording: rr.RecordingStream, robots: int) -> None:
    """What never changes on the time timeline: each robot's lag series and the outlines."""
    for r in range(robots):
        recording.log(
            scene.lag_of(r),
            rr.SeriesLines(colors=scene.robot_colour(r), names=scene.robot_label(r), widths=2.0),
            static=True,
        )
    recording.log(scene.WORKING, rr.Boxes2D.from_fields(radii=0.05, draw_order=46.0), static=True)


class PacedRun:
    """The state of an asynchronous run along its dispatch events, and the rows that draw it on
    the ``time`` timeline (sent by :meth:`send`, which the execution logger calls with its
    batches).

    Speed: a run has several dispatch events per action, so each one only updates a robot's
    drawn position in place and copies the few numbers of the robots' row (rows at one instant
    are merged into one); the columns are built at :meth:`send`."""

    def __init__(self, started: RunStarted) -> None:
        view = start_view(started)
        robots = started.robots
        self.cells: list[Cell] = list(view.robots)
        self.carrying = np.array(view.carrying, dtype=bool)
        self.tiles: set[Cell] = set(view.tiles)
        self.placed = view.placed
        self.working: dict[Cell, int] = {}
        """The cells of the picks and places under way, and whose they are."""
        self.queues: list[deque[ActionSent]] = [deque() for _ in range(robots)]
        self.steps = planned_steps(started)
        self.applied = [
            sum(a.robot == r and a.kind is not ActionKind.WAIT
                for actions in started.ticks[: started.first_tick - 1] for a in actions)
            for r in range(robots)
        ]  # fmt: skip
        """Every robot's steps drawn as done: the ticks before ``first_tick`` (a resumed run),
        then each step done; a resumed run's robot that is sent step ``k`` first did the steps
        before it in an earlier process, and those are caught up with then."""
        self.orders: dict[tuple[int, int], tuple[str, Cell, Cell]] = {}
        """Every step sent, by ``(robot, sequence)``: what the waits' lines name."""
        self.off_plan = False
        """A step was sent that the planned schedule does not have there (a lost robot's work
        taken over goes on with a schedule of its own, numbered on): from then on only the
        steps sent tell what a sequence is."""
        self.now = 0.0
        """The latest time an event told, seconds."""
        self.xy = scene.points(self.cells)
        """Where each robot is drawn now (``x, y``)."""
        self._times: list[float] = []
        self._xy: list[np.ndarray] = []
        self._carried: list[np.ndarray] = []
        self._lags: list[tuple[list[float], list[float]]] = [([], []) for _ in range(robots)]
        self.rows: dict[str, Rows] = {
            path: Rows(path, kind, scene.TIME)
            for path, kind in (
                (scene.TILES, rr.Boxes2D),
                (scene.WORKING, rr.Boxes2D),
                (scene.PLACED, rr.Scalars),
            )
        }
        self._draw_robots(0.0)
        self._draw_tiles(0.0)
        self._draw_working(0.0)

    def pending(self) -> int:
        """Rows of the robots not sent yet."""
        return len(self._times)

    # -- events -------------------------------------------------------------------------------

    def sent(self, event: ActionSent) -> bool:
        """Takes a step sent in; whether the run just left the planned schedule."""
        self.now = max(self.now, event.at)
        self._catch_up(event.robot, event.sequence, event.at)
        queue = self.queues[event.robot]
        # A move queued behind others starts where the last of them ends.
        origin = next(
            (q.cell for q in reversed(queue) if q.action == "move"), self.cells[event.robot]
        )
        order = (event.action, origin, event.cell)
        self.orders[(event.robot, event.sequence)] = order
        planned = self._planned(event.robot, event.sequence)
        left = not self.off_plan and (planned is None or planned[::2] != order[::2])
        self.off_plan = self.off_plan or left
        queue.append(event)
        if len(queue) == 1:
            self._begin(event, event.at)
        return left

    def done(self, event: ActionDone) -> None:
        at = event.done_at
        self.now = max(self.now, at)
        queue = self.queues[event.robot]
        if queue and queue[0].sequence == event.sequence:
            queue.popleft()
        else:  # not the step the robot was on: drop it wherever it is
            for sent in list(queue):
                if sent.sequence == event.sequence:
                    queue.remove(sent)
        self._catch_up(event.robot, event.sequence, at)
        self._end(event, at)
        self.applied[event.robot] = max(self.applied[event.robot], event.sequence + 1)
        times, values = self._lags[event.robot]
        times.append(at)
        values.append(event.lag)
        if queue:
            self._begin(queue[0], at)
        self._draw_robots(at)

    def finished(self) -> None:
        """Every planned step is done: a robot of a resumed run that had done all of its steps
        before is drawn where they left it."""
        for robot, steps in enumerate(self.steps):
            self._catch_up(robot, len(steps), self.now)

    def waited(self, event: DependencyWaited) -> str:
        """The text log's line of a wait: who waits to do what, for whose step, and why."""
        self.now = max(self.now, event.at)
        own = self._step(event.robot, event.sequence)
        other = self._step(event.on_robot, event.on_sequence)
        mine = "" if own is None else f" to {_own_words(own)}"
        theirs = f"step {event.on_sequence}" if other is None else _their_words(other)
        return (
            f"{scene.robot_label(event.robot)} waits{mine} for "
            f"{scene.robot_label(event.on_robot)}'s {theirs} ({_WHY.get(event.why, event.why)})"
        )

    # -- drawing ------------------------------------------------------------------------------

    def _catch_up(self, robot: int, sequence: int, at: float) -> None:
        """Draw ``robot``'s planned steps before ``sequence`` done, if not yet (a resumed run:
        done in an earlier process); never once the run has left the plan."""
        if self.off_plan or self.applied[robot] >= sequence or self.queues[robot]:
            return
        steps = self.steps[robot][self.applied[robot] : sequence]
        for action, _, cell in steps:
            if action == "move":
                self.cells[robot] = cell
                self.xy[robot] = (cell[1], cell[0])
            elif action == "pick":
                self.tiles.discard(cell)
                self.carrying[robot] = True
            else:
                self.tiles.add(cell)
                self.carrying[robot] = False
                self.placed += 1
        self.applied[robot] = sequence
        if any(action != "move" for action, _, _ in steps):
            self._draw_tiles(at)
            self.rows[scene.PLACED].add(at, scalars=[float(self.placed)])
        self._draw_robots(at)

    def _step(self, robot: int, sequence: int) -> tuple[str, Cell, Cell] | None:
        """What ``robot``'s step ``sequence`` is: as sent, else as planned while the run
        keeps to the plan, else unknown."""
        order = self.orders.get((robot, sequence))
        if order is not None or self.off_plan:
            return order
        return self._planned(robot, sequence)

    def _planned(self, robot: int, sequence: int) -> tuple[str, Cell, Cell] | None:
        steps = self.steps[robot] if 0 <= robot < len(self.steps) else []
        return steps[sequence] if 0 <= sequence < len(steps) else None

    def _begin(self, event: ActionSent, at: float) -> None:
        if event.action == "move":
            # Halfway: a moving robot holds both its cells until the move is done.
            (r0, c0), (r1, c1) = self.cells[event.robot], event.cell
            self.xy[event.robot] = ((c0 + c1) / 2, (r0 + r1) / 2)
            self._draw_robots(at)
        else:
            self.working[event.cell] = event.robot
            self._draw_working(at)

    def _end(self, event: ActionDone, at: float) -> None:
        robot, (row, col) = event.robot, event.cell
        if event.action == "move":
            self.cells[robot] = event.cell
            self.xy[robot] = (col, row)
            return
        self.working.pop(event.cell, None)
        if event.action == "pick":
            self.tiles.discard(event.cell)
            self.carrying[robot] = True
        else:
            self.tiles.add(event.cell)
            self.carrying[robot] = False
            self.placed += 1
            self.rows[scene.PLACED].add(at, scalars=[float(self.placed)])
        self._draw_tiles(at)
        self._draw_working(at)

    def _draw_robots(self, at: float) -> None:
        if self._times and self._times[-1] == at:  # one instant, one row: the last state
            self._xy[-1], self._carried[-1] = self.xy.copy(), self.carrying.copy()
            return
        self._times.append(at)
        self._xy.append(self.xy.copy())
        self._carried.append(self.carrying.copy())

    def _draw_tiles(self, at: float) -> None:
        centres = scene.points(sorted(self.tiles))
        self.rows[scene.TILES].add(
            at, centers=centres, half_sizes=np.full_like(centres, scene.TILE_SIDE / 4)
        )

    def _draw_working(self, at: float) -> None:
        cells = sorted(self.working)
        centres = scene.points(cells)
        colours = np.array(
            [scene.robot_colour(self.working[c]) for c in cells], dtype=np.uint8
        ).reshape(-1, 3)
        self.rows[scene.WORKING].add(
            at, centers=centres, half_sizes=np.full_like(centres, WORKING_HALF), colors=colours
        )

    # -- sending ------------------------------------------------------------------------------

    def send(self, recording: rr.RecordingStream) -> None:
        """Send every row not sent yet, one ``send_columns`` call per entity."""
        if self._times:
            index = [time_column(scene.TIME, self._times)]
            scene.send_robots(recording, index, np.stack(self._xy), np.stack(self._carried))
            self._times, self._xy, self._carried = [], [], []
        for robot, (times, values) in enumerate(self._lags):
            if times:
                recording.send_columns(
                    scene.lag_of(robot),
                    indexes=[time_column(scene.TIME, times)],
                    columns=rr.Scalars.columns(scalars=values),
                )
                self._lags[robot] = ([], [])
        for rows in self.rows.values():
            rows.send(recording)


def _own_words(step: tuple[str, Cell, Cell]) -> str:
    action, _, cell = step
    if action == "move":
        return f"move into {list(cell)}"
    return f"pick {list(cell)}" if action == "pick" else f"place on {list(cell)}"


def _their_words(step: tuple[str, Cell, Cell]) -> str:
    action, origin, cell = step
    if action == "move":
        return f"move {list(origin)} -> {list(cell)}"
    return f"pick of {list(cell)}" if action == "pick" else f"place on {list(cell)}"
