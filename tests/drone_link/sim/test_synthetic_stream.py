"""The synthetic stream used by the screenshot, the GUI benchmark and the GUI tests."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    GroundTruth,
    Obstacle,
)
from drone_link.sim.synthetic_stream import HandleGains, SyntheticConfig, SyntheticStream
from drone_link.vehicle.description import default_vehicle
from station.teleop.force_cue import ForceCueParams
from station.teleop.mapping import MappingParams

STATION_GAINS = HandleGains(
    MappingParams().k_v, MappingParams().k_psi, ForceCueParams().k_p_N_per_m
)
"""The station's own defaults place the synthetic handle."""


@pytest.fixture(scope="module")
def stream_items() -> list:
    stream = SyntheticStream(
        SyntheticConfig(STATION_GAINS, width=80, height=60, n_poses=3), np.random.default_rng(0)
    )
    return stream.until(1.0) + stream.until(2.0)


def test_rates_and_time_order(stream_items: list) -> None:
    def count(kind: type) -> int:
        return sum(isinstance(m, kind) for m in stream_items)

    assert count(Estimate) == count(GroundTruth) == count(Command) == 200
    assert count(DepthImage) == count(ColorImage) == count(Obstacle) == 60
    assert count(DroneStatus) == 20
    times = [m.t for m in stream_items]
    assert times == sorted(times) and times[-1] == 2.0


def test_velocity_is_the_derivative_of_the_path_along_the_heading(stream_items: list) -> None:
    truth = [m for m in stream_items if isinstance(m, GroundTruth)]
    t = np.array([m.t for m in truth])
    north = np.array([m.position[0] for m in truth])
    speed = np.hypot(*np.array([m.v[:2] for m in truth]).T)
    np.testing.assert_allclose(np.gradient(north, t)[5:-5], speed[5:-5], atol=2e-3)
    heading = [math.atan2(m.v[1], m.v[0]) for m in truth if abs(m.v[0]) > 1e-3]
    np.testing.assert_allclose(heading, math.radians(45.0), atol=1e-9)


def test_frames_have_the_configured_size(stream_items: list) -> None:
    depth = next(m for m in stream_items if isinstance(m, DepthImage))
    color = next(m for m in stream_items if isinstance(m, ColorImage))
    assert depth.depth_mm.shape == (60, 80) and depth.depth_mm.dtype == np.uint16
    assert color.rgb.shape == (60, 80, 3) and color.rgb.dtype == np.uint8
    assert (depth.depth_mm > 0).mean() > 0.5


def test_the_vehicle_yaw_turns_the_mounted_camera_north(stream_items: list) -> None:
    """The yaw comes from the camera mount (no copy of it): heading ψ + α = 0, north."""
    alpha = default_vehicle().mount.yaw_right_rad
    yaws = [m.yaw for m in stream_items if isinstance(m, GroundTruth)]
    np.testing.assert_allclose(yaws, -alpha, atol=1e-12)
    assert alpha != 0.0  # the default mount is yawed: the test tells the two apart
