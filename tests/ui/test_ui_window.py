"""The main window builds offscreen and its panels show what the stream says."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drone_link.messages import DepthImage, DroneStatus, Estimate, FlightMode, Health, Obstacle
from drone_link.vehicle.camera_model import CameraModel, CameraMount
from drone_link.vehicle.info import camera_info
from station.processes.haptic_client import HapticUpdate
from station.processes.haptic_ipc import LoopStatus
from station.window.camera_projection import project_points_H
from station.window.depth_colormap import depth_index_table
from station.window.session_actions import HapticPoller
from ui.camera_view import UNDESCRIBED_DEPTH_RANGE_M, depth_palette
from ui.plots import LIVE_PLOT_HZ, peak_decimate

pytestmark = pytest.mark.gui


def test_window_builds_and_waits_for_the_drone(make_window) -> None:
    window = make_window()
    assert window.isVisible()
    assert "operator station" in window.windowTitle()
    assert window.banner.isVisible() and window.banner.text() == "WAITING FOR THE DRONE"
    assert window.camera.age_label.text() == "no frame yet"
    assert window.camera.stale_badge.isVisible()
    assert window.training is None
    # The camera view is the largest panel.
    assert window.camera.width() > window.plots.width() > 0


def test_panels_follow_the_stream(make_window, feed, synthetic_items, clock) -> None:
    window = make_window()
    feed(window, synthetic_items)
    model = window.bridge.model
    assert not window.banner.isVisible()
    assert "CONNECTED" in window.status.link_label.text()
    assert "flying" in window.status.mode_label.text()
    assert "est 100  truth 100  obs 30  yaw 100  cmd 100 Hz" in window.status.rates_label.text()
    assert window.haptic.deadman_label.text() == "DEAD-MAN held"
    assert window.haptic.position_label.text().startswith("p_D [mm]:")

    # Camera: the newest depth frame through the 65536-entry table of the palette (the stream
    # does not describe its camera: the placeholder range).
    depth = model.depth
    assert depth is not None and depth.t == 3.0
    lo_m, hi_m = UNDESCRIBED_DEPTH_RANGE_M
    table = depth_palette()[depth_index_table(lo_m * 1e3, hi_m * 1e3)]
    np.testing.assert_array_equal(window.camera.image.buffer, table[depth.depth_mm])
    assert window.camera.age_label.text() == "age 0 ms"
    assert not window.camera.stale_badge.isVisible()

    # Obstacle minima drawn where the projection puts them (pixel centres at +0.5).
    obstacle, estimate = model.obstacle, model.estimate
    uv, visible = project_points_H(
        np.asarray(obstacle.points), estimate.roll, estimate.pitch, window.camera.camera_geometry
    )
    x, y = window.camera.minima.getData()
    np.testing.assert_allclose(np.column_stack([x, y]), uv[visible] + 0.5)

    # Plots: each curve holds the last window of its series, the x range ends at drone time.
    t_est, v_est = model.v_est.since(3.0 - window.plots.window_s)
    curve, name, column = window.plots.curves[0][0]
    assert (name, column) == ("v_est", 0)
    t_curve, y_curve = curve.getData()
    np.testing.assert_array_equal(t_curve, t_est)
    np.testing.assert_array_equal(y_curve, v_est[:, 0])
    x_range = window.plots.plots[0].vb.viewRange()[0]
    assert x_range == pytest.approx([3.0 - window.plots.window_s, 3.0])


def test_the_plots_redraw_at_their_rate_and_catch_up_with_what_they_skipped(
    make_window, feed, clock
) -> None:
    window = make_window()
    window.plots.max_hz = LIVE_PLOT_HZ  # the fixture's windows redraw on every tick
    camera_frames, drawn = 0, window.plots.redraws
    for k in range(90):  # 3 s of 30 Hz ticks, new telemetry and a new frame on each
        depth = DepthImage(t=k / 30.0, depth_mm=np.full((120, 160), 1000 + k, np.uint16))
        feed(window, [Estimate(t=k / 30.0, v=(0.01 * k, 0.0, 0.0)), depth])
        camera_frames += int(window.camera.image.buffer[0, 0] != 0)
        clock.now += 1.0 / 30.0
    assert window.plots.redraws - drawn == pytest.approx(3 * LIVE_PLOT_HZ, abs=1)
    assert camera_frames == 90  # the camera keeps the bridge's rate
    drawn = window.plots.redraws
    feed(window, [Estimate(t=3.0, v=(0.9, 0.0, 0.0))])  # due or not, it must appear
    clock.now += 1.0 / 30.0
    feed(window, [])
    assert window.plots.redraws == drawn + 1
    t_curve, v_curve = window.plots.curves[0][0][0].getData()
    assert (t_curve[-1], v_curve[-1]) == (3.0, 0.9)
    assert window.plots.plots[0].vb.viewRange()[0][1] == pytest.approx(3.0)


def test_colour_toggle_shows_the_colour_frame(make_window, feed, synthetic_items, qtbot) -> None:
    window = make_window()
    feed(window, synthetic_items)
    window.camera.colour_toggle.setChecked(True)
    window.bridge.tick()
    np.testing.assert_array_equal(window.camera.image.buffer, window.bridge.model.color.rgb)


def test_link_lost_and_stale_frame_show_at_a_glance(
    make_window, feed, synthetic_items, clock
) -> None:
    window = make_window()
    feed(window, synthetic_items)
    assert not window.banner.isVisible()
    clock.now += 1.2  # the stream stops: nothing arrives for 1.2 s of station time
    window.bridge.tick()
    assert window.banner.isVisible()
    assert window.banner.text() == "LINK LOST — no telemetry for 1.2 s"
    assert "#c62828" in window.banner.styleSheet()  # red
    assert "LOST" in window.status.link_label.text()
    assert "(last known)" in window.status.mode_label.text()
    assert window.status.rates_label.text() == "–"
    assert "link lost" in window.status_link.text()
    assert window.camera.stale_badge.isVisible()
    assert "STALE" in window.status_frame.text()
    # Telemetry again: the banner goes.
    feed(window, [Estimate(t=3.5)])
    assert not window.banner.isVisible()


def test_degraded_estimator_and_refused_request_are_visible(make_window, feed) -> None:
    window = make_window()
    status = DroneStatus(
        t=1.0,
        mode=FlightMode.LANDED,
        health=Health.DEGRADED,
        collisions=2,
        detail="take-off refused",
    )
    feed(window, [status])
    assert "degraded" in window.status.health_label.text()
    assert "#ef6c00" in window.status.health_label.text()
    assert window.status.collisions_label.text() == "2"
    assert window.status.detail_label.text() == "take-off refused"


def test_minima_without_geometry_are_counted_not_drawn(make_window, feed) -> None:
    window = make_window()
    window.camera.camera_geometry = None
    items = [
        Estimate(t=1.0),
        Obstacle(t=1.0, points=((1.0, 0.5, 0.2), (0.9, 0.4, 0.1))),
        DepthImage(t=1.0, depth_mm=np.full((120, 160), 1500, np.uint16)),
    ]
    feed(window, items)
    assert window.camera.minima_label.text() == "2 minima (no camera geometry)"
    assert len(window.camera.minima.getData()[0]) == 0


def test_minima_are_not_drawn_on_a_frame_of_another_size(make_window, feed) -> None:
    window = make_window()  # geometry 160×120
    items = [
        Estimate(t=1.0),
        Obstacle(t=1.0, points=((1.0, 0.5, 0.2),)),
        DepthImage(t=1.0, depth_mm=np.full((240, 320), 1500, np.uint16)),
    ]
    feed(window, items)
    assert window.camera.minima_label.text() == "1 minima (geometry is 160×120)"
    assert len(window.camera.minima.getData()[0]) == 0


def test_non_finite_telemetry_does_not_break_the_display(
    make_window, feed, synthetic_items
) -> None:
    window = make_window()
    feed(window, synthetic_items)
    y_before = window.plots.plots[0].vb.viewRange()[1]
    nan, inf = float("nan"), float("inf")
    feed(window, [Estimate(t=3.01, v=(nan, inf, -inf), roll=nan, pitch=nan)])
    assert window.plots.plots[0].vb.viewRange()[1] == pytest.approx(y_before)
    t_curve, _ = window.plots.curves[0][0][0].getData()
    assert t_curve[-1] == pytest.approx(3.01)
    feed(window, [Obstacle(t=3.02, points=((1.0, 0.2, 0.1),))])  # projected with NaN roll/pitch
    assert len(window.camera.minima.getData()[0]) == 0


def _loop_status(**changes) -> LoopStatus:
    base = LoopStatus(
        t=1.0,
        cycles=10_000,
        rate_hz=1000.2,
        p50_s=1e-3,
        p99_s=1.01e-3,
        p999_s=1.06e-3,
        max_s=2.1e-3,
        gaps=0,
        overruns=0,
        deadman=False,
        forces_on=True,
        link_lost=False,
        estimate_age_s=0.01,
        realtime=True,
        cpu=1,
    )
    return dataclasses.replace(base, **changes)


class _StatusOnly:
    """A haptic client whose polls carry one loop status each."""

    def __init__(self, statuses: list[LoopStatus]) -> None:
        self.statuses = statuses

    def poll(self, newest_state_only: bool = False) -> HapticUpdate:
        return HapticUpdate(status=self.statuses.pop(0))


def test_the_haptic_loop_health_is_shown_and_turns_amber_when_it_is_not_real_time(
    make_window,
) -> None:
    window = make_window()
    label = window.haptic.loop_label
    assert label.text() == "loop: –"
    poller = HapticPoller(
        _StatusOnly([_loop_status(), _loop_status(realtime=False, cpu=None, p999_s=6.2e-3)])
    )
    poller(window.bridge.inbox)
    window.bridge.tick()
    assert label.text() == "loop 1000 Hz · p99.9 1.06 ms · 0 > 5 ms · real-time, CPU 1"
    assert "#ffb300" not in label.styleSheet()
    poller(window.bridge.inbox)
    window.bridge.tick()
    assert label.text() == "loop 1000 Hz · p99.9 6.20 ms · 0 > 5 ms · NOT real-time"
    assert "#ffb300" in label.styleSheet()


def test_the_camera_geometry_comes_from_the_drones_camera_info(make_window, feed) -> None:
    window = make_window()
    window.camera.camera_geometry = None  # nothing assumed about the vehicle
    feed(window, [Estimate(t=1.0)])
    assert "waiting for the drone's camera description" in window.status.link_label.text()
    mount = CameraMount(math.radians(-30.0), math.radians(10.0), 0.0, (0.1, 0.0, 0.0))
    model = CameraModel(
        "test camera", 160, 120, 150.0, 150.0, 79.5, 59.5, depth_min_m=0.3, depth_max_m=6.0
    )
    points = ((1.0, -0.4, 0.2), (1.2, -0.5, 0.1))
    items = [
        camera_info(1.0, model, mount),
        Estimate(t=1.1),
        Obstacle(t=1.1, points=points),
        DepthImage(t=1.1, depth_mm=np.full((120, 160), 1500, np.uint16)),
    ]
    feed(window, items)
    assert "waiting for" not in window.status.link_label.text()
    geometry = window.bridge.model.geometry
    assert math.degrees(geometry.heading_rad) == pytest.approx(-30.0)
    uv, visible = project_points_H(np.asarray(points), 0.0, 0.0, geometry)
    assert visible.any()
    x, y = window.camera.minima.getData()
    np.testing.assert_allclose(np.column_stack([x, y]), uv[visible] + 0.5)
    assert any("heading α = -30.0°" in e.text for e in window.bridge.model.log)
    # The depth colours span the camera's range, not a setting's.
    assert window.camera.colorbar.levels() == pytest.approx((0.3, 6.0))
    table = depth_palette()[depth_index_table(300.0, 6000.0)]
    np.testing.assert_array_equal(window.camera.image.buffer, table[items[-1].depth_mm])


@pytest.mark.parametrize(("n", "ds"), [(10, 1), (10, 3), (9, 3), (2000, 3), (2, 5)])
def test_peak_decimation_keeps_each_blocks_extremes_and_the_newest_samples(n, ds) -> None:
    rng = np.random.default_rng(n + ds)
    t, y = np.arange(n) * 0.01, rng.normal(size=n)
    y[n // 2] = np.nan
    t_out, y_out = peak_decimate(t, y, ds)
    want_t, want_y = [], []
    whole = (n - 1) // ds * ds if ds > 1 else 0  # whole blocks before the newest sample
    for start in range(0, whole, ds):  # by hand
        block = list(y[start : start + ds])
        low = high = block[0]
        for v in block:
            low = v if (math.isnan(v) or v < low) and not math.isnan(low) else low
            high = v if (math.isnan(v) or v > high) and not math.isnan(high) else high
        want_t += [t[start], t[start]]
        want_y += [low, high]
    want_t += list(t[whole:])
    want_y += list(y[whole:])
    np.testing.assert_array_equal(t_out, want_t)
    np.testing.assert_array_equal(y_out, want_y)
    assert t_out[-1] == t[-1]
