"""Complementary roll/pitch filter against ``ahrs`` (Mahony) and analytic cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ahrs.filters import Mahony
from scipy.spatial.transform import Rotation

from drone_link.estimation.complementary import (
    ComplementaryFilter,
    ComplementaryParams,
    tilt_from_accel,
)
from drone_link.frames import (
    GRAVITY,
    R_X_PI,
    R_QW_from_euler,
    euler_from_R_QW,
    quat_to_matrix,
)

RATE_HZ = 1000.0
DT = 1.0 / RATE_HZ


def specific_force_Q(R_QN: np.ndarray) -> np.ndarray:
    """Accelerometer of a body at rest: f = −g expressed in Q (NED N: gravity +z)."""
    return R_QN.T @ np.array([0.0, 0.0, -GRAVITY])


def roll_pitch_of(R_QN: np.ndarray) -> tuple[float, float]:
    roll, pitch, _ = euler_from_R_QW(R_X_PI @ R_QN)
    return roll, pitch


def pure_rotation_imu(
    rng: np.random.Generator, seconds: float, gyro_noise: float, bias: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """True attitude, gyro and accelerometer of a body rotating in place (no acceleration)."""
    n = int(seconds * RATE_HZ)
    t = np.arange(n) * DT
    omega = np.stack(
        [0.8 * np.sin(1.3 * t), 0.6 * np.cos(0.7 * t + 0.4), 0.5 * np.sin(0.4 * t) + 0.2],
        axis=1,
    )
    R = Rotation.from_matrix(R_X_PI @ R_QW_from_euler(0.2, -0.1, 0.5))
    R_true = np.empty((n, 3, 3))
    for k in range(n):
        R_true[k] = R.as_matrix()
        R = R * Rotation.from_rotvec(omega[k] * DT)
    gyro = omega + bias + gyro_noise * rng.normal(size=(n, 3))
    # Sample k's gyro drives the step k-1 -> k (as both filters integrate it).
    gyro = np.vstack([gyro[:1], gyro[:-1]])
    accel = np.einsum("nji,j->ni", R_true, np.array([0.0, 0.0, -GRAVITY]))
    accel += 0.05 * rng.normal(size=accel.shape)
    return R_true, gyro, accel


def down_Q(q: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """Tilt as the down axis of N in Q, from the quaternion (w, x, y, z) of R_Q^N."""
    return quat_to_matrix(np.asarray(q)).T @ np.array([0.0, 0.0, 1.0])


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))


@pytest.mark.parametrize(("k_p", "k_i"), [(1.0, 0.0), (2.0, 0.3)])
def test_matches_ahrs_mahony_on_pure_rotation(k_p: float, k_i: float) -> None:
    """Same noisy, biased IMU data, both filters started 0.2 rad off: the tilts agree."""
    rng = np.random.default_rng(31)
    R_true, gyro, accel = pure_rotation_imu(rng, 12.0, 0.01, np.array([0.02, -0.01, 0.005]))
    roll0, pitch0 = roll_pitch_of(R_true[0])
    ours = ComplementaryFilter(ComplementaryParams(k_p, k_i), roll0=roll0 + 0.2, pitch0=pitch0)
    ref = Mahony(frequency=RATE_HZ, k_P=k_p, k_I=max(k_i, 1.0))
    ref.k_I = k_i  # ahrs refuses k_I = 0 in its constructor only
    q_ref = np.array(ours.quaternion)
    diff = err_ours = err_ref = 0.0
    for k in range(1, len(gyro)):
        ours.update(DT, tuple(gyro[k]), tuple(accel[k]))
        q_ref = ref.updateIMU(q_ref, gyro[k], -accel[k], dt=DT)
        d_ours, d_ref = down_Q(ours.quaternion), down_Q(q_ref)
        diff = max(diff, angle_between(d_ours, d_ref))
        if k > 8 * RATE_HZ:
            d_true = R_true[k].T @ np.array([0.0, 0.0, 1.0])
            err_ours = max(err_ours, angle_between(d_ours, d_true))
            err_ref = max(err_ref, angle_between(d_ref, d_true))
    print(f"Mahony k_P={k_p} k_I={k_i}: max tilt Δ vs ahrs {diff:.1e} rad, vs truth {err_ours:.1e}")
    assert diff < 1e-6
    np.testing.assert_allclose(ours.bias, ref.b, atol=1e-6)
    assert err_ours == pytest.approx(err_ref, abs=1e-5)
    assert err_ours < 0.03


def test_static_tilt_converges_at_rate_k_p() -> None:
    """Small initial error e0 decays as e0·exp(−k_P t) (linearised Mahony)."""
    true_roll, true_pitch = 0.3, -0.2
    R_QN = R_X_PI @ R_QW_from_euler(true_roll, true_pitch, 0.7)
    f_Q = tuple(specific_force_Q(R_QN))
    e0 = 0.02
    f = ComplementaryFilter(ComplementaryParams(k_p=1.0), roll0=true_roll + e0, pitch0=true_pitch)
    for _ in range(int(RATE_HZ)):
        f.update(DT, (0.0, 0.0, 0.0), f_Q)
    roll, pitch = f.roll_pitch
    assert math.hypot(roll - true_roll, pitch - true_pitch) == pytest.approx(
        e0 * math.exp(-1.0), rel=0.03
    )
    for _ in range(int(14 * RATE_HZ)):
        f.update(DT, (0.0, 0.0, 0.0), f_Q)
    roll, pitch = f.roll_pitch
    assert abs(roll - true_roll) < 1e-6
    assert abs(pitch - true_pitch) < 1e-6


def test_first_sample_initialises_from_accelerometer() -> None:
    R_QN = R_X_PI @ R_QW_from_euler(-0.4, 0.25, 2.0)
    f = ComplementaryFilter()
    roll, pitch = f.update(DT, (0.0, 0.0, 0.0), tuple(specific_force_Q(R_QN)))
    assert (roll, pitch) == pytest.approx((-0.4, 0.25), abs=1e-12)
    assert tilt_from_accel((0.0, 0.0, -GRAVITY)) == pytest.approx((0.0, 0.0), abs=1e-15)


@pytest.mark.parametrize("axis", [0, 1])
def test_gyro_bias_without_integral_gives_asin_b_over_kp(axis: int) -> None:
    """Level and still, gyro bias b about x (y): roll (pitch) settles at asin(b/k_P)."""
    b, k_p = 0.05, 1.0
    bias = [0.0, 0.0, 0.0]
    bias[axis] = b
    f = ComplementaryFilter(ComplementaryParams(k_p=k_p), roll0=0.0, pitch0=0.0)
    level = (0.0, 0.0, -GRAVITY)
    for _ in range(int(15 * RATE_HZ)):
        f.update(DT, tuple(bias), level)
    tilt = f.roll_pitch
    assert tilt[axis] == pytest.approx(math.asin(b / k_p), abs=1e-5)
    assert abs(tilt[1 - axis]) < 1e-6


def test_gyro_bias_is_estimated_with_integral_gain() -> None:
    bias = (0.03, -0.02, 0.01)
    f = ComplementaryFilter(ComplementaryParams(k_p=2.0, k_i=0.5), roll0=0.0, pitch0=0.0)
    for _ in range(int(30 * RATE_HZ)):
        f.update(DT, bias, (0.0, 0.0, -GRAVITY))
    roll, pitch = f.roll_pitch
    assert abs(roll) < 1e-4
    assert abs(pitch) < 1e-4
    # The vertical component is unobservable from the accelerometer when level.
    np.testing.assert_allclose(f.bias[:2], bias[:2], atol=1e-4)


def test_yaw_rate_does_not_disturb_tilt() -> None:
    """Spinning about the vertical at a fixed tilt keeps roll/pitch (yaw drops out)."""
    roll0, pitch0, rate = 0.15, -0.1, 1.5
    R_QH = R_X_PI @ R_QW_from_euler(roll0, pitch0, 0.0)
    omega_Q = tuple(R_QH.T @ np.array([0.0, 0.0, rate]))
    f = ComplementaryFilter(roll0=roll0, pitch0=pitch0)
    worst = 0.0
    for k in range(1, 3000):
        R_QN = R_X_PI @ R_QW_from_euler(roll0, pitch0, rate * k * DT)
        roll, pitch = f.update(DT, omega_Q, tuple(specific_force_Q(R_QN)))
        worst = max(worst, abs(roll - roll0), abs(pitch - pitch0))
    assert worst < 1e-9


def test_reset_and_validation() -> None:
    f = ComplementaryFilter(roll0=0.1, pitch0=0.0)
    for _ in range(10):
        f.update(DT, (1.0, 0.0, 0.0), (0.0, 0.0, -GRAVITY))
    f.reset()
    assert f.roll_pitch == pytest.approx((0.1, 0.0), abs=1e-15)
    with pytest.raises(ValueError, match="k_p"):
        ComplementaryParams(k_p=-1.0)
