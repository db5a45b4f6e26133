"""IMU of the MK board (paper §2 iv): three ADXRS610 gyros and three LIS344ALH accelerometers
on the 10-bit ADC of the Atmega1284p, sampled at ≈ 1 kHz, mounted at O_Q with the axes of Q.

Each axis reads ``quantise(x + b + n)``: the true value x (gyro ``omega_Q``; accelerometer the
specific force ``f_Q = R_QWᵀ (a_W - g_W)``, ≈ (0, 0, -g) when level at rest), a bias b that
does a random walk ``b ← b + σ_b √dt · N(0, 1)``, and white noise n with
``σ = noise_density / √dt`` (the convention σ = ND √fs of docs/references.md [R-IMU-MK], with
no anti-alias band limit), quantised to the ADC step and clipped to its range (1024 levels).

The sample is compiled (:func:`imu_sample_into`, numba): the simulator's 1 kHz loop draws the
twelve standard normals of each sample from its ``numpy.random.Generator`` in blocks and
passes them in; :meth:`ImuModel.sample` is the Python entry point, one sample at a time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from drone_link.frames import GRAVITY
from drone_link.messages import Imu
from drone_link.sim.dynamics import VehicleState

_DEG = math.pi / 180.0
_G0 = GRAVITY


@dataclass(frozen=True)
class InertialSensorSpec:
    """One triaxial sensor; ``unit`` is rad/s for a gyro, m/s² for an accelerometer."""

    noise_density: float
    """White noise density [unit/√Hz]."""
    bias_random_walk: float
    """Bias random walk [unit/√s]."""
    initial_bias_std: float
    """σ of the bias left after the start-up calibration [unit]."""
    resolution: float
    """ADC step [unit]."""
    full_scale: float
    """Range ±full_scale [unit]."""
    levels: int = 1024
    """ADC levels (10 bit)."""


ADXRS610 = InertialSensorSpec(
    noise_density=0.05 * _DEG,  # ≈ 0.05 °/s/√Hz, recalled (docs/references.md [R-GYRO-ADXRS610])
    bias_random_walk=2e-4,  # assumed: ≈ 0.7 °/s drift per hour of flight
    initial_bias_std=0.3 * _DEG,  # assumed: after the MK's gyro calibration at start
    resolution=0.586 * _DEG,  # paper §2: 0.586 °/s
    full_scale=300.0 * _DEG,  # paper §2: ±300 °/s
)
"""Gyro of the MK board (paper §2 iv)."""

LIS344ALH = InertialSensorSpec(
    noise_density=50e-6 * _G0,  # 50 µg/√Hz, datasheet (docs/references.md [R-ACCEL-LIS344ALH])
    bias_random_walk=5e-4,  # assumed
    initial_bias_std=0.02 * _G0,  # assumed: of the ±20 mg zero-g offset after calibration
    resolution=0.0039 * _G0,  # paper §2: 0.0039 g
    full_scale=2.0 * _G0,  # paper §2: ±2 g
)
"""Accelerometer of the MK board (paper §2 iv)."""


@dataclass(frozen=True)
class ImuParams:
    """Sample rate and the two sensors of the IMU."""

    rate_hz: float = 1000.0
    """When the caller samples: ≈ 1 kHz on the MK board (docs/references.md [R-IMU-MK]; the
    lab's code assumes 1/1080 s), one sample per 1 ms physics step. The ``dt`` given to
    ``sample`` sets the noise and the bias walk."""
    gyro: InertialSensorSpec = field(default=ADXRS610)
    accel: InertialSensorSpec = field(default=LIS344ALH)


@numba.njit(cache=True)
def quantise(x: float, resolution: float, levels: int) -> float:
    """ADC reading of ``x`` [unit]: the nearest step of ``resolution``, clipped to the codes
    ``-levels/2 … levels/2 - 1`` (ties round to even)."""
    half = levels // 2
    return min(max(np.rint(x / resolution), -half), half - 1) * resolution


def specific_force_Q(state: VehicleState, gravity: float = GRAVITY) -> np.ndarray:
    """``f_Q = R_QWᵀ (a_W - g_W)`` [m/s²] with ``g_W = (0, 0, -g)`` and ``a_W`` the state's
    mean acceleration over its last step."""
    a = state.a_W.copy()
    a[2] += gravity
    return a @ state.R_QW


@numba.njit(cache=True)
def imu_sample_into(
    x: np.ndarray,
    a_W: np.ndarray,
    bias: np.ndarray,
    z: np.ndarray,
    dt: float,
    ic: np.ndarray,
    gravity: float,
    out: np.ndarray,
) -> None:
    """One IMU reading into ``out`` (gyro [rad/s], then specific force [m/s²], in Q) of the
    state vector ``x`` (17,) with the mean acceleration ``a_W`` [m/s²] of its last step;
    ``bias`` (gyro, accelerometer) walks in place; ``z`` twelve standard normals (gyro bias
    walk, accelerometer bias walk, gyro noise, accelerometer noise); ``ic`` the sensor
    constants (:meth:`ImuModel.constants`); ``dt`` [s] since the previous sample."""
    sqrt_dt = math.sqrt(dt)
    for i in range(3):
        bias[i] += (ic[0] * sqrt_dt) * z[i]
        bias[3 + i] += (ic[1] * sqrt_dt) * z[3 + i]
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    w, qx, qy, qz = qw * n, qx * n, qy * n, qz * n
    ax, ay, az = a_W[0], a_W[1], a_W[2] + gravity
    f0 = ax * (1 - 2 * (qy * qy + qz * qz)) + ay * (2 * (qx * qy + w * qz))
    f0 += az * (2 * (qx * qz - w * qy))
    f1 = ax * (2 * (qx * qy - w * qz)) + ay * (1 - 2 * (qx * qx + qz * qz))
    f1 += az * (2 * (qy * qz + w * qx))
    f2 = ax * (2 * (qx * qz + w * qy)) + ay * (2 * (qy * qz - w * qx))
    f2 += az * (1 - 2 * (qx * qx + qy * qy))
    gn, an = ic[2] / sqrt_dt, ic[3] / sqrt_dt
    gl, al = int(ic[5]), int(ic[7])
    for i in range(3):
        out[i] = quantise(x[10 + i] + bias[i] + gn * z[6 + i], ic[4], gl)
    out[3] = quantise(f0 + bias[3] + an * z[9], ic[6], al)
    out[4] = quantise(f1 + bias[4] + an * z[10], ic[6], al)
    out[5] = quantise(f2 + bias[5] + an * z[11], ic[6], al)


class ImuModel:
    """Gyro + accelerometer with their bias states; one :meth:`sample` per IMU period."""

    def __init__(self, rng: np.random.Generator, params: ImuParams | None = None) -> None:
        self.params = params or ImuParams()
        g, a = self.params.gyro, self.params.accel
        self.bias = np.concatenate(
            [
                g.initial_bias_std * rng.standard_normal(3),
                a.initial_bias_std * rng.standard_normal(3),
            ]
        )
        """Gyro bias [rad/s] then accelerometer bias [m/s²] (6,)."""
        self.constants = np.array(
            [
                g.bias_random_walk,
                a.bias_random_walk,
                g.noise_density,
                a.noise_density,
                g.resolution,
                g.levels,
                a.resolution,
                a.levels,
            ],
            dtype=float,
        )
        """Bias random walks, noise densities, gyro ADC step and levels, accelerometer ADC
        step and levels: the ``ic`` of :func:`imu_sample_into`."""

    @property
    def gyro_bias(self) -> np.ndarray:
        """Gyro bias [rad/s] (3,), a view of :attr:`bias`."""
        return self.bias[0:3]

    def sample(
        self,
        t: float,
        dt: float,
        state: VehicleState,
        rng: np.random.Generator,
        gravity: float = GRAVITY,
    ) -> Imu:
        """IMU message at time ``t`` [s] for the true ``state``; ``dt`` [s] is the time since
        the previous sample (bias walk and noise bandwidth); ``gravity`` [m/s²] must match
        the dynamics' (``VehicleParams.gravity``)."""
        out = np.empty(6)
        imu_sample_into(
            state.x,
            state.a_W,
            self.bias,
            rng.standard_normal(12),
            float(dt),
            self.constants,
            float(gravity),
            out,
        )
        g = out.tolist()
        return Imu(t=t, gyro=(g[0], g[1], g[2]), accel=(g[3], g[4], g[5]))
