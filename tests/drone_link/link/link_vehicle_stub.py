"""A small faithful stand-in vehicle for the link tests, and a script that serves it.

Kinematics: first-order velocity response v̇_H = (v_cmd − v_H)/τ, τ = 0.25 s, integrated at
100 Hz of its own clock up to the wall time of each poll; yaw integrates the yaw rate. The
mode machine follows the vehicle contract of :class:`drone_link.link.server.VehicleBackend`:
commands move it only while FLYING, ``land()`` and ``hold_hover()`` are no-ops when landed.

Run as a script (``python link_vehicle_stub.py --port P``) it serves the link until SIGTERM.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable

import numpy as np

from drone_link.frames import R_HW_from_yaw
from drone_link.link.endpoints import Endpoints
from drone_link.link.server import ServerConfig, serve_until_signal
from drone_link.messages import (
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    Message,
    ModeRequestKind,
    YawRate,
)

TAU_S = 0.25
STEP_S = 0.01
TAKEOFF_S = 0.3
LANDING_S = 0.3


class StubVehicle:
    """First-order velocity vehicle; ``clock`` [s] drives it (monotonic by default)."""

    def __init__(
        self,
        clock: Callable[[], float] = time.monotonic,
        *,
        frame_shape: tuple[int, int] | None = None,
        frame_hz: float = 30.0,
    ) -> None:
        self._clock = clock
        self._t = clock()
        self.t0 = self._t
        self.mode = FlightMode.LANDED
        self.v_H = np.zeros(3)
        self.p_W = np.zeros(3)
        self.yaw = 0.0
        self.v_cmd = np.zeros(3)
        self.yaw_rate_cmd = 0.0
        self.calls: list[str] = []
        self.call_t: list[float] = []
        """``clock`` time [s] of each entry of ``calls``: when the vehicle acted."""
        self.reason = ""
        self.autonomous_changes = 0
        self.commands: list[Command] = []
        self._mode_until = math.inf
        self._next_status = self._t
        self._frame_shape = frame_shape
        self._frame_period = 1.0 / frame_hz
        self._next_frame = self._t
        self._frames: list[DepthImage] = []

    def apply_command(self, command: Command) -> None:
        self.commands.append(command)
        if self.mode is FlightMode.FLYING:
            self.v_cmd = np.array(command.v_des)
            self.yaw_rate_cmd = command.yaw_rate

    def request_mode(self, request: ModeRequestKind) -> None:
        self._called(request.value)
        if request is ModeRequestKind.ARM and self.mode is FlightMode.LANDED:
            self.mode = FlightMode.ARMED
        elif request is ModeRequestKind.TAKE_OFF and self.mode is FlightMode.ARMED:
            self.mode, self._mode_until = FlightMode.TAKING_OFF, self._t + TAKEOFF_S
        elif request is ModeRequestKind.LAND:
            self._start_landing()
        elif request is ModeRequestKind.EMERGENCY_STOP:
            self.mode = FlightMode.EMERGENCY
            self._stop_motion()

    def hold_hover(self, reason: str) -> None:
        self._called("hold_hover")
        if self.mode is FlightMode.FLYING:
            self._autonomous(reason)
        self.v_cmd = np.zeros(3)
        self.yaw_rate_cmd = 0.0

    def land(self, reason: str) -> None:
        self._called("land")
        if self._start_landing():
            self._autonomous(reason)

    def _start_landing(self) -> bool:
        if self.mode not in (FlightMode.FLYING, FlightMode.TAKING_OFF):
            return False
        self.mode, self._mode_until = FlightMode.LANDING, self._t + LANDING_S
        self.v_cmd = np.zeros(3)
        self.yaw_rate_cmd = 0.0
        return True

    def _autonomous(self, reason: str) -> None:
        self.reason = reason
        self.autonomous_changes += 1

    def _called(self, name: str) -> None:
        self.calls.append(name)
        self.call_t.append(self._clock())

    def call_time(self, name: str) -> float:
        """``clock`` time [s] of the first call ``name``."""
        return self.call_t[self.calls.index(name)]

    def _stop_motion(self) -> None:
        self.v_cmd[:] = 0.0
        self.v_H[:] = 0.0
        self.yaw_rate_cmd = 0.0

    def _step(self, out: list[Message]) -> None:
        self._t += STEP_S
        if self._t >= self._mode_until:
            self._mode_until = math.inf
            if self.mode is FlightMode.TAKING_OFF:
                self.mode = FlightMode.FLYING
            elif self.mode is FlightMode.LANDING:
                self.mode = FlightMode.LANDED
                self._stop_motion()
        yaw_rate = self.yaw_rate_cmd if self.mode is FlightMode.FLYING else 0.0
        self.v_H += (self.v_cmd - self.v_H) * (STEP_S / TAU_S)
        self.yaw += yaw_rate * STEP_S
        self.p_W += STEP_S * (R_HW_from_yaw(self.yaw) @ self.v_H)
        t = self._t - self.t0
        v = tuple(float(x) for x in self.v_H)
        out.append(Estimate(t=t, v=v))
        out.append(YawRate(t=t, commanded=self.yaw_rate_cmd, measured=yaw_rate))
        out.append(GroundTruth(t=t, v=v, position=tuple(float(x) for x in self.p_W), yaw=self.yaw))
        if self._t >= self._next_status:
            self._next_status += 0.1
            out.append(
                DroneStatus(
                    t=t,
                    mode=self.mode,
                    reason=self.reason,
                    autonomous_changes=self.autonomous_changes,
                )
            )
        if self._frame_shape is not None and self._t >= self._next_frame:
            self._next_frame += self._frame_period
            depth = np.full(self._frame_shape, 1000 + int(t * 100) % 1000, dtype=np.uint16)
            depth[::7, ::5] = 0
            self._frames.append(DepthImage(t=t, depth_mm=depth))

    def poll_telemetry(self) -> list[Message]:
        out: list[Message] = []
        now = self._clock()
        while self._t + STEP_S <= now:
            self._step(out)
        return out

    def poll_frames(self) -> list[DepthImage]:
        frames, self._frames = self._frames, []
        return frames


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--frames", action="store_true", help="publish 480×640 depth at 30 Hz")
    parser.add_argument("--compress", action="store_true")
    args = parser.parse_args(argv)
    vehicle = StubVehicle(frame_shape=(480, 640) if args.frames else None)
    print("serving", flush=True)
    serve_until_signal(
        vehicle,
        Endpoints(port=args.port),
        config=ServerConfig(compress_depth=args.compress),
    )
    print("stopped", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
