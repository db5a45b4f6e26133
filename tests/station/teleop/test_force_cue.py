"""Force cue f = K_p p + K_d ṗ − w K_e M⁺(c − ĉ) against hand-computed cases and its signs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.messages import Estimate, FlightMode, Health
from station.teleop.force_cue import (
    ForceCueError,
    ForceCueParams,
    force_cue,
    mismatch_D,
    telemetry_weight,
)
from station.teleop.mapping import MappingParams, command_from_device, device_from_command

MAP = MappingParams()  # k_v 10 1/s, k_psi 12, deadband 5 mm
CUE = ForceCueParams()  # K_p −20, K_d −5, K_e 100, fade 0.1–0.2 s
ALPHA = math.radians(45.0)


def _command(p_D: tuple[float, float, float]) -> tuple[tuple[float, float, float], float]:
    v, r = command_from_device(np.asarray(p_D), ALPHA, MAP)
    return (float(v[0]), float(v[1]), float(v[2])), float(r)


def _cue(
    p_D,
    v_D=(0.0, 0.0, 0.0),
    est_v=(0.0, 0.0, 0.0),
    est_r=0.0,
    age=0.0,
    deadman=True,
    health=Health.OK,
    mode=FlightMode.FLYING,
):
    estimate = Estimate(t=0.0, v=est_v, omega=(0.0, 0.0, est_r), health=health)
    return force_cue(p_D, v_D, _command(p_D), estimate, age, deadman, ALPHA, MAP, CUE, mode=mode)


def test_released_deadman_renders_only_the_centring_spring_and_damping() -> None:
    p, v = (0.03, -0.01, 0.02), (0.1, 0.2, -0.3)
    cue = _cue(p, v, est_v=(-1.0, 1.0, 0.5), est_r=1.0, deadman=False)
    assert cue.total == pytest.approx((-20 * 0.03 - 0.5, 0.2 - 1.0, -0.4 + 1.5))
    assert cue.mismatch == (0.0, 0.0, 0.0)
    assert cue.weight == 0.0


def test_a_drone_slower_than_commanded_pushes_the_handle_back() -> None:
    # Handle 35 mm away: forward command k_v (p − d) = 0.3 m/s along α; drone still at rest.
    cue = _cue((0.035, 0.0, 0.0))
    # M⁺(c − ĉ) = (0.3 / k_v, 0, 0) = 30 mm → mismatch −K_e · 0.03 = −3 N toward the operator.
    assert cue.error_D == pytest.approx((0.03, 0.0, 0.0))
    assert cue.mismatch == pytest.approx((-3.0, 0.0, 0.0))
    assert cue.total == pytest.approx((-0.7 - 3.0, 0.0, 0.0))


def test_half_the_speed_gives_half_the_push_and_full_speed_none() -> None:
    v_cmd, _ = _command((0.035, 0.0, 0.0))
    half = _cue((0.035, 0.0, 0.0), est_v=tuple(0.5 * c for c in v_cmd))
    full = _cue((0.035, 0.0, 0.0), est_v=v_cmd)
    assert half.mismatch[0] == pytest.approx(-1.5)
    assert full.mismatch == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_a_drone_faster_than_commanded_pulls_the_handle_on() -> None:
    v_cmd, _ = _command((0.035, 0.0, 0.0))
    cue = _cue((0.035, 0.0, 0.0), est_v=tuple(2.0 * c for c in v_cmd))
    assert cue.mismatch[0] == pytest.approx(+3.0)


def test_an_obstacle_push_against_the_heading_is_felt_as_a_push_back() -> None:
    # The drone flies v*_des + v_obs with v_obs = 0.2 m/s against the heading α.
    v_cmd, _ = _command((0.035, 0.0, 0.0))
    v_obs = (-0.2 * math.cos(ALPHA), -0.2 * math.sin(ALPHA), 0.0)
    est = tuple(a + b for a, b in zip(v_cmd, v_obs, strict=True))
    cue = _cue((0.035, 0.0, 0.0), est_v=est)
    assert cue.mismatch == pytest.approx((-100.0 * 0.2 / 10.0, 0.0, 0.0))


def test_velocity_across_the_heading_is_not_rendered() -> None:
    # Perpendicular to α = 45° in H: (−sin α, cos α). M⁺ drops it (least squares).
    across = (-0.3 * math.sin(ALPHA), 0.3 * math.cos(ALPHA), 0.0)
    cue = _cue((0.0, 0.0, 0.0), est_v=across)
    assert cue.mismatch == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_yaw_and_vertical_mismatch_push_toward_the_centre() -> None:
    # Handle right (p_y < 0) → ψ̇* > 0; handle up (p_z > 0) → climb (v_z < 0); nothing happens.
    p = (0.0, -0.025, 0.025)
    cue = _cue(p)
    rate = 12.0 * 0.020  # k_psi (|p_y| − d)
    climb = 10.0 * 0.020  # k_v (p_z − d)
    assert cue.error_D == pytest.approx((0.0, -rate / 12.0, climb / 10.0))
    assert cue.mismatch == pytest.approx((0.0, +100.0 * 0.020, -100.0 * 0.020))
    # executed yaw rate equal to the command: no lateral force
    assert _cue(p, est_r=rate).mismatch[1] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("age", "weight"),
    [
        (0.0, 1.0),
        (0.1, 1.0),
        (0.125, 0.75),
        (0.15, 0.5),
        (0.2, 0.0),
        (0.5, 0.0),
        (math.inf, 0.0),
        (math.nan, 0.0),
    ],
)
def test_the_mismatch_fades_out_with_telemetry_age(age: float, weight: float) -> None:
    assert telemetry_weight(age, CUE) == pytest.approx(weight)
    assert _cue((0.035, 0.0, 0.0), age=age).mismatch[0] == pytest.approx(-3.0 * weight)


def test_a_failed_estimate_renders_no_mismatch() -> None:
    cue = _cue((0.035, 0.0, 0.0), health=Health.FAILED)
    assert cue.mismatch == (0.0, 0.0, 0.0)
    assert _cue((0.035, 0.0, 0.0), health=Health.DEGRADED).mismatch[0] == pytest.approx(-3.0)


def test_no_estimate_yet_renders_no_mismatch() -> None:
    p = (0.035, 0.0, 0.0)
    cue = force_cue(
        p, (0.0, 0.0, 0.0), _command(p), None, math.inf, True, ALPHA, MAP, CUE, mode=None
    )
    assert cue.total == pytest.approx((-0.7, 0.0, 0.0))


def test_mismatch_is_the_linear_part_of_the_mapping_inverse() -> None:
    # Independent reference: station.teleop.mapping's M⁺ without deadband, inside the limits.
    rng = np.random.default_rng(3)
    no_deadband = MappingParams(deadband_m=0.0)
    for _ in range(200):
        forward, vz, rate = rng.uniform(-0.9, 0.9), rng.uniform(-0.4, 0.4), rng.uniform(-1, 1)
        alpha = rng.uniform(-math.pi, math.pi)
        v = (forward * math.cos(alpha), forward * math.sin(alpha), vz)
        expected = device_from_command(np.asarray(v), rate, alpha, no_deadband)
        got = mismatch_D(v, rate, (0.0, 0.0, 0.0), 0.0, alpha, MAP)
        np.testing.assert_allclose(got, expected, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"k_p_N_per_m": 1.0},
        {"k_d_Ns_per_m": 0.5},
        {"k_e_N_per_m": -1.0},
        {"fade_start_s": 0.3},
        {"k_p_N_per_m": math.nan},
        {"stale_after_s": math.inf},
    ],
)
def test_out_of_range_gains_are_rejected(kwargs: dict[str, float]) -> None:
    with pytest.raises(ForceCueError):
        ForceCueParams(**kwargs)


@pytest.mark.parametrize(
    "mode",
    [FlightMode.LANDED, FlightMode.ARMED, FlightMode.TAKING_OFF, FlightMode.LANDING,
     FlightMode.EMERGENCY],
)  # fmt: skip
def test_no_mismatch_term_unless_the_operator_flies_the_vehicle(mode: FlightMode) -> None:
    # Climbing at 0.5 m/s on its own (take-off) while the handle asks 0.3 m/s forward: the
    # vehicle ignores the command, so only the spring and the damper act.
    p = (0.035, 0.0, 0.0)
    cue = _cue(p, est_v=(0.0, 0.0, -0.5), mode=mode)
    assert cue.mismatch == (0.0, 0.0, 0.0) and cue.weight == 0.0
    assert cue.total == pytest.approx((-20.0 * 0.035, 0.0, 0.0))
    flying = _cue(p, est_v=(0.0, 0.0, -0.5), mode=FlightMode.FLYING)
    assert flying.mismatch == pytest.approx((-3.0, 0.0, 100.0 * 0.5 / MAP.k_v))
    assert _cue(p, est_v=(0.0, 0.0, -0.5), mode=None).mismatch == flying.mismatch
