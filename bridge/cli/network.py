"""Where the Zenoh sessions of the command line sit: `run`'s options for robots over Zenoh, the
network they choose (the embedded default or the endpoints given), and the sessions opened on
it: the executor's peer, and the client of a `tilebots bridge` or `tilebots watch`.

The embedded default needs no server: the executor opens a Zenoh peer listening on a free
port of 127.0.0.1 and starts one reference bridge per robot, connected to it. For real
robots, `--zenoh-listen` / `--zenoh-connect` (and a Zenoh JSON5 `--zenoh-config`) say where
the hardware bridges are, and none is started (`--bridges external`).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from tilebots.bridge.cli.endpoints import endpoint_argument

if TYPE_CHECKING:  # zenoh is imported when a session opens, not to build the parser
    import zenoh

ZENOH_OPTIONS = ("zenoh_listen", "zenoh_connect", "zenoh_config")
DEFAULT_CONNECT = "tcp/127.0.0.1:7447"
"""Where a bridge or a watcher connects when no ``--connect`` is given."""


def add_zenoh_arguments(parser: argparse.ArgumentParser) -> None:
    """`run`'s options for robots over Zenoh."""
    group = parser.add_argument_group("robots over Zenoh (docs/zenoh.md)")
    group.add_argument(
        "--zenoh",
        action="store_true",
        help="drive the robots through Zenoh hardware bridges (embedded default: a peer on "
        "127.0.0.1 and one reference bridge per robot as a subprocess)",
    )
    group.add_argument(
        "--zenoh-listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="listen on this Zenoh endpoint (e.g. tcp/127.0.0.1:7447)",
    )
    group.add_argument(
        "--zenoh-connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="connect to this Zenoh endpoint (a router or the bridges' peer)",
    )
    group.add_argument(
        "--zenoh-config",
        default=None,
        metavar="FILE",
        help="a Zenoh JSON5 configuration (the options above win)",
    )
    group.add_argument(
        "--bridges",
        choices=("spawn", "external"),
        default=None,
        help="start reference bridges (default when no endpoint is given) or "
        "wait for external ones",
    )
    group.add_argument(
        "--journal",
        default=None,
        metavar="FILE",
        help="the run journal (default: beside the schedule, or RUN_ID.journal)",
    )
    group.add_argument(
        "--journal-sync",
        action="store_true",
        help="also sync the journal to disk every tick (survives a power cut; costs ms a tick)",
    )
    group.add_argument(
        "--resume",
        default=None,
        metavar="JOURNAL",
        help="go on with the run a journal recorded, from its last tick",
    )
    group.add_argument(
        "--ack-timeout", type=float, default=0.5, help="seconds before a command is sent again"
    )
    group.add_argument("--retries", type=int, default=5, help="times a command is sent again")
    group.add_argument(
        "--presence-timeout",
        type=float,
        default=60.0,
        help="seconds to wait for every robot's bridge (a bridge that ends sooner fails at once)",
    )
    group.add_argument(
        "--bridge-latency",
        type=float,
        default=0.0,
        metavar="MS",
        help="spawned bridges: simulated latency per command",
    )
    group.add_argument(
        "--bridge-jitter",
        type=float,
        default=0.0,
        metavar="MS",
        help="spawned bridges: latency jitter",
    )
    group.add_argument(
        "--bridge-drop-rate",
        type=float,
        default=0.0,
        metavar="P",
        help="spawned bridges: share of acknowledgements lost",
    )
    group.add_argument(
        "--bridge-log",
        default=None,
        metavar="PREFIX",
        help="spawned bridges: log commands carried out to PREFIX<robot>.jsonl",
    )


def wants_zenoh(args: argparse.Namespace) -> bool:
    return bool(args.zenoh or any(getattr(args, name) for name in ZENOH_OPTIONS))


@dataclass(frozen=True)
class Network:
    """Where the executor's session sits: its settings and the endpoint bridges connect to."""

    listen: tuple[str, ...]
    connect: tuple[str, ...]
    config_file: str | None
    spawn: bool

    @property
    def bridge_endpoint(self) -> str | None:
        return self.listen[0] if self.listen else (self.connect[0] if self.connect else None)


def network_of(args: argparse.Namespace, remembered: str | None = None) -> Network:
    # The protocol imports zenoh: only when a run over Zenoh starts (fast --help).
    from tilebots.bridge.zenoh_adapter.protocol import free_loopback_port, loopback_endpoint

    listen = tuple(args.zenoh_listen or ())
    connect = tuple(args.zenoh_connect or ())
    spawn = args.bridges == "spawn" or (
        args.bridges is None and not listen and not connect and not args.zenoh_config
    )
    if not listen and not connect and not args.zenoh_config:
        # Embedded: a resumed run listens where it did, so surviving bridges find it again.
        listen = (remembered or loopback_endpoint(free_loopback_port()),)
    return Network(listen, connect, args.zenoh_config, spawn)


def open_executor_session(network: Network) -> zenoh.Session:
    # The protocol imports zenoh: only when a session opens (fast --help).
    from tilebots.bridge.zenoh_adapter.protocol import SessionSettings, open_session

    return open_session(
        SessionSettings("peer", network.listen, network.connect, network.config_file)
    )


def add_client_arguments(parser: argparse.ArgumentParser, listen: bool = False) -> None:
    """Where the client of a `bridge` or a `watch` connects (and, with ``listen``, listens)."""
    parser.add_argument(
        "--connect",
        action="append",
        default=None,
        type=endpoint_argument,
        metavar="ENDPOINT",
        help=f"the executor's endpoint (default {DEFAULT_CONNECT})",
    )
    if listen:
        parser.add_argument(
            "--listen", action="append", default=None, type=endpoint_argument, metavar="ENDPOINT"
        )
    parser.add_argument("--zenoh-config", default=None, metavar="FILE")


def open_client_session(args: argparse.Namespace, connect_timeout: float = 15.0) -> zenoh.Session:
    """The client session that :func:`add_client_arguments`' options describe; it gives up
    when no endpoint answers in ``connect_timeout`` seconds."""
    # The protocol imports zenoh: only when a session opens (fast --help).
    from tilebots.bridge.zenoh_adapter.protocol import SessionSettings, open_session

    connect = tuple(args.connect or (DEFAULT_CONNECT,))
    listen = tuple(getattr(args, "listen", None) or ())
    settings = SessionSettings("client", listen, connect, args.zenoh_config)
    return open_session(replace(settings, connect_timeout=connect_timeout))
