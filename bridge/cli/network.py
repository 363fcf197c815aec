"""Where the Zenoh sessions of the command line sit: `run`'s options for robots over Zenoh, the
network they choose (the embedded default or the endpoints given), and the sessions opened on
it: the executor's peer, and the client of a `tilebots bridge` or `tilebots watch`.

The embedded default needs no server: the executor opens a Zenoh peer listening on a free
port of 127.0.0.1 and starts one reference bridge per robot, connected to it. For real
robots, `--zenoh-listen` / `--zenoh-connect` (and a Zenoh JSON5 `--zenoh-config`, whose own
endpoints count) say where the hardware bridges are, and none is started (`--bridges
external`). The journal records the network, and a resume drives the robots the same way.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from tilebots.bridge.cli.endpoints import endpoint_argument
from tilebots.bridge.cli.errors import CommandError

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
        type=endpoint_argument,
        default=None,
        metavar="ENDPOINT",
        help="listen on this Zenoh endpoint (e.g. tcp/127.0.0.1:7447)",
    )
    group.add_argument(
        "--zenoh-connect",
        action="append",
        type=endpoint_argument,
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


BRIDGE_MODES = ("spawn", "external", "simulated")
"""How a run's robots are driven: reference bridges the executor starts, bridges of their own
(real robots), or no Zenoh at all (a journalled run on simulated robots)."""


@dataclass(frozen=True)
class Network:
    """Where the executor's session sits (its endpoints, those of ``config_file`` included)
    and how its robots are driven (``bridges``: one of :data:`BRIDGE_MODES`)."""

    listen: tuple[str, ...]
    connect: tuple[str, ...]
    config_file: str | None
    bridges: str

    @property
    def spawn(self) -> bool:
        return self.bridges == "spawn"

    @property
    def bridge_endpoint(self) -> str | None:
        return self.listen[0] if self.listen else (self.connect[0] if self.connect else None)

    def to_json(self) -> dict[str, Any]:
        """The journal's record of it: a resume drives the robots the same way."""
        return {"bridges": self.bridges, "listen": list(self.listen),
                "connect": list(self.connect), "config": self.config_file}  # fmt: skip


SIMULATED = Network((), (), None, "simulated")


def network_of(args: argparse.Namespace) -> Network:
    """The network a new run's options describe."""
    # The protocol imports zenoh: only when a run over Zenoh starts (fast --help).
    from tilebots.bridge.zenoh_adapter.protocol import free_loopback_port, loopback_endpoint

    listen, connect = config_endpoints(args.zenoh_config)
    listen = tuple(args.zenoh_listen or listen)
    connect = tuple(args.zenoh_connect or connect)
    embedded = not listen and not connect and not args.zenoh_config
    bridges = args.bridges or ("spawn" if embedded else "external")
    if not listen and not connect and bridges == "external":
        raise CommandError(
            f"{args.zenoh_config}: no listen or connect endpoints: bridges of their own could "
            "not find the executor (give --zenoh-listen or --zenoh-connect)"
        )
    if not listen and not connect:
        listen = (loopback_endpoint(free_loopback_port()),)
    return Network(listen, connect, args.zenoh_config, bridges)


def config_endpoints(path: str | None) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The listen and connect endpoints a Zenoh JSON5 file sets (those of a peer where it sets
    them per mode); none for what it leaves to Zenoh's defaults (all interfaces: never)."""
    if path is None:
        return (), ()
    # zenoh and the protocol only when a run over Zenoh starts (fast --help).
    import zenoh
    from tilebots.bridge.zenoh_adapter.protocol import zenoh_reason

    try:
        config, default = zenoh.Config.from_file(path), zenoh.Config()
    except zenoh.ZError as error:
        raise CommandError(f"{path}: not a Zenoh configuration: {zenoh_reason(error)}") from None
    found = []
    for name in ("listen/endpoints", "connect/endpoints"):
        value = json.loads(config.get_json(name))
        if value == json.loads(default.get_json(name)):
            value = []
        if isinstance(value, dict):
            value = value.get("peer", [])
        if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            raise CommandError(f"{path}: {name}: expected a list of endpoints")
        found.append(tuple(value))
    return found[0], found[1]


def recorded_network(args: argparse.Namespace, record: Any, endpoint: Any, source: str) -> Network:
    """The network a journal recorded (``record``, its header's ``network``; ``endpoint``,
    what journals before it said), for a resume: the same endpoints and the same bridges,
    ``--bridges`` alone may change who starts them. Anything else is refused with one line."""
    if record is None:  # a journal of before: an embedded run listened on its endpoint
        if not isinstance(endpoint, str) or not endpoint:
            raise CommandError(
                f"{source}:1: the journal says no network (endpoint {endpoint!r}): "
                "it cannot say how its robots were driven"
            )
        record = {"bridges": "spawn", "listen": [endpoint], "connect": [], "config": None}
    try:
        bridges, config = record["bridges"], record["config"]
        listen, connect = tuple(record["listen"]), tuple(record["connect"])
        if bridges not in BRIDGE_MODES or not (config is None or isinstance(config, str)):
            raise ValueError
        if not all(isinstance(e, str) and e for e in listen + connect):
            raise ValueError
        if bridges != "simulated" and not listen and not connect:
            raise ValueError
    except (KeyError, TypeError, ValueError):
        raise CommandError(f"{source}:1: network: not a network record: {record!r:.80}") from None
    if args.bridges is not None and bridges != "simulated":
        bridges = args.bridges
    return Network(listen, connect, config, bridges)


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
