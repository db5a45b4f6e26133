"""The onboard estimator's handling of a clipped accelerometer (an impact): the propagated
velocity is forgotten, the learnt bias kept; the age of the velocity it hands the tracker."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

from drone_link.estimation.complementary import ComplementaryParams
from drone_link.estimation.estimator_config import (
    LEAD_ONE_EURO_MIN_CUTOFF_HZ,
    EstimatorConfig,
    EstimatorKind,
)
from drone_link.estimation.onboard import (
    I_GYRO,
    I_PITCH,
    I_ROLL,
    MAX_AHEAD_S,
    OnboardEstimator,
    VisualVelocity,
)
from drone_link.frames import GRAVITY
from drone_link.messages import Imu
from drone_link.sim.camera import CameraConfig

DT = 1e-3


def _estimator(config: EstimatorConfig | None = None) -> OnboardEstimator:
    camera = CameraConfig(width=320, height=240)
    return OnboardEstimator(
        config or EstimatorConfig(),
        camera.intrinsics,
        camera.mount.R_CQ,
        np.asarray(camera.mount.p_QC_Q),
    )


def _descend(est: OnboardEstimator, seconds: float, a_down: float, t0: float = 0.0) -> float:
    """Level IMU samples of a vehicle accelerating downward at ``a_down`` [m/s²] (NED +z)."""
    n = round(seconds / DT)
    for k in range(1, n + 1):
        est.on_imu(Imu(t=t0 + k * DT, gyro=(0.0, 0.0, 0.0), accel=(0.0, 0.0, a_down - GRAVITY)))
    return t0 + n * DT


@pytest.mark.parametrize("clipped", [False, True])
def test_a_clipped_accelerometer_sample_forgets_the_velocity(clipped: bool) -> None:
    est = _estimator()
    est.on_imu(Imu(t=0.0, gyro=(0.0, 0.0, 0.0), accel=(0.0, 0.0, -GRAVITY)))
    est.at_rest(0.0)
    t = _descend(est, 0.5, 0.8)
    assert est.velocity_for_control(t)[2] == pytest.approx(0.4, abs=1e-6)  # descending
    est.fusion.bias = [0.01, -0.02, 0.03]
    # touch-down: the floor stops the vehicle within one sample, beyond the ±2 g range
    impact = -2.0 * GRAVITY if clipped else -1.5 * GRAVITY
    est.on_imu(Imu(t=t + DT, gyro=(0.0, 0.0, 0.0), accel=(0.0, 0.0, impact)))
    v = est.velocity_for_control(t + DT)
    if clipped:
        assert v == (0.0, 0.0, 0.0)
        assert not est.fusion.initialised and est.accel_clips == 1
        assert est.fusion.bias == [0.01, -0.02, 0.03]  # what was learnt stays
        _descend(est, 0.1, 0.8, t + DT)  # no propagation until a visual velocity or a rest
        assert est.velocity_for_control(t + 0.1)[2] == 0.0
        est.at_rest(t + 0.1)
        assert est.fusion.initialised
    else:  # 1.5 g is a real deceleration: integrated, no clip
        assert v[2] == pytest.approx(0.4 - (0.5 * GRAVITY + 0.03) * DT, abs=1e-9)  # bias 0.03
        assert est.accel_clips == 0


@pytest.mark.parametrize("tau", [1.0, 0.0])
def test_level_calibration_at_rest_removes_an_accelerometer_offset(tau: float) -> None:
    """A level vehicle on the floor whose accelerometer reads 0.05 g off on x and y: with the
    calibration the attitude estimate is level; without it, tilted by ≈ 3°."""
    camera = CameraConfig(width=320, height=240)
    est = OnboardEstimator(
        EstimatorConfig(level_calibration_s=tau),
        camera.intrinsics,
        camera.mount.R_CQ,
        np.asarray(camera.mount.p_QC_Q),
    )
    offset = (0.05 * GRAVITY, -0.05 * GRAVITY, 0.02 * GRAVITY)
    reading = (offset[0], offset[1], -GRAVITY + offset[2])
    for k in range(8000):  # 8 s at 1 kHz, the flight modes calling at_rest at 100 Hz
        est.on_imu(Imu(t=k * DT, gyro=(0.0, 0.0, 0.0), accel=reading))
        if k % 10 == 0:
            est.at_rest(k * DT)
    tilt = np.degrees(np.hypot(est.roll, est.pitch))
    if tau > 0.0:
        np.testing.assert_allclose(est.accel_offset, offset, atol=1e-3)
        assert tilt < 0.05
    else:
        assert est.accel_offset == (0.0, 0.0, 0.0)
        assert tilt == pytest.approx(np.degrees(np.hypot(0.05, 0.05)), rel=0.05)


@pytest.mark.parametrize("tau", [1.0, 0.0])
def test_gyro_calibration_at_rest_removes_the_tilt_error_of_a_gyro_offset(tau: float) -> None:
    """The MK's gyros read (0.6, −0.8, 0.1) °/s off (seed 3 of the simulator): 6 s on the floor,
    then 10 s of hover with the calibration frozen. With it the attitude stays level within
    the average's noise (≈ 0.04 °/s); without it the lab's complementary filter (k_P = 1 s⁻¹,
    k_I = 0) settles at the tilt error b / k_P of 0.6° and −0.8° (roll by b_x, pitch by b_y),
    a horizontal acceleration of ≈ 0.17 m/s²."""
    est = _estimator(replace(EstimatorConfig.paper_lead(), gyro_calibration_s=tau))
    offset = np.radians((0.6, -0.8, 0.1))
    rng = np.random.default_rng(3)
    for k in range(16_000):
        noise = rng.normal(0.0, 0.03, 3)  # 1.6 °/s per sample: the ADXRS610 at 1 kHz
        gyro = (offset + noise).tolist()
        est.on_imu(Imu(t=k * DT, gyro=(gyro[0], gyro[1], gyro[2]), accel=(0.0, 0.0, -GRAVITY)))
        if k < 6000 and k % 10 == 0:
            est.at_rest(k * DT)
    k_p = est.config.complementary.k_p
    expected = offset[:2] / k_p if tau == 0.0 else np.zeros(2)
    if tau > 0.0:
        np.testing.assert_allclose(est.gyro_offset, offset, atol=np.radians(0.15))
    else:
        assert est.gyro_offset == (0.0, 0.0, 0.0)
    tilt_error = np.array([est.roll, est.pitch]) - expected
    assert np.all(np.abs(tilt_error) < np.radians(0.15)), np.degrees([est.roll, est.pitch])


@pytest.mark.parametrize("rest_s", [0.2, 1.5])
def test_the_gyro_offset_is_taken_only_after_a_whole_average_on_the_floor(rest_s: float) -> None:
    """A station that arms and takes off at once leaves the vehicle on the floor for less than
    the average's time: the offset is then not taken (an average of a few noisy samples of
    1.6 °/s each would be read as an offset and turn the vehicle at that rate, seen as 1.6 °/s
    of yaw in a session). After a whole second, the plain mean of every sample since the
    first is within its noise of the offset."""
    est = _estimator(replace(EstimatorConfig.paper_lead(), gyro_calibration_s=1.0))
    offset = np.radians((0.6, -0.8, 0.1))
    rng = np.random.default_rng(4)
    for k in range(int(rest_s / DT)):
        gyro = (offset + rng.normal(0.0, 0.03, 3)).tolist()
        est.on_imu(Imu(t=k * DT, gyro=(gyro[0], gyro[1], gyro[2]), accel=(0.0, 0.0, -GRAVITY)))
        if k % 10 == 0:
            est.at_rest(k * DT)
    if rest_s < 1.0:
        assert est.gyro_offset == (0.0, 0.0, 0.0)
    else:
        np.testing.assert_allclose(est.gyro_offset, offset, atol=np.radians(0.15))


def test_the_paper_lead_pipeline_is_the_lab_one_with_a_lighter_one_euro_and_the_lead() -> None:
    lab, lead = EstimatorConfig.paper(), EstimatorConfig.paper_lead()
    assert lead.kind is EstimatorKind.PAPER_LEAD and lab.kind is EstimatorKind.PAPER
    assert EstimatorConfig.of_kind(EstimatorKind.PAPER_LEAD) == lead
    assert lead.tracker_lead and not lab.tracker_lead and lead.fusion is None
    for mine, theirs in (
        (lead.vo_velocity.position_filter, lab.vo_velocity.position_filter),
        (lead.vo_velocity.orientation_filter, lab.vo_velocity.orientation_filter),
    ):
        assert mine is not None and theirs is not None
        assert mine.min_cutoff_hz == LEAD_ONE_EURO_MIN_CUTOFF_HZ == 2.0
        assert theirs.min_cutoff_hz == 0.5  # the lab's, unchanged
        assert (mine.beta, mine.d_cutoff_hz, mine.derivative) == (
            theirs.beta,
            theirs.d_cutoff_hz,
            theirs.derivative,
        )


@pytest.mark.parametrize("kind", list(EstimatorKind))
def test_the_velocity_is_as_old_as_its_frame_plus_differencing_and_filter_lag(kind) -> None:
    config = EstimatorConfig.of_kind(kind)
    est = _estimator(config)
    assert est.velocity_age_s(5.0) == 0.0  # nothing seen yet
    frame_dt = 1.0 / 30.0
    est.apply_visual(VisualVelocity(2.0, (0.1, 0.0, 0.0), frame_dt, 1.0), t=2.08)
    if kind is EstimatorKind.FUSED:
        assert est.velocity_age_s(2.1) == 0.0  # propagated to the present
        return
    f = config.vo_velocity.position_filter
    assert f is not None
    lag = 1.0 / (2.0 * math.pi * f.min_cutoff_hz)
    assert est.velocity_age_s(2.1) == pytest.approx(0.1 + 0.5 * frame_dt + lag, abs=1e-12)


def _imu_link_estimator(delay_s: float, period_s: float) -> OnboardEstimator:
    lab = EstimatorConfig.paper()
    return _estimator(replace(lab, imu_link_delay_s=delay_s, imu_link_period_s=period_s))


def test_over_the_imu_link_a_sample_reaches_the_estimator_its_delay_later() -> None:
    """The board sends every second sample (2 ms: the first, at 1 ms, then the odd
    milliseconds) and the estimator has each 6 ms after it was taken; the board's own attitude
    and gyro (the attitude controller's) have every sample at once. A roll rate of 0.5 rad/s
    from 1.001 s: the board's gyro shows it at 1.001 s, the estimator's gyro low-pass first at
    1.007 s. A one-sample spike of 3 rad/s at 0.500 s, which the board does not send, rolls the
    board's attitude by 3 mrad and never reaches the estimator."""
    est = _imu_link_estimator(0.006, 0.002)
    for k in range(1, 1101):
        t = k * DT
        gyro = 0.5 if k >= 1001 else (3.0 if k == 500 else 0.0)
        est.on_imu(Imu(t=t, gyro=(gyro, 0.0, 0.0), accel=(0.0, 0.0, -GRAVITY)))
        if k < 7:
            assert est.imu_time_s is None
            continue
        lag = 0.006 if k % 2 == 1 else 0.007  # the newest odd-millisecond sample ≥ 6 ms old
        assert est.imu_time_s == pytest.approx(t - lag, abs=1e-9)
        assert est.imu_state[I_GYRO] == gyro
        assert (est.omega_Q[0] > 0.0) == (k >= 1007), t
        if 500 <= k < 520:
            assert est.imu_state[I_ROLL] == pytest.approx(3e-3, rel=0.05)
            assert abs(est.roll) < 1e-9


def test_without_an_imu_link_the_board_attitude_is_the_estimators() -> None:
    est = _imu_link_estimator(0.0, 0.0)
    for k in range(1, 301):
        est.on_imu(Imu(t=k * DT, gyro=(0.2, -0.1, 0.0), accel=(0.0, 0.0, -GRAVITY)))
        assert est.imu_time_s == k * DT
        assert (est.imu_state[I_ROLL], est.imu_state[I_PITCH]) == (est.roll, est.pitch)
    assert est.roll > 0.05 and est.pitch < -0.02


def test_the_imu_link_holds_at_most_its_capacity() -> None:
    with pytest.raises(ValueError, match="IMU link"):
        _imu_link_estimator(0.2, 0.0)


def _push_pitch(t: float, t0: float, period_s: float, pitch_max: float) -> tuple[float, float]:
    """Pitch [rad] and pitch rate [rad/s] of one push: −pitch_max sin(2π (t − t0) / period)
    over one period (nose down: accelerate north, then brake), level outside it."""
    if not t0 <= t <= t0 + period_s:
        return 0.0, 0.0
    w = 2.0 * math.pi / period_s
    return -pitch_max * math.sin(w * (t - t0)), -pitch_max * w * math.cos(w * (t - t0))


def test_in_an_accelerated_push_the_fused_attitude_stays_on_the_truth_and_the_velocity_is_now():
    """A push at ±15° of pitch, thrust along the body axis (what the accelerometer of a
    quadrotor sees), IMU over the 6 ms / 2 ms link, visual velocities of the true motion at
    30 Hz reaching the estimate 80 ms after their frame (docs/estimation.md, "Why the fused
    pipeline lost accuracy with latency"). The board's filter, the lab's, is pulled toward level
    by ≈ 4°; the estimator's velocity-aided one stays within 0.3°, and the fused velocity
    handed to the tracker is the present one (reference: the pitch profile and the integral of
    its acceleration −g tan θ by ``scipy.integrate.quad``)."""
    t0, period_s, pitch_max, frame_dt = 2.0, 1.2, math.radians(15.0), 1.0 / 30.0

    def v_north(t: float) -> float:
        if t <= t0:
            return 0.0
        a = lambda s: -GRAVITY * math.tan(_push_pitch(s, t0, period_s, pitch_max)[0])  # noqa: E731
        return quad(a, t0, min(t, t0 + period_s), limit=200)[0]

    config = EstimatorConfig(imu_link_delay_s=0.006, imu_link_period_s=0.002)
    est = _estimator(config)
    arriving: list[tuple[float, VisualVelocity]] = []
    next_frame = 1.5
    pitch_err, board_err, v_err = [], [], []
    for k in range(4001):
        t = k * DT
        pitch, rate = _push_pitch(t, t0, period_s, pitch_max)
        accel = (0.0, 0.0, -GRAVITY / math.cos(pitch))
        est.on_imu(Imu(t=t, gyro=(0.0, rate, 0.0), accel=accel))
        if t < 1.0 and k % 10 == 0:
            est.at_rest(t)
        if t >= next_frame - 1e-9:
            t_meas = t - config.measurement_delay_s(frame_dt)
            update = VisualVelocity(t, (v_north(t_meas), 0.0, 0.0), frame_dt, 1.0)
            arriving.append((t + 0.08, update))
            next_frame += frame_dt
        while arriving and arriving[0][0] <= t + 1e-9:
            est.apply_visual(arriving.pop(0)[1], t)
        if t0 <= t <= t0 + period_s + 0.5 and k % 10 == 0:
            t_imu = est.imu_time_s
            assert t_imu is not None
            pitch_err.append(est.pitch - _push_pitch(t_imu, t0, period_s, pitch_max)[0])
            board_err.append(est.imu_state[I_PITCH] - pitch)
            v_err.append(est.velocity_for_control(t)[0] - v_north(t))
    assert math.degrees(max(map(abs, board_err))) > 3.0  # the lab's filter, pulled toward level
    assert math.degrees(max(map(abs, pitch_err))) < 0.3
    assert max(map(abs, v_err)) < 0.01  # 0.0155 m/s when it is the newest sample's (6–7 ms old)


def test_the_aided_attitude_ignores_the_accelerometer_direction_in_flight_not_on_the_floor():
    """A static 5° roll of the specific force (the accelerometer's "down" off the body axis, the
    gyro at rest): once a visual velocity has been accepted the fused estimator's attitude does
    not follow it (the fusion shows no acceleration error, b_H = 0); on the floor it does, at
    the lab's k_P = 1 s⁻¹ (reference: 5°·(1 − exp(−k_P t)) of the plain filter)."""
    est = _estimator(EstimatorConfig(level_calibration_s=0.0, gyro_calibration_s=0.0))
    tilt = math.radians(5.0)
    level = (0.0, 0.0, -GRAVITY)
    tilted = (0.0, -GRAVITY * math.sin(tilt), -GRAVITY * math.cos(tilt))  # roll +5° at rest
    t = 0.0
    for k in range(1, 501):
        t = k * DT
        est.on_imu(Imu(t=t, gyro=(0.0, 0.0, 0.0), accel=level))
        if k % 10 == 0:
            est.at_rest(t)
    est.apply_visual(VisualVelocity(t, (0.0, 0.0, 0.0), 1.0 / 30.0, 1.0), t)
    for k in range(1, 2001):  # in flight, 2 s
        est.on_imu(Imu(t=t + k * DT, gyro=(0.0, 0.0, 0.0), accel=tilted))
    assert abs(est.roll) < math.radians(0.01)
    t += 2.0
    for k in range(1, 2001):  # back on the floor, 2 s
        est.on_imu(Imu(t=t + k * DT, gyro=(0.0, 0.0, 0.0), accel=tilted))
        if k % 10 == 0:
            est.at_rest(t + k * DT)
    assert est.roll == pytest.approx(tilt * (1.0 - math.exp(-2.0)), rel=0.02)


def test_after_a_clipped_sample_the_attitude_follows_the_accelerometer_again() -> None:
    """An impact (a sample at the ±2 g clip) ends the velocity-aided attitude with the fused
    velocity: the 5° roll of the specific force then pulls the attitude at k_P, as on the floor."""
    est = _estimator(EstimatorConfig(level_calibration_s=0.0, gyro_calibration_s=0.0))
    tilt = math.radians(5.0)
    tilted = (0.0, -GRAVITY * math.sin(tilt), -GRAVITY * math.cos(tilt))
    est.on_imu(Imu(t=0.0, gyro=(0.0, 0.0, 0.0), accel=(0.0, 0.0, -GRAVITY)))
    est.at_rest(0.0)
    est.apply_visual(VisualVelocity(0.0, (0.0, 0.0, 0.0), 1.0 / 30.0, 1.0), 0.0)
    est.on_imu(Imu(t=DT, gyro=(0.0, 0.0, 0.0), accel=(0.0, 0.0, -2.0 * GRAVITY)))
    assert est.accel_clips == 1
    for k in range(2, 1002):
        est.on_imu(Imu(t=k * DT, gyro=(0.0, 0.0, 0.0), accel=tilted))
    assert est.roll == pytest.approx(tilt * (1.0 - math.exp(-1.0)), rel=0.03)


def test_the_fused_velocity_is_brought_ahead_of_a_stalled_imu_by_at_most_the_link_capacity():
    """Level, accelerating north at 1 m/s² from rest: 10 ms after the last sample the velocity
    is the truth of then; 0.4 s after it, no more than ``MAX_AHEAD_S`` ahead (k_P = 0: the
    attitude stays level, as the truth)."""
    est = _estimator(EstimatorConfig(complementary=ComplementaryParams(k_p=0.0)))
    est.on_imu(Imu(t=0.0, gyro=(0.0, 0.0, 0.0), accel=(0.0, 0.0, -GRAVITY)))
    est.at_rest(0.0)
    for k in range(1, 501):
        est.on_imu(Imu(t=k * DT, gyro=(0.0, 0.0, 0.0), accel=(1.0, 0.0, -GRAVITY)))
    assert est.velocity_for_control(0.51)[0] == pytest.approx(0.51, abs=1e-9)
    assert est.velocity_for_control(0.9)[0] == pytest.approx(0.5 + MAX_AHEAD_S, abs=1e-9)
