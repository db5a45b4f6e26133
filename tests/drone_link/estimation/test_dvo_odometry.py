"""Dense RGB-D odometry on real frames re-rendered along known motions (ground truth exact)."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.datasets.arena_sequence import StartPose, render_frames
from drone_link.datasets.rerender import orbit_poses, rerender
from drone_link.estimation.dvo import (
    DenseRgbdOdometry,
    DvoInputError,
    DvoParams,
    TrackingFailure,
)
from drone_link.estimation.dvo.photometric import WarpBuffers, photometric_residuals
from drone_link.estimation.dvo.reference import SelectionParams, prepare_level
from drone_link.se3 import invert_T, rotation_angle, se3_exp
from drone_link.sim.arena import load_arena
from drone_link.sim.camera import CameraConfig, RgbdCamera

pytestmark = pytest.mark.dataset


def _pose_error(T_CkC0: np.ndarray, T_C0Ck_true: np.ndarray) -> tuple[float, float]:
    """(translation [m], rotation [deg]) between an estimate and the truth."""
    E = invert_T(T_CkC0) @ T_C0Ck_true
    return float(np.linalg.norm(E[:3, 3])), float(np.degrees(rotation_angle(E[:3, :3])))


def _track_pair(frame, T_SD, params=None, transform=None):
    gray, depth, K = frame
    g0, d0 = rerender(gray, depth, K, np.eye(4))
    g1, d1 = rerender(gray, depth, K, T_SD)
    if transform is not None:
        g1, d1 = transform(g1, d1)
    odo = DenseRgbdOdometry(K, params)
    first = odo.track(0.0, g0, d0)
    return first, odo.track(1.0 / 30.0, g1, d1)


def test_first_frame_is_the_origin(fr1_frame):
    gray, depth, K = fr1_frame
    result = DenseRgbdOdometry(K).track(5.0, gray, depth)
    assert not result.ok
    assert result.reason is TrackingFailure.FIRST_FRAME
    np.testing.assert_array_equal(result.T_CkC0, np.eye(4))


@pytest.mark.parametrize("finest_level", [0, 1])
def test_recovers_known_motion_of_a_rerendered_real_frame(fr1_frame, rng, finest_level):
    for _ in range(4):
        xi = np.concatenate([rng.uniform(-0.02, 0.02, 3), rng.uniform(-0.02, 0.02, 3)])
        T_SD = se3_exp(xi)  # takes C0 coordinates to C1: C1 = the moved camera
        _, result = _track_pair(fr1_frame, T_SD, DvoParams(finest_level=finest_level))
        assert result.ok, result.reason
        trans, rot = _pose_error(result.T_CkC0, invert_T(T_SD))
        assert trans < 2e-3
        assert rot < 0.1
        np.testing.assert_allclose(result.p_C0Ck_C0, invert_T(T_SD)[:3, 3], atol=2e-3)


def test_exposure_change_and_missing_depth(fr1_frame, rng):
    T_SD = se3_exp(np.array([0.015, -0.01, 0.01, 0.01, -0.015, 0.005]))

    def degrade(g, d):
        drop = rng.random(d.shape) < 0.3
        return np.clip(1.25 * g + 0.04, 0.0, 1.0).astype(np.float32), np.where(drop, 0.0, d)

    _, result = _track_pair(fr1_frame, T_SD, transform=degrade)
    assert result.ok, result.reason
    trans, rot = _pose_error(result.T_CkC0, invert_T(T_SD))
    assert trans < 3e-3
    assert rot < 0.15


def test_brightness_model_is_what_handles_the_exposure_change(fr1_frame):
    T_SD = se3_exp(np.array([0.015, -0.01, 0.01, 0.01, -0.015, 0.005]))

    def darker(g, d):
        return (0.6 * g).astype(np.float32), d

    with_model = _track_pair(fr1_frame, T_SD, transform=darker)[1]
    without = _track_pair(fr1_frame, T_SD, DvoParams(estimate_brightness=False), darker)[1]
    err_with = _pose_error(with_model.T_CkC0, invert_T(T_SD))[0]
    err_without = _pose_error(without.T_CkC0, invert_T(T_SD))[0] if without.ok else np.inf
    assert err_with < 3e-3
    assert err_with < err_without


@pytest.fixture(scope="module")
def orbit_frames(fr1_frame):
    gray, depth, K = fr1_frame
    return [(T, *rerender(gray, depth, K, invert_T(T))) for T in orbit_poses(45)]


@pytest.mark.parametrize(
    ("params", "max_drift_m"),
    [(DvoParams(), 0.004), (DvoParams(keyframe_max_translation_m=0.0), 0.02)],
    ids=["keyframes", "frame_to_frame"],
)
def test_tracks_a_rerendered_sequence_with_small_drift(
    fr1_frame, orbit_frames, params, max_drift_m
):
    odo = DenseRgbdOdometry(fr1_frame[2], params)
    worst = 0.0
    keyframes = 0
    for k, (T_C0Ck, g, d) in enumerate(orbit_frames):
        result = odo.track(k / 30.0, g, d)
        assert result.ok or k == 0, (k, result.reason)
        keyframes += result.keyframe
        worst = max(worst, _pose_error(result.T_CkC0, T_C0Ck)[0])
    assert worst < max_drift_m
    if params.keyframe_max_translation_m > 0.0:
        assert 1 < keyframes < len(orbit_frames) // 2


def test_reports_too_few_pixels_when_the_reference_has_no_depth(fr1_frame):
    gray, depth, K = fr1_frame
    odo = DenseRgbdOdometry(K, DvoParams(keyframe_max_translation_m=0.0))
    odo.track(0.0, gray, depth)
    # tracked against the previous frame's depth: fine; but it becomes the next reference
    assert odo.track(0.033, gray, np.zeros_like(depth)).ok
    result = odo.track(0.066, gray, depth)
    assert not result.ok
    assert result.reason is TrackingFailure.TOO_FEW_PIXELS
    np.testing.assert_allclose(result.T_CkC0, np.eye(4), atol=1e-6)


def test_reports_failure_on_an_unrelated_image_then_recovers(fr1_frame, rng):
    gray, depth, K = fr1_frame
    odo = DenseRgbdOdometry(K)
    odo.track(0.0, gray, depth)
    noise = rng.random(gray.shape).astype(np.float32)
    bad = odo.track(0.033, noise, depth)
    assert not bad.ok
    assert bad.reason in (TrackingFailure.LARGE_RESIDUAL, TrackingFailure.DIVERGED)
    T_SD = se3_exp(np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0]))
    g, d = rerender(noise, depth, K, T_SD)
    again = odo.track(0.066, g, d)
    assert again.ok, again.reason


def test_reset_starts_a_new_origin(fr1_frame):
    T_SD = se3_exp(np.array([0.01, 0.0, 0.0, 0.0, 0.01, 0.0]))
    gray, depth, K = fr1_frame
    odo = DenseRgbdOdometry(K)
    odo.track(0.0, gray, depth)
    g, d = rerender(gray, depth, K, T_SD)
    assert odo.track(0.033, g, d).ok
    odo.reset()
    assert odo.track(0.066, g, d).reason is TrackingFailure.FIRST_FRAME


def test_jacobian_matches_finite_differences(fr1_frame):
    gray, depth, K = fr1_frame
    ref = prepare_level(gray, depth, K, SelectionParams(max_pixels=3000))

    def residuals(T):
        out = WarpBuffers.empty(ref.count)
        photometric_residuals(ref.P_R, ref.I_R, gray, T, K, 0.0, 0.0, out)
        return out.r, out.valid

    r0, _ = residuals(np.eye(4))
    for k in range(6):
        e = np.zeros(6)
        e[k] = 1e-4
        r1, valid = residuals(se3_exp(e))
        numeric = (r1 - r0) / 1e-4
        strong = valid & (np.abs(ref.J[:, k]) > np.percentile(np.abs(ref.J[:, k]), 50))
        assert np.corrcoef(numeric[strong], ref.J[strong, k])[0, 1] > 0.85
        assert np.median(numeric[strong] / ref.J[strong, k]) == pytest.approx(1.0, abs=0.05)


def test_rejects_frames_of_the_wrong_size(fr1_frame):
    gray, depth, K = fr1_frame
    odo = DenseRgbdOdometry(K)
    with pytest.raises(DvoInputError, match="must both be"):
        odo.track(0.0, gray[:240], depth[:240])
    with pytest.raises(DvoInputError):
        odo.track(0.0, gray, depth[:, :320])


@pytest.mark.parametrize(
    ("accel", "expected_frames"),
    [(2.0, 2), (1e-4, 3)],
    ids=["images_win_at_2_m_s2", "prior_wins_at_1e-4_m_s2"],
)
def test_motion_prior_weighs_constant_velocity_against_the_images(
    fr1_frame, accel, expected_frames
):
    """The camera moves 5 mm per frame along x for two frames (tracked with the defaults),
    then the third image repeats the second (the camera stopped). With a realistic
    acceleration bound for that frame the images win; with a near-zero one the
    constant-velocity prediction wins (sign and scale of the prior term)."""
    gray, depth, K = fr1_frame
    step = 0.005
    odo = DenseRgbdOdometry(K)
    for k, shown in enumerate((0, 1, 2, 2)):
        if k == 3:
            odo.params = DvoParams(prior_accel_m_s2=accel, prior_accel_rad_s2=accel)
        T_SD = se3_exp(np.array([-step * shown, 0.0, 0.0, 0.0, 0.0, 0.0]))
        result = odo.track(k / 30.0, *rerender(gray, depth, K, T_SD))
        assert result.ok or k == 0, result.reason
    np.testing.assert_allclose(result.p_C0Ck_C0, [step * expected_frames, 0.0, 0.0], atol=1e-3)


def test_prior_precision_follows_the_frame_interval(fr1_frame):
    odo = DenseRgbdOdometry(fr1_frame[2], DvoParams(prior_accel_m_s2=2.0, prior_accel_rad_s2=4.0))
    dt = 1.0 / 30.0
    np.testing.assert_allclose(
        odo._prior_precision(dt), [(0.5 * 2.0 * dt**2) ** -2] * 3 + [(0.5 * 4.0 * dt**2) ** -2] * 3
    )
    np.testing.assert_allclose(odo._prior_precision(2 * dt), odo._prior_precision(dt) / 16)
    off = DenseRgbdOdometry(fr1_frame[2], DvoParams(prior_accel_m_s2=0.0, prior_accel_rad_s2=0.0))
    np.testing.assert_array_equal(off._prior_precision(dt), np.zeros(6))


def test_poses_stay_rotations_over_a_long_run():
    """Keyframe chains multiply hundreds of transforms and invert them by transposition: the
    pose must stay on SO(3) (it once drifted off it, ×4 every 5 frames on a 10 s run)."""
    arena = load_arena("paper")
    camera = RgbdCamera(CameraConfig(width=160, height=120), arena)
    n = 240
    motion = orbit_poses(n, period_s=2.0, amplitude_m=0.25, amplitude_rad=0.3)
    T_CW = np.einsum("ij,njk->nik", StartPose().T_CW(), motion)
    odo = DenseRgbdOdometry(camera.intrinsics, DvoParams.for_width(160))
    worst, keyframes = 0.0, 0
    for k, frame in enumerate(
        render_frames(camera, np.arange(n) / 30.0, T_CW, np.random.default_rng(1))
    ):
        result = odo.track(k / 30.0, frame.rgb, frame.depth_mm.astype(np.float32) * 1e-3)
        R = result.R_CkC0
        worst = max(worst, float(np.abs(R @ R.T - np.eye(3)).max()))
        keyframes += int(result.keyframe)
    assert keyframes > 40  # the chain is long
    assert worst < 1e-12
    np.testing.assert_allclose(result.T_CkC0[:3, 3], motion[-1][:3, 3], atol=0.02)
