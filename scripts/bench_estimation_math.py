"""Cost of one update of each estimator-math block; prints medians [µs] and ratios.

    .venv/bin/python scripts/bench_estimation_math.py

Baselines, measured in the same run: the reference packages doing the same job
(``ahrs.filters.Mahony.updateIMU`` for the complementary filter, PyPI ``OneEuroFilter`` for
the 1€ filter; three of them for a 3-vector). The IMU loop has ≈ 926 µs per sample at
1080 Hz, a camera frame ≈ 33 ms.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable

import numpy as np
from ahrs.filters import Mahony
from OneEuroFilter import OneEuroFilter as ReferenceOneEuro

from drone_link.estimation.complementary import ComplementaryFilter
from drone_link.estimation.gyro_lowpass import GyroLowPass
from drone_link.estimation.one_euro import LAB_ONE_EURO, OneEuroFilter
from drone_link.estimation.orientation_filter import OrientationOneEuroFilter
from drone_link.estimation.vo_velocity import CameraExtrinsics, VoVelocityEstimator
from drone_link.frames import camera_R_CQ, quat_from_rotvec, so3_exp
from station.teleop.mapping import MappingParams, command_from_device

CYCLES = 5_000
REPEATS = 7
DT = 1.0 / 1080.0


def _median_us(cycle: Callable[[int], object]) -> float:
    samples = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for i in range(1, CYCLES + 1):
            cycle(i)
        samples.append((time.perf_counter() - t0) / CYCLES * 1e6)
    return statistics.median(samples)


def _row(name: str, us: float, baseline_name: str = "", baseline_us: float = 0.0) -> None:
    ratio = f"   {baseline_name} / this = {baseline_us / us:5.2f}" if baseline_us else ""
    print(f"{name:<44s} {us:8.2f} µs{ratio}")


def main() -> None:
    rng = np.random.default_rng(1)
    gyro = [tuple(g) for g in 0.3 * rng.normal(size=(CYCLES + 1, 3))]
    accel = [tuple(a) for a in (0.0, 0.0, -9.81) + 0.1 * rng.normal(size=(CYCLES + 1, 3))]
    gyro_np = np.array(gyro)
    accel_np = -np.array(accel)

    ours = ComplementaryFilter(roll0=0.0, pitch0=0.0)
    ref = Mahony(frequency=1080.0, k_P=1.0, k_I=0.3)
    q_ref = [np.array([1.0, 0.0, 0.0, 0.0])]

    def ahrs_cycle(i: int) -> None:
        q_ref[0] = ref.updateIMU(q_ref[0], gyro_np[i], accel_np[i], dt=DT)

    mahony_us = _median_us(ahrs_cycle)
    _row("ahrs Mahony.updateIMU (baseline)", mahony_us)
    _row(
        "ComplementaryFilter.update",
        _median_us(lambda i: ours.update(DT, gyro[i], accel[i])),
        "ahrs",
        mahony_us,
    )
    lpf = GyroLowPass()
    _row("GyroLowPass.update", _median_us(lambda i: lpf.update(DT, gyro[i])))

    x = rng.normal(size=CYCLES + 1)
    ref1 = ReferenceOneEuro(33.0, 0.5, 1.0, 1.0)
    ref_scalar_us = _median_us(lambda i: ref1(float(x[i]), 1.0 + i / 33.0))
    _row("PyPI OneEuroFilter, scalar (baseline)", ref_scalar_us)
    one = OneEuroFilter(LAB_ONE_EURO)
    _row(
        "OneEuroFilter.update, scalar",
        _median_us(lambda i: one.update(1.0 + i / 33.0, float(x[i]))),
        "PyPI",
        ref_scalar_us,
    )
    v = rng.normal(size=(CYCLES + 1, 3))
    refs = [ReferenceOneEuro(33.0, 0.5, 1.0, 1.0) for _ in range(3)]

    def refs_cycle(i: int) -> None:
        for k in range(3):
            refs[k](float(v[i, k]), 1.0 + i / 33.0)

    ref_vec_us = _median_us(refs_cycle)
    _row("3 × PyPI OneEuroFilter, 3-vector (baseline)", ref_vec_us)
    vec = OneEuroFilter(LAB_ONE_EURO)
    _row(
        "OneEuroFilter.update, 3-vector",
        _median_us(lambda i: vec.update(1.0 + i / 33.0, v[i])),
        "3 × PyPI",
        ref_vec_us,
    )
    quats = [quat_from_rotvec(r) for r in 0.01 * rng.normal(size=(CYCLES + 1, 3))]
    ori = OrientationOneEuroFilter(LAB_ONE_EURO)
    _row(
        "OrientationOneEuroFilter.update",
        _median_us(lambda i: ori.update(1.0 + i / 33.0, quats[i])),
    )

    est = VoVelocityEstimator(
        CameraExtrinsics(camera_R_CQ(math.radians(45), math.radians(30)), np.full(3, 0.03))
    )
    rots = [so3_exp(r) for r in 0.01 * rng.normal(size=(CYCLES + 1, 3))]
    omega = np.array([0.0, 0.0, 0.2])

    def vo_cycle(i: int) -> None:
        if i == 1:
            est.reset()  # each repeat restarts the frame clock
        est.update(1.0 + i / 33.0, v[i], rots[i], omega, 0.01, 0.02)

    _row("VoVelocityEstimator.update (lab 1€, screw)", _median_us(vo_cycle))
    params = MappingParams()
    _row(
        "command_from_device, one position",
        _median_us(lambda i: command_from_device(v[i] * 0.02, 0.78, params)),
    )


if __name__ == "__main__":
    main()
