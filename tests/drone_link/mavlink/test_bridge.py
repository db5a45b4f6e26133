"""The MAVLink bridge (:class:`MavlinkBackend`) against ``hapteleop fc-sim`` in its own process,
over real UDP MAVLink 2 and fc-sim's camera socket: the IMU stream the estimator gets, arming,
take-off into OFFBOARD on attitude set-points, flying a command, the emergency stop as a
forced disarm, a refused request's reason, and the board's silence. Flights are bounded in
board time; wall-clock limits are only generous timeouts."""

from __future__ import annotations

import math
import os
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
import pytest
from fc_sim_helpers import FcSimProcess, mavutil, running_fc_sim

from drone_link.camera.sim_socket import SimCameraSource
from drone_link.control.board_mode import BoardMode
from drone_link.mavlink.bridge import MavlinkBackend
from drone_link.mavlink.bridge_config import BridgeConfig, FcMode
from drone_link.mavlink.connection import COMPONENT_ONBOARD_COMPUTER, open_connection
from drone_link.messages import (
    Command,
    DroneStatus,
    FlightMode,
    GroundTruth,
    ModeRequestKind,
)
from drone_link.vehicle.description import load_vehicle

pytestmark = pytest.mark.integration

VEHICLE = load_vehicle("mk_quadro")
START = "--start=-2.0,0.0,0"
"""Facing north in the middle of the paper arena's south half: 1.7 m from the box's face."""


class Recorder:
    """Collects the backend's telemetry as the link server would poll it."""

    def __init__(self, backend: MavlinkBackend) -> None:
        self.backend = backend
        self.messages: list = []

    def poll(self) -> None:
        self.messages += self.backend.poll_telemetry()
        self.backend.poll_frames()

    def reasons(self, since: int = 0) -> set[str]:
        """Every reason the statuses have given (from message ``since`` on)."""
        return {m.reason for m in self.messages[since:] if isinstance(m, DroneStatus)}

    def last(self, kind: type):
        return next((m for m in reversed(self.messages) if isinstance(m, kind)), None)

    def wait(self, predicate: Callable[[], bool], timeout_s: float = 120.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.poll()
            if predicate():
                return
            time.sleep(0.02)
        raise AssertionError(f"timed out; last status {self.last(DroneStatus)}")

    def fly_for(self, board_s: float, command: Command) -> None:
        """Hold ``command`` (re-sent every 50 ms) for ``board_s`` seconds of board time."""
        t_end = self.backend._t + board_s
        while self.backend._t < t_end:
            self.backend.apply_command(command)
            self.poll()
            time.sleep(0.05)


@contextmanager
def bridge(fc_mode: FcMode = FcMode.ATTITUDE) -> Iterator[tuple[Recorder, FcSimProcess]]:
    """The bridge in this process against an fc-sim process (whose ``log`` is filled once the
    block ends)."""
    with running_fc_sim(START) as sim:
        connection = open_connection(
            f"udpout:127.0.0.1:{sim.port}", system=1, component=COMPONENT_ONBOARD_COMPUTER
        )
        camera = SimCameraSource(sim.camera, VEHICLE.camera)
        config = BridgeConfig(fc_mode=fc_mode, ground_truth_from_board=True)
        backend = MavlinkBackend(connection, VEHICLE, camera, config)
        backend.start()
        try:
            yield Recorder(backend), sim
        finally:
            backend.stop()
            connection.close()
            assert backend.error is None, backend.error


def _mode(rec: Recorder) -> FlightMode | None:
    status = rec.last(DroneStatus)
    return None if status is None else status.mode


def _take_off(rec: Recorder) -> None:
    b = rec.backend
    rec.wait(lambda: b.imu_stats.samples > 0 and b.board_mode is not None)
    b.request_mode(ModeRequestKind.ARM)
    rec.wait(lambda: b.modes.mode is FlightMode.ARMED and b.board_armed)
    b.request_mode(ModeRequestKind.TAKE_OFF)
    rec.wait(lambda: b.board_mode is BoardMode.OFFBOARD)
    rec.wait(lambda: b.modes.mode is FlightMode.FLYING)


@pytest.mark.parametrize("fc_mode", [FcMode.ATTITUDE, FcMode.VELOCITY])
def test_the_bridge_flies_fc_sim_on_its_own_estimate_and_stops_it_with_a_forced_disarm(fc_mode):
    with bridge(fc_mode) as (rec, sim):
        b = rec.backend
        _take_off(rec)
        stats = b.imu_stats
        assert stats.rate_hz >= 190.0, stats.rate_hz  # asked 250 Hz; fc-sim samples at 250 Hz
        start = rec.last(GroundTruth)
        assert 0.7 <= start.position[2] <= 1.3, start  # hovering at the take-off height
        rec.fly_for(1.5, Command(t=0.0, v_des=(0.2, 0.0, 0.0)))
        end = rec.last(GroundTruth)
        heading = start.yaw
        moved_W = np.subtract(end.position, start.position)
        # H's x is the nose's heading, W is NWU: a move along H x is (cos ψ, −sin ψ) in W
        along = moved_W[0] * math.cos(heading) - moved_W[1] * math.sin(heading)
        assert 0.1 <= along <= 0.9, moved_W  # 0.3 m asked; loose: a starved odometry under-reads
        assert abs(end.position[2] - start.position[2]) < 0.3
        b.request_mode(ModeRequestKind.EMERGENCY_STOP)
        rec.wait(lambda: not b.board_armed, timeout_s=30)
        assert b.modes.mode is FlightMode.EMERGENCY
        rec.wait(lambda: "(forced)" in rec.last(DroneStatus).detail, timeout_s=10)
        assert "collision" not in rec.last(DroneStatus).reason.lower()
    print(  # the figures of docs/real_vehicle.md (run with -s)
        f"\n{fc_mode.value}: IMU {stats.rate_hz:.0f} Hz over {stats.samples} samples, arrival "
        f"gaps p50 {1e3 * stats.gap_s(0.5):.1f} ms, p99 {1e3 * stats.gap_s(0.99):.1f} ms; "
        + sim.log.strip().rsplit("; ", 1)[-1]
    )


def test_a_board_refusal_comes_back_as_a_one_line_reason_and_board_silence_is_reported():
    with bridge() as (rec, sim):
        b = rec.backend
        rec.wait(lambda: b.board_mode is not None)
        offboard = mavutil.mavlink.MAV_CMD_DO_SET_MODE
        b._send_command(offboard, 1.0, 6.0, 0.0)  # OFFBOARD with no set-points: PX4 refuses
        expected = "board refused offboard: denied (Offboard denied: no set-points streaming)"
        rec.wait(lambda: expected in rec.reasons())  # a loaded host may add later reasons
        fc_sim = _fc_sim_pid(sim.port)
        rec.poll()
        since = len(rec.messages)
        os.kill(fc_sim, signal.SIGSTOP)
        try:
            t0 = time.monotonic()
            rec.wait(
                lambda: any(r.startswith("board link lost") for r in rec.reasons(since)),
                timeout_s=10,
            )
            assert 0.4 <= time.monotonic() - t0 <= 3.0  # 0.5 s after the last message heard
        finally:
            os.kill(fc_sim, signal.SIGCONT)
        rec.wait(lambda: "board link back" in rec.reasons(since), timeout_s=30)


def _fc_sim_pid(port: int) -> int:
    """The pid of the fc-sim process serving ``port``."""
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    args = f.read().split(b"\0")
            except OSError:
                continue
            if b"fc-sim" in args and f"udpin:127.0.0.1:{port}".encode() in args:
                return int(entry)
    raise AssertionError("fc-sim process not found")
