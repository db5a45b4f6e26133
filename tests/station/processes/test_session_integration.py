"""The mock device drives the simulated drone through the link with force
feedback, and the recorder logs it. Processes: ``hapteleop drone --sim`` (oracle velocity
source), the haptic process (mock device + scripted hand), the recorder; this test is the GUI."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import FlightLogReader, LogEntry
from drone_link.flightlog.schemas import decode_haptic_batch
from drone_link.messages import (
    CameraInfo,
    DroneStatus,
    FlightMode,
    GroundTruth,
    HapticState,
    ModeRequest,
    ModeRequestKind,
    VehicleInfo,
)
from drone_link.vehicle.description import default_vehicle, vehicle_path
from drone_link.vehicle.info import CameraGeometry
from haptics.scripted_hand import HandWaypoint, ScriptedHand
from station.link_client import ClientConfig, LinkClient
from station.processes.haptic_client import HapticClient, HapticUpdate
from station.processes.haptic_ipc import LoopStatus
from station.processes.haptic_server import HapticOptions
from station.processes.session import SessionConfig, StationSession
from station.replay.replay_model import ReplayModel
from station.teleop.haptic_loop import HapticLoopConfig

pytestmark = pytest.mark.integration
START_YAW = math.radians(-45.0)  # nose 45° left of north: the camera (45° right) looks north
PUSH_S = 4.0
"""How long the hand pushes at least, in drone time [s]."""
PUSH_MAX_S = 20.0
"""How long it pushes at most [s of drone time] while the drone has not moved 0.5 m: a
starved haptic process delivers commands more than ``command_validity_s`` late, which the
drone does not act on (it hovers; seen at load 15 with two busy loops: 3 cm in 4 s)."""


def _collect(client: HapticClient, into: HapticUpdate) -> None:
    u = client.poll()
    into.states += u.states
    into.commands += u.commands
    into.cues += u.cues


def _push(
    monitor: LinkClient, client: HapticClient, into: HapticUpdate
) -> tuple[GroundTruth, GroundTruth, list[GroundTruth]]:
    """Start the hand script and collect the haptic updates for ``PUSH_S`` of drone time,
    longer (up to ``PUSH_MAX_S``) until the drone has moved 0.5 m; the ground truth at the
    start, at the end, and every one between. Bounded by the drone's clock, read from every
    message the monitor received (not the newest one when this process looks: on a loaded
    host it looked tens of seconds of drone time late, after the drone had flown on and
    landed); fails when the drone's
    clock stops for a minute of wall time or the drone leaves FLYING (with its reason, e.g.
    its watchdog landed when the haptic process was starved for 2 s).

    The start is read after the script started: read before it and before the discarding
    poll (tens of thousands of 1 kHz states from the take-off, decoded one by one), the
    drone's clock once ran past start + 4 s meanwhile and the push "ended" as it began."""
    client.poll(newest_state_only=True)  # the take-off's backlog: only the cues from here on
    client.start_script()
    monitor.drain()
    start = monitor.latest(GroundTruth.TOPIC).message
    truths: list[GroundTruth] = []
    moved = (start.t, time.monotonic())
    end: GroundTruth | None = None
    while end is None:
        for got in monitor.drain():
            m = got.message
            if end is None and isinstance(m, GroundTruth) and m.t > start.t:
                truths.append(m)
                far = math.dist(m.position[:2], start.position[:2]) > 0.5
                if m.t >= start.t + PUSH_MAX_S or (far and m.t >= start.t + PUSH_S):
                    end = m
            elif end is None and isinstance(m, DroneStatus):
                landed = m.mode is not FlightMode.FLYING
                assert not landed, f"{m.mode.value} while pushed: {m.reason}"
        if truths and truths[-1].t > moved[0]:
            moved = (truths[-1].t, time.monotonic())
        assert time.monotonic() - moved[1] < 60.0, f"the drone's clock stopped at {moved[0]} s"
        _collect(client, into)
        time.sleep(0.05)
    return start, end, truths


def _push_away() -> ScriptedHand:
    """Push the handle 40 mm away over 1 s and hold it: 0.35 m/s along the camera heading."""
    return ScriptedHand(
        [
            HandWaypoint(0.0, (0.0, 0.0, 0.0), buttons=1),
            HandWaypoint(1.0, (0.04, 0.0, 0.0), buttons=1),
            HandWaypoint(PUSH_S, (0.04, 0.0, 0.0), buttons=1),
        ]
    )


def _within_drone_time(monitor: LinkClient, predicate, drone_s: float, what: str) -> None:
    """Wait until ``predicate()``; fail once the drone's clock has run ``drone_s`` [s] past
    its time at the call (however slowly a loaded machine runs the simulator), or has not
    moved for a minute of wall time."""
    t_end = None
    moved = (-math.inf, time.monotonic())
    while not predicate():
        got = monitor.latest(DroneStatus.TOPIC)
        now = time.monotonic()
        if got is not None:
            t_end = got.message.t + drone_s if t_end is None else t_end
            assert got.message.t < t_end, f"no {what} within {drone_s} s of drone time"
            if got.message.t > moved[0]:
                moved = (got.message.t, now)
        assert now - moved[1] < 60.0, f"the drone's clock stopped while waiting for {what}"
        time.sleep(0.05)


def _adopted_alpha(client: HapticClient, monitor: LinkClient) -> float:
    """The camera heading α [rad] the haptic loop took from the drone's camera_info, once it
    has (no motion and no cue before: a push started earlier moves nothing)."""
    status: list[LoopStatus] = []

    def adopted() -> bool:
        update = client.poll()
        if update.status is not None:
            status.append(update.status)
        return bool(status) and status[-1].alpha_rad is not None

    # the drone describes its camera once a second of its time
    _within_drone_time(monitor, adopted, 3.0, "camera_info adopted by the loop")
    alpha = status[-1].alpha_rad
    assert alpha is not None
    return alpha


def _take_off(client: HapticClient, monitor: LinkClient) -> None:
    """Arm and take off through the haptic loop's link session; wait until flying (the
    take-off climbs for ≈ 2.5 s of drone time)."""

    def mode() -> FlightMode | None:
        r = monitor.latest(DroneStatus.TOPIC)
        return None if r is None else r.message.mode

    client.request_mode(ModeRequestKind.ARM)
    _within_drone_time(monitor, lambda: mode() is FlightMode.ARMED, 5.0, "ARMED")
    client.request_mode(ModeRequestKind.TAKE_OFF)
    _within_drone_time(monitor, lambda: mode() is FlightMode.FLYING, 10.0, "FLYING")


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"
    except FileNotFoundError:
        return False


def test_the_mock_device_flies_the_simulated_drone_with_force_feedback(tmp_path: Path) -> None:
    hand = _push_away()
    loop = HapticLoopConfig()
    log = tmp_path / "flight.mcap"
    config = SessionConfig(
        training=True,
        drone_args=("--velocity-source", "oracle", f"--start=-2.0,1.0,{math.degrees(START_YAW)}"),
        haptic=HapticOptions(loop=loop, scripted_hand=hand),
        record=log,
    )
    got = HapticUpdate()
    with StationSession(config) as session:
        pids = list(session.pids.values())
        assert len(pids) == 3
        monitor = LinkClient(session.drone, config=ClientConfig(send_commands=False)).start()
        client = session.haptic_client()
        try:
            _adopted_alpha(client, monitor)
            _take_off(client, monitor)
            start, end, truths = _push(monitor, client, got)
        finally:
            client.close()
            monitor.stop()
    assert not any(_alive(pid) for pid in pids), "a child process outlived the session"

    # The drone moved along the camera heading: north in W (NWU), heading ψ + α = 0 in NED.
    alpha = default_vehicle().mount.heading_rad  # what the simulated drone describes
    heading_W = START_YAW + alpha
    d = np.subtract(end.position[:2], start.position[:2])
    assert np.linalg.norm(d) > 0.5, d
    expected = np.array([math.cos(heading_W), -math.sin(heading_W)])  # NED yaw → NWU xy
    assert math.degrees(math.acos(np.dot(d, expected) / np.linalg.norm(d))) < 15.0, d
    fastest = max(truths, key=lambda m: math.hypot(m.v[0], m.v[1]))
    v_dir = math.atan2(fastest.v[1], fastest.v[0])  # in H: α to the right of the nose
    assert math.degrees(abs(v_dir - alpha)) < 20.0, fastest.v

    # Force feedback: while the drone accelerates it is slower than commanded and the cue
    # pushes the handle back toward the operator (x < 0), beyond the centring spring.
    t0 = got.cues[0]["t"]
    accelerating = [c for c in got.cues if 0.5 <= c["t"] - t0 <= 1.5]
    assert max(c["error_D"][0] for c in accelerating) > 0.005  # ≥ 0.05 m/s slower than c
    assert min(c["mismatch"][0] for c in accelerating) < -0.5  # ≥ 0.5 N push back
    slower = [c for c in got.cues if c["error_D"][0] > 0.005 and c["weight"] > 0.0]
    assert slower and all(c["mismatch"][0] < 0.0 for c in slower)
    pushed = [s for s in got.states if s.t - t0 > 0.5]
    assert np.mean([s.force[0] for s in pushed]) < np.mean([-20.0 * s.position[0] for s in pushed])
    assert max(c.v_des[0] for c in got.commands) > 0.15

    # The recorder's log: station and drone topics on one (the drone's) clock.
    with FlightLogReader(log) as reader:
        entries = list(reader.iter_messages())
        meta = reader.metadata()
    by_topic: dict[str, list[float]] = {}
    for e in entries:
        if e.topic == HapticState.TOPIC:  # batches of states
            by_topic.setdefault(e.topic, []).extend(s.t for s in decode_haptic_batch(e.raw))
        elif e.message is not None:  # /camera/calibration is Foxglove's, not a hapteleop type
            by_topic.setdefault(e.topic, []).append(e.message.t)
    for topic in ("/haptic/state", "/station/command", "/drone/estimate", "/drone/ground_truth"):
        assert len(by_topic.get(topic, ())) > 50, topic
    drone_span = (min(by_topic["/drone/estimate"]), max(by_topic["/drone/estimate"]))
    commands = by_topic["/station/command"]
    assert drone_span[0] - 1.0 < min(commands) and max(commands) < drone_span[1] + 1.0
    assert meta["recorder"]["time_base"] == "drone"
    assert "haptic_loop" in meta["session"]
    # The operator's requests, in order, each before the mode it asked for was reported.
    requests = [e.message for e in entries if e.topic == ModeRequest.TOPIC]
    assert [r.request for r in requests] == ["arm", "take_off"]
    first_flying = min(
        e.message.t for e in entries if e.topic == DroneStatus.TOPIC and e.message.mode == "flying"
    )
    # In log order, each before the mode it asked for; the recorder places station messages at
    # the drone time it had heard when they were stamped, so two requests within one telemetry
    # interval share a time.
    assert requests[0].t <= requests[1].t < first_flying


def test_the_station_maps_along_the_camera_heading_the_drone_describes(tmp_path: Path) -> None:
    # A vehicle whose camera looks 30° left (the simulator's default is 45° right): the station
    # must take α from the drone's /drone/camera_info, so a push "away" flies where it looks.
    data = json.loads(vehicle_path("mk_quadro").read_text())
    data["mount"]["yaw_deg"] = -30.0
    vehicle = tmp_path / "left_camera.json"
    vehicle.write_text(json.dumps(data))
    start_yaw = math.radians(30.0)  # nose 30° right of north: the camera looks north
    hand = _push_away()
    log = tmp_path / "flight.mcap"
    config = SessionConfig(
        training=True,
        drone_args=(
            "--vehicle",
            str(vehicle),
            "--velocity-source",
            "oracle",
            f"--start=-2.0,1.0,{math.degrees(start_yaw)}",
        ),
        haptic=HapticOptions(loop=HapticLoopConfig(), scripted_hand=hand),
        record=log,
    )
    got = HapticUpdate()
    with StationSession(config) as session:
        monitor = LinkClient(session.drone, config=ClientConfig(send_commands=False)).start()
        client = session.haptic_client()
        try:
            assert math.degrees(_adopted_alpha(client, monitor)) == pytest.approx(-30.0, abs=1e-6)
            _take_off(client, monitor)
            start, end, _ = _push(monitor, client, got)
        finally:
            client.close()
            monitor.stop()
    d = np.subtract(end.position[:2], start.position[:2])
    assert np.linalg.norm(d) > 0.5, d
    off_north = math.degrees(math.atan2(d[1], d[0]))  # NWU: north is +x
    assert abs(off_north) < 5.0, d
    t0 = got.cues[0]["t"]
    accelerating = [c for c in got.cues if 0.5 <= c["t"] - t0 <= 1.5]
    assert min(c["mismatch"][0] for c in accelerating) < -0.5  # the cue pushes back along it
    first: dict[str, LogEntry] = {}
    with FlightLogReader(log) as reader:
        for entry in reader.iter_messages():
            first.setdefault(entry.topic, entry)
    info = first[CameraInfo.TOPIC].message
    assert isinstance(info, CameraInfo)
    assert math.degrees(CameraGeometry.from_camera_info(info).heading_rad) == pytest.approx(-30.0)
    # Latched: the recorder, which connects after the drone started, has both descriptions
    # with the first drone messages it writes, not up to a second later.
    drone_start_ns = min(e.log_time_ns for e in first.values() if e.topic.startswith("/drone/"))
    for topic in (CameraInfo.TOPIC, VehicleInfo.TOPIC, "/camera/calibration"):
        assert first[topic].log_time_ns - drone_start_ns <= 50_000_000, topic
    with ReplayModel(log) as replay:  # replay draws with the log's own camera
        replay.seek(replay.start_s + 1.0)
        geometry = replay.telemetry.geometry
        assert replay.fallback_camera is None and geometry is not None
        assert math.degrees(geometry.heading_rad) == pytest.approx(-30.0)
