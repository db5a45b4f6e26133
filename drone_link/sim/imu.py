"""IMU of the MK board (paper §2 iv): three ADXRS610 gyros and three LIS344ALH accelerometers
on the 10-bit ADC of the Atmega1284p, sampled at ≈ 1 kHz, mounted at O_Q with the axes of Q.

Each axis reads ``quantise(x + b + n)``: the true value x (gyro ``omega_Q``; accelerometer the
specific force ``f_Q = R_QWᵀ (a_W - g_W)``, ≈ (0, 0, -g) when level at rest), a bias b that
does a random walk ``b ← b + σ_b √dt · N(0, 1)``, and white noise n with
``σ = noise_density / √dt`` (the convention σ = ND √fs of docs/references.md [R-IMU-MK], with
no anti-alias band limit), quantised to the ADC step and clipped to its range (1024 levels).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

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


def quantise(x: float, resolution: float, levels: int) -> float:
    """ADC reading of ``x`` [unit]: the nearest step of ``resolution``, clipped to the codes
    ``-levels/2 … levels/2 - 1`` (ties round to even)."""
    half = levels // 2
    return min(max(round(x / resolution), -half), half - 1) * resolution


def specific_force_Q(state: VehicleState, gravity: float = GRAVITY) -> np.ndarray:
    """``f_Q = R_QWᵀ (a_W - g_W)`` [m/s²] with ``g_W = (0, 0, -g)`` and ``a_W`` the state's
    mean acceleration over its last step."""
    a = state.a_W.copy()
    a[2] += gravity
    return a @ state.R_QW


class ImuModel:
    """Gyro + accelerometer with their bias states; one :meth:`sample` per IMU period."""

    def __init__(self, rng: np.random.Generator, params: ImuParams | None = None) -> None:
        self.params = params or ImuParams()
        self.gyro_bias = self.params.gyro.initial_bias_std * rng.standard_normal(3)
        self.accel_bias = self.params.accel.initial_bias_std * rng.standard_normal(3)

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
        g, a = self.params.gyro, self.params.accel
        z = rng.standard_normal(12)
        sqrt_dt = math.sqrt(dt)
        self.gyro_bias += (g.bias_random_walk * sqrt_dt) * z[0:3]
        self.accel_bias += (a.bias_random_walk * sqrt_dt) * z[3:6]
        gyro = (state.omega_Q + self.gyro_bias + (g.noise_density / sqrt_dt) * z[6:9]).tolist()
        accel = (
            specific_force_Q(state, gravity)
            + self.accel_bias
            + (a.noise_density / sqrt_dt) * z[9:12]
        ).tolist()
        rg, ng, ra, na = g.resolution, g.levels, a.resolution, a.levels
        return Imu(
            t=t,
            gyro=(quantise(gyro[0], rg, ng), quantise(gyro[1], rg, ng), quantise(gyro[2], rg, ng)),
            accel=(
                quantise(accel[0], ra, na),
                quantise(accel[1], ra, na),
                quantise(accel[2], ra, na),
            ),
        )
