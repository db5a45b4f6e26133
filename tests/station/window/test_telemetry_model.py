"""The Qt-free telemetry model: ring buffers, message routing, link/frame staleness, log."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drone_link.link.link_delay import LinkDelay, LinkDelayEstimator
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    HapticState,
    Imu,
    ModeRequest,
    Obstacle,
    YawRate,
)
from drone_link.vehicle.description import default_vehicle
from drone_link.vehicle.info import camera_info
from station.window.ring_series import RingSeries
from station.window.telemetry_model import Level, LinkState, ModelConfig, TelemetryModel


@dataclass
class FakeLinkStats:
    link_lost: bool = False
    age_s: float = 0.01
    latency_p50_s: float = 0.002
    latency_p99_s: float = 0.004
    rates_hz: dict[str, float] = field(default_factory=dict)
    delay: LinkDelay = field(default_factory=lambda: LinkDelayEstimator().snapshot())
    uplink_loss: float = 0.0
    downlink_loss: float = 0.0
    drone: None = None


@settings(max_examples=60, deadline=None)
@given(
    capacity=st.integers(1, 9),
    steps=st.lists(st.floats(0.0, 0.3, allow_nan=False), min_size=0, max_size=40),
)
def test_ring_keeps_the_newest_samples_in_order(capacity: int, steps: list[float]) -> None:
    ring = RingSeries(capacity, 2)
    reference: list[tuple[float, float, float]] = []
    t = 0.0
    for i, dt in enumerate(steps):
        t += dt
        assert ring.append(t, (float(i), -float(i)))
        reference.append((t, float(i), -float(i)))
    t_view, y_view = ring.view()
    expected = np.array(reference[-capacity:]).reshape(-1, 3)
    np.testing.assert_array_equal(t_view, expected[:, 0])
    np.testing.assert_array_equal(y_view, expected[:, 1:])
    if reference:
        t_from = reference[len(reference) // 2][0]
        t_since, _ = ring.since(t_from)
        np.testing.assert_array_equal(t_since, expected[expected[:, 0] >= t_from, 0])


def test_ring_drops_late_samples_and_clears_on_a_clock_restart() -> None:
    ring = RingSeries(8, 1, restart_s=1.0)
    for t in (10.0, 10.1, 10.2):
        ring.append(t, (t,))
    assert not ring.append(10.15, (0.0,))  # late: dropped
    assert len(ring) == 3
    assert ring.append(0.5, (0.5,))  # a new simulation: the old samples go
    np.testing.assert_array_equal(ring.view()[0], [0.5])
    assert ring.t_last == 0.5


def test_ring_rate_of_a_100_hz_series() -> None:
    ring = RingSeries(1000, 1)
    for i in range(500):
        ring.append(i / 100.0, (0.0,))
    assert ring.rate_hz(2.0) == pytest.approx(100.0, abs=0.6)
    assert RingSeries(4, 1).rate_hz(2.0) == 0.0


def test_messages_land_in_their_series_on_the_drone_clock() -> None:
    model = TelemetryModel()
    model.ingest(Estimate(t=1.0, v=(0.1, 0.2, 0.3), roll=0.05), now_s=100.0)
    model.ingest(GroundTruth(t=1.0, v=(0.4, 0.5, 0.6)), now_s=100.0)
    model.ingest(Obstacle(t=1.01, v_obs=(-0.2, 0.0, 0.0), points=((1.0, 0.0, 0.0),)), 100.0)
    model.ingest(YawRate(t=1.02, commanded=0.3, measured=0.25), now_s=100.0)
    # The station's own command, on the station clock (t=5000), goes at the newest drone time.
    model.ingest(Command(t=5000.0, v_des=(0.7, 0.0, -0.1), yaw_rate=0.3), now_s=100.0)
    assert model.drone_time == 1.02
    np.testing.assert_array_equal(model.v_est.view()[1], [[0.1, 0.2, 0.3]])
    np.testing.assert_array_equal(model.v_gt.view()[1], [[0.4, 0.5, 0.6]])
    np.testing.assert_array_equal(model.v_obs.view()[1], [[-0.2, 0.0, 0.0]])
    np.testing.assert_array_equal(model.yaw_rate.view()[1], [[0.3, 0.25]])
    t_cmd, v_cmd = model.v_cmd.view()
    np.testing.assert_array_equal(t_cmd, [1.02])
    np.testing.assert_array_equal(v_cmd, [[0.7, 0.0, -0.1]])
    assert model.estimate is not None and model.estimate.roll == 0.05
    assert model.obstacle is not None and model.obstacle.points == ((1.0, 0.0, 0.0),)


def test_station_messages_do_not_keep_the_link_alive() -> None:
    model = TelemetryModel(ModelConfig(lost_after_s=0.5))
    assert model.link_state(0.0) is LinkState.WAITING
    model.ingest(HapticState(t=0.0), now_s=0.0)
    model.ingest(Command(t=0.0), now_s=0.0)
    assert model.link_state(0.1) is LinkState.WAITING
    model.ingest(Imu(t=3.0), now_s=1.0)
    assert model.link_state(1.2) is LinkState.CONNECTED
    assert model.link_state(1.51) is LinkState.LOST


def test_the_link_flag_overrides_fresh_messages() -> None:
    model = TelemetryModel()
    model.ingest(DroneStatus(t=1.0, mode=FlightMode.FLYING), now_s=10.0)
    model.set_link(FakeLinkStats(link_lost=True))
    assert model.link_state(10.0) is LinkState.LOST
    model.set_link(FakeLinkStats(link_lost=False))
    assert model.link_state(10.0) is LinkState.CONNECTED


def test_frame_age_on_the_drone_clock_and_staleness_on_the_station_clock() -> None:
    model = TelemetryModel(ModelConfig(stale_after_s=0.5))
    assert math.isnan(model.frame_age_s())
    assert model.frame_stale(0.0)
    depth = DepthImage(t=2.0, depth_mm=np.zeros((4, 4), np.uint16))
    model.ingest_frame(depth, now_s=50.0)
    model.ingest(Estimate(t=2.07), now_s=50.01)
    assert model.frame_age_s() == pytest.approx(0.07)
    assert not model.frame_stale(50.4)
    assert model.frame_stale(50.6)
    revision = model.frame_revision
    model.ingest_frame(ColorImage(t=2.1, rgb=np.zeros((4, 4, 3), np.uint8)), now_s=50.1)
    assert model.frame_revision == revision + 1
    assert model.depth is depth  # colour does not replace depth


def test_log_counts_repeats_and_unknown_messages_are_reported() -> None:
    model = TelemetryModel()
    for now in (1.0, 2.0, 3.0):
        model.report(Level.ERROR, "link down", now)
    model.report(Level.INFO, "arm requested", 4.0)
    assert [(e.text, e.count, e.t_s) for e in model.log] == [
        ("link down", 3, 3.0),
        ("arm requested", 1, 4.0),
    ]
    model.ingest(object(), now_s=5.0)  # type: ignore[arg-type]
    assert model.log[-1].level is Level.WARNING and "object" in model.log[-1].text


def test_reset_clears_data_but_keeps_the_log() -> None:
    model = TelemetryModel()
    model.ingest(Estimate(t=1.0), now_s=1.0)
    model.report(Level.INFO, "hello", 1.0)
    model.reset()
    assert len(model.v_est) == 0 and model.estimate is None
    assert model.link_state(1.0) is LinkState.WAITING
    assert [e.text for e in model.log] == ["hello"]


def test_logged_mode_requests_are_reported_once_at_their_time() -> None:
    m = TelemetryModel()
    take_off = ModeRequest(t=7.0, request="take_off")
    m.ingest(ModeRequest(t=6.0, request="arm"), now_s=6.0)
    m.ingest(take_off, now_s=7.0)
    assert m.drone_time == -math.inf  # station messages are not drone time
    m.reset()  # replay re-feeds its window after a seek
    m.ingest(take_off, now_s=7.0)
    lines = [(e.t_s, e.text) for e in m.log if e.text.startswith("operator")]
    assert lines == [(6.0, "operator: arm requested"), (7.0, "operator: take off requested")]


def test_each_autonomous_change_of_the_drone_is_logged_with_its_reason() -> None:
    """Regression: the drone landed mid-flight with no reason shown."""
    model = TelemetryModel()
    model.ingest(DroneStatus(t=1.0, mode=FlightMode.FLYING), now_s=10.0)
    hold = "watchdog hold: no valid command for 0.20 s (hovers after 0.2 s)"
    land = "link lost: no valid message from the station for 2.00 s (watchdog lands after 2 s)"
    for t, mode, reason, count in [
        (1.1, FlightMode.FLYING, hold, 1),
        (1.2, FlightMode.FLYING, hold, 1),  # repeated in every status: logged once
        (3.1, FlightMode.LANDING, land, 3),  # the status of change 2 was never seen
        (3.2, FlightMode.LANDING, land, 3),
    ]:
        status = DroneStatus(t=t, mode=mode, reason=reason, autonomous_changes=count)
        model.ingest(status, now_s=10.0 + t)
    warnings = [(e.t_s, e.text) for e in model.log if e.level is Level.WARNING]
    assert warnings == [(11.1, f"drone (flying): {hold}"), (13.1, f"drone (landing): {land}")]
    assert model.status.reason == land


def _camera_lines(model: TelemetryModel) -> list[tuple[Level, str]]:
    return [(e.level, e.text) for e in model.log if "camera" in e.text]


def test_a_changed_camera_description_is_shown_once_and_rederives_the_heading() -> None:
    vehicle = default_vehicle()
    first = camera_info(1.0, vehicle.camera, vehicle.mount)
    turned = dataclasses.replace(vehicle.mount, yaw_right_rad=math.radians(-30.0))
    model = TelemetryModel()
    for t in (1.0, 2.0, 3.0):  # the 1 Hz repetition
        model.ingest(dataclasses.replace(first, t=t), now_s=t)
    model.ingest(camera_info(4.0, vehicle.camera, turned), now_s=4.0)
    model.ingest(camera_info(5.0, vehicle.camera, turned), now_s=5.0)
    assert model.geometry is not None
    assert math.degrees(model.geometry.heading_rad) == pytest.approx(-30.0)
    lines = _camera_lines(model)
    assert [level for level, _ in lines] == [Level.INFO, Level.WARNING]
    assert "camera described" in lines[0][1] and "+45.0°" in lines[0][1]
    assert "camera description CHANGED" in lines[1][1] and "-30.0°" in lines[1][1]
    model.reset()  # replay re-feeds its window after a seek: nothing new to say
    model.ingest(camera_info(4.0, vehicle.camera, turned), now_s=4.0)
    assert _camera_lines(model) == lines and model.geometry is not None


def test_a_camera_description_that_describes_no_camera_is_refused_once() -> None:
    vehicle = default_vehicle()
    good = camera_info(1.0, vehicle.camera, vehicle.mount)
    model = TelemetryModel()
    model.ingest(good, now_s=1.0)
    for t in (2.0, 3.0):
        model.ingest(dataclasses.replace(good, t=t, depth_max_m=0.0), now_s=t)
    assert model.camera_info == good  # the valid one is kept
    refused = [text for level, text in _camera_lines(model) if level is Level.ERROR]
    assert len(refused) == 1 and "depth range" in refused[0]
