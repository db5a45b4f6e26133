"""Frames and rotations (drone_link.frames) against scipy and the paper's definitions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drone_link import frames as fr

N_RANDOM = 200


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20130901)


def random_euler(rng: np.random.Generator) -> tuple[float, float, float]:
    roll = rng.uniform(-np.pi, np.pi)
    pitch = rng.uniform(-0.49 * np.pi, 0.49 * np.pi)
    yaw = rng.uniform(-np.pi, np.pi)
    return roll, pitch, yaw


def to_scipy(q: np.ndarray) -> Rotation:
    """scipy's quaternions are scalar-last."""
    return Rotation.from_quat(np.asarray(q)[[1, 2, 3, 0]])


def test_rotations_are_the_canonical_ones() -> None:
    for axis, f in (("x", fr.rot_x), ("y", fr.rot_y), ("z", fr.rot_z)):
        for angle in (-2.0, -0.3, 0.0, 0.7, 3.0):
            np.testing.assert_allclose(
                f(angle), Rotation.from_euler(axis, angle).as_matrix(), atol=1e-15
            )


def test_R_QW_is_the_papers_product(rng: np.random.Generator) -> None:
    for _ in range(N_RANDOM):
        roll, pitch, yaw = random_euler(rng)
        expected = (
            Rotation.from_euler("x", np.pi)
            * Rotation.from_euler("z", yaw)
            * Rotation.from_euler("y", pitch)
            * Rotation.from_euler("x", roll)
        ).as_matrix()
        np.testing.assert_allclose(fr.R_QW_from_euler(roll, pitch, yaw), expected, atol=1e-14)


def test_R_QH_derived_from_R_QW(rng: np.random.Generator) -> None:
    """R_Q^H = (R_H^W)ᵀ R_Q^W with R_H^W = Rx(π) Rz(ψ): H has Q's yaw and Z_H ∥ −Z_W."""
    for _ in range(N_RANDOM):
        roll, pitch, yaw = random_euler(rng)
        R_QW = fr.R_QW_from_euler(roll, pitch, yaw)
        R_HW = fr.R_HW_from_yaw(yaw)
        np.testing.assert_allclose(R_HW.T @ R_QW, fr.R_QH_from_roll_pitch(roll, pitch), atol=1e-14)
        # Z_H points down (−Z_W) and X_H is Q's nose projected on the horizontal plane.
        np.testing.assert_allclose(R_HW @ [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], atol=1e-15)
        nose_W = R_QW @ [1.0, 0.0, 0.0]
        x_H_W = R_HW @ [1.0, 0.0, 0.0]
        horizontal = nose_W[:2] / np.linalg.norm(nose_W[:2])
        np.testing.assert_allclose(x_H_W[:2], horizontal, atol=1e-12)


def test_papers_printed_R_HQ_is_inconsistent() -> None:
    """The paper prints R_H^Q = Rz(θ)Rx(φ); it disagrees with R_Q^W for any pitch."""
    roll, pitch = 0.2, 0.3
    printed_R_HQ = fr.rot_z(pitch) @ fr.rot_x(roll)
    derived_R_HQ = fr.R_QH_from_roll_pitch(roll, pitch).T
    assert np.max(np.abs(printed_R_HQ - derived_R_HQ)) > 0.1
    assert np.max(np.abs(printed_R_HQ.T - derived_R_HQ)) > 0.1


def test_euler_round_trip(rng: np.random.Generator) -> None:
    for _ in range(N_RANDOM):
        angles = random_euler(rng)
        back = fr.euler_from_R_QW(fr.R_QW_from_euler(*angles))
        np.testing.assert_allclose(back, angles, atol=1e-12)


def test_euler_matches_scipy_zyx(rng: np.random.Generator) -> None:
    """Rx(π)·R_Q^W is the NED ZYX (yaw-pitch-roll) rotation of scipy's intrinsic 'ZYX'."""
    for _ in range(N_RANDOM):
        roll, pitch, yaw = random_euler(rng)
        R_QN = fr.R_X_PI @ fr.R_QW_from_euler(roll, pitch, yaw)
        yaw_s, pitch_s, roll_s = Rotation.from_matrix(R_QN).as_euler("ZYX")
        np.testing.assert_allclose((roll_s, pitch_s, yaw_s), (roll, pitch, yaw), atol=1e-12)


def test_so3_exp_log_vs_scipy(rng: np.random.Generator) -> None:
    for scale in (1e-10, 1e-6, 1e-3, 1.0, 3.0):
        for _ in range(50):
            phi = rng.normal(size=3)
            phi *= scale * rng.uniform(0.1, 1.0) / np.linalg.norm(phi)
            R = fr.so3_exp(phi)
            np.testing.assert_allclose(R, Rotation.from_rotvec(phi).as_matrix(), atol=1e-14)
            np.testing.assert_allclose(fr.so3_log(R), phi, atol=1e-12 * max(1.0, scale))


def test_so3_log_near_pi() -> None:
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    for angle in (np.pi - 1e-6, np.pi):
        R = fr.so3_exp(angle * axis)
        phi = fr.so3_log(R)
        np.testing.assert_allclose(fr.so3_exp(phi), R, atol=1e-9)
        assert abs(np.linalg.norm(phi) - angle) < 1e-6


def test_skew_is_cross(rng: np.random.Generator) -> None:
    a, b = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(fr.skew(a) @ b, np.cross(a, b), atol=1e-15)


def test_quaternion_conversions_vs_scipy(rng: np.random.Generator) -> None:
    for _ in range(N_RANDOM):
        R = Rotation.random(random_state=rng)
        R_m = R.as_matrix()
        x, y, z, w = R.as_quat()
        q_ref = np.array([w, x, y, z]) * (1.0 if w >= 0 else -1.0)
        q = fr.quat_from_matrix(R_m)
        assert q[0] >= 0.0
        np.testing.assert_allclose(q, q_ref, atol=1e-12)
        np.testing.assert_allclose(fr.quat_to_matrix(q), R_m, atol=1e-14)
        np.testing.assert_allclose(fr.quat_to_matrix(-q), R_m, atol=1e-14)
        np.testing.assert_allclose(fr.quat_to_rotvec(q), R.as_rotvec(), atol=1e-12)
        np.testing.assert_allclose(fr.quat_to_rotvec(-q), R.as_rotvec(), atol=1e-12)


def test_quat_from_matrix_every_branch() -> None:
    """Each of the four branches of the matrix → quaternion conversion (angles near π)."""
    for rotvec in ([3.1, 0.0, 0.0], [0.0, 3.1, 0.0], [0.0, 0.0, 3.1], [0.1, 0.2, 0.3]):
        R = Rotation.from_rotvec(rotvec)
        q = fr.quat_from_matrix(R.as_matrix())
        np.testing.assert_allclose(to_scipy(q).as_matrix(), R.as_matrix(), atol=1e-14)


def test_quat_multiply_is_composition(rng: np.random.Generator) -> None:
    for _ in range(N_RANDOM):
        a, b = Rotation.random(2, random_state=rng)
        qa, qb = (np.roll(r.as_quat(), 1) for r in (a, b))
        np.testing.assert_allclose(
            fr.quat_to_matrix(fr.quat_multiply(qa, qb)), (a * b).as_matrix(), atol=1e-14
        )
        np.testing.assert_allclose(
            fr.quat_multiply(qa, fr.quat_conjugate(qa)), [1.0, 0.0, 0.0, 0.0], atol=1e-15
        )


def test_quat_from_rotvec_vs_scipy(rng: np.random.Generator) -> None:
    for scale in (0.0, 1e-9, 1e-7, 1e-3, 1.0, 3.0):
        phi = rng.normal(size=3)
        phi *= scale / np.linalg.norm(phi)
        q = fr.quat_from_rotvec(phi)
        ref = np.roll(Rotation.from_rotvec(phi).as_quat(), 1)
        np.testing.assert_allclose(q, ref, atol=1e-15)
        np.testing.assert_allclose(fr.quat_to_rotvec(q), phi, atol=1e-14)


@pytest.mark.parametrize(
    ("yaw_right", "pitch_down"), [(np.radians(45), np.radians(30)), (0.87, 0.40), (-0.5, -0.2)]
)
def test_camera_R_CQ_optical_axis(yaw_right: float, pitch_down: float) -> None:
    R_CQ = fr.camera_R_CQ(yaw_right, pitch_down)
    np.testing.assert_allclose(R_CQ @ R_CQ.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(R_CQ) == pytest.approx(1.0, abs=1e-14)
    optical_axis_Q = R_CQ @ [0.0, 0.0, 1.0]
    expected = [
        np.cos(pitch_down) * np.cos(yaw_right),
        np.cos(pitch_down) * np.sin(yaw_right),  # NED: +y is to the right
        np.sin(pitch_down),  # NED: +z is down
    ]
    np.testing.assert_allclose(optical_axis_Q, expected, atol=1e-15)
    # No roll about the optical axis: the image x axis (right) stays horizontal in Q.
    right_Q = R_CQ @ [1.0, 0.0, 0.0]
    assert abs(right_Q[2]) < 1e-15
    assert right_Q @ np.cross([0.0, 0.0, 1.0], optical_axis_Q) > 0.0
    # Image y (down) points below the horizontal plane.
    assert (R_CQ @ [0.0, 1.0, 0.0])[2] > 0.0


def test_camera_R_CQ_level_forward() -> None:
    """A level, forward-looking optical camera: z_C = x_Q, x_C = y_Q, y_C = z_Q."""
    np.testing.assert_allclose(
        fr.camera_R_CQ(0.0, 0.0), [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15
    )


@pytest.mark.parametrize("yaw_right", [np.radians(45), np.radians(50), -1.0, 2.5])
@pytest.mark.parametrize("pitch_down", [0.0, np.radians(23), np.radians(30), -0.3])
def test_camera_heading_eq9(yaw_right: float, pitch_down: float) -> None:
    """α of eq. 9 is the literal atan2(r21, r11) of the link-frame rotation, equals the
    heading of the optical axis, and is the mounting yaw; the literal formula applied to the
    optical-frame R_C^Q would be off by 90°."""
    R_CQ = fr.camera_R_CQ(yaw_right, pitch_down)
    alpha = fr.camera_heading(R_CQ)
    assert alpha == pytest.approx(yaw_right, abs=1e-12)
    R_LQ = R_CQ @ fr.R_LC
    assert alpha == pytest.approx(np.arctan2(R_LQ[1, 0], R_LQ[0, 0]), abs=1e-15)
    assert alpha == pytest.approx(np.arctan2(R_CQ[1, 2], R_CQ[0, 2]), abs=1e-12)
    literal_on_optical = np.arctan2(R_CQ[1, 0], R_CQ[0, 0])
    diff = np.angle(np.exp(1j * (literal_on_optical - yaw_right)))
    assert diff == pytest.approx(np.pi / 2, abs=1e-12)


def test_camera_heading_independent_of_roll_about_axis() -> None:
    R_CQ = fr.camera_R_CQ(0.8, 0.4)
    rolled = R_CQ @ fr.rot_z(0.6)  # rotate the image about the optical axis z_C
    assert fr.camera_heading(rolled) == pytest.approx(0.8, abs=1e-12)
