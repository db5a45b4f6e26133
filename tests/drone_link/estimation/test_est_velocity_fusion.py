"""IMU-aided velocity fusion: analytic propagation, yaw-frame rotation, bias, outlier gate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.estimation.velocity_fusion import FusionParams, VelocityFusion
from drone_link.frames import GRAVITY, R_QH_from_roll_pitch, rot_z

DT = 1e-3


def _specific_force_Q(a_H: np.ndarray, roll: float, pitch: float) -> tuple[float, float, float]:
    """f_Q with a_H = R_QH f_Q + g e_z (NED)."""
    f = R_QH_from_roll_pitch(roll, pitch).T @ (a_H - np.array([0.0, 0.0, GRAVITY]))
    return (float(f[0]), float(f[1]), float(f[2]))


@pytest.mark.parametrize(("roll", "pitch"), [(0.0, 0.0), (0.2, -0.1), (-0.3, 0.25)])
def test_constant_acceleration_integrates_exactly(roll: float, pitch: float) -> None:
    fusion = VelocityFusion()
    fusion.set_velocity((0.1, -0.2, 0.0))
    a_H = np.array([0.5, -0.3, 0.2])
    f_Q = _specific_force_Q(a_H, roll, pitch)
    for k in range(1000):
        fusion.propagate((k + 1) * DT, DT, f_Q, (0.0, 0.0, 0.0), roll, pitch)
    np.testing.assert_allclose(fusion.v, [0.6, -0.5, 0.2], atol=1e-9)


def test_velocity_constant_in_the_world_turns_in_the_yawing_frame() -> None:
    """At rest in the world but yawing at ψ̇: v_H(t) = Rz(ψ̇ t)ᵀ v_H(0)."""
    fusion = VelocityFusion()
    v0 = np.array([0.4, 0.0, 0.0])
    fusion.set_velocity(tuple(v0))
    yaw_rate = 0.5
    level = _specific_force_Q(np.zeros(3), 0.0, 0.0)
    for k in range(2000):
        fusion.propagate((k + 1) * DT, DT, level, (0.0, 0.0, yaw_rate), 0.0, 0.0)
    np.testing.assert_allclose(fusion.v, rot_z(yaw_rate * 2.0).T @ v0, atol=1e-9)


def test_accelerometer_bias_is_learnt_from_the_visual_velocity() -> None:
    """A constant 0.3 m/s² bias on x: with exact visual velocities every 1/30 s the estimate
    error vanishes and the bias estimate converges to the bias."""
    fusion = VelocityFusion()
    fusion.set_velocity((0.0, 0.0, 0.0))
    biased = _specific_force_Q(np.array([0.3, 0.0, 0.0]), 0.0, 0.0)
    t = 0.0
    for _ in range(30 * 40):
        for _ in range(33):
            t += DT
            fusion.propagate(t, DT, biased, (0.0, 0.0, 0.0), 0.0, 0.0)
        assert fusion.correct(t, (0.0, 0.0, 0.0), 0.033)
    assert fusion.bias[0] == pytest.approx(0.3, abs=0.01)
    assert abs(fusion.v[0]) < 0.01


def test_outliers_are_rejected_then_a_persistent_change_is_accepted() -> None:
    params = FusionParams()
    fusion = VelocityFusion(params)
    fusion.set_velocity((0.0, 0.0, 0.0))
    assert not fusion.correct(0.0, (2.0, 0.0, 0.0), 0.033)
    assert fusion.v == [0.0, 0.0, 0.0]
    for _ in range(params.max_rejections - 1):
        assert not fusion.correct(0.0, (2.0, 0.0, 0.0), 0.033)
    assert fusion.correct(0.0, (2.0, 0.0, 0.0), 0.033)
    assert fusion.v[0] == pytest.approx(2.0)
    assert fusion.rejected_total == params.max_rejections


def test_delayed_measurement_is_compared_with_the_state_of_its_time() -> None:
    """Accelerating at 1 m/s²: an exact measurement 0.1 s old must not pull the estimate back."""
    fusion = VelocityFusion()
    fusion.set_velocity((0.0, 0.0, 0.0))
    f_Q = _specific_force_Q(np.array([1.0, 0.0, 0.0]), 0.0, 0.0)
    for k in range(200):
        fusion.propagate((k + 1) * DT, DT, f_Q, (0.0, 0.0, 0.0), 0.0, 0.0)
    before = fusion.v[0]
    assert fusion.correct(0.1, (0.1, 0.0, 0.0), 0.033)
    assert fusion.v[0] == pytest.approx(before, abs=2e-3)
    assert math.isclose(before, 0.2, abs_tol=1e-9)
