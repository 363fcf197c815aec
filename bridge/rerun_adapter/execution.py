"""The execution logger: an executor observer that draws a run from its event stream alone.

It needs no ``Problem`` and no ``Plan``: :class:`~tilebots.executor.core.events.RunStarted` carries
the map, the start and goal tiles and the whole schedule (the one the executor checked and
drives, tick for tick), and the events that follow say how far the run got, which tiles were
relayed, which robot took which move and how it ended. So the same logger serves ``tilebots
run`` (events straight from the executor) and a viewer process that decodes the events of a
run elsewhere (``event_from_json``).

On the ``tick`` timeline, for every tick carried out: the tiles, the robots (cell, label,
colour, the tile carried), the walk each sets off on, the relayed tiles, and the plots of busy
and waiting ticks per robot and of tiles placed so far; an entity gets a row only when it
changed, since latest-at queries fill the ticks between.

Speed: an executor sends several events per robot and tick, so the logger does next to nothing
per event. At :class:`RunStarted` it lays the whole run out in arrays (one pass over the
schedule, :class:`Film`); a :class:`TickEnded` only moves the mark of the ticks carried out,
and the rows up to that mark are sent with ``send_columns`` every ``batch_ticks`` ticks, at
least every ``live_seconds`` seconds (a live viewer stays current on a slow run), and at the
end. A run that stops early (a failed robot) is drawn up to its last tick and no further. What
never changes (colours, labels, sizes) is logged static once.

An asynchronous run (its robots at their own pace: the first
:class:`~tilebots.executor.core.events.ActionSent` tells) is drawn on the ``time`` timeline as
well, where the robots really are, with each robot's lag behind the plan
(:mod:`~tilebots.bridge.rerun_adapter.asynchronous`); the ``tick`` timeline keeps the planned
schedule, carried out up to the last tick whose every step is done. The text log's rows are
then on both timelines, and the blueprint is sent again to open on ``time``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import rerun as rr
from tilebots.bridge.rerun_adapter import asynchronous, layout, scene
from tilebots.bridge.rerun_adapter.asynchronous import PacedRun
from tilebots.bridge.rerun_adapter.columns import Rows
from tilebots.executor.core.events import (
    ActionDone,
    ActionSent,
    DependencyWaited,
    Event,
    Finished,
    RunStarted,
    RunStatus,
    TaskAssigned,
    TickEnded,
    TilePicked,
    TilePlaced,
)
from tilebots.executor.core.records import busy_ticks
from tilebots.maps.tilemap import Cell
from tilebots.robots.model import ActionKind, Durations


@dataclass(frozen=True)
class ExecutionLogSettings:
    """``path_ahead``: at most this many cells are drawn of the walk a robot sets off on (to
    its next pick or place; drawn from where it stands when the walk begins, until the next);
    ``log_moves``: also write every pick and place to the text log (tasks, relays and the end
    are always written); ``blueprint``: send the default blueprint at :class:`RunStarted`,
    with the planning plots too if ``planning_plots``; ``batch_ticks``, ``live_seconds``: rows
    are sent every this many ticks or seconds, whichever comes first."""

    path_ahead: int = 40
    log_moves: bool = True
    blueprint: bool = True
    planning_plots: bool = False
    batch_ticks: int = 500
    live_seconds: float = 0.25


class Film:
    """A run laid out tick by tick from its :class:`RunStarted`: index ``t`` is the state
    after tick ``t`` (0: the start). Rows: robot cells ``(x, y)``, who carries, cumulative busy
    and waiting ticks per robot, tiles placed; the tiles, and each robot's walks, as
    ``(tick, value)`` at the ticks they change."""

    def __init__(self, started: RunStarted, path_limit: int) -> None:
        ticks, robots = started.ticks, started.robots
        durations = Durations(*started.durations)
        busy_waits = [busy_ticks([tick[r] for tick in ticks], durations) for r in range(robots)]
        cells = list(started.robot_starts)
        carrying = [False] * robots
        # The tiles as a grid: a snapshot is its set cells in row-major order, which is the
        # order of sorted (row, col) cells, without sorting thousands of cells per change.
        width = started.width
        ground = np.zeros(started.height * width, dtype=bool)
        for r, c in started.start_tiles:
            ground[r * width + c] = True
        busy, waiting, placed = [0] * robots, [0] * robots, 0
        # Plain lists while replaying, one conversion to arrays at the end.
        cell_rows, carry_rows = [tuple(cells)], [tuple(carrying)]
        busy_rows, wait_rows, placed_rows = [tuple(busy)], [tuple(waiting)], [0]
        self.tiles: list[tuple[int, np.ndarray]] = [(0, tiles_snapshot(ground, width))]
        # per robot: the walks, as (tick it begins after, cells moved to), one after every
        # pick or place
        walks: list[list[tuple[int, list[Cell]]]] = [[(0, [])] for _ in range(robots)]
        for index, actions in enumerate(ticks):
            changed_tiles = False
            for action in actions:
                r, kind = action.robot, action.kind
                if kind is ActionKind.WAIT:
                    if busy_waits[r][index]:
                        busy[r] += 1
                    else:
                        waiting[r] += 1
                    continue
                busy[r] += 1
                if kind is ActionKind.MOVE:
                    cells[r] = action.cell
                    walk = walks[r][-1][1]
                    if len(walk) < path_limit:
                        walk.append(action.cell)
                    continue
                if kind is ActionKind.PICK:
                    ground[action.cell[0] * width + action.cell[1]] = False
                    carrying[r] = True
                else:
                    ground[action.cell[0] * width + action.cell[1]] = True
                    carrying[r] = False
                    placed += 1
                changed_tiles = True
                walks[r].append((index + 1, []))
            cell_rows.append(tuple(cells))
            carry_rows.append(tuple(carrying))
            busy_rows.append(tuple(busy))
            wait_rows.append(tuple(waiting))
            placed_rows.append(placed)
            if changed_tiles:
                self.tiles.append((index + 1, tiles_snapshot(ground, width)))
        self.cells = np.ascontiguousarray(
            np.array(cell_rows, dtype=np.float32).reshape(len(cell_rows), robots, 2)[:, :, ::-1]
        )  # (row, col) -> (x, y)
        self.carrying = np.array(carry_rows, dtype=bool).reshape(len(carry_rows), robots)
        self.busy = np.array(busy_rows, dtype=np.float64).reshape(len(busy_rows), robots)
        self.waiting = np.array(wait_rows, dtype=np.float64).reshape(len(wait_rows), robots)
        self.placed = np.array(placed_rows, dtype=np.float64)
        # A walk is drawn from where the robot stands when it begins.
        self.walks: list[list[tuple[int, np.ndarray]]] = [
            [
                (t, np.vstack([self.cells[t, r][None, :], scene.points(moved)]))
                for t, moved in robot_walks
            ]
            for r, robot_walks in enumerate(walks)
        ]


def tiles_snapshot(ground: np.ndarray, width: int) -> np.ndarray:
    """``scene.points`` of the tiles of a flat grid of them, in sorted (row, col) order."""
    at = np.flatnonzero(ground)
    return np.ascontiguousarray(np.stack([at % width, at // width], axis=1), dtype=np.float32)


class ExecutionLogger:
    """An executor observer (``logger(event)``) that logs a run to ``recording``.

    Construct it with the recording only; feed it every event of one run, in order, starting
    with :class:`RunStarted` (events before it are ignored). A recording whose viewer went
    away keeps accepting data (the session that owns the recording tells the user).
    """

    def __init__(
        self, recording: rr.RecordingStream, settings: ExecutionLogSettings | None = None
    ) -> None:
        self.recording = recording
        self.settings = settings or ExecutionLogSettings()
        self.started: RunStarted | None = None
        self.film: Film | None = None
        self.done = 0
        """The last tick carried out (``first_tick - 1`` before the first)."""
        self._sent = -1
        self._cursors: list[int] = []  # next row to send: the tiles', then each robot's walks
        self._relays: set[Cell] = set()
        self._rows: dict[str, Rows] = {}
        self._sent_at = time.monotonic()
        self.paced: PacedRun | None = None
        """The run on the ``time`` timeline, once it shows itself asynchronous."""
        self._steps_left: list[int] = []  # per planned tick, its steps not done yet

    def __call__(self, event: Event) -> None:
        if isinstance(event, RunStarted):
            self._start(event)
            return
        if self.film is None:
            return  # joined mid-run without the static part: nothing to draw on
        if isinstance(event, TickEnded):
            self.done = max(self.done, event.tick)
            self._send_soon()
        elif isinstance(event, ActionSent | ActionDone | DependencyWaited):
            self._dispatched(event)
        elif isinstance(event, TilePicked | TilePlaced):
            self._tile_event(event)
        elif isinstance(event, TaskAssigned):
            self._text(
                event.tick,
                f"{scene.robot_label(event.robot)} takes move {event.task}: tile "
                f"{list(event.pickup)} -> {list(event.dropoff)}",
            )
        elif isinstance(event, Finished):
            self._finish(event)

    def _send_soon(self) -> None:
        paced = self.paced
        if (
            self.done - self._sent >= self.settings.batch_ticks
            or (paced is not None and paced.pending() >= self.settings.batch_ticks)
            or time.monotonic() - self._sent_at >= self.settings.live_seconds
        ):
            self.send()

    # -- events ---------------------------------------------------------------------------

    def _start(self, started: RunStarted) -> None:
        rec = self.recording
        rec.reset_time()
        scene.log_map(
            rec,
            started.height,
            started.width,
            started.obstacles,
            started.start_tiles,
            started.goal_tiles,
        )
        if self.settings.blueprint:
            rec.send_blueprint(
                layout.default_blueprint(
                    self.settings.planning_plots, True, started.height, started.width
                )
            )
        robots = started.robots
        colours = [scene.robot_colour(r) for r in range(robots)]
        names = [scene.robot_label(r) for r in range(robots)]
        # Static: what never changes; the ticks carry only positions and values.
        for path in (scene.BUSY, scene.WAITING):
            rec.log(path, rr.SeriesLines(colors=colours, names=names, widths=2.0), static=True)
        rec.log(
            scene.PLACED,
            rr.SeriesLines(colors=scene.TILE_COLOUR, names="tiles placed", widths=2.0),
            static=True,
        )
        rec.log(
            scene.ROBOTS,
            rr.Points2D.from_fields(
                radii=scene.robot_radius(started.height, started.width),
                colors=colours,
                labels=names,
                show_labels=True,
                draw_order=40.0,
            ),
            static=True,
        )
        for r, colour in enumerate(colours):
            rec.log(
                scene.path_of(r),
                rr.LineStrips2D.from_fields(colors=colour, radii=0.06, draw_order=35.0),
                static=True,
            )
        for path, colour, radius, order in (
            (scene.CARRIED, scene.TILE_COLOUR, scene.CARRIED_SIDE / 4, 45.0),
            (scene.RELAYS, scene.RELAY_COLOUR, 0.07, 32.0),
        ):
            rec.log(
                path,
                rr.Boxes2D.from_fields(colors=colour, radii=radius, draw_order=order),
                static=True,
            )
        self.started = started
        self.film = Film(started, self.settings.path_ahead)
        self.done = started.first_tick - 1
        self._sent = started.first_tick - 2
        # A resumed run starts drawing where it goes on.
        self._cursors = [
            _first_at_or_after(changes, self.done)
            for changes in (self.film.tiles, *self.film.walks)
        ]
        self._relays = set()
        self.paced = None
        self._steps_left = [
            sum(a.kind is not ActionKind.WAIT for a in actions) for actions in started.ticks
        ]
        self._rows = {
            path: Rows(path, kind, scene.TICK)
            for path, kind in ((scene.RELAYS, rr.Boxes2D), (scene.LOG, rr.TextLog))
        }
        self._text(
            started.first_tick - 1,
            f"run {started.run_id}: map {started.map_name} ({started.height}x{started.width}), "
            f"{len(started.start_tiles)} tiles, {robots} robot{'s' if robots != 1 else ''}, "
            f"{len(started.moves)} moves, makespan {started.makespan} ticks",
        )
        self.send()

    def _dispatched(self, event: ActionSent | ActionDone | DependencyWaited) -> None:
        paced = self.paced
        if paced is None:
            paced = self._go_asynchronous()
        if isinstance(event, ActionSent):
            if paced.sent(event):
                self._text(
                    event.tick,
                    f"{scene.robot_label(event.robot)} is sent a step the planned schedule does "
                    "not have (a robot's work taken over): the tick timeline shows the plan up "
                    f"to tick {self.done}, the time timeline the run",
                    "WARN",
                )
            return
        if isinstance(event, DependencyWaited):
            self._text(event.tick, paced.waited(event), "DEBUG")
            return
        paced.done(event)
        # The planned tick timeline: carried out up to the last tick whose steps are all done.
        if 1 <= event.tick <= len(self._steps_left):
            self._steps_left[event.tick - 1] -= 1
        while self.done < len(self._steps_left) and self._steps_left[self.done] <= 0:
            self.done += 1
        self._send_soon()

    def _go_asynchronous(self) -> PacedRun:
        started = self.started
        assert started is not None  # only called once a run has started
        self.paced = PacedRun(started)
        asynchronous.log_static(self.recording, started.robots)
        if self.settings.blueprint:
            self.recording.send_blueprint(
                layout.default_blueprint(
                    self.settings.planning_plots, True, started.height, started.width,
                    asynchronous=True,
                )
            )
        self._rows[scene.LOG].seconds = scene.TIME
        self._text(
            started.first_tick - 1,
            "the robots go at their own pace: the time timeline shows where they are, the "
            "tick timeline the planned schedule",
        )
        return self.paced

    def _tile_event(self, event: TilePicked | TilePlaced) -> None:
        placed = isinstance(event, TilePlaced)
        if event.relay:
            if placed:
                self._relays.add(event.cell)
            else:
                self._relays.discard(event.cell)
            cells = scene.points(sorted(self._relays))
            self._rows[scene.RELAYS].add(
                event.tick, centers=cells, half_sizes=np.full_like(cells, 0.45)
            )
        if not (event.relay or self.settings.log_moves):
            return
        verb = "places" if placed else "picks"
        what = "the relayed tile" if event.relay and not placed else "its tile"
        task = "" if event.task is None else f" (move {event.task})"
        relay = ", relaying it for another robot" if event.relay and placed else ""
        self._text(
            event.tick,
            f"{scene.robot_label(event.robot)} {verb} {what} at {list(event.cell)}{task}{relay}",
            "DEBUG" if not event.relay else "INFO",
        )

    def _finish(self, event: Finished) -> None:
        started, paced = self.started, self.paced
        if event.status is RunStatus.FINISHED and started and not (paced and paced.off_plan):
            # Every planned step is done (a resumed asynchronous run did some before).
            self.done = max(self.done, min(event.makespan, started.makespan))
            if paced is not None:
                paced.finished()
        level = "INFO" if event.status is RunStatus.FINISHED else "WARN"
        message = f": {event.message}" if event.message else ""
        self._text(
            max(event.makespan, self.done),
            f"run {event.status.value} after tick {event.makespan}{message}",
            level,
        )
        self.send()

    def _text(self, tick: int, text: str, level: str = "INFO") -> None:
        now = 0.0 if self.paced is None else self.paced.now
        self._rows[scene.LOG].add(tick, at=now, text=[text], level=[level])

    # -- sending ----------------------------------------------------------------------------

    def send(self) -> None:
        """Send every row up to the last tick carried out (done by itself every
        ``batch_ticks`` ticks, every ``live_seconds`` and at the end)."""
        film = self.film
        if film is None:
            return
        first, last = self._sent + 1, self.done
        if last >= first:
            self._send_ticks(film, first, last)
            self._sent = last
        for rows in self._rows.values():
            rows.send(self.recording)
        if self.paced is not None:
            self.paced.send(self.recording)
        self._sent_at = time.monotonic()

    def _send_ticks(self, film: Film, first: int, last: int) -> None:
        rec = self.recording
        span = slice(first, last + 1)
        ticks = np.arange(first, last + 1)
        cells, carrying = film.cells[span], film.carrying[span]
        # Robots (and what they carry): a row where any of them moved or picked or placed.
        previous = max(first - 1, 0)
        before = np.concatenate([film.cells[previous : previous + 1], cells[:-1]])
        carried_before = np.concatenate([film.carrying[previous : previous + 1], carrying[:-1]])
        changed = np.any(cells != before, axis=(1, 2)) | np.any(carrying != carried_before, axis=1)
        if self.started is not None and first == self.started.first_tick - 1:
            changed[0] = True  # the first row drawn
        robots = cells.shape[1]
        if changed.any():
            index = [rr.TimeColumn(scene.TICK, sequence=ticks[changed])]
            scene.send_robots(rec, index, cells[changed], carrying[changed])
        plotted = ticks >= 1  # the plots start at tick 1: tick 0 is no tick carried out
        if plotted.any():
            index = [rr.TimeColumn(scene.TICK, sequence=ticks[plotted])]
            rows = int(plotted.sum())
            for path, values in ((scene.BUSY, film.busy), (scene.WAITING, film.waiting)):
                rec.send_columns(
                    path,
                    indexes=index,
                    columns=rr.Scalars.columns(
                        scalars=values[span][plotted].reshape(-1)
                    ).partition([robots] * rows),
                )
            rec.send_columns(
                scene.PLACED,
                indexes=index,
                columns=rr.Scalars.columns(scalars=film.placed[span][plotted]),
            )
        paths = [scene.path_of(r) for r in range(robots)]
        for i, (path, changes) in enumerate(zip((scene.TILES, *paths), (film.tiles, *film.walks),
                                                strict=True)):  # fmt: skip
            self._cursors[i] = self._send_changes(path, changes, self._cursors[i], last)

    def _send_changes(self, path: str, changes: list, cursor: int, last: int) -> int:
        """The rows of ``changes`` (``(tick, value)``, by tick) from ``cursor`` up to tick
        ``last``; returns the new cursor."""
        end = cursor
        while end < len(changes) and changes[end][0] <= last:
            end += 1
        if end == cursor:
            return cursor
        part = changes[cursor:end]
        index = [rr.TimeColumn(scene.TICK, sequence=[t for t, _ in part])]
        if path == scene.TILES:
            centres = np.concatenate([row for _, row in part])
            columns = rr.Boxes2D.columns(
                centers=centres, half_sizes=np.full_like(centres, scene.TILE_SIDE / 4)
            ).partition([len(row) for _, row in part])
        else:
            columns = rr.LineStrips2D.columns(strips=[strip for _, strip in part])
        self.recording.send_columns(path, indexes=index, columns=columns)
        return end


def _first_at_or_after(changes: list, tick: int) -> int:
    # The last change at or before `tick` is the state then; rows start there.
    at = 0
    while at + 1 < len(changes) and changes[at + 1][0] <= tick:
        at += 1
    return at
