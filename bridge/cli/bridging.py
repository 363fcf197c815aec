"""`tilebots bridge`: a reference hardware bridge, simulated robots driven over Zenoh (one
process per robot in the embedded default of `run --zenoh`; docs/zenoh.md).

SIGTERM and Ctrl-C are how a bridge is told to stop: it ends quietly, with status 0. Such a
process imports neither numpy nor the planners (its start-up is paid per robot); the adapter,
and zenoh with it, is imported when the command runs.
"""

from __future__ import annotations

import argparse
import re
import signal

from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.network import add_client_arguments, open_client_session
from tilebots.bridge.cli.runs import run_id_argument
from tilebots.maps.atomic import Output, check_outputs


def robots_argument(text: str) -> tuple[int, ...]:
    """``--robots``: distinct decimal robot ids, without leading zeros (as in the keys)."""
    parts = text.split(",")
    if not all(_ROBOT_ID.fullmatch(part) for part in parts):
        raise argparse.ArgumentTypeError(f"expected robot ids like 0,1, found {text!r}")
    robots = tuple(int(part) for part in parts)
    if not robots or any(r < 0 or r > 9999 for r in robots) or len(set(robots)) != len(robots):
        raise argparse.ArgumentTypeError(f"expected distinct robot ids 0..9999, found {text!r}")
    return robots


_ROBOT_ID = re.compile(r"0|[1-9][0-9]{0,3}")


def register(commands: argparse._SubParsersAction) -> None:
    bridge = commands.add_parser(
        "bridge", help="a reference hardware bridge: simulated robots driven over Zenoh"
    )
    bridge.add_argument(
        "--run", dest="run_id", required=True, type=run_id_argument, help="the run id"
    )
    bridge.add_argument("--robots", required=True, type=robots_argument, help="ids, e.g. 0,1")
    add_client_arguments(bridge, listen=True)
    bridge.add_argument("--latency", type=float, default=0.0, metavar="MS")
    bridge.add_argument("--jitter", type=float, default=0.0, metavar="MS")
    bridge.add_argument("--drop-rate", type=float, default=0.0, metavar="P")
    bridge.add_argument("--seed", type=int, default=0)
    bridge.add_argument(
        "--idle-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="stop after this long without an executor",
    )
    bridge.add_argument(
        "--log",
        default=None,
        help="the bridge's memory: a JSON line per command carried out; started again with "
        "the same file, a bridge goes on from it (no command carried out twice)",
    )
    bridge.add_argument(
        "--delays",
        type=delays_argument,
        default=None,
        metavar="SPEC",
        help="how long actions really take (the executor's delay model: lognormal:SIGMA, "
        "stops:K, slow:ROBOT:FACTOR, comma-separated): an action of t ticks lasts "
        "t x latency x its factor",
    )
    bridge.add_argument(
        "--delay-seed", type=int, default=0, metavar="N", help="the seed of the delay draws"
    )
    bridge.add_argument(
        "--steps-done",
        type=steps_argument,
        default=(),
        metavar="N[,N...]",
        help="per robot of --robots, the steps it has done (a resumed run at the robots' own "
        "pace): a robot the bridge does not remember starts where they leave it",
    )
    bridge.add_argument(
        "--parent",
        type=int,
        default=None,
        metavar="PID",
        help="the executor that starts this bridge (spawned bridges): if it is gone before the "
        "bridge serves, the bridge does not start",
    )
    bridge.set_defaults(run=run_bridge)


def delays_argument(text: str):
    """``--delays``: the delay model's spec (executor/dispatch/delays.py)."""
    from tilebots.executor.dispatch.delays import DelaySpecError, parse_delays

    try:
        return parse_delays(text)
    except DelaySpecError as error:
        raise argparse.ArgumentTypeError(str(error).removeprefix("--delays: ")) from None


def steps_argument(text: str) -> tuple[int, ...]:
    """``--steps-done``: counts of steps, comma-separated."""
    parts = text.split(",")
    if not all(part.isdigit() and len(part) <= 9 for part in parts):
        raise argparse.ArgumentTypeError(f"expected counts of steps like 0,12, found {text!r}")
    return tuple(int(part) for part in parts)


class _Quit(Exception):
    """SIGTERM or Ctrl-C before a bridge serves, or while it closes: just end."""


def run_bridge(args: argparse.Namespace) -> int:
    # The adapter imports zenoh: only when the command runs (fast --help).
    from tilebots.bridge.zenoh_adapter.reference import (
        BridgeSettings,
        Orphaned,
        ReferenceBridge,
        SecondDriver,
    )

    # Its memory is read and appended to: a regular file, never one of its own inputs.
    log = None if args.log is None else Output("--log", args.log, stream=False)
    check_outputs([log], [args.zenoh_config])
    if args.steps_done and len(args.steps_done) != len(args.robots):
        raise CommandError(
            f"bridge: --steps-done: {len(args.steps_done)} counts for {len(args.robots)} robots"
        )
    try:
        settings = BridgeSettings(
            args.latency, args.jitter, args.drop_rate, args.seed, args.idle_timeout, args.log,
            args.parent, steps_done=args.steps_done, delay_seed=args.delay_seed,
            **({} if args.delays is None else {"delays": args.delays}),
        )
    except ValueError as error:
        raise CommandError(str(error)) from None
    serving: list[ReferenceBridge] = []

    def stop(_signum: int, _frame: object) -> None:
        # SIGTERM and Ctrl-C are how a bridge is told to stop: while it serves, it finishes
        # the command at hand; before or after, it just ends. Never a message: it was asked.
        if serving:
            serving[0].stop()
        else:
            raise _Quit

    previous = {signum: signal.signal(signum, stop) for signum in (signal.SIGTERM, signal.SIGINT)}
    try:
        session = open_client_session(args)
        try:
            bridge = ReferenceBridge(session, args.run_id, args.robots, settings)
            serving.append(bridge)
            try:
                bridge.serve()
            finally:
                serving.clear()
                bridge.close()
        finally:
            session.close()
    except (_Quit, Orphaned):
        return 0  # asked to stop, or nobody to serve: nothing to say
    except (ConnectionError, SecondDriver) as error:
        raise CommandError(str(error)) from None
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if bridge.conflict:  # one driver per robot: the other one keeps it
        raise CommandError(bridge.conflict)
    return 0
