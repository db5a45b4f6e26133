"""A relay that puts delay, jitter and loss on a real drone link (training and tests).

It sits between the stations and the drone as a network would: it binds ``front`` (what the
stations connect to) and connects ``back`` (the drone's endpoints), and forwards every
ZeroMQ message unchanged, the station → drone stream through one
:class:`~drone_link.link.impairment.ImpairedQueue` and the drone → station stream through
another. Nothing is decoded, so the drone's guard and watchdog see exactly what a delayed
network would deliver. ``hapteleop drone --link-delay`` runs one in front of its server;
``fly --link-delay`` in front of the remote drone.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing.connection import Connection

import zmq

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.impairment import ImpairedQueue, RelayConfig
from drone_link.link.security import (
    ClientSecurity,
    ServerSecurity,
    apply_client,
    apply_server,
    start_authenticator,
)

_MAX_READ = 200
"""Most messages read from one socket per wake-up (the other direction is served between)."""


@dataclass
class RelayCounters:
    """Messages forwarded and lost per direction (mutable statistics)."""

    uplink_passed: int = 0
    uplink_lost: int = 0
    downlink_passed: int = 0
    downlink_lost: int = 0


class ImpairedRelay:
    """See the module docstring; :meth:`start` runs it in a thread, :meth:`stop` ends it.

    ``front_security`` secures the bound side (the stations connect with CURVE),
    ``back_security`` the connection to a drone that requires CURVE.
    """

    def __init__(
        self,
        front: Endpoints,
        back: Endpoints,
        config: RelayConfig,
        *,
        front_security: ServerSecurity | None = None,
        back_security: ClientSecurity | None = None,
    ) -> None:
        self.front, self.back, self.config = front, back, config
        self.counters = RelayCounters()
        self._stop = threading.Event()
        self._context = zmq.Context()
        self._auth = start_authenticator(self._context, front_security) if front_security else None
        try:
            self._front_pull = self._context.socket(zmq.PULL)
            self._front_pub = self._context.socket(zmq.PUB)
            self._back_push = self._context.socket(zmq.PUSH)
            self._back_sub = self._context.socket(zmq.SUB)
            for sock in (self._front_pull, self._front_pub, self._back_push, self._back_sub):
                sock.linger = 0
            for sock in (self._front_pull, self._front_pub):
                if front_security:
                    apply_server(sock, front_security)
            for sock in (self._back_push, self._back_sub):
                if back_security:
                    apply_client(sock, back_security)
            self._back_push.sndhwm = 1000
            self._back_sub.setsockopt(zmq.SUBSCRIBE, b"")
            self._front_pull.bind(front.command_url)
            self._front_pub.bind(front.telemetry_url)
            self._back_push.connect(back.command_url)
            self._back_sub.connect(back.telemetry_url)
        except zmq.ZMQError as exc:
            self.close()
            raise OSError(f"link relay cannot bind {front.host}:{front.port}/+1: {exc}") from exc
        self._thread: threading.Thread | None = None

    def start(self) -> ImpairedRelay:
        """Forward in a background thread until :meth:`stop`."""
        self._thread = threading.Thread(target=self.run, name="hapteleop-relay", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """End the thread and close the sockets (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        self.close()

    def close(self) -> None:
        """Close the sockets and the context (idempotent)."""
        if self._auth is not None:
            self._auth.stop()
            self._auth = None
        self._context.destroy(linger=0)

    def run(self, stop: threading.Event | None = None) -> None:
        """Forward until :meth:`stop`, or until ``stop`` is set (blocking)."""
        stop = self._stop if stop is None else stop
        up: ImpairedQueue[list[zmq.Frame]] = ImpairedQueue(self.config.uplink, self.config.seed)
        down_seed = None if self.config.seed is None else self.config.seed + 1
        down: ImpairedQueue[list[zmq.Frame]] = ImpairedQueue(self.config.downlink, down_seed)
        poller = zmq.Poller()
        poller.register(self._front_pull, zmq.POLLIN)
        poller.register(self._back_sub, zmq.POLLIN)
        while not stop.is_set():
            now = time.monotonic()
            wait_s = min(0.01, max(0.0, min(up.next_due(), down.next_due()) - now))
            events = dict(poller.poll(math.ceil(wait_s * 1e3)))
            now = time.monotonic()
            if self._front_pull in events:
                self._read(self._front_pull, up, now)
            if self._back_sub in events:
                self._read(self._back_sub, down, now)
            for frames in up.pop_due(now):
                try:
                    self._back_push.send_multipart(frames, zmq.NOBLOCK, copy=False)
                except zmq.Again:
                    up.lost += 1
            for frames in down.pop_due(now):
                self._front_pub.send_multipart(frames, copy=False)
            c = self.counters
            c.uplink_passed, c.uplink_lost = up.passed, up.lost
            c.downlink_passed, c.downlink_lost = down.passed, down.lost

    @staticmethod
    def _read(sock: zmq.Socket, queue: ImpairedQueue[list[zmq.Frame]], now: float) -> None:
        for _ in range(_MAX_READ):
            try:
                queue.push(sock.recv_multipart(zmq.NOBLOCK, copy=False), now)
            except zmq.Again:
                return


def _relay_child(
    args: tuple[Endpoints, Endpoints, RelayConfig, ServerSecurity | None, ClientSecurity | None],
    ready: Connection,
) -> None:
    """Entry point of :class:`RelayProcess`: SIGTERM stops it, SIGINT is left to the parent,
    and on Linux the parent's death sends SIGTERM (``PR_SET_PDEATHSIG``)."""
    if sys.platform == "linux":
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    front, back, config, front_security, back_security = args
    try:
        relay = ImpairedRelay(
            front, back, config, front_security=front_security, back_security=back_security
        )
    except OSError as exc:
        ready.send(("error", str(exc)))
        return
    ready.send(("ok", os.getpid()))
    try:
        relay.run(stop)
    finally:
        relay.close()


class RelayProcess:
    """An :class:`ImpairedRelay` in a process of its own (spawned), so that forwarding and
    its timing never compete for one interpreter with a simulator or a GUI."""

    def __init__(
        self,
        front: Endpoints,
        back: Endpoints,
        config: RelayConfig,
        *,
        front_security: ServerSecurity | None = None,
        back_security: ClientSecurity | None = None,
    ) -> None:
        self.front, self.back, self.config = front, back, config
        self._args = (front, back, config, front_security, back_security)
        self._process: multiprocessing.process.BaseProcess | None = None

    def start(self, timeout_s: float = 60.0) -> RelayProcess:
        """Start it; returns once its sockets are bound. OSError (one line) otherwise."""
        context = multiprocessing.get_context("spawn")
        parent, child = context.Pipe(duplex=False)
        self._process = context.Process(
            target=_relay_child, args=(self._args, child), name="hapteleop-relay", daemon=True
        )
        self._process.start()
        child.close()
        if not parent.poll(timeout_s):
            self.stop()
            raise OSError(f"the link relay did not start within {timeout_s:g} s")
        status, detail = parent.recv()
        if status != "ok":
            self.stop()
            raise OSError(f"link relay: {detail}")
        return self

    def stop(self) -> None:
        """SIGTERM, then SIGKILL after 5 s (idempotent)."""
        process, self._process = self._process, None
        if process is None:
            return
        if process.is_alive():
            process.terminate()
            process.join(5.0)
        if process.is_alive():
            process.kill()
            process.join(5.0)


@contextmanager
def impaired_front(
    public: Endpoints, config: RelayConfig | None, security: ServerSecurity | None
) -> Iterator[tuple[Endpoints, ServerSecurity | None]]:
    """The endpoints and security a drone's server should bind so that stations reach it on
    ``public`` through a relay process with ``config``: ``public`` itself without an
    impairment, else free loopback ports behind a relay that binds ``public`` (with
    ``security``)."""
    if config is None or (config.uplink.is_none and config.downlink.is_none):
        yield public, security
        return
    internal = Endpoints(port=free_port_pair())
    relay = RelayProcess(public, internal, config, front_security=security).start()
    try:
        yield internal, None
    finally:
        relay.stop()
