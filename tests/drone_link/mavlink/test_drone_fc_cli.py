"""``hapteleop drone --fc mavlink:URL --camera sim:ENDPOINT`` as a real process between
``hapteleop fc-sim`` and the station's link client: the station's requests reach the board,
the drone describes itself with its MAVLink backend, and when the station falls silent the
link watchdog lands the vehicle through the board, which ends disarmed."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable

import pytest
from fc_sim_helpers import REPO_ROOT, child_env, running_fc_sim

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.messages import (
    CameraInfo,
    Command,
    DroneStatus,
    FlightMode,
    GroundTruth,
    ModeRequestKind,
    VehicleInfo,
)
from station.link_client import ClientConfig, LinkClient

pytestmark = pytest.mark.integration


def _wait(predicate: Callable[[], bool], what: str, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _status(client: LinkClient) -> DroneStatus | None:
    got = client.latest(DroneStatus.TOPIC)
    return None if got is None else got.message


def _mode_is(client: LinkClient, mode: FlightMode) -> Callable[[], bool]:
    return lambda: (s := _status(client)) is not None and s.mode is mode


def _request_until(
    station: LinkClient, request: ModeRequestKind, reached: Callable[[], bool], what: str
) -> None:
    """Send ``request`` every 2 s until ``reached`` (the client drops a request it cannot
    send within a second, e.g. before its command socket connected on a loaded host)."""
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline:
        station.request_mode(request)
        try:
            _wait(reached, what, 2.0)
            return
        except AssertionError:
            continue
    raise AssertionError(f"timed out waiting for {what}")


def test_the_station_flies_fc_sim_through_drone_fc_and_the_watchdog_lands_it_through_the_board():
    with running_fc_sim("--start=-2.0,0.0,0") as sim:
        link_port = free_port_pair()
        drone = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "station.cli",
                "drone",
                "--fc",
                f"mavlink:udpout:127.0.0.1:{sim.port}",
                "--camera",
                f"sim:{sim.camera}",
                "--bind",
                f"tcp://127.0.0.1:{link_port}",
                "--fc-ground-truth",
            ],
            cwd=REPO_ROOT,
            env=child_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        endpoints = Endpoints(port=link_port)
        try:
            with LinkClient(endpoints, config=ClientConfig(send_commands=False)) as monitor:
                with LinkClient(endpoints) as station:
                    _wait(lambda: _status(monitor) is not None, "the first status")
                    _wait(lambda: monitor.latest(VehicleInfo.TOPIC) is not None, "vehicle_info")
                    info = monitor.latest(VehicleInfo.TOPIC)
                    assert info is not None and info.message.backend == "mavlink-attitude"
                    assert monitor.latest(CameraInfo.TOPIC) is not None
                    armed = _mode_is(monitor, FlightMode.ARMED)
                    _request_until(station, ModeRequestKind.ARM, armed, "armed")
                    taking_off = _mode_is(monitor, FlightMode.TAKING_OFF)
                    _request_until(station, ModeRequestKind.TAKE_OFF, taking_off, "take-off")
                    _wait(_mode_is(monitor, FlightMode.FLYING), "flying")
                    assert monitor.latest("/camera/depth") is not None
                    truth = monitor.latest(GroundTruth.TOPIC)
                    assert truth is not None and 0.7 <= truth.message.position[2] <= 1.3
                    for _ in range(50):
                        station.set_command(Command(t=0.0))
                        time.sleep(0.02)
                # the station is gone: hold, then land after 2 s, through the board
                _wait(_mode_is(monitor, FlightMode.LANDING), "landing", 30.0)
                assert _status(monitor).reason.startswith("link lost")
                _wait(_mode_is(monitor, FlightMode.LANDED), "touch-down", 60.0)
                _wait(  # by the bridge at touch-down, not by the board's failsafe
                    lambda: "Disarmed by external command" in _status(monitor).detail,
                    "the bridge disarming the board",
                    30.0,
                )
                truth = monitor.latest(GroundTruth.TOPIC)
                assert truth is not None and truth.message.position[2] < 0.2
        finally:
            drone.terminate()
            _, err = drone.communicate(timeout=20)
        assert drone.returncode == 0, err.decode()


@pytest.mark.parametrize(
    ("camera", "expected"),
    [
        (["--camera", "640x480"], "--camera 640x480 is a simulator resolution: with --fc give"),
        (["--camera", "sequence:/nonexistent"], "/nonexistent: not a directory"),
        (["--velocity-source", "oracle"], "--velocity-source oracle needs --sim"),
        (["--estimator", "paper-lead"], "--estimator paper-lead needs --sim"),
    ],
)
def test_drone_fc_takes_a_real_camera_source_and_refuses_what_it_cannot_fly(
    camera: list[str], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Real sources are opened with --fc (their stamps are mapped by TIMESYNC): a missing
    sequence folder fails when opened, one line; a resolution, the truth and the tracker lead
    (it needs the attitude loop's lag, which a board does not give) are refused."""
    from station.cli import main

    code = main(["drone", "--fc", "mavlink:udpout:127.0.0.1:9", *camera])
    err = capsys.readouterr().err
    assert code == 1 and expected in err and "Traceback" not in err, err
