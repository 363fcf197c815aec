"""The reference hardware bridge: what a real BILL-E driver does, with simulated hardware.

It serves one or several robots of one run: it declares a liveliness token per robot once it
listens to their commands, answers state queries, and for each lockstep command checks the
action against its own copy of the world (the schedule's ticks before the command's, from the
run's ``RunStarted``, and its robots' own states), carries it out (here: waits the simulated
hardware's time), and acknowledges it. Sequenced orders (robots at their own pace) go to a
short queue per robot, carried out one after the other in sequence order by a thread of
that robot, so each robot of a bridge keeps its own pace; an order is checked against what
the robot alone knows (docs/zenoh.md, "At their own pace"). An id is carried out once: a
retried or re-sent command is acknowledged again with what was done the first time, so no
action is executed twice. Garbage on its keys is logged once per kind and ignored; it takes
the run's ``RunStarted`` and ``Finished`` from the executor's session only (senders.py). It
stops by itself: when its run finishes, or when no executor has been present for
``idle_timeout`` seconds.

A driver for real robots replaces :meth:`ReferenceBridge.actuate` (and, where the hardware
knows better, :meth:`ReferenceBridge.impossible`); the rest is the protocol.
"""

from __future__ import annotations

import json
import os
import queue
import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import IO, Any

import zenoh
from tilebots.bridge.zenoh_adapter.protocol import (
    COMMAND_QOS,
    ENCODING,
    ORDERS_VERSION,
    QUEUE_LIMIT,
    STREAM_QOS,
    Ack,
    Command,
    GarbageLog,
    PayloadError,
    alive_executor_key,
    alive_robot_key,
    alive_robots_pattern,
    cell_of,
    command_from_json,
    decode_json,
    driver_of,
    encode,
    event_of,
    events_key,
    load_json,
    robot_key,
    session_id,
    state_json,
    undeclare_all,
)
from tilebots.bridge.zenoh_adapter.senders import ExecutorSender, sender_of, stamp
from tilebots.executor.core.events import (
    Finished,
    RunStarted,
    RunStatus,
    RunView,
    advance_to,
    start_view,
)
from tilebots.executor.dispatch.delays import NO_DELAYS, Delays, DelaySpec
from tilebots.robots.model import Action, ActionKind, RobotState, adjacent

Pace = Callable[[int, int, int], float]
"""How many ticks robot ``robot``'s action ``index`` of ``ticks`` planned ticks really takes
(the delay model's draw, in ticks): ``pace(robot, index, ticks)``."""


@dataclass(frozen=True)
class BridgeSettings:
    """Simulated hardware: ``latency`` ms (plus or minus ``jitter`` ms, uniform) before an
    acknowledgement, a share ``drop_rate`` of acknowledgements lost (the command is still
    carried out), randomness from ``seed``; the bridge stops after ``idle_timeout`` seconds
    without an executor; ``log`` is the bridge's memory, a JSON line per command carried out (with
    the robot's state after it): a bridge started again with the same file goes on from it."""

    latency: float = 0.0
    jitter: float = 0.0
    drop_rate: float = 0.0
    seed: int = 0
    idle_timeout: float = 30.0
    log: str | None = None
    parent: int | None = None
    """The pid of the executor that started this bridge (``--parent``): where that process is
    gone before the bridge says it drives its robots, the bridge does not start, so that a
    bridge still starting when its executor was killed never becomes a second driver beside
    those the resumed run starts or reuses."""
    pace: Pace | None = None
    """An action lasts ``pace(robot, index, ticks)`` times ``latency`` ms; without one (and
    without ``delays``), ``ticks`` times. The same draws in lockstep and at the robots' own
    pace (a lockstep command's index is counted from the schedule)."""
    delays: DelaySpec = NO_DELAYS
    """The delay model (``--delays``, executor/dispatch/delays.py) with ``delay_seed``: the
    pace, once the bridge knows how many robots the run has (its draws depend on it)."""
    delay_seed: int = 0
    steps_done: tuple[int, ...] = ()
    """For every robot of the bridge, the steps its robot has done when the bridge starts
    (``--steps-done``: a resumed run at the robots' own pace restarts a bridge that remembers
    nothing): the simulated robot starts where the schedule has it after them."""

    def __post_init__(self) -> None:
        if not (self.latency >= 0 and 0 <= self.jitter <= self.latency):
            raise ValueError("bridge: latency >= 0 ms, jitter between 0 and the latency")
        if not 0 <= self.drop_rate < 1:
            raise ValueError("bridge: drop rate in [0, 1)")
        if not self.idle_timeout > 0:
            raise ValueError("bridge: idle timeout > 0 seconds")


class SecondDriver(RuntimeError):
    """Another bridge already drives one of this bridge's robots: this one does not start."""


class Orphaned(RuntimeError):
    """The executor that started this bridge is gone before it served: it does not start."""


class ReferenceBridge:
    """Robots ``robots`` of run ``run`` on ``session``; :meth:`serve` runs until done."""

    def __init__(
        self,
        session: zenoh.Session,
        run: str,
        robots: tuple[int, ...],
        settings: BridgeSettings = BridgeSettings(),
    ) -> None:
        self.session = session
        self.run = run
        self.robots = robots
        self.settings = settings
        self.rng = random.Random(settings.seed)
        self.garbage = GarbageLog(f"bridge {','.join(map(str, robots))}")
        self.executor = ExecutorSender(session, run, self.garbage)
        self.inbox: queue.Queue[tuple[str, Any]] = queue.Queue()
        self.started: RunStarted | None = None
        self.states: dict[int, RobotState] = {}
        self.done: dict[str, Ack] = {}
        self.executed = 0
        self._lock = threading.RLock()
        """The robots' states, what was done and the log: the robots' threads share them."""
        self._next: dict[int, int] = {}
        """Every robot's next sequence number to take (sequenced orders)."""
        self._queued: set[str] = set()
        self._orders: dict[int, queue.Queue[Command | None]] = {r: queue.Queue() for r in robots}
        self._pace = settings.pace
        self._steps: dict[int, list[tuple[int, Action]]] = {}
        """Every robot's steps in the schedule: (tick, action), waits left out."""
        self._view: RunView | None = None
        self._executor_seen = time.monotonic()
        self._executor_present = False
        self._finished = False
        self.session_id = session_id(session)
        self.conflict = ""
        """Why the bridge stopped driving (another driver for one of its robots), or ''."""
        self._refuse_orphan()
        self._refuse_second_driver()
        if settings.log:
            self._remember(settings.log)
        self._log: IO[str] | None = open(settings.log, "a") if settings.log else None  # noqa: SIM115
        self._declared: list = []
        self._acks: dict[int, zenoh.Publisher] = {}
        self._ack_sequence = 0
        self._state_out: dict[int, zenoh.Publisher] = {}
        for robot in robots:
            self._acks[robot] = session.declare_publisher(
                robot_key(run, robot, "ack"), **COMMAND_QOS
            )
            self._state_out[robot] = session.declare_publisher(
                robot_key(run, robot, "state"), **STREAM_QOS
            )
            self._declared.append(
                session.declare_subscriber(
                    robot_key(run, robot, "cmd"), self._inbox_of("cmd", robot)
                )
            )
            self._declared.append(
                session.declare_queryable(
                    robot_key(run, robot, "state"), self._inbox_of("state", robot)
                )
            )
        self._declared.append(session.declare_subscriber(events_key(run), self._inbox_of("event")))
        self._declared.append(
            session.liveliness().declare_subscriber(
                alive_executor_key(run), self._inbox_of("executor"), history=True
            )
        )
        self._declared.extend(self._acks.values())
        self._declared.extend(self._state_out.values())
        for robot in robots:
            self._declared.append(
                session.liveliness().declare_subscriber(
                    alive_robots_pattern(run, robot), self._inbox_of("driver"), history=True
                )
            )
        # Tokens last: a token says the robot listens to its commands.
        self._tokens: list = []
        self._token_epoch = -1
        self._refuse_orphan()  # the executor may have died while this one was setting up
        self._hands = [
            threading.Thread(target=self._work, args=(robot,), daemon=True) for robot in robots
        ]
        for hand in self._hands:
            hand.start()
        self._declare_tokens(0)

    def _declare_tokens(self, epoch: int) -> None:
        """Say which epoch of the run this bridge follows: the new tokens first, then the old
        ones taken back, so the robot never looks driverless."""
        old, self._token_epoch = self._tokens, epoch
        liveliness = self.session.liveliness()
        self._tokens = [
            liveliness.declare_token(alive_robot_key(self.run, robot, self.session_id, epoch))
            for robot in self.robots
        ]
        undeclare_all(old)

    def _other_drivers(self, robot: int) -> list[str]:
        """The sessions of the other bridges whose token for ``robot`` is up now."""
        others = []
        pattern = alive_robots_pattern(self.run, robot)
        for reply in self.session.liveliness().get(pattern, timeout=2.0):
            driver = None if reply.ok is None else driver_of(self.run, str(reply.ok.key_expr))
            if driver is not None and driver.session != self.session_id:
                others.append(driver.session or "(no session id)")
        return others

    def _refuse_orphan(self) -> None:
        parent = self.settings.parent
        if parent is not None and os.getppid() != parent:
            raise Orphaned(f"bridge: the executor that started it (pid {parent}) is gone")

    def _refuse_second_driver(self) -> None:
        """One driver per robot: a robot that already has a bridge gets no second one."""
        for robot in self.robots:
            others = self._other_drivers(robot)
            if others:
                raise SecondDriver(
                    f"bridge: robot {robot} already has a driver (bridge session "
                    f"{', '.join(others)}); not starting a second one"
                )

    def _on_driver(self, sample: zenoh.Sample) -> None:
        """A token of one of this bridge's robots: another bridge's means two drivers. The one
        that follows an older epoch of the run gives way (a bridge of a killed executor that
        joins late beside the one its resumed run started), and of two that follow the same
        epoch the one with the greater session id (so exactly one stays, and the executor,
        which sees both, runs nothing meanwhile)."""
        driver = driver_of(self.run, str(sample.key_expr))
        if driver is None or driver.session == self.session_id:
            return
        newer = driver.epoch > self._token_epoch
        same = driver.epoch == self._token_epoch and driver.session < self.session_id
        if sample.kind == zenoh.SampleKind.PUT and (newer or same):
            self.conflict = (
                f"bridge: robot {driver.robot} has another driver (bridge session "
                f"{driver.session or '(no session id)'}); this bridge stops driving"
            )

    def _remember(self, path: str) -> None:
        """Take up where an earlier process with the same log stopped: its robots' states and
        the commands it carried out (acknowledged again, never carried out twice), as a robot's
        own memory of what it did survives its bridge process."""
        try:
            with open(path, encoding="utf-8") as file:
                lines = file.read().splitlines()
        except FileNotFoundError:
            return
        for text in lines:
            try:
                line = load_json(text.encode())
                robot, state = line["robot"], line["state"]
                if not line["id"].startswith(f"{self.run}:") or robot not in self.robots:
                    continue
                remembered = RobotState(robot, cell_of(state["cell"]), bool(state["carrying"]))
                ack = Ack(self.run, line["id"], line["tick"], robot, True, remembered)
            except (ValueError, KeyError, TypeError, AttributeError):
                continue  # a line cut short by a crash, or not ours
            self.done[ack.id] = ack
            self.states[robot] = remembered
            sequence = line.get("sequence")
            if isinstance(sequence, int) and not isinstance(sequence, bool):
                self._next[robot] = max(self._next.get(robot, 0), sequence + 1)

    def _inbox_of(self, kind: str, robot: int | None = None):
        def put(item: Any) -> None:
            self.inbox.put((kind, (robot, item)))

        return put

    # -- the loop -------------------------------------------------------------------------------

    def serve(self) -> None:
        """Handle commands, queries and events until the run finishes or the executor has been
        gone for ``idle_timeout`` seconds."""
        while not self._finished:
            idle = time.monotonic() - self._executor_seen
            if not self._executor_present and idle > self.settings.idle_timeout:
                return
            try:
                kind, (robot, item) = self.inbox.get(timeout=0.5)
            except queue.Empty:
                continue
            if kind == "cmd":
                self._on_command(robot, item)
            elif kind == "state":
                self._on_state_query(robot, item)
            elif kind == "event":
                self._on_event(item)
            elif kind == "stop":
                return
            elif kind == "driver":
                self._on_driver(item)
                if self.conflict:
                    return
            elif kind == "executor":
                self._executor_present = item.kind == zenoh.SampleKind.PUT
                self._executor_seen = time.monotonic()
                if self._executor_present:
                    self.executor.executor_changed()

    def stop(self) -> None:
        """Make :meth:`serve` return after the command at hand (safe from a signal handler)."""
        self.inbox.put(("stop", (None, None)))

    def _work(self, robot: int) -> None:
        """The robot's own thread: its sequenced orders, one after the other, in order."""
        orders = self._orders[robot]
        while (command := orders.get()) is not None:
            ack = self._carry_out(command)
            with self._lock:
                self.done[command.id] = ack
                self._queued.discard(command.id)
            self._acknowledge(ack)

    def _on_event(self, sample: zenoh.Sample) -> None:
        event = event_of(sample, self.run, self.garbage)
        if event is None or not isinstance(event, RunStarted | Finished):
            return  # the rest of the stream is for followers
        if not self.executor.admits(event, sample):
            return
        if isinstance(event, Finished) and event.status is RunStatus.FINISHED:
            self._finished = True
        if isinstance(event, RunStarted):
            self._adopt(event)

    def _adopt(self, started: RunStarted) -> None:
        """Take the run's static part; a robot this bridge already drives keeps its own state
        (the hardware knows where it is), a new one starts where the run has it now."""
        if self.started is not None and started.ticks == self.started.ticks:
            if started.epoch > self.started.epoch:  # the same run, taken over by a resume
                self.started = replace(self.started, epoch=started.epoch)
                self._follow_epoch()
            return  # nothing new in the world
        self.started = started
        self._view = start_view(started)
        if self.settings.pace is None and self.settings.delays.parts:
            delays = Delays(self.settings.delays, self.settings.delay_seed, started.robots)
            self._pace = delays.seconds  # in ticks: its tick is one second
        with self._lock:
            for index, robot in enumerate(self.robots):
                if robot >= started.robots:
                    continue
                steps = [
                    (tick, action)
                    for tick, actions in enumerate(started.ticks, start=1)
                    for action in actions
                    if action.robot == robot and action.kind is not ActionKind.WAIT
                ]
                self._steps[robot] = steps
                if robot in self.states:
                    continue
                if index < len(self.settings.steps_done):
                    done = min(self.settings.steps_done[index], len(steps))
                    self.states[robot] = state_after(started, robot, steps[:done])
                    self._next[robot] = done
                else:
                    cell, carrying = self._view.robots[robot], self._view.carrying[robot]
                    self.states[robot] = RobotState(robot, cell, carrying)
                    self._next.setdefault(
                        robot, sum(1 for tick, _ in steps if tick < started.first_tick)
                    )
        self._follow_epoch()

    def _follow_epoch(self) -> None:
        if self.started is not None and self.started.epoch != self._token_epoch:
            self._declare_tokens(self.started.epoch)

    def _ensure_started(self) -> bool:
        if self.started is None:
            started = self.executor.learn()
            if started is not None:
                self._adopt(started)
        return self.started is not None

    def _on_state_query(self, robot: int, query: zenoh.Query) -> None:
        known = self._ensure_started() and robot in self.states
        reply: dict[str, Any] = {"schema": 1, "run": self.run, "known": known}
        if known:
            with self._lock:
                reply |= state_json(self.states[robot]) | {"protocol": ORDERS_VERSION}
        try:
            query.reply(robot_key(self.run, robot, "state"), encode(reply), encoding=ENCODING)
        except zenoh.ZError:
            pass
        finally:
            query.drop()

    def _on_command(self, robot: int, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            command = command_from_json(decode_json(sample.payload.to_bytes(), self.run), self.run)
            if command.robot != robot:
                raise PayloadError("unknown robot", f"command for robot {command.robot} on {key}")
        except PayloadError as error:
            self.garbage(key, error)
            return
        if not self._of_this_epoch(command):
            self.garbage(key, PayloadError("stale epoch", f"{command.id} of epoch {command.epoch}"))
            return
        if command.sequence is not None and not self.executor.accepts(sample):
            # An order moves the robot on the executor's word alone: its session stamps it.
            sender = sender_of(sample) or "an unstamped sender"
            self.garbage(key, PayloadError("foreign sender", f"order {command.id} from {sender}"))
            return
        with self._lock:
            ack = self.done.get(command.id)
        if ack is not None:
            self.garbage(key, PayloadError("repeated command", f"{command.id} acknowledged again"))
        elif command.sequence is not None:
            ack = self._take_order(key, command)
            if ack is None:
                return  # queued: its own thread acknowledges it when it is done
        else:
            ack = self._carry_out(command)
            with self._lock:
                self.done[command.id] = ack
        self._acknowledge(ack)

    def _take_order(self, key: str, command: Command) -> Ack | None:
        """Queue a sequenced order at its robot (``None``), or the refusal of one that is not
        the robot's next: a robot carries its orders out in sequence order, each once."""
        robot, sequence = command.robot, command.sequence
        assert sequence is not None
        with self._lock:
            if command.id in self._queued:  # sent again while held: a receipt, not done yet
                return replace(self._ack(command, self.states[robot], ""), done=False)
            if not self._ensure_started() or robot not in self.states:
                state = self.states.get(robot, RobotState(robot, (0, 0)))
                return self._ack(command, state, "the bridge does not know the run's world")
            expected = self._next.get(robot, 0)
            if sequence != expected:
                return self._ack(
                    command,
                    self.states[robot],
                    f"order {sequence} out of order: the robot's next order is {expected}",
                )
            if len(self._queued) >= QUEUE_LIMIT * len(self.robots):
                return self._ack(
                    command, self.states[robot], f"order {sequence}: the queue is full"
                )
            self._next[robot] = expected + 1
            self._queued.add(command.id)
        self._orders[robot].put(command)
        return None

    def _of_this_epoch(self, command: Command) -> bool:
        """Whether ``command`` comes from the executor driving the run now: one of a newer
        epoch (a resume took over) makes the bridge read the run again; one of an older epoch
        (the executor taken over, still sending) is not carried out."""
        epoch = 0 if self.started is None else self.started.epoch
        if command.epoch > epoch:
            started = self.executor.learn()
            if started is not None and started.epoch >= command.epoch:
                self._adopt(started)
                epoch = started.epoch
        return command.epoch >= epoch

    def _carry_out(self, command: Command) -> Ack:
        robot = command.robot
        with self._lock:
            if not self._ensure_started() or robot not in self.states:
                state = self.states.get(robot, RobotState(robot, (0, 0)))
                return self._ack(command, state, "the bridge does not know the run's world")
            state = self.states[robot]
            reason = self.impossible(command, state)
        if reason:
            return self._ack(command, state, reason)
        state = self.actuate(command, state)  # the hardware's time: outside the lock
        with self._lock:
            self.states[robot] = state
            self.executed += 1
            if self._log is not None:
                line = {
                    "id": command.id,
                    "tick": command.tick,
                    "robot": robot,
                    "action": command.action.kind.value,
                    "state": state_json(state),
                } | ({} if command.sequence is None else {"sequence": command.sequence})
                self._log.write(json.dumps(line) + "\n")
                self._log.flush()
            self._state_out[robot].put(encode({"schema": 1, "run": self.run} | state_json(state)))
        return self._ack(command, state, "")

    def _world_before(self, tick: int) -> RunView | None:
        """The run's world at the start of ``tick``, as the schedule has it."""
        view, started = self._view, self.started
        if view is None or started is None or tick - 1 < view.tick or tick - 1 > started.makespan:
            return None
        self._view = advance_to(view, tick - 1)
        return self._view

    def impossible(self, command: Command, state: RobotState) -> str:
        """Why this bridge's copy of the world says the action cannot be done, or ''."""
        if command.sequence is not None:
            return self._impossible_order(command, state)
        action = command.action
        world = self._world_before(command.tick)
        if world is None:
            return f"tick {command.tick} is not the run's next tick here"
        if action.kind is ActionKind.WAIT:
            return ""
        cell = action.cell
        assert cell is not None
        reason = robot_alone(action, state)
        if reason:
            return reason
        if action.kind is ActionKind.MOVE and cell not in world.tiles:
            return f"move {list(cell)}: no tile there"
        if action.kind is ActionKind.PICK and (cell not in world.tiles or cell in world.robots):
            return f"pick {list(cell)}: no free tile there"
        if action.kind is ActionKind.PLACE:
            started = self.started
            assert started is not None
            inside = 0 <= cell[0] < started.height and 0 <= cell[1] < started.width
            if not inside or cell in world.tiles or cell in set(started.obstacles):
                return f"place {list(cell)}: the cell is not free"
        return ""

    def _impossible_order(self, command: Command, state: RobotState) -> str:
        """A sequenced order (taken from the executor's session only, in sequence order),
        checked against what the robot alone knows: next to it, and its carrying allows it.
        Where the other robots and the tiles are is the executor's to know: its dependency
        graph sends an order only once every step it depends on is acknowledged done, also
        in the schedule of a lost robot's work taken over, which numbers its orders on
        (docs/zenoh.md, "At their own pace")."""
        return robot_alone(command.action, state)

    def duration(self, command: Command) -> float:
        """Milliseconds the (simulated) hardware takes for ``command``: ``latency`` per tick
        of it, times the delay model's factor, plus or minus ``jitter`` (drawn from the seed,
        the robot and the step alone: the same in lockstep and at the robots' own pace)."""
        settings, robot = self.settings, command.robot
        if command.action.kind is ActionKind.WAIT:  # a lockstep tick's wait: one tick's time
            return max(0.0, settings.latency + self.rng.uniform(-1, 1) * settings.jitter)
        index = command.sequence
        if index is None:  # a lockstep command: its step's number, counted in the schedule
            index = sum(1 for tick, _ in self._steps.get(robot, []) if tick < command.tick)
        ticks = command.ticks if self._pace is None else self._pace(robot, index, command.ticks)
        jitter = random.Random(f"{settings.seed}:jitter:{robot}:{index}").uniform(-1, 1)
        return max(0.0, settings.latency * ticks + jitter * settings.jitter)

    def actuate(self, command: Command, state: RobotState) -> RobotState:
        """Carry the action out on the (simulated) hardware; the state after it."""
        delay = self.duration(command)
        if delay > 0:
            time.sleep(delay / 1000)  # the hardware's own time, not a synchronisation
        action = command.action
        if action.kind is ActionKind.MOVE:
            assert action.cell is not None
            return RobotState(state.robot, action.cell, state.carrying)
        if action.kind is ActionKind.PICK:
            return RobotState(state.robot, state.cell, True)
        if action.kind is ActionKind.PLACE:
            return RobotState(state.robot, state.cell, False)
        return state

    def _ack(self, command: Command, state: RobotState, error: str) -> Ack:
        return Ack(
            self.run, command.id, command.tick, command.robot, not error, state, error,
            command.sequence,
        )  # fmt: skip

    def _acknowledge(self, ack: Ack) -> None:
        if self.settings.drop_rate and self.rng.random() < self.settings.drop_rate:
            return  # a lost acknowledgement: the executor will ask again
        # Stamped with this bridge's session: the executor takes a robot's acknowledgements
        # only from the session whose token drives it.
        with self._lock:  # the robots' threads acknowledge too: one stamp sequence
            publisher = self._acks[ack.robot]
            self._ack_sequence += 1
            publisher.put(encode(ack), source_info=stamp(publisher, self._ack_sequence))

    def close(self) -> None:
        # The orders at hand are finished; those still queued are not started (the executor
        # sends them again, the same ids, to whichever bridge drives the robot next).
        for robot in self.robots:
            orders = self._orders[robot]
            while True:
                try:
                    dropped = orders.get_nowait()
                except queue.Empty:
                    break
                if dropped is not None:
                    with self._lock:
                        self._queued.discard(dropped.id)
            orders.put(None)
        for hand in self._hands:
            hand.join(timeout=30)
        undeclare_all(self._tokens)
        undeclare_all(self._declared)
        self.garbage.summary()
        if self._log is not None:
            self._log.close()
            self._log = None


def robot_alone(action: Action, state: RobotState) -> str:
    """Why the robot itself cannot do ``action`` from ``state`` (not next to it, carrying
    already or nothing to place), or ''."""
    cell = action.cell
    assert cell is not None
    if not adjacent(state.cell, cell):
        return f"{action.kind.value} {list(cell)}: not next to the robot at {list(state.cell)}"
    if action.kind is ActionKind.PICK and state.carrying:
        return f"pick {list(cell)}: the robot already carries a tile"
    if action.kind is ActionKind.PLACE and not state.carrying:
        return f"place {list(cell)}: the robot carries no tile"
    return ""


def state_after(started: RunStarted, robot: int, steps: list[tuple[int, Action]]) -> RobotState:
    """Where ``robot`` is, and whether it carries, after ``steps`` of its schedule."""
    cell, carrying = started.robot_starts[robot], False
    for _, action in steps:
        if action.kind is ActionKind.MOVE and action.cell is not None:
            cell = action.cell
        elif action.kind in (ActionKind.PICK, ActionKind.PLACE):
            carrying = action.kind is ActionKind.PICK
    return RobotState(robot, cell, carrying)
