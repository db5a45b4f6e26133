"""A camera description that changes in flight re-derives the haptic loop's α (eq. 9): the
haptic process, linked to a drone over the real link, maps along the new heading."""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from pathlib import Path

import pytest

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.server import LinkServer
from drone_link.messages import CameraInfo, Command, Estimate, Message, ModeRequestKind
from drone_link.vehicle.camera_model import CameraMount
from drone_link.vehicle.description import default_vehicle
from drone_link.vehicle.info import camera_info
from station.processes.haptic_client import HapticClient, HapticProcess
from station.processes.haptic_server import HapticOptions, HapticProcessConfig
from station.teleop.haptic_loop import HapticLoopConfig

pytestmark = pytest.mark.integration


class DescribingDrone:
    """A hovering drone that publishes its estimate and ``camera`` (swappable) at 20 Hz."""

    def __init__(self, camera: CameraInfo) -> None:
        self.camera = camera
        self._t0 = time.monotonic()
        self._next = 0.0

    def apply_command(self, command: Command) -> None:
        pass

    def request_mode(self, request: ModeRequestKind) -> None:
        pass

    def hold_hover(self, reason: str) -> None:
        pass

    def land(self, reason: str) -> None:
        pass

    def poll_telemetry(self) -> list[Message]:
        t = time.monotonic() - self._t0
        if t < self._next:
            return []
        self._next = t + 0.05
        return [Estimate(t=t), dataclasses.replace(self.camera, t=t)]

    def poll_frames(self) -> list:
        return []


def _camera(yaw_deg: float) -> CameraInfo:
    vehicle = default_vehicle()
    mount = CameraMount(math.radians(yaw_deg), 0.3, 0.0, vehicle.mount.p_QC_Q)
    return camera_info(0.0, vehicle.camera, mount)


def _wait_for_alpha(client: HapticClient, alpha_deg: float, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    seen = None
    while time.monotonic() < deadline:
        status = client.poll().status
        if status is not None:
            seen = status.alpha_rad
            if seen is not None and math.isclose(math.degrees(seen), alpha_deg, abs_tol=1e-6):
                return
        time.sleep(0.05)
    raise AssertionError(f"α stayed {seen} rad, expected {alpha_deg}°")


def test_a_changed_camera_description_rederives_the_heading(tmp_path: Path) -> None:
    drone = DescribingDrone(_camera(45.0))
    server = LinkServer(drone, Endpoints(port=free_port_pair()))
    stop = threading.Event()
    thread = threading.Thread(target=server.run, args=(stop,), daemon=True)
    thread.start()
    config = HapticProcessConfig(
        control_url=f"ipc://{tmp_path}/c",
        state_url=f"ipc://{tmp_path}/s",
        options=HapticOptions(loop=HapticLoopConfig()),  # α: from the drone
        link=server.endpoints,
    )
    proc = HapticProcess(config).start()
    client = HapticClient(config.control_url, config.state_url)
    try:
        _wait_for_alpha(client, 45.0)
        drone.camera = _camera(-30.0)  # the mount changed in flight
        _wait_for_alpha(client, -30.0)
    finally:
        client.close()
        proc.stop()
        stop.set()
        thread.join(5.0)
        server.close()
