"""IMU model: specific force against RotorPy's IMU, noise and bias statistics, 10-bit ADC."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from drone_link.frames import GRAVITY, R_X_PI, R_QW_from_euler, quat_from_matrix
from drone_link.sim.dynamics import STATE_SIZE, VehicleState
from drone_link.sim.imu import ADXRS610, LIS344ALH, ImuModel, ImuParams, quantise, specific_force_Q

FS = 1080.0
DT = 1.0 / FS


def state(euler=(0.0, 0.0, 0.0), omega_Q=(0.0, 0.0, 0.0), a_W=(0.0, 0.0, 0.0)):
    x = np.zeros(STATE_SIZE)
    x[6:10] = quat_from_matrix(R_QW_from_euler(*euler))
    x[10:13] = omega_Q
    return VehicleState.from_vector(x, a_W=np.array(a_W, dtype=float))


def noiseless(**spec_changes) -> ImuParams:
    """No noise, no bias, a fine ADC: the IMU then reads the true values."""
    quiet = dict(noise_density=0.0, bias_random_walk=0.0, initial_bias_std=0.0, **spec_changes)
    return ImuParams(
        rate_hz=FS,
        gyro=replace(ADXRS610, resolution=1e-9, levels=2**40, **quiet),
        accel=replace(LIS344ALH, resolution=1e-9, levels=2**40, **quiet),
    )


def test_level_at_rest_reads_minus_g_on_z():
    f = specific_force_Q(state(euler=(0.0, 0.0, 1.2)))
    assert f == pytest.approx([0.0, 0.0, -GRAVITY], abs=1e-12)


def test_free_fall_reads_zero_specific_force():
    f = specific_force_Q(state(euler=(0.4, -0.2, 0.3), a_W=(0.0, 0.0, -GRAVITY)))
    assert f == pytest.approx(np.zeros(3), abs=1e-12)


def test_specific_force_matches_rotorpy_imu():
    """RotorPy's noiseless IMU mounted with the axes of Q (R_BS = diag(1, −1, −1) in FLU)."""
    imu_mod = pytest.importorskip("rotorpy.sensors.imu", reason="rotorpy is not installed")
    from drone_link.evaluation.rotorpy_compare import rotorpy_state

    reference = imu_mod.Imu(R_BS=R_X_PI.copy(), gravity_vector=np.array([0.0, 0.0, -9.81]))
    rng = np.random.default_rng(3)
    for _ in range(20):
        s = state(tuple(rng.uniform(-0.8, 0.8, 3)), tuple(rng.normal(0, 2, 3)), rng.normal(0, 3, 3))
        accel = {"vdot": s.a_W, "wdot": np.zeros(3)}
        m = reference.measurement(rotorpy_state(s), accel, with_noise=False)
        assert specific_force_Q(s, 9.81) == pytest.approx(m["accel"], abs=1e-9)
        # RotorPy's gyro ignores R_BS and reads FLU body rates
        assert s.omega_Q == pytest.approx(R_X_PI @ m["gyro"], abs=1e-12)


def test_quantisation_steps_and_range_are_the_papers():
    assert 1024 * ADXRS610.resolution == pytest.approx(math.radians(600.0), rel=1e-3)
    assert 1024 * LIS344ALH.resolution == pytest.approx(4.0 * GRAVITY, rel=3e-3)
    res, n = ADXRS610.resolution, ADXRS610.levels
    q = [quantise(math.radians(d), res, n) for d in (1000.0, -1000.0, 1.0)]
    assert q[0] == pytest.approx(511 * ADXRS610.resolution)
    assert q[1] == pytest.approx(-512 * ADXRS610.resolution)
    assert q[2] == pytest.approx(2 * ADXRS610.resolution)  # 1 °/s is 1.7 steps of 0.586 °/s


def test_readings_are_on_the_adc_grid():
    rng = np.random.default_rng(0)
    imu = ImuModel(rng)
    for k in range(50):
        m = imu.sample(k * DT, DT, state(omega_Q=(0.3, -0.1, 0.05)), rng)
        codes = np.array(m.gyro) / ADXRS610.resolution
        assert codes == pytest.approx(np.rint(codes), abs=1e-9)
        codes = np.array(m.accel) / LIS344ALH.resolution
        assert codes == pytest.approx(np.rint(codes), abs=1e-9)


def test_white_noise_has_the_stated_sigma():
    """σ = ND √fs; with a fine ADC the sample std must match within a few percent."""
    params = ImuParams(
        rate_hz=FS,
        gyro=replace(
            ADXRS610, bias_random_walk=0.0, initial_bias_std=0.0, resolution=1e-7, levels=2**30
        ),
        accel=replace(
            LIS344ALH, bias_random_walk=0.0, initial_bias_std=0.0, resolution=1e-7, levels=2**30
        ),
    )
    rng = np.random.default_rng(7)
    imu = ImuModel(rng, params)
    s = state()
    samples = [imu.sample(k * DT, DT, s, rng) for k in range(4000)]
    gyro = np.array([m.gyro for m in samples])
    accel = np.array([m.accel for m in samples]) - [0.0, 0.0, -GRAVITY]
    assert gyro.std(axis=0) == pytest.approx(
        np.full(3, ADXRS610.noise_density * math.sqrt(FS)), rel=0.05
    )
    assert accel.std(axis=0) == pytest.approx(
        np.full(3, LIS344ALH.noise_density * math.sqrt(FS)), rel=0.05
    )


def test_bias_random_walk_variance_grows_linearly():
    spec = replace(ADXRS610, noise_density=0.0, initial_bias_std=0.0, bias_random_walk=0.01)
    params = replace(noiseless(), gyro=spec)
    rng = np.random.default_rng(11)
    s = state()
    final = []
    for _ in range(300):
        imu = ImuModel(rng, params)
        for k in range(100):
            imu.sample(k * DT, DT, s, rng)
        final.append(imu.gyro_bias.copy())
    var = np.var(np.array(final), axis=0)
    assert var == pytest.approx(np.full(3, 0.01**2 * 100 * DT), rel=0.2)


def test_seeded_runs_are_identical():
    def run(seed):
        rng = np.random.default_rng(seed)
        imu = ImuModel(rng)
        return [imu.sample(k * DT, DT, state(omega_Q=(0.1, 0.2, 0.3)), rng) for k in range(20)]

    assert run(5) == run(5)
    assert run(5) != run(6)


def test_default_rate_is_in_the_issues_range():
    assert 500.0 <= ImuParams().rate_hz <= 1000.0
