"""Spawned child processes of the station (haptic loop, recorder): start handshake, ordered
stop, signals and parent-death handling, shared by :mod:`station.processes.haptic_server` and
:mod:`station.processes.recorder_process`.

A child's entry point is ``target(config, ready_pipe, parent_pid)``: it calls
:func:`install_child_signals`, sends ``("ok", pid)`` or ``("error", text)`` on the pipe once
it runs, checks :class:`ParentWatch` in its loop and exits cleanly when its stop event is set.

Every child of the station is forked by :func:`launch` on one daemon thread that lives as long
as the process: Linux sends the parent-death signal (``PR_SET_PDEATHSIG``) when the *thread*
that forked the child ends, not the process, so a child forked on a short-lived thread (a
training reset) would be stopped as soon as that thread returned.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import queue
import signal
import sys
import threading
from collections.abc import Callable
from concurrent.futures import Future
from typing import TypeVar

from station.errors import StationError


class ChildProcessError(StationError):
    """A child process did not come up (its message says why)."""


T = TypeVar("T")


class _Launcher:
    """Runs the calls given to :meth:`run` on one daemon thread, started on first use."""

    def __init__(self) -> None:
        self._calls: queue.SimpleQueue[tuple[Future, Callable[[], object]]] = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def run(self, call: Callable[[], T]) -> T:
        if threading.current_thread() is self._thread:
            return call()
        with self._lock:
            if self._thread is None:
                self._thread = threading.Thread(
                    target=self._serve, name="child-launcher", daemon=True
                )
                self._thread.start()
        future: Future = Future()
        self._calls.put((future, call))
        return future.result()

    def _serve(self) -> None:
        while True:
            future, call = self._calls.get()
            if future.set_running_or_notify_cancel():
                try:
                    future.set_result(call())
                except BaseException as exc:  # handed to the caller's thread
                    future.set_exception(exc)


_LAUNCHER = _Launcher()
"""The process's one launcher thread (a daemon: it ends with the process, never before)."""


def launch(call: Callable[[], T]) -> T:
    """Run ``call`` (a fork: ``subprocess.Popen``, ``Process.start``) on the launcher thread,
    which lives as long as this process, and return its result or raise its exception."""
    return _LAUNCHER.run(call)


def install_child_signals(stop: threading.Event) -> None:
    """SIGTERM (and SIGHUP) set ``stop``; SIGINT is ignored (the parent stops its children in
    order); on Linux the process gets SIGTERM when its parent dies (``PR_SET_PDEATHSIG``)."""
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, lambda *_: stop.set())
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG


class ParentWatch:
    """True from :meth:`gone` once the parent process has exited (checked at most at 2 Hz)."""

    def __init__(self, parent_pid: int) -> None:
        self.parent_pid = parent_pid
        self._next = 0.0

    def gone(self, now: float) -> bool:
        """Whether the parent is gone (``now`` [s] rate-limits the check)."""
        if now < self._next:
            return False
        self._next = now + 0.5
        return os.getppid() != self.parent_pid


class ChildProcess:
    """A child spawned (``multiprocessing`` *spawn*) from ``target``; :meth:`start` waits for
    its report and raises :attr:`error` (a :class:`StationError`) when it does not come up."""

    error: type[StationError] = ChildProcessError
    what = "child process"

    def __init__(self, target: Callable[..., None], config: object, name: str) -> None:
        self.config = config
        self._target, self._name = target, name
        self._process: multiprocessing.process.BaseProcess | None = None
        self.ready_detail: object = None
        """What the child sent with its ``"ok"`` (its pid, and whatever else it reports)."""

    def start(self, timeout_s: float = 60.0):
        """Spawn the process and wait up to ``timeout_s`` for it to report ready (a spawned
        child imports numpy, ZeroMQ, … afresh: seconds of CPU, more than 20 s of wall time on
        two cores shared by a dozen busy processes)."""
        if self._process is not None:
            raise self.error(f"the {self.what} was already started")
        ctx = multiprocessing.get_context("spawn")
        ours, theirs = ctx.Pipe(duplex=False)
        self._process = ctx.Process(
            target=self._target, args=(self.config, theirs, os.getpid()), name=self._name
        )
        launch(self._process.start)
        theirs.close()
        if not ours.poll(timeout_s):
            self.stop()
            raise self.error(f"the {self.what} did not start within {timeout_s} s")
        try:
            status, detail = ours.recv()
        except EOFError:
            self._process.join(2.0)
            status, detail = "error", f"it exited with code {self._process.exitcode}"
        if status != "ok":
            self.stop()
            raise self.error(f"the {self.what} failed to start: {detail}")
        self.ready_detail = detail
        return self

    @property
    def pid(self) -> int | None:
        """Process id (None before :meth:`start`)."""
        return None if self._process is None else self._process.pid

    @property
    def sentinel(self) -> int | None:
        """A handle that becomes ready when the process ends (``multiprocessing.connection.
        wait``); None before :meth:`start`."""
        return None if self._process is None else self._process.sentinel

    def is_alive(self) -> bool:
        """True while the process runs."""
        return self._process is not None and self._process.is_alive()

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """SIGTERM, wait ``timeout_s`` for a clean exit, then SIGKILL; returns the exit code
        (idempotent; None if never started)."""
        proc = self._process
        if proc is None:
            return None
        if proc.is_alive():
            proc.terminate()
            proc.join(timeout_s)
        if proc.is_alive():
            proc.kill()
            proc.join(timeout_s)
        return proc.exitcode
