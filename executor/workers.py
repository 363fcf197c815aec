"""Jobs run side by side: this process and worker processes forked from it, each handed the
next job over its pipe when it is free (only job numbers and results cross), so a faster core
does more. A job whose worker died, raised or garbled its answer is run here; the results are
the same with any number of workers.

The workers are reaped on every way out (an exception, Ctrl-C: SIGTERM, then SIGKILL). The
signals are held back while one is forked; it resets the handlers it inherits (the CLI's
turn a signal into an exception, a traceback in a worker), ignores Ctrl-C (which reaches the
whole process group: the parent stops its workers), closes the pipe ends it inherits and dies
with its parent (``PR_SET_PDEATHSIG``). Only the standard library: a bridge may use it too.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import Connection
from typing import TypeVar

STOP_SECONDS = 5.0
"""How long a worker is given to end (told it has no more jobs, or SIGTERM) before the next
step: SIGTERM, then SIGKILL."""

T = TypeVar("T")


def worker_count(wanted: int | None, jobs: int) -> int:
    """Processes to run ``jobs`` jobs with: ``wanted``, else the cores this process may run
    on; never more than the jobs, one where forking is not at hand or not allowed."""
    if sys.platform != "linux" or "fork" not in multiprocessing.get_all_start_methods():
        return 1
    if multiprocessing.current_process().daemon:
        return 1  # a daemonic process (a pool's or a cluster's worker) may have no children
    return max(1, min(wanted or len(os.sched_getaffinity(0)), jobs))


def run_side_by_side(jobs: Sequence[Callable[[], T]], count: int) -> list[T | None]:
    """Each job's result, the jobs run by ``count`` workers: this process and others forked
    from it (they inherit the jobs; only job numbers and results cross a pipe). Each worker
    is handed the next job not yet taken when it is free, so a faster core does more of
    them. A job whose worker died or raised is run here; the workers are reaped on every
    way out."""
    results: list[T | None] = [None] * len(jobs)
    done = [False] * len(jobs)
    left = iter(range(len(jobs)))
    lock = threading.Lock()

    def take() -> int | None:
        with lock:
            return next(left, None)

    # Each worker with this side of its pipe, and the thread that serves it.
    workers: list[tuple[multiprocessing.process.BaseProcess, Connection]] = []
    servers: list[threading.Thread] = []

    def serve(connection: Connection) -> None:
        # Hands the worker its jobs one by one, reading each result as it comes.
        try:
            while (index := take()) is not None:
                connection.send(index)
                sent, result, ok = connection.recv()
                if ok:
                    results[sent], done[sent] = result, True
            connection.send(None)
        except Exception:  # the worker is gone (or garbled its answer): its job is done here
            return

    finished = False
    try:
        if count > 1:
            context = multiprocessing.get_context("fork")
            for _ in range(1, count):
                try:
                    here, there = context.Pipe()
                except OSError:  # no descriptors to be had: the others do the jobs
                    break
                # The ends of this side a worker inherits are closed in it: with them open,
                # a worker whose parent was killed would never see its pipe close.
                inherited = [*(connection for _, connection in workers), here]
                arguments = (jobs, there, inherited, os.getpid())
                worker = context.Process(target=_work, args=arguments, daemon=True)
                workers.append((worker, here))  # reaped even if it does not start
                try:
                    with _signals_held():
                        worker.start()
                except OSError:  # no process to be had (a limit): the others do the jobs
                    break
                finally:
                    there.close()
                servers.append(threading.Thread(target=serve, args=(here,), daemon=True))
                servers[-1].start()
        while (index := take()) is not None:
            results[index], done[index] = jobs[index](), True
        for server in servers:
            server.join()
        finished = True
    finally:
        for worker, _ in workers:
            _reap(worker, finished)
        for server in servers:
            server.join()
        for _, here in workers:
            here.close()
    for index, job in enumerate(jobs):
        if not done[index]:
            results[index] = job()
    return results


def _reap(worker: multiprocessing.process.BaseProcess, finished: bool) -> None:
    """Wait for ``worker`` to end (told it has no more jobs) or, where this process stops
    early, stop it; kill it where it does not stop."""
    if worker.pid is None:
        return  # never started
    if finished:
        worker.join(STOP_SECONDS)
    if worker.is_alive():
        worker.terminate()
        worker.join(STOP_SECONDS)
    if worker.is_alive():
        worker.kill()
        worker.join()


def _work(
    jobs: Sequence[Callable[[], object]],
    connection: Connection,
    inherited: Sequence[Connection],
    parent: int,
) -> None:
    """A worker: run the jobs it is handed and send each result (or that it failed)."""
    _plain_signals()
    for other in inherited:
        other.close()
    die_with_parent()
    if os.getppid() != parent:
        return  # the parent died before the worker could tie itself to it
    try:
        while (index := connection.recv()) is not None:
            try:
                connection.send((index, jobs[index](), True))
            except (EOFError, OSError):
                return  # the parent is gone or stopped listening: nothing left to do
            except Exception:  # the job or its result failed: the parent meets it itself
                connection.send((index, None, False))
    except (EOFError, OSError):
        pass
    finally:
        connection.close()


def _held() -> set[int]:
    """The signals held back around a fork: those this process handles in Python (the CLI's
    turn each into an exception) and the two that stop a run."""
    handled = set()
    for signum in signal.valid_signals():
        with contextlib.suppress(OSError, ValueError):
            if callable(signal.getsignal(signum)):
                handled.add(signum)
    return handled | {signal.SIGINT, signal.SIGTERM}


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Those signals held back while a worker is forked: until the worker has reset the
    handlers it inherits, a Ctrl-C would unwind it with a traceback; this process gets them
    right after, the worker never (a pending signal is not inherited)."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _held())
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _plain_signals() -> None:
    """In a worker: each signal does what it does by default (SIGTERM ends it, even where
    this process ignores it), for the handlers inherited from this process would unwind the
    worker with a traceback; but Ctrl-C, which reaches the whole process group, is ignored:
    the parent stops its workers itself. Then the signals held for the fork are let in."""
    held = _held()
    for signum in held:
        with contextlib.suppress(OSError, ValueError):
            signal.signal(signum, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, held)


def die_with_parent() -> None:
    """Have the kernel send SIGTERM to this process when its parent dies (Linux; for a
    worker, and for a viewer between fork and exec)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
