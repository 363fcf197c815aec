"""A resume drives the robots the way the run did, through real processes on 127.0.0.1: the
bridges that outlived a SIGKILLed executor are reused (no second set), a `--zenoh-connect`
run connects again, `--zenoh-config` endpoints are listened on, a journal that does not say
how its robots were driven is refused, and a signal while bridges are spawned leaves none."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from tilebots.bridge.cli import main, spawning
from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.network import recorded_network
from tilebots.bridge.zenoh_adapter.protocol import (
    SessionSettings,
    free_loopback_port,
    loopback_endpoint,
    open_session,
)
from tilebots.executor.core.journal import read_journal

from tests.bridge.zenoh_adapter.harness import bridge_thread
from tests.bridge.zenoh_adapter.processes import (
    TILEBOTS,
    TickWatch,
    bridge_pids,
    executed_ids,
    reap,
    wait_gone,
)


def resume(journal: Path, *flags: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*TILEBOTS, "run", "--resume", str(journal), "--json", *flags],
        capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL,
    )  # fmt: skip


def kill_at_tick(executor: subprocess.Popen, watch: TickWatch, tick: int) -> None:
    watch.wait_for(tick)
    os.kill(executor.pid, signal.SIGKILL)
    executor.wait(timeout=30)


def test_a_resume_after_a_sigkill_reuses_the_bridges_that_kept_running(world):
    folder, map_path = world
    run = f"reuse-{os.getpid()}"
    endpoint = loopback_endpoint(free_loopback_port())
    journal, prefix = folder / "run.journal", folder / "b"
    executor = subprocess.Popen(
        [*TILEBOTS, "run", str(map_path), "--planner", "glc", "--robots", "2", "--run-id", run,
         "--zenoh-listen", endpoint, "--bridges", "spawn", "--bridge-latency", "20",
         "--bridge-log", str(prefix), "--journal", str(journal), "--dispatch", "lockstep"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        with open_session(SessionSettings("client", connect=(endpoint,))) as session:
            kill_at_tick(executor, TickWatch(session, run), 3)
        survivors = bridge_pids(run)
        assert len(survivors) == 2  # in their idle window, without an executor
        resumed = resume(journal)  # plain: the journal says who started the bridges
        assert resumed.returncode == 0, resumed.stderr
        assert f"run {run}: bridges still up for robots 0, 1; starting none" in resumed.stderr
        record = read_journal(journal)
        assert record.finished == "finished" and record.last_tick == record.schedule.makespan
        assert record.epoch == 2  # the resume took the run over from the process killed
        ids = executed_ids(folder / "b0.jsonl", folder / "b1.jsonl")
        assert len(ids) == len(set(ids)) == 2 * record.schedule.makespan  # none twice
        assert all(wait_gone(pid) for pid in survivors)  # the run's end stopped them
        assert bridge_pids(run) == []
    finally:
        reap(executor)
        for pid in bridge_pids(run):
            os.kill(pid, signal.SIGKILL)


def test_a_zenoh_connect_run_resumes_by_connecting_again(world):
    folder, map_path = world
    run = f"connect-{os.getpid()}"
    endpoint = loopback_endpoint(free_loopback_port())
    journal = folder / "run.journal"
    with (
        open_session(SessionSettings("router", listen=(endpoint,))) as router,
        bridge_thread(endpoint, run, (0,)) as first,
        bridge_thread(endpoint, run, (1,)) as second,
    ):
        executor = subprocess.Popen(
            [*TILEBOTS, "run", str(map_path), "--planner", "glc", "--robots", "2",
             "--run-id", run, "--zenoh-connect", endpoint, "--journal", str(journal),
             "--dispatch", "lockstep"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            kill_at_tick(executor, TickWatch(router, run), 3)
        finally:
            reap(executor)
        # Listening where the router listens would fail (address in use): it connects.
        resumed = resume(journal)
        assert resumed.returncode == 0, resumed.stderr
        makespan = read_journal(journal).schedule.makespan
        assert first.executed + second.executed == 2 * makespan  # every id once
        assert json.loads(resumed.stdout.splitlines()[-1])["status"] == "finished"


def test_zenoh_config_endpoints_are_listened_on_and_journalled(world, capsys):
    folder, map_path = world
    endpoint = loopback_endpoint(free_loopback_port())
    config = folder / "zenoh.json5"
    config.write_text(f'{{ // JSON5\n  listen: {{ endpoints: ["{endpoint}"] }},\n}}\n')
    journal = folder / "run.journal"
    argv = ["run", str(map_path), "--planner", "glc", "--robots", "1", "--run-id", "config",
            "--zenoh-config", str(config), "--bridges", "spawn",
            "--journal", str(journal)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    record = read_journal(journal)
    assert record.epoch == 1
    network = record.network
    assert network == {"bridges": "spawn", "listen": [endpoint], "connect": [],
                       "config": str(config)}  # fmt: skip


def test_a_zenoh_config_without_endpoints_for_external_bridges_is_refused(world, capsys):
    folder, map_path = world
    config = folder / "zenoh.json5"
    config.write_text("{ mode: 'peer' }\n")
    schedule = folder / "s.json"
    argv = ["run", str(map_path), "--planner", "glc", "--zenoh-config", str(config),
            "--schedule-out", str(schedule)]  # fmt: skip
    assert main(argv) == 2
    assert capsys.readouterr().err == (
        f"tilebots: error: {config}: no listen or connect endpoints: bridges of their own "
        "could not find the executor (give --zenoh-listen or --zenoh-connect)\n"
    )
    assert sorted(path.name for path in folder.iterdir()) == ["swap.map", "zenoh.json5"]  # before
    # any work: no schedule written


@pytest.mark.parametrize(
    "network, endpoint, says",
    [
        (None, None, "the journal says no network (endpoint None)"),
        (None, 7, "the journal says no network (endpoint 7)"),
        ({"bridges": "spawn", "listen": [], "connect": [], "config": None}, None, "network:"),
        ({"bridges": "robots", "listen": ["tcp/127.0.0.1:1"], "connect": [], "config": None},
         None, "network:"),
    ],
)  # fmt: skip
def test_a_journal_that_does_not_say_how_its_robots_were_driven_is_refused(network, endpoint, says):
    args = argparse.Namespace(bridges=None)
    with pytest.raises(CommandError) as refused:
        recorded_network(args, network, endpoint, "j.journal")
    assert str(refused.value).startswith("j.journal:1: ") and says in str(refused.value)


def test_an_external_bridges_run_resumes_with_external_bridges_unless_told():
    external = {"bridges": "external", "listen": ["tcp/127.0.0.1:9"], "connect": [],
                "config": None}  # fmt: skip
    kept = recorded_network(argparse.Namespace(bridges=None), external, None, "j")
    assert kept.bridges == "external" and kept.listen == ("tcp/127.0.0.1:9",)
    assert recorded_network(argparse.Namespace(bridges="spawn"), external, None, "j").spawn


def test_a_signal_while_bridges_are_spawned_leaves_no_bridge(world, capsys, monkeypatch):
    folder, map_path = world
    started: list[subprocess.Popen] = []
    real = subprocess.Popen

    def popen(*args, **kwargs):
        process = real(*args, **kwargs)
        started.append(process)
        if len(started) == 2:  # the signal lands inside Popen, the child just forked
            os.kill(os.getpid(), signal.SIGTERM)
        return process

    monkeypatch.setattr(spawning.subprocess, "Popen", popen)
    argv = ["run", str(map_path), "--planner", "glc", "--robots", "3", "--zenoh",
            "--journal", str(folder / "run.journal")]  # fmt: skip
    try:
        assert main(argv) == 143
        assert len(started) == 2  # the third was never started
        assert all(process.returncode is not None for process in started)  # reaped
        assert "tilebots: stopped by SIGTERM" in capsys.readouterr().err
    finally:
        for process in started:
            reap(process)


def test_a_spawned_bridge_that_gave_way_to_a_late_one_is_no_failure():
    bridges = spawning.SpawnedBridges()
    gave_way = subprocess.Popen([sys.executable, "-c", "raise SystemExit(2)"])
    bridges.processes.append(gave_way)
    bridges.robots.append(0)
    try:
        gave_way.wait(timeout=30)
        bridges.check(lambda: {0})  # robot 0 has its bridge: the one that rejoined late
        with pytest.raises(ConnectionError, match="a reference bridge ended with status 2"):
            bridges.check(set)
    finally:
        bridges.close()
