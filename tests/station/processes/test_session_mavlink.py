"""A training session via MAVLink: ``hapteleop fc-sim`` and the bridge ``hapteleop drone --fc``
to it as the session's children (the path of ``train --via mavlink`` and ``experiment --via
mavlink``); the station arms, takes off and flies through them, the recorder logs fc-sim's
truth paired with the bridge's estimates, and no child outlives the session."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pytest

from drone_link.flightlog import FlightLogReader
from drone_link.messages import (
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    ModeRequestKind,
    VehicleInfo,
)
from station.link_client import ClientConfig, LinkClient
from station.processes.drone_via import DroneVia
from station.processes.session import SessionConfig, StationSession, _bridge_args

pytestmark = pytest.mark.integration


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"
    except FileNotFoundError:
        return False


def _wait(predicate: Callable[[], bool], what: str, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def test_the_bridge_gets_the_vehicle_and_the_estimator_and_fc_sim_the_world() -> None:
    args = ("--vehicle", "quad250_d435", "--arena", "paper", "--seed", "3", "--start=-2,0,0")
    assert _bridge_args((*args, "--estimator", "paper")) == [
        "--vehicle",
        "quad250_d435",
        "--estimator",
        "paper",
    ]
    assert _bridge_args(("--arena", "paper")) == []


def test_a_session_via_mavlink_flies_fc_sim_through_the_bridge(tmp_path: Path) -> None:
    log = tmp_path / "flight.mcap"
    config = SessionConfig(
        training=True,
        via=DroneVia.MAVLINK,
        drone_args=("--arena", "paper", "--start=-2.0,0.0,0", "--seed", "0"),
        record=log,
        drone_timeout_s=120.0,
    )
    with StationSession(config) as session:
        pids = session.pids
        assert {"drone", "fc-sim", "haptic", "recorder"} <= set(pids)
        monitor = LinkClient(session.drone, config=ClientConfig(send_commands=False)).start()
        client = session.haptic_client()

        def mode() -> FlightMode | None:
            got = monitor.latest(DroneStatus.TOPIC)
            return None if got is None else got.message.mode

        def request_until(request: ModeRequestKind, reached: FlightMode) -> None:
            deadline = time.monotonic() + 120.0
            while mode() is not reached:
                assert time.monotonic() < deadline, f"never {reached}: {mode()}"
                client.request_mode(request)
                time.sleep(1.0)

        try:
            _wait(lambda: monitor.latest(VehicleInfo.TOPIC) is not None, "vehicle_info")
            info = monitor.latest(VehicleInfo.TOPIC)
            assert info is not None and info.message.backend == "mavlink-attitude"
            request_until(ModeRequestKind.ARM, FlightMode.ARMED)
            request_until(ModeRequestKind.TAKE_OFF, FlightMode.FLYING)
            t_flying = monitor.latest(DroneStatus.TOPIC).message.t
            _wait(lambda: monitor.latest(DroneStatus.TOPIC).message.t > t_flying + 2.0, "2 s")
        finally:
            client.close()
            monitor.stop()
    assert not any(_alive(pid) for pid in pids.values()), "a child outlived the session"

    # The truth (fc-sim's LOCAL_POSITION_NED at the IMU's rate) is stamped with the control
    # steps' times, so the evaluation (FlightScore: estimate and truth of the same time, the
    # estimate first) pairs nearly every estimate with one.
    estimates: set[float] = set()
    paired = 0
    flown = 0.0
    with FlightLogReader(log) as reader:
        for entry in reader.iter_messages([Estimate.TOPIC, GroundTruth.TOPIC]):
            m = entry.message
            if isinstance(m, Estimate) and m.t > t_flying:
                estimates.add(m.t)
            elif isinstance(m, GroundTruth) and m.t > t_flying:
                paired += m.t in estimates
                flown = max(flown, m.position[2])
    assert flown > 0.5  # it flew
    assert len(estimates) > 100 and paired > 0.8 * len(estimates), (paired, len(estimates))
