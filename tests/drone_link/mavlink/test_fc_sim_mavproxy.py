"""fc-sim checked by MAVProxy (ArduPilot's ground station, not written here; skipped without
``mavproxy.py``), twice: as a client of its own (heartbeat, the PX4 mode it decodes, arm, a
refused disarm in the air, take-off) and as the router between fc-sim and the bridge
``drone --fc``, as labs run it (``--out``), through which the station arms and flies."""

from __future__ import annotations

import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from fc_sim_helpers import REPO_ROOT, child_env, free_udp_port, running_fc_sim

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.messages import DroneStatus, FlightMode, ModeRequestKind
from station.link_client import ClientConfig, LinkClient

MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))
pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(
        not Path(MAVPROXY).exists(),
        reason="MAVProxy is not installed (pip install 'hapteleop[mavproxy]')",
    ),
]


class MavProxy:
    """A running ``mavproxy.py`` whose console lines are collected; commands on its stdin."""

    def __init__(self, process: subprocess.Popen[str]) -> None:
        self.process = process
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.append(line.rstrip())

    def send(self, command: str) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(command + "\n")
        self.process.stdin.flush()

    def wait_for(self, text: str, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not any(text in line for line in self.lines):
            assert time.monotonic() < deadline, f"MAVProxy never said {text!r}: {self.lines}"
            time.sleep(0.05)


@contextmanager
def running_mavproxy(tmp_path: Path, *args: str) -> Iterator[MavProxy]:
    """``mavproxy.py ARGS`` in ``tmp_path`` (its logs), its console on a pipe; killed on exit
    (it does not end on SIGTERM while its modules run)."""
    process = subprocess.Popen(
        [MAVPROXY, f"--state-basedir={tmp_path}", *args],
        cwd=tmp_path,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        yield MavProxy(process)
    finally:
        process.kill()
        process.wait(10)


def test_mavproxy_sees_a_px4_heartbeat_and_arms_and_takes_off(tmp_path: Path) -> None:
    with (
        running_fc_sim() as sim,
        running_mavproxy(tmp_path, f"--master=udpout:127.0.0.1:{sim.port}") as mavproxy,
    ):
        mavproxy.wait_for("Detected vehicle 1:1")
        mavproxy.wait_for("Mode MANUAL")  # PX4's custom mode, decoded by mavutil's px4 map
        mavproxy.send("arm throttle")
        mavproxy.wait_for("COMPONENT_ARM_DISARM: ACCEPTED")
        mavproxy.wait_for("ARMED")
        mavproxy.send("takeoff 1.0")
        mavproxy.wait_for("NAV_TAKEOFF: ACCEPTED")
        mavproxy.wait_for("TAKEOFF>")  # its prompt: the mode of the heartbeat
        mavproxy.wait_for("Mode LOITER")  # PX4's HOLD after the take-off
        mavproxy.send("disarm")
        mavproxy.wait_for("COMPONENT_ARM_DISARM: DENIED")  # not in the air
        mavproxy.wait_for("Disarming denied: not landed")
        mavproxy.send("disarm force")
        mavproxy.wait_for("DISARMED")


def test_the_station_flies_fc_sim_through_mavproxy_routing_to_the_bridge(tmp_path: Path) -> None:
    out_port = free_udp_port()
    with (
        running_fc_sim("--start=-2.0,0.0,0") as sim,
        running_mavproxy(
            tmp_path,
            f"--master=udpout:127.0.0.1:{sim.port}",
            f"--out=udpin:127.0.0.1:{out_port}",
            "--non-interactive",
        ) as mavproxy,
    ):
        mavproxy.wait_for("Detected vehicle 1:1")
        link_port = free_port_pair()
        drone = subprocess.Popen(
            [
                sys.executable, "-m", "station.cli", "drone",
                "--fc", f"mavlink:udpout:127.0.0.1:{out_port}", "--camera", f"sim:{sim.camera}",
                "--bind", f"tcp://127.0.0.1:{link_port}",
            ],
            cwd=REPO_ROOT,
            env=child_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )  # fmt: skip
        try:
            endpoints = Endpoints(port=link_port)
            with (
                LinkClient(endpoints, config=ClientConfig(send_commands=False)) as monitor,
                LinkClient(endpoints) as station,
            ):
                reasons: set[str] = set()

                def fly_until(request: ModeRequestKind, mode: FlightMode) -> None:
                    deadline = time.monotonic() + 120.0
                    next_request = 0.0
                    while True:
                        got = monitor.latest(DroneStatus.TOPIC)
                        if got is not None:
                            reasons.add(got.message.reason)
                            if got.message.mode is mode:
                                return
                        assert time.monotonic() < deadline, f"never {mode}: {got}"
                        if time.monotonic() >= next_request:
                            station.request_mode(request)
                            next_request = time.monotonic() + 1.0
                        time.sleep(0.02)

                fly_until(ModeRequestKind.ARM, FlightMode.ARMED)
                mavproxy.wait_for("ARMED")  # MAVProxy saw the board arm for the bridge
                fly_until(ModeRequestKind.TAKE_OFF, FlightMode.FLYING)
                mavproxy.wait_for("Mode OFFBOARD")
                # MAVProxy's own requests (data streams, parameters, FTP) are acked to it
                # through the same link: none became a refusal of ours
                assert not any("refused" in reason for reason in reasons), reasons
        finally:
            drone.terminate()
            _, err = drone.communicate(timeout=20)
        assert drone.returncode == 0, err.decode()
