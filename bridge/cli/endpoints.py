"""Zenoh endpoints as a user writes them on the command line (``tcp/127.0.0.1:7447``):
checked when the options are read, so a typo is one line before any session opens (Zenoh's
own message would name its Rust sources)."""

from __future__ import annotations

import argparse
import re

from tilebots.maps.text import one_line

_ENDPOINT = re.compile(
    r"(?:tcp|udp|tls|quic|ws)/(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+):(?P<port>[0-9]{1,5})"
    r"|unixsock-stream/[^\s?#]+"
)


def endpoint_argument(text: str) -> str:
    """``text`` when it is ``<protocol>/<host>:<port>`` (or a unix socket's path)."""
    match = _ENDPOINT.fullmatch(text)
    if match is None or not 0 < int(match.group("port") or 1) < 65536:
        raise argparse.ArgumentTypeError(
            f"expected an endpoint like tcp/127.0.0.1:7447, found '{one_line(text[:60])}'"
        )
    return text
