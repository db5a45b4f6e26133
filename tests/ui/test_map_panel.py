"""The arena map panel in the station and replay windows: what it draws, its rate limit, and
that refreshes reuse its items."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from drone_link.messages import Estimate, GroundTruth, Obstacle
from drone_link.sim.arena import load_arena
from station.replay.replay_model import ReplayConfig, ReplayModel
from station.testdata.synthetic_log import synthetic_flight, write_synthetic_log
from station.window.arena_map import arena_outlines, map_xy

pytestmark = pytest.mark.gui


def _xy(item) -> np.ndarray:
    x, y = item.getData()
    return np.stack([x, y], axis=-1) if x is not None else np.empty((0, 2))


def test_station_map_shows_the_arena_the_true_pose_path_and_fov(
    make_window, feed, synthetic_items, clock
) -> None:
    window = make_window(training=True)
    model = window.bridge.model
    model.arena_map.set_arena(load_arena("paper"))
    clock.now += 1.0  # past the rate limit of the window's first draw
    feed(window, synthetic_items)
    panel = window.map
    walls, boxes = arena_outlines(load_arena("paper"))
    np.testing.assert_array_equal(_xy(panel.walls), walls)
    np.testing.assert_array_equal(_xy(panel.boxes), boxes)
    assert "true pose" in panel.getPlotItem().titleLabel.text
    pose = model.arena_map.pose
    assert pose is not None
    truths = [m for m in synthetic_items if isinstance(m, GroundTruth)]
    assert (pose.x_W, pose.y_W) == (truths[-1].position[0], truths[-1].position[1])
    nose = _xy(panel.vehicle)[0]  # the glyph's nose is ahead of the vehicle along its yaw
    ahead_W = np.array([pose.x_W + math.cos(pose.yaw), pose.y_W - math.sin(pose.yaw)])
    centre = map_xy(np.array([pose.x_W, pose.y_W]))
    assert np.linalg.norm(nose - map_xy(ahead_W)) < np.linalg.norm(centre - map_xy(ahead_W))
    np.testing.assert_array_equal(_xy(panel.path), model.arena_map.path_xy())
    assert len(_xy(panel.path)) > 10
    wedge = np.array([(q.x(), q.y()) for q in panel.fov.polygon()])
    np.testing.assert_allclose(wedge[0], centre)  # the wedge starts at the vehicle
    assert len(wedge) > 3


def test_real_flight_map_is_dead_reckoned_and_says_it_drifts(make_window, feed, clock) -> None:
    window = make_window()
    clock.now += 1.0
    feed(window, [Estimate(t=0.1 * i, v=(1.0, 0.0, 0.0)) for i in range(11)])
    title = window.map.getPlotItem().titleLabel.text
    assert "DEAD-RECKONED" in title and "drifts" in title
    assert len(_xy(window.map.walls)) == 0  # no arena known
    np.testing.assert_allclose(_xy(window.map.path)[-1], [0.0, 1.0], atol=1e-9)  # 1 m north


def test_obstacle_points_and_v_obs_arrow_are_drawn_at_the_pose(make_window, feed, clock) -> None:
    window = make_window()
    clock.now += 1.0
    feed(
        window,
        [
            GroundTruth(t=1.0, position=(0.5, 0.0, 1.0), yaw=0.0),
            Obstacle(t=1.0, v_obs=(-0.3, 0.0, 0.0), points=((1.0, 0.2, 0.0), (1.1, -0.2, 0.0))),
        ],
    )
    m = window.bridge.model.arena_map
    np.testing.assert_array_equal(_xy(window.map.points), m.obstacle_points_xy())
    np.testing.assert_allclose(_xy(window.map.points)[0], [0.2, 1.5])  # 0.2 m right: east
    np.testing.assert_array_equal(_xy(window.map.v_obs), m.v_obs_arrow_xy())


def test_refresh_is_rate_limited_and_reuses_its_items(make_window, feed, clock) -> None:
    window = make_window()
    panel = window.map
    items = list(panel.getPlotItem().items)
    start = panel.redraws
    clock.now += 1.0
    for i in range(10):  # 10 changes within 45 ms of station time: one redraw
        feed(window, [GroundTruth(t=0.01 * i, position=(0.01 * i, 0.0, 1.0))])
        clock.now += 0.005
    assert panel.redraws - start == 1
    for i in range(10, 20):  # one change per 60 ms: a redraw each
        clock.now += 0.06
        feed(window, [GroundTruth(t=0.01 * i, position=(0.01 * i, 0.0, 1.0))])
    assert panel.redraws - start == 11
    clock.now += 1.0
    window.bridge.tick()  # nothing new: no redraw
    assert panel.redraws - start == 11
    assert list(panel.getPlotItem().items) == items


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("map_replay") / "flight.mcap"
    write_synthetic_log(path, synthetic_flight(4.0, np.random.default_rng(4), []))
    return path


def test_replay_window_map_shows_the_logged_truth_and_the_link_says_replay(qtbot, log) -> None:
    from ui.app import make_application
    from ui.replay_window import ReplayWindow

    make_application()
    replay = ReplayModel(log, ReplayConfig(window_s=2.0), clock=lambda: 0.0)
    wall = itertools.count(100.0, 1.0)  # a second per call: never rate-limited
    window = ReplayWindow(replay, clock=lambda: float(next(wall)), start_timer=False)
    qtbot.addWidget(window)
    window.seek(3.0)
    m = replay.telemetry.arena_map
    assert m.pose is not None and m.pose.t == pytest.approx(3.0, abs=0.05)
    assert "true pose" in window.map.getPlotItem().titleLabel.text
    np.testing.assert_array_equal(_xy(window.map.path), m.path_xy())
    assert "replay" in window.status.link_label.text()
    assert "CONNECTED" not in window.status.link_label.text()


def test_replay_cli_screenshots_the_map_panel(log: Path, tmp_path: Path, monkeypatch) -> None:
    import cv2

    from station.cli import main

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    out = tmp_path / "map.png"
    argv = ["replay", str(log), "--at", "3", "--screenshot", str(out), "--panel", "map"]
    assert main([*argv, "--quiet"]) == 0
    height, width = cv2.imread(str(out)).shape[:2]
    assert 0 < width < 1600 and 0 < height < 1000  # the panel, not the window
