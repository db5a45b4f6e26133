"""Replay draws with the camera the log itself describes (``/drone/camera_info``); a log
recorded before the drone described its camera falls back on its session metadata, and says
so."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import FlightLogWriter
from drone_link.messages import Estimate, Obstacle
from drone_link.vehicle.camera_model import CameraMount
from drone_link.vehicle.description import default_vehicle, load_vehicle
from drone_link.vehicle.info import camera_info
from station.replay.replay_model import ReplayConfig, ReplayModel
from station.window.telemetry_model import Level

WINDOW = ReplayConfig(window_s=2.0)


def _write(path: Path, described: bool, metadata: dict[str, str] | None = None) -> None:
    """4 s of estimates and obstacles; with the camera of quad250_d435, yawed 20° left, at
    1 Hz if ``described``."""
    vehicle = load_vehicle("quad250_d435")
    mount = CameraMount(math.radians(-20.0), 0.0, 0.0, (0.1, 0.0, 0.0))
    with FlightLogWriter(path, metadata=metadata or {}) as log:
        for k in range(400):
            t = k / 100.0
            if described and k % 100 == 0:
                log.write(camera_info(t, vehicle.camera, mount))
            log.write(Estimate(t=t))
            if k % 10 == 0:
                log.write(Obstacle(t=t, points=((1.0, -0.3, 0.1),)))


def _warnings(replay: ReplayModel) -> list[str]:
    return [e.text for e in replay.telemetry.log if e.level is Level.WARNING]


@pytest.mark.parametrize("at_s", [0.0, 0.5, 3.9, 1.2])
def test_the_geometry_and_depth_range_come_from_the_logs_camera_info(tmp_path, at_s) -> None:
    path = tmp_path / "f.mcap"
    _write(path, described=True)
    warned: list[str] = []
    with ReplayModel(path, WINDOW, warn=warned.append) as replay:
        replay.seek(at_s)
        model = replay.telemetry
        assert model.geometry is not None and model.camera_info is not None
        assert math.degrees(model.geometry.heading_rad) == pytest.approx(-20.0)
        k = model.geometry.intrinsics
        assert (k.width, k.height) == (640, 480)
        camera = load_vehicle("quad250_d435").camera
        assert (model.camera_info.depth_min_m, model.camera_info.depth_max_m) == (
            camera.depth_min_m,
            camera.depth_max_m,
        )
        assert replay.fallback_camera is None and warned == []


def test_a_log_without_camera_info_falls_back_on_its_metadata_with_a_note(tmp_path) -> None:
    path = tmp_path / "old.mcap"
    R_CQ = default_vehicle().mount.R_CQ
    metadata = {
        "camera": "160x120",
        "extrinsics_R_CQ": json.dumps(R_CQ.tolist()),
        "extrinsics_p_QC_Q": json.dumps([0.05, 0.0, 0.02]),
    }
    _write(path, described=False, metadata=metadata)
    warned: list[str] = []
    with ReplayModel(path, WINDOW, warn=warned.append) as replay:
        for at_s in (3.0, 0.5):  # each refill after a seek keeps it
            replay.seek(at_s)
            geometry = replay.telemetry.geometry
            assert geometry is not None
            np.testing.assert_allclose(geometry.R_CQ, R_CQ)
            np.testing.assert_allclose(geometry.p_QC_Q, (0.05, 0.0, 0.02))
            mk = default_vehicle().camera.resized(160, 120).intrinsics
            assert geometry.intrinsics == mk
        assert len(warned) == 1 and "no /drone/camera_info" in warned[0]
        assert sum("no /drone/camera_info" in w for w in _warnings(replay)) == 1


def test_a_log_without_any_camera_says_the_minima_are_not_drawn(tmp_path) -> None:
    path = tmp_path / "bare.mcap"
    _write(path, described=False)
    warned: list[str] = []
    with ReplayModel(path, WINDOW, warn=warned.append) as replay:
        replay.seek(2.0)
        assert replay.telemetry.geometry is None
    assert len(warned) == 1 and "minima not drawn" in warned[0]
