"""1€ filter on SO(3): reference equivalence about a fixed axis, validity, continuity."""

from __future__ import annotations

import numpy as np
import pytest
from OneEuroFilter import OneEuroFilter as ReferenceFilter
from scipy.spatial.transform import Rotation

from drone_link.estimation.one_euro import (
    LAB_ONE_EURO,
    DerivativeSource,
    OneEuroFilter,
    OneEuroParams,
)
from drone_link.estimation.orientation_filter import OrientationOneEuroFilter
from drone_link.frames import quat_from_rotvec, quat_to_rotvec

PARAMS = OneEuroParams(freq_hz=33.0, min_cutoff_hz=0.5, beta=1.0, d_cutoff_hz=1.0)


def angle_sequence(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    t = 1.0 + np.cumsum(rng.uniform(0.01, 0.06, size=n))
    angle = 1.2 * np.sin(0.8 * t) + 0.02 * rng.normal(size=n)
    return t, angle


def random_axis(rng: np.random.Generator) -> np.ndarray:
    axis = rng.normal(size=3)
    return axis / np.linalg.norm(axis)


def test_fixed_axis_equals_scalar_reference() -> None:
    rng = np.random.default_rng(11)
    t, angle = angle_sequence(rng, 400)
    axis = random_axis(rng)
    ref = ReferenceFilter(PARAMS.freq_hz, PARAMS.min_cutoff_hz, PARAMS.beta, PARAMS.d_cutoff_hz)
    f = OrientationOneEuroFilter(PARAMS)
    errors = []
    for ti, ai in zip(t, angle, strict=True):
        q = f.update(ti, quat_from_rotvec(ai * axis))
        expected = ref(float(ai), float(ti))
        errors.append(np.linalg.norm(quat_to_rotvec(q) - expected * axis))
    print(f"SO(3) 1€ about a fixed axis vs PyPI scalar: max error {max(errors):.1e} rad")
    assert max(errors) < 1e-9


def test_fixed_axis_raw_variant_equals_scalar_raw_variant() -> None:
    rng = np.random.default_rng(12)
    t, angle = angle_sequence(rng, 300)
    axis = random_axis(rng)
    scalar = OneEuroFilter(LAB_ONE_EURO)
    f = OrientationOneEuroFilter(LAB_ONE_EURO)
    assert LAB_ONE_EURO.derivative is DerivativeSource.RAW
    for ti, ai in zip(t, angle, strict=True):
        q = f.update(ti, quat_from_rotvec(ai * axis))
        np.testing.assert_allclose(quat_to_rotvec(q), scalar.update(ti, ai) * axis, atol=1e-9)


def test_valid_rotation_and_no_sign_flips() -> None:
    """Inputs with random quaternion signs and a fast tumbling motion: the output stays unit
    norm and continuous (consecutive outputs in the same hemisphere)."""
    rng = np.random.default_rng(13)
    f = OrientationOneEuroFilter(PARAMS)
    q_prev = None
    R = Rotation.identity()
    omega = np.array([2.0, -1.0, 3.0])  # rad/s, several full turns
    for k in range(600):
        t = 1.0 + k / 30.0
        R = Rotation.from_rotvec(omega / 30.0 + 0.01 * rng.normal(size=3)) * R
        q_in = np.roll(R.as_quat(), 1) * rng.choice([-1.0, 1.0])
        q = f.update(t, q_in)
        assert abs(np.linalg.norm(q) - 1.0) < 1e-12
        if q_prev is not None:
            assert q @ q_prev > 0.9
        q_prev = q


def test_converges_on_constant_input() -> None:
    f = OrientationOneEuroFilter(PARAMS)
    q0 = quat_from_rotvec([0.1, 0.2, -0.3])
    q1 = quat_from_rotvec([1.0, -0.5, 2.0])
    f.update(1.0, q0)
    for k in range(1, 400):
        q = f.update(1.0 + k / 30.0, q1 * (-1.0) ** k)
    residual = Rotation.from_quat(np.roll(q, -1)).inv() * Rotation.from_quat(np.roll(q1, -1))
    assert residual.magnitude() < 1e-6
    assert np.linalg.norm(f.angular_rate) < 1e-3


def test_reduces_rotation_noise() -> None:
    rng = np.random.default_rng(14)
    truth = Rotation.from_rotvec([0.3, -0.2, 0.9])
    f = OrientationOneEuroFilter(PARAMS)
    raw_err, filt_err = [], []
    for k in range(300):
        noisy = Rotation.from_rotvec(np.radians(1.0) * rng.normal(size=3)) * truth
        q = f.update(1.0 + k / 30.0, np.roll(noisy.as_quat(), 1))
        if k >= 60:
            raw_err.append((noisy * truth.inv()).magnitude())
            filt_err.append((Rotation.from_quat(np.roll(q, -1)) * truth.inv()).magnitude())
    assert np.sqrt(np.mean(np.square(filt_err))) < 0.5 * np.sqrt(np.mean(np.square(raw_err)))


@pytest.mark.parametrize("params", [PARAMS, LAB_ONE_EURO])
def test_reset_is_a_fresh_filter(params: OneEuroParams) -> None:
    f = OrientationOneEuroFilter(params)
    for k in range(20):
        f.update(1.0 + k / 30.0, quat_from_rotvec([0.1 * k, 0.0, 0.0]))
    f.reset()
    fresh = OrientationOneEuroFilter(params)
    for k in range(20):
        q = quat_from_rotvec([0.0, 0.05 * k, 0.0])
        np.testing.assert_array_equal(f.update(5.0 + k / 30.0, q), fresh.update(5.0 + k / 30.0, q))
