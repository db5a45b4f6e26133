"""Vehicle description files: the shipped vehicles, validation with key-naming one-line errors,
and what the simulator takes from them."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from drone_link.frames import camera_heading
from drone_link.sim.camera import XTION_FOV_X_RAD, XTION_FOV_Y_RAD, intrinsics_from_fov
from drone_link.sim.simulated_drone import SimConfig, SimulatedDrone
from drone_link.vehicle.description import (
    VehicleFileError,
    available_vehicles,
    load_vehicle,
    vehicle_path,
)


def _mk() -> dict:
    return json.loads(vehicle_path("mk_quadro").read_text())


def test_the_shipped_vehicles_load() -> None:
    assert {"mk_quadro", "quad250_d435"} <= set(available_vehicles())
    for name in available_vehicles():
        v = load_vehicle(name)
        assert v.name == name and len(v.sha256) == 64
        assert v.airframe.thrust_max_N > 2.0 * v.airframe.weight_N


def test_mk_quadro_is_the_paper_platform_with_the_xtion_at_qvga() -> None:
    v = load_vehicle("mk_quadro")
    # The intrinsics are the Xtion's 58° × 45° field of view at 320 × 240 (paper §2).
    ref = intrinsics_from_fov(320, 240, XTION_FOV_X_RAD, XTION_FOV_Y_RAD)
    assert v.camera.intrinsics == pytest.approx(ref)
    assert (v.camera.depth_min_m, v.camera.depth_max_m, v.camera.rate_hz) == (0.8, 3.5, 30.0)
    assert math.degrees(v.mount.heading_rad) == pytest.approx(45.0)
    spans = [math.hypot(x, y) for x, y, _ in v.airframe.rotor_positions_Q]
    assert spans == pytest.approx([0.25] * 4)
    assert v.airframe.rotor_positions_Q[1] == pytest.approx((0.0, 0.25, 0.0))  # "+": right
    assert v.tracker.k_p == (7.5, 7.5, 7.5) and v.tracker.k_i == (0.8, 0.8, 0.8)


def test_the_second_airframe_is_an_x_quad_with_a_forward_camera() -> None:
    v = load_vehicle("quad250_d435")
    front_right = v.airframe.rotor_positions_Q[0]
    assert front_right == pytest.approx((0.125 / math.sqrt(2), 0.125 / math.sqrt(2), 0.0))
    assert v.mount.heading_rad == pytest.approx(0.0)
    assert (v.camera.width, v.camera.height) == (640, 480)
    # Yaw torque of the X layout still sums to zero at equal rotor speeds (two each way).
    assert v.airframe.allocation @ np.ones(4) == pytest.approx([4.0, 0.0, 0.0, 0.0], abs=1e-12)


def _set(data: dict, dotted: str, value: object) -> None:
    *path, key = dotted.split(".")
    for part in path:
        data = data[part]
    if value is KeyError:
        del data[key]
    else:
        data[key] = value


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("camera.fx", "abc", "camera.fx: must be a number > 0, got 'abc'"),
        ("camera.fx", True, "camera.fx: must be a number > 0"),
        ("camera.width", 320.5, "camera.width: must be an integer"),
        ("airframe.mass_kg", KeyError, "airframe.mass_kg: missing"),
        ("airframe.mass_kg", -1.0, "airframe.mass_kg: must be a number > 0"),
        ("airframe.inertia_diag_Q", [1.0, 2.0], "airframe.inertia_diag_Q: must be 3 numbers"),
        ("airframe.rotor_yaw_signs", [1, 1, 1, -1], "airframe.rotor_yaw_signs: must be two 1"),
        ("airframe.rotor_layout", "hexa", "airframe.rotor_layout: must be 'plus' or 'x'"),
        ("airframe.rotor_speed_max", 200.0, "rotor_speed_max: gives no more thrust"),
        ("camera.fxx", 1.0, "camera.fxx: unknown key"),
        ("mount.yaw_deg", math.nan, "mount.yaw_deg: must be a number"),
        ("mount.pitch_deg", 120.0, "mount.pitch_deg: must be a number >= -90 and <= 90"),
        ("gains.tracker.k_p", [1.0, "x", 1.0], "gains.tracker.k_p: must be 3 numbers"),
        ("format", "other/2", "format: must be 'hapteleop.vehicle/1'"),
        ("camera.depth_min_m", 5.0, "camera: need 0 < depth_min_m < depth_max_m"),
    ],
)
def test_a_bad_key_is_named_in_one_line(
    tmp_path: Path, key: str, value: object, message: str
) -> None:
    data = copy.deepcopy(_mk())
    _set(data, key, value)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(VehicleFileError) as info:
        load_vehicle(path)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path)), text
    assert message in text, text


def test_missing_or_broken_files_are_one_line_errors(tmp_path: Path) -> None:
    with pytest.raises(VehicleFileError, match=r"does not exist .*mk_quadro"):
        load_vehicle("no_such_vehicle")
    broken = tmp_path / "v.json"
    broken.write_text("{ not json")
    with pytest.raises(VehicleFileError, match="not valid JSON"):
        load_vehicle(broken)


def test_the_simulator_takes_camera_mount_and_gains_from_the_vehicle() -> None:
    v = load_vehicle("quad250_d435")
    config = SimConfig(vehicle=v)
    assert config.camera.intrinsics == v.camera.intrinsics
    assert config.camera.noise.z_min_m == v.camera.depth_min_m
    drone = SimulatedDrone(config, np.random.default_rng(0))
    assert drone.params is v.airframe
    assert camera_heading(drone.camera.R_CQ) == pytest.approx(0.0, abs=1e-12)
    assert drone.tracker.gains == v.tracker and drone.attitude.gains == v.attitude
    assert drone.avoidance.params.body_radius_m == v.airframe.body_radius_m
    # A smaller image of the same optics: intrinsics scaled, pixel centres kept at integers.
    half = SimConfig(vehicle=v, camera_size=(320, 240)).camera.intrinsics
    assert (half.fx, half.cx, half.width) == pytest.approx((191.5, 159.5, 320))
