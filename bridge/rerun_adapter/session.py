"""One Rerun recording per run, on the sinks the user asked for, and its orderly end.

Sinks, in any combination: a native viewer started here (``spawn``), a viewer already running
(``connect``), a headless gRPC server with the web viewer started here (``serve``), a file
(``save``). Viewers started here are the ``rerun`` binary itself, run with
``--bind 127.0.0.1``: the SDK's own ``spawn()`` and ``serve_grpc()`` listen on all interfaces.

What the session promises:

- the recording is an explicit ``RecordingStream(application_id="tilebots",
  recording_id=run_id)``, never the process-global one;
- a viewer that dies or goes away costs one warning (on stderr and in the recording's text log)
  and nothing else: the run goes on and the file sink is untouched;
- ``save`` writes ``NAME.partial.rrd`` next to the target and renames it to the target only when
  the command ends normally; an interrupted or failed command leaves ``NAME.partial.rrd`` (a
  valid recording of what was done, said on stderr), so a file under the requested name is
  always complete;
- every viewer process started here is stopped and reaped on every way out, Ctrl-C included;
  they are also asked (Linux: ``PR_SET_PDEATHSIG``) to die with this process.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import time
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rerun as rr
from tilebots.bridge.rerun_adapter import scene
from tilebots.bridge.rerun_adapter.execution import ExecutionLogger, ExecutionLogSettings
from tilebots.bridge.rerun_adapter.files import partial_path, saved_path
from tilebots.bridge.rerun_adapter.planning import PlanningLogger
from tilebots.executor.core.events import Event, Observer
from tilebots.executor.workers import die_with_parent
from tilebots.planner.problem import Problem
from tilebots.planner.termination import Progress

READY_TIMEOUT = 20.0
"""Seconds a viewer started here may take to accept connections."""

PROBE_EVERY = 1.0
"""Seconds between checks that the live viewers are still there."""


class ViewerError(RuntimeError):
    """A viewer could not be started (or exited before it listened)."""


def rerun_binary() -> str:
    """The ``rerun`` executable itself. The ``rerun`` script on PATH is a Python wrapper that
    runs it as a child, so killing the wrapper would orphan the viewer."""
    override = os.environ.get("RERUN_CLI_PATH")
    if override:
        return override
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or spec.origin is None:
        raise ViewerError("the rerun viewer (package rerun-sdk, module rerun_cli) is not installed")
    return str(Path(spec.origin).parent / "rerun")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def accepts(host: str, port: int, timeout: float = 0.2) -> bool:
    """Whether something accepts TCP connections on ``host:port``."""
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


def grpc_url(port: int) -> str:
    return f"rerun+http://127.0.0.1:{port}/proxy"


class ViewerProcess:
    """A ``rerun`` process started here, listening on 127.0.0.1 only; :meth:`stop` reaps it."""

    def __init__(self, arguments: list[str], port: int, web_port: int | None = None) -> None:
        self.port = port
        self.web_port = web_port
        self.url = grpc_url(port)
        # The viewer's own output, kept for the one line an early exit is explained with; it
        # lives as long as the process, so no `with` block fits.
        self._log = tempfile.TemporaryFile()  # noqa: SIM115
        self.process = subprocess.Popen(
            [rerun_binary(), *arguments],
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=self._log,
            # Its own session: the terminal's Ctrl-C reaches us, and we stop it in order.
            start_new_session=True,
            preexec_fn=die_with_parent if sys.platform.startswith("linux") else None,
        )

    @classmethod
    def native(cls, files: tuple[str, ...] = ()) -> ViewerProcess:
        """The native viewer, receiving on a free port (or showing ``files``)."""
        port = free_port()
        return cls([*files, "--bind", "127.0.0.1", "--port", str(port)], port)

    @classmethod
    def web(cls, port: int | None = None, web_port: int | None = None) -> ViewerProcess:
        """A headless gRPC server with the web viewer (``rerun --serve-web``)."""
        port, web_port = port or free_port(), web_port or free_port()
        arguments = ["--serve-web", "--bind", "127.0.0.1", "--port", str(port)]
        return cls([*arguments, "--web-viewer-port", str(web_port)], port, web_port)

    @property
    def web_url(self) -> str | None:
        if self.web_port is None:
            return None
        query = urllib.parse.quote(self.url, safe="")
        return f"http://127.0.0.1:{self.web_port}/?url={query}"

    def alive(self) -> bool:
        return self.process.poll() is None

    def wait_ready(self, timeout: float = READY_TIMEOUT) -> None:
        """Return once the viewer accepts connections; :class:`ViewerError` if it exits or
        the timeout passes first. Between attempts it waits on the process itself, so an
        early exit is seen at once."""
        deadline = time.monotonic() + timeout
        while not accepts("127.0.0.1", self.port):
            try:
                status = self.process.wait(timeout=0.05)
            except subprocess.TimeoutExpired:
                if time.monotonic() > deadline:
                    self.stop()
                    message = f"the viewer did not listen on {self.url} in {timeout:g} s"
                    raise ViewerError(message) from None
                continue
            raise ViewerError(f"the viewer exited with status {status}: {self.last_words()}")

    def last_words(self) -> str:
        self._log.seek(0)
        lines = [line for line in self._log.read().decode(errors="replace").splitlines() if line]
        return lines[-1].strip() if lines else "no output"

    def wait(self) -> int:
        return self.process.wait()

    def stop(self) -> None:
        """Stop the process (TERM, then KILL) and reap it; harmless if it already exited."""
        process = self.process
        if process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
        self._log.close()


@dataclass(frozen=True)
class SinkOptions:
    """The sinks of one run: ``spawn`` a native viewer, ``connect`` to the viewer at this URL,
    ``serve`` the web viewer, ``save`` to this ``.rrd`` path. None of them: no recording."""

    spawn: bool = False
    connect: str | None = None
    serve: bool = False
    save: str | None = None

    @property
    def wanted(self) -> bool:
        return self.spawn or self.serve or self.connect is not None or self.save is not None


def _warn(message: str) -> None:
    print(f"tilebots: warning: {message}", file=sys.stderr, flush=True)


class RecordingSession:
    """The recording of one run: :meth:`open` it (sinks and viewers), hand out guarded loggers,
    :meth:`close` it. Usable as a context manager (an exception closes it as incomplete)."""

    def __init__(
        self,
        options: SinkOptions,
        warn: Callable[[str], None] = _warn,
        say: Callable[[str], None] = print,
    ) -> None:
        self.run_id: str | None = None
        self.options = options
        self.warn = warn
        self.say = say
        self.recording: rr.RecordingStream | None = None
        self.viewers: list[ViewerProcess] = []
        self.lost = False
        self.broken = False
        self._planning: list[PlanningLogger] = []
        self._executing: list[ExecutionLogger] = []
        self._planned = False
        self._live: list[tuple[str, Callable[[], bool]]] = []
        self._next_probe = 0.0

    # -- opening ------------------------------------------------------------------------------

    def open(self, run_id: str) -> rr.RecordingStream:
        """The recording of run ``run_id``, opened on first use (viewers started and ready,
        sinks attached); the recording id is the run id."""
        if self.recording is not None:
            return self.recording
        self.run_id = run_id
        options = self.options
        try:
            if options.spawn:
                self.viewers.append(ViewerProcess.native())
            if options.serve:
                self.viewers.append(ViewerProcess.web())
            for viewer in self.viewers:
                viewer.wait_ready()
        except BaseException:
            self._stop_viewers()
            raise
        sinks: list[Any] = []
        if options.save is not None:
            sinks.append(rr.FileSink(partial_path(saved_path(options.save))))
        for viewer in self.viewers:
            sinks.append(rr.GrpcSink(viewer.url))
            self._live.append((viewer.url, viewer.alive))
            if viewer.web_url is not None:
                self.say(f"web viewer: {viewer.web_url}")
        if options.connect is not None:
            address = urllib.parse.urlsplit(options.connect.replace("rerun+", "", 1))
            host, port = address.hostname or "127.0.0.1", address.port or 9876
            if accepts(host, port):
                sinks.append(rr.GrpcSink(options.connect))
                self._live.append((options.connect, lambda: accepts(host, port)))
            else:
                # A sink that never connects would only hold the end of the run up (its
                # retries); said once, and the run goes on without it.
                self.lost = True
                kept = f"; still saving to {options.save}" if options.save else ""
                self.warn(f"no Rerun viewer at {options.connect}: no live view{kept}")
        # With no sink left the stream is created disabled, so that nothing is buffered.
        recording = rr.RecordingStream(
            application_id=scene.APPLICATION_ID,
            recording_id=self.run_id,
            default_enabled=bool(sinks),
        )
        if sinks:
            recording.set_sinks(*sinks)
        self.recording = recording
        self._next_probe = time.monotonic() + PROBE_EVERY
        return recording

    # -- loggers ------------------------------------------------------------------------------

    def planning_progress(
        self, run_id: str, problem: Problem, planner: Any
    ) -> Callable[[Progress], None]:
        """A guarded :class:`PlanningLogger` for ``planner.solve(problem, ..., progress)``. A
        planner without a search tree (GLC, MWPMexpand, ...) gets the map and whatever progress
        it reports; the planning plots join the blueprint only for a tree."""
        logger = PlanningLogger(self.open(run_id), problem, planner)
        self._planning.append(logger)
        self._planned = self._planned or hasattr(planner, "tree")
        return self._guard(logger)

    def execution_observer(self, run_id: str) -> Observer:
        """A guarded :class:`ExecutionLogger`; the planning part (if any) is finished first."""
        recording = self.open(run_id)
        self._finish_planning()
        logger = ExecutionLogger(recording, ExecutionLogSettings(planning_plots=self._planned))
        self._executing.append(logger)
        return self._guard(logger)

    def _finish_planning(self) -> None:
        for logger in self._planning:
            self._guard(lambda _, done=logger.finish: done())(None)
        self._planning = []

    def _guard(self, logger: Callable[[Any], None]) -> Callable[[Any], None]:
        """``logger`` that can never take the run down: the first error it raises stops the
        logging with one warning; and a place to notice a viewer that went away."""

        def guarded(item: Event | Progress | None) -> None:
            if self.broken:
                return
            try:
                logger(item)
            except Exception as error:  # the run matters more than its picture
                self.broken = True
                self.warn(f"the Rerun logging failed ({error}); the run goes on without it")
                return
            self.check_live()

        return guarded

    def check_live(self, now: bool = False) -> None:
        """Warn once when a live viewer is gone (checked at most every ``PROBE_EVERY`` s,
        unless ``now``)."""
        if self.lost or not self._live or (time.monotonic() < self._next_probe and not now):
            return
        self._next_probe = time.monotonic() + PROBE_EVERY
        for url, alive in self._live:
            if not alive():
                self._lose(url)
                return

    def _lose(self, url: str) -> None:
        self.lost = True
        kept = f"; still saving to {self.options.save}" if self.options.save else ""
        text = f"the live view at {url} was lost; the run goes on{kept}"
        self.warn(text)
        if self.recording is not None and not self.broken:
            scene.log_text(self.recording, text, "WARN")

    # -- closing ------------------------------------------------------------------------------

    def close(self, complete: bool = True) -> None:
        """Flush and end the recording; put a complete ``--save`` file in place; keep viewers
        started here open until the user closes them (``complete`` only), then reap them."""
        try:
            if self.recording is not None:
                self._finish_planning()
                # Rows kept for the next batch (a stream that stopped without its end event).
                for logger in self._executing:
                    self._guard(lambda _, send=logger.send: send())(None)
                self.check_live(now=True)
                try:
                    self.recording.flush(timeout_sec=30.0)
                except RuntimeError:
                    # A severed gRPC sink fails the flush; the file sink is finished by the
                    # disconnect below all the same.
                    if not self.lost:
                        self._lose(" and ".join(url for url, _ in self._live))
                finally:
                    self.recording.disconnect()
                self._put_file(complete)
            if complete and self.viewers and any(v.alive() for v in self.viewers):
                self.say("tilebots: the viewer stays open; close it (or press Ctrl-C) to exit")
                try:
                    for viewer in self.viewers:
                        viewer.wait()
                except KeyboardInterrupt:
                    pass  # the run is done and saved: Ctrl-C here only closes the viewers
        finally:
            self._stop_viewers()

    def _put_file(self, complete: bool) -> None:
        save = self.options.save
        if save is None:
            return
        target = saved_path(save)
        partial = partial_path(target)
        if not partial.exists():
            return
        if complete:
            with contextlib.suppress(FileNotFoundError):
                # A replaced recording keeps its mode, as every output does (maps/atomic.py).
                os.chmod(partial, stat.S_IMODE(os.stat(target).st_mode))
            # On disk before it takes the name: the name then always holds a whole recording.
            descriptor = os.open(partial, os.O_RDONLY)
            try:
                os.fsync(descriptor)
            finally:
                os.close(descriptor)
            os.replace(partial, target)
        else:
            self.warn(f"the run did not end normally; what was recorded is in {partial}")

    def _stop_viewers(self) -> None:
        for viewer in self.viewers:
            viewer.stop()

    def __enter__(self) -> RecordingSession:
        return self

    def __exit__(self, kind: type[BaseException] | None, *_: object) -> None:
        self.close(complete=kind is None)
