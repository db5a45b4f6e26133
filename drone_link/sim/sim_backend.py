"""The simulated drone behind the link: a :class:`~drone_link.link.server.VehicleBackend`.

The simulator runs in its own thread in steps of ``step_s`` simulated seconds, paced to the
wall clock (``realtime``) or as fast as it can. The link server's thread hands it commands and
mode requests and takes the telemetry and frames it produced; the two meet only under one
lock. Frames keep only the newest ``max_frames`` per poll (the station shows the newest).

In real-time mode the simulator measures how fast its clock runs against the wall clock over
windows of ``RATE_WINDOW_S`` and reports it in every :class:`~drone_link.messages.DroneStatus`
(``realtime_factor``): about 1.0 while it keeps up, less when the host is too slow for it.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections import deque
from collections.abc import Callable

from drone_link.control.flight_modes import FlightEvent
from drone_link.link.outbox import drain
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Message,
    ModeRequestKind,
)
from drone_link.sim.simulated_drone import SimulatedDrone

_EVENTS = {
    ModeRequestKind.ARM: FlightEvent.ARM,
    ModeRequestKind.TAKE_OFF: FlightEvent.TAKE_OFF,
    ModeRequestKind.LAND: FlightEvent.LAND,
    ModeRequestKind.EMERGENCY_STOP: FlightEvent.EMERGENCY_STOP,
}


RATE_WINDOW_S = 1.0
"""Wall-clock window [s] of the measured real-time factor."""


class SimBackend:
    """Runs ``drone`` in a thread and serves it to the link (``start``/``stop``)."""

    def __init__(
        self,
        drone: SimulatedDrone,
        *,
        realtime: bool = True,
        step_s: float = 0.01,
        max_frames: int = 4,
        max_telemetry: int = 20_000,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        """``clock`` [s] is the wall clock the simulator is paced to and measured against."""
        self.drone = drone
        self._clock = clock
        self.realtime = realtime
        self.step_s = step_s
        self._lock = threading.Lock()
        self._command = Command(t=0.0)
        self._events: list[tuple[FlightEvent, str | None]] = []
        """Flight-mode events for the next step, with the reason of an autonomous one."""
        self._telemetry: deque[Message] = deque(maxlen=max_telemetry)
        self._frames: deque[DepthImage | ColorImage] = deque(maxlen=2 * max_frames)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sim-drone", daemon=True)
        self.error: BaseException | None = None
        """The exception that stopped the simulator thread, if any."""
        self.realtime_factor = 1.0
        """Simulated over wall time in the last full window (real-time mode; else 1.0)."""

    def start(self) -> None:
        """Start the simulator thread."""
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the simulator thread and wait for it."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    def join(self) -> None:
        """Wait until the simulator thread ends (by :meth:`stop` or an error)."""
        self._thread.join()

    def apply_command(self, command: Command) -> None:
        """VehicleBackend: the operator's latest command."""
        with self._lock:
            self._command = command

    def request_mode(self, request: ModeRequestKind) -> None:
        """VehicleBackend: a mode request, applied at the next simulator step."""
        with self._lock:
            self._events.append((_EVENTS[request], None))

    def hold_hover(self, reason: str) -> None:
        """VehicleBackend watchdog: zero velocity and yaw rate (``reason`` into the status)."""
        with self._lock:
            self._command = Command(t=self._command.t)
            self._events.append((FlightEvent.HOLD, reason))

    def land(self, reason: str) -> None:
        """VehicleBackend watchdog: land (refused harmlessly when not flying)."""
        with self._lock:
            self._command = Command(t=self._command.t)
            self._events.append((FlightEvent.LAND, reason))

    def poll_telemetry(self) -> list[Message]:
        """VehicleBackend: small messages since the last call, oldest first."""
        return drain(self._lock, self._telemetry)

    def poll_frames(self) -> list[DepthImage | ColorImage]:
        """VehicleBackend: the newest frames since the last call, oldest first."""
        return drain(self._lock, self._frames)

    def _sink(self, msg: object) -> None:
        if isinstance(msg, DroneStatus):
            msg = dataclasses.replace(msg, realtime_factor=self.realtime_factor)
        if isinstance(msg, DepthImage | ColorImage):
            self._frames.append(msg)
        elif isinstance(msg, Message):
            self._telemetry.append(msg)

    def _run(self) -> None:
        drone = self.drone
        wall0 = self._clock()
        t_sim0 = drone.t
        window = (wall0, t_sim0)
        pending: list[object] = []
        try:
            while not self._stop.is_set():
                with self._lock:
                    events, self._events = self._events, []
                    command = self._command
                for event, reason in events:
                    drone.request(event, reason)
                drone.set_command(command)
                drone.advance_to(drone.t + self.step_s, pending.append)
                with self._lock:
                    for msg in pending:
                        self._sink(msg)
                pending.clear()
                if self.realtime:
                    now = self._clock()
                    if now - window[0] >= RATE_WINDOW_S:
                        self.realtime_factor = (drone.t - window[1]) / (now - window[0])
                        window = (now, drone.t)
                    lag = (drone.t - t_sim0) - (now - wall0)
                    if lag > 0.0:
                        self._stop.wait(lag)
        except BaseException as exc:  # reported by the owner (hapteleop drone), never lost
            self.error = exc
