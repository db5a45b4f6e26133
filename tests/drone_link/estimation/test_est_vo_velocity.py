"""Velocity from VO poses (eq. 1–5): analytic screw motions, noise, and a real trajectory."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation, Slerp

from drone_link.estimation.vo_velocity import (
    CameraExtrinsics,
    Differencing,
    VoVelocityError,
    VoVelocityEstimator,
    VoVelocityParams,
    camera_velocity_C,
)
from drone_link.frames import (
    R_QH_from_roll_pitch,
    R_QW_from_euler,
    camera_R_CQ,
    euler_from_R_QW,
    skew,
    so3_exp,
)
from drone_link.se3 import invert_T, make_T

TUM_DESK = (
    Path(__file__).resolve().parents[3] / ".." / "shared" / "data" / "tum_fr1_desk_groundtruth"
)
MOUNT = CameraExtrinsics(
    R_CQ=camera_R_CQ(math.radians(45.0), math.radians(30.0)),
    p_QC_Q=np.array([0.08, -0.03, 0.05]),
)
UNFILTERED = VoVelocityParams(position_filter=None, orientation_filter=None)


def screw_motion(
    times: np.ndarray, v_Q: np.ndarray, yaw_rate: float, roll: float, pitch: float
) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray, np.ndarray]:
    """VO poses of a body with constant body velocity ``v_Q``, constant tilt and yaw rate.

    Poses by the matrix exponential of the body twist (scipy ``expm``, independent of the
    code under test). Returns ``p_C0Ck_C0``, ``R_CkC0``, ω_Q and the true v_H.
    """
    R_QH = R_QH_from_roll_pitch(roll, pitch)
    omega_Q = R_QH.T @ np.array([0.0, 0.0, yaw_rate])
    twist = np.zeros((4, 4))
    twist[:3, :3] = skew(omega_Q)
    twist[:3, 3] = v_Q
    T_QW0 = make_T(R_QW_from_euler(roll, pitch, 0.4), np.array([1.0, 2.0, 1.5]))
    T_CQ = make_T(MOUNT.R_CQ, MOUNT.p_QC_Q)
    T_WC0 = invert_T(T_QW0 @ T_CQ)
    p, R = [], []
    for t in times:
        T_CkC0 = T_WC0 @ T_QW0 @ expm((t - times[0]) * twist) @ T_CQ
        p.append(T_CkC0[:3, 3])
        R.append(T_CkC0[:3, :3])
    return p, R, omega_Q, R_QH @ v_Q


CASES = [
    (np.array([0.5, 0.0, 0.0]), 0.5, 0.0, 0.0),
    (np.array([0.3, -0.4, -0.2]), -0.8, 0.12, -0.09),
    (np.array([0.0, 0.0, 0.0]), 1.0, 0.05, 0.1),  # turning on the spot: only the lever arm
    (np.array([-0.2, 0.6, 0.1]), 0.0, -0.2, 0.15),
]


@pytest.mark.parametrize(("v_Q", "yaw_rate", "roll", "pitch"), CASES)
def test_screw_differencing_recovers_v_H_exactly(
    v_Q: np.ndarray, yaw_rate: float, roll: float, pitch: float
) -> None:
    rng = np.random.default_rng(51)
    times = 2.0 + np.cumsum(rng.uniform(0.025, 0.045, size=60))  # ≈ 30 Hz with jitter
    p, R, omega_Q, v_H_true = screw_motion(times, v_Q, yaw_rate, roll, pitch)
    est = VoVelocityEstimator(MOUNT, UNFILTERED)
    assert est.update(times[0], p[0], R[0], omega_Q, roll, pitch) is None
    worst = 0.0
    for k in range(1, len(times)):
        v_H = est.update(times[k], p[k], R[k], omega_Q, roll, pitch)
        worst = max(worst, float(np.max(np.abs(v_H - v_H_true))))
    print(f"screw motion v_Q={v_Q}, ψ̇={yaw_rate}: max |v_H error| = {worst:.1e} m/s")
    assert worst < 1e-6


def test_first_order_is_equation_1_as_printed() -> None:
    """Eq. 1 on a constant camera twist (v_C, ω_C) equals exp(−ω_C ΔT)·J(ω_C ΔT)·v_C: it is
    exact only without rotation, with an error ≈ ½|ω × v|ΔT."""
    v_Q, yaw_rate, roll, pitch = CASES[1]
    times = 1.0 + np.arange(30) / 30.0
    p, R, omega_Q, _ = screw_motion(times, v_Q, yaw_rate, roll, pitch)
    omega_C = MOUNT.R_CQ.T @ omega_Q
    v_C = MOUNT.R_CQ.T @ (v_Q + np.cross(omega_Q, MOUNT.p_QC_Q))
    dt = 1.0 / 30.0
    twist_C = np.zeros((4, 4))
    twist_C[:3, :3] = skew(omega_C)
    twist_C[:3, 3] = v_C
    T_rel = expm(dt * twist_C)  # pose of C_k in C_(k-1)
    expected = T_rel[:3, :3].T @ T_rel[:3, 3] / dt  # = exp(−ω_C ΔT)·J(ω_C ΔT)·v_C
    for k in range(1, len(times)):
        got = camera_velocity_C(p[k - 1], R[k - 1], p[k], R[k], dt, Differencing.FIRST_ORDER)
        np.testing.assert_allclose(got, expected, atol=1e-9)
        exact = camera_velocity_C(p[k - 1], R[k - 1], p[k], R[k], dt, Differencing.SCREW)
        np.testing.assert_allclose(exact, v_C, atol=1e-9)
    error = np.linalg.norm(expected - v_C)
    assert error == pytest.approx(0.5 * np.linalg.norm(np.cross(omega_C, v_C)) * dt, rel=0.05)


def noisy_run(
    params: VoVelocityParams, rng: np.random.Generator, sigma_p: float, sigma_r: float
) -> float:
    """RMS error [m/s] of v_H on a 20 s, 30 Hz screw motion with noisy VO poses."""
    v_Q, yaw_rate, roll, pitch = np.array([0.5, 0.1, -0.1]), 0.3, 0.05, -0.08
    times = 1.0 + np.arange(600) / 30.0
    p, R, omega_Q, v_H_true = screw_motion(times, v_Q, yaw_rate, roll, pitch)
    est = VoVelocityEstimator(MOUNT, params)
    errors = []
    for k, t in enumerate(times):
        p_noisy = p[k] + sigma_p * rng.normal(size=3)
        R_noisy = R[k] @ so3_exp(sigma_r * rng.normal(size=3))
        v_H = est.update(t, p_noisy, R_noisy, omega_Q, roll, pitch)
        if k >= 60:
            errors.append(v_H - v_H_true)
    return float(np.sqrt(np.mean(np.sum(np.square(errors), axis=1))))


def test_equation_2_beats_equation_1_with_pose_noise() -> None:
    sigma_p, sigma_r = 0.003, math.radians(0.3)
    rms_eq1 = noisy_run(UNFILTERED, np.random.default_rng(52), sigma_p, sigma_r)
    rms_eq2 = noisy_run(VoVelocityParams(), np.random.default_rng(52), sigma_p, sigma_r)
    # Eq. 1 differentiates white noise: ≈ √2·σ_p·30 Hz per axis.
    lag_only = noisy_run(VoVelocityParams(), np.random.default_rng(52), 0.0, 0.0)
    print(f"analytic, 3 mm/0.3° noise: RMS eq. 1 {rms_eq1:.3f}, eq. 2 {rms_eq2:.3f} m/s")
    print(f"analytic, no noise: RMS eq. 2 (lab 1€ lag only) {lag_only:.4f} m/s")
    assert rms_eq1 == pytest.approx(math.sqrt(3 * 2) * sigma_p * 30.0, rel=0.15)
    assert rms_eq2 < 0.5 * rms_eq1
    assert lag_only < 0.05  # without noise the 1€ filters cost only their lag


def test_reset_and_bad_time() -> None:
    times = 1.0 + np.arange(5) / 30.0
    p, R, omega_Q, _ = screw_motion(times, np.array([0.2, 0.0, 0.0]), 0.0, 0.0, 0.0)
    est = VoVelocityEstimator(MOUNT)
    est.update(times[0], p[0], R[0], omega_Q, 0.0, 0.0)
    est.update(times[1], p[1], R[1], omega_Q, 0.0, 0.0)
    with pytest.raises(VoVelocityError, match="does not follow"):
        est.update(times[1], p[2], R[2], omega_Q, 0.0, 0.0)
    est.reset()
    assert est.v_C is None
    assert est.update(times[0], p[0], R[0], omega_Q, 0.0, 0.0) is None


def test_extrinsics_are_validated() -> None:
    with pytest.raises(VoVelocityError, match="rotation"):
        CameraExtrinsics(R_CQ=2.0 * np.eye(3), p_QC_Q=np.zeros(3))
    with pytest.raises(VoVelocityError, match="p_QC_Q"):
        CameraExtrinsics(R_CQ=np.eye(3), p_QC_Q=np.array([0.0, np.nan, 0.0]))


def load_tum_desk() -> tuple[np.ndarray, np.ndarray]:
    """Timestamps and camera poses ``T_CW`` (camera to mocap world) of fr1/desk."""
    if not (TUM_DESK / "groundtruth.txt").is_file():
        pytest.skip(f"TUM fr1/desk ground truth not found at {TUM_DESK} (../shared/data)")
    data = np.loadtxt(TUM_DESK / "groundtruth.txt", comments="#")
    T = np.tile(np.eye(4), (len(data), 1, 1))
    T[:, :3, :3] = Rotation.from_quat(data[:, 4:8]).as_matrix()
    T[:, :3, 3] = data[:, 1:4]
    return data[:, 0] - data[0, 0], T


def fd_reference(t: np.ndarray, T_XW: np.ndarray, slerp: Slerp, k: int) -> tuple:
    """Finite-difference velocity [m/s] of frame X's origin over [t_{k−1}, t_k] in W, and
    X's orientation (R_XW) at mid-interval by slerp of the full-rate poses."""
    v_W = (T_XW[k][:3, 3] - T_XW[k - 1][:3, 3]) / (t[k] - t[k - 1])
    return v_W, slerp([0.5 * (t[k - 1] + t[k])]).as_matrix()[0]


@pytest.mark.dataset
@pytest.mark.parametrize(("step", "rms_max"), [(1, 1e-5), (3, 2e-3)])
def test_real_trajectory_camera_velocity(step: int, rms_max: float) -> None:
    """fr1/desk at 100 Hz and ≈ 33 Hz (every 3rd pose): v_C from the VO-like relative poses
    against the world-frame finite difference rotated into the camera at mid-interval. The
    printed eq. 1 (first order) is several times further off."""
    t_all, T_all = load_tum_desk()
    t, T = t_all[::step], T_all[::step]
    slerp = Slerp(t_all, Rotation.from_matrix(T_all[:, :3, :3]))
    T_WC0 = invert_T(T[0])
    rms = {}
    for differencing in Differencing:
        params = VoVelocityParams(None, None, differencing)
        est = VoVelocityEstimator(CameraExtrinsics(np.eye(3), np.zeros(3)), params)
        errors, speeds = [], []
        for k in range(len(t)):
            T_CkC0 = T_WC0 @ T[k]
            est.update(t[k], T_CkC0[:3, 3], T_CkC0[:3, :3], np.zeros(3), 0.0, 0.0)
            if k > 0:
                v_W, R_CW = fd_reference(t, T, slerp, k)
                errors.append(est.v_C - R_CW.T @ v_W)
                speeds.append(np.linalg.norm(v_W))
        rms[differencing] = float(np.sqrt(np.mean(np.sum(np.square(errors), axis=1))))
        assert np.mean(speeds) > 0.4  # the hand-held camera really moves (≈ 0.45 m/s)
    figures = ", ".join(f"{d.value} {v:.1e}" for d, v in rms.items())
    print(f"fr1/desk every {step}: RMS v_C vs finite difference: {figures} m/s")
    assert rms[Differencing.SCREW] < rms_max
    assert rms[Differencing.FIRST_ORDER] > 3.0 * rms[Differencing.SCREW]


@pytest.mark.dataset
def test_real_trajectory_full_chain_to_H() -> None:
    """The same trajectory as a camera on a virtual body (45° right, 30° down, offset), at
    ≈ 33 Hz: eq. 1–5 with the body rate and tilt of each interval against the finite
    difference of O_Q rotated into H."""
    t_all, T_all = load_tum_desk()
    T_CQ = make_T(MOUNT.R_CQ, MOUNT.p_QC_Q)
    T_QW_all = T_all @ invert_T(T_CQ)
    slerp = Slerp(t_all, Rotation.from_matrix(T_QW_all[:, :3, :3]))
    t, T_QW = t_all[::3], T_QW_all[::3]
    T_WC0 = invert_T(T_QW[0] @ T_CQ)
    est = VoVelocityEstimator(MOUNT, UNFILTERED)
    errors = []
    for k in range(len(t)):
        T_CkC0 = T_WC0 @ T_QW[k] @ T_CQ
        if k == 0:
            est.update(t[k], T_CkC0[:3, 3], T_CkC0[:3, :3], np.zeros(3), 0.0, 0.0)
            continue
        v_W, R_QW_mid = fd_reference(t, T_QW, slerp, k)
        roll, pitch, yaw = euler_from_R_QW(R_QW_mid)
        R_rel = T_QW[k - 1][:3, :3].T @ T_QW[k][:3, :3]
        omega_Q = Rotation.from_matrix(R_rel).as_rotvec() / (t[k] - t[k - 1])
        v_H = est.update(t[k], T_CkC0[:3, 3], T_CkC0[:3, :3], omega_Q, roll, pitch)
        errors.append(v_H - R_QW_from_euler(0.0, 0.0, yaw).T @ v_W)
    rms = float(np.sqrt(np.mean(np.sum(np.square(errors), axis=1))))
    print(f"fr1/desk full chain to H: RMS {rms:.1e} m/s")
    assert rms < 3e-3


@pytest.mark.dataset
def test_real_trajectory_with_pose_noise_eq2_beats_eq1() -> None:
    """fr1/desk at ≈ 33 Hz with 5 mm / 0.3° pose noise added: the lab's 1€ filters (eq. 2)
    halve the error of eq. 1 against the clean finite-difference reference, although their
    lag on this fast hand-held motion costs ≈ 0.15 m/s RMS by itself."""
    t_all, T_all = load_tum_desk()
    t, T = t_all[::3], T_all[::3]
    slerp = Slerp(t_all, Rotation.from_matrix(T_all[:, :3, :3]))
    T_WC0 = invert_T(T[0])
    rms = []
    for params in (UNFILTERED, VoVelocityParams()):
        rng = np.random.default_rng(53)
        est = VoVelocityEstimator(CameraExtrinsics(np.eye(3), np.zeros(3)), params)
        errors = []
        for k in range(len(t)):
            T_CkC0 = T_WC0 @ T[k]
            p_noisy = T_CkC0[:3, 3] + 0.005 * rng.normal(size=3)
            R_noisy = T_CkC0[:3, :3] @ so3_exp(math.radians(0.3) * rng.normal(size=3))
            est.update(t[k], p_noisy, R_noisy, np.zeros(3), 0.0, 0.0)
            if k >= 30:
                v_W, R_CW = fd_reference(t, T, slerp, k)
                errors.append(est.v_C - R_CW.T @ v_W)
        rms.append(float(np.sqrt(np.mean(np.sum(np.square(errors), axis=1)))))
    rms_eq1, rms_eq2 = rms
    print(f"fr1/desk + 5 mm/0.3° noise: RMS eq. 1 {rms_eq1:.3f}, eq. 2 {rms_eq2:.3f} m/s")
    assert rms_eq1 > 0.3
    assert rms_eq2 < 0.5 * rms_eq1
