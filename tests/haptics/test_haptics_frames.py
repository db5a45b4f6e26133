"""SDK frame → D frame: Rz(π) against drone_link's rotations, and the scalar fast paths."""

from __future__ import annotations

import numpy as np

from drone_link.frames import rot_z
from haptics.frames import (
    R_D_SDK,
    R_SDK_D,
    position_sdk_to_D,
    vector_D_to_sdk,
    vector_sdk_to_D,
)


def test_R_SDK_D_is_a_half_turn_about_z() -> None:
    np.testing.assert_allclose(R_SDK_D, rot_z(np.pi), atol=1e-15)
    np.testing.assert_allclose(R_SDK_D @ R_D_SDK, np.eye(3), atol=1e-15)
    assert np.linalg.det(R_SDK_D) == 1.0


def test_axes_toward_operator_becomes_minus_x_right_becomes_minus_y() -> None:
    # SDK +x points toward the operator; D +x points away from the operator.
    assert position_sdk_to_D(0.01, 0.0, 0.0) == (-0.01, 0.0, 0.0)
    # SDK +y is the operator's right; D +y is the operator's left.
    assert position_sdk_to_D(0.0, 0.02, 0.0) == (0.0, -0.02, 0.0)
    assert position_sdk_to_D(0.0, 0.0, 0.03) == (0.0, 0.0, 0.03)


def test_scalar_paths_match_the_matrix_with_a_rest_offset() -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        p_SDK, p_rest, f_D = rng.normal(size=(3, 3)) * 0.05
        expected = R_SDK_D @ (p_SDK - p_rest)
        np.testing.assert_allclose(position_sdk_to_D(*p_SDK, tuple(p_rest)), expected, atol=1e-15)
        np.testing.assert_allclose(vector_sdk_to_D(*p_SDK), R_SDK_D @ p_SDK, atol=1e-15)
        np.testing.assert_allclose(vector_D_to_sdk(*f_D), R_D_SDK @ f_D, atol=1e-15)
