"""Run ids: one per `plan` or `run` invocation unless given, printed, stored in the plan and
schedule files, used as the Rerun recording id and as the Zenoh key prefix of the run."""

from __future__ import annotations

import argparse
import secrets
import time

from tilebots.maps.documents import RUN_ID_RULE, is_run_id


def new_run_id() -> str:
    """A fresh id: the UTC time of day to the second and 24 random bits, e.g.
    ``20261216T110512-3fa2c1`` (sortable by start time, unique enough for one lab)."""
    return time.strftime("%Y%m%dT%H%M%S", time.gmtime()) + "-" + secrets.token_hex(3)


def run_id_argument(text: str) -> str:
    if not is_run_id(text):
        raise argparse.ArgumentTypeError(f"a run id is {RUN_ID_RULE}")
    return text


def add_run_id_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--run-id",
        type=run_id_argument,
        default=None,
        help="the run's id (default: a fresh one, printed); the Rerun recording id and Zenoh key",
    )
