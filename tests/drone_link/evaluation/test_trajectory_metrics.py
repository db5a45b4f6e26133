"""TUM-benchmark RPE and ATE, cross-checked against the ``evo`` package."""

from __future__ import annotations

import numpy as np
import pytest
from evo.core import metrics, sync
from evo.core.trajectory import PoseTrajectory3D

from drone_link.evaluation.trajectory_metrics import (
    absolute_trajectory_error,
    align_rigid,
    relative_pose_error,
)
from drone_link.frames import so3_exp
from drone_link.se3 import make_T, se3_exp


def _random_walk(rng: np.random.Generator, n: int) -> np.ndarray:
    T = [np.eye(4)]
    for _ in range(n - 1):
        xi = np.concatenate([rng.normal(0.0, 0.01, 3), rng.normal(0.0, 0.01, 3)])
        T.append(T[-1] @ se3_exp(xi + np.array([0.01, 0, 0, 0, 0.005, 0])))
    return np.array(T)


def _evo(t: np.ndarray, T: np.ndarray) -> PoseTrajectory3D:
    return PoseTrajectory3D(poses_se3=list(T), timestamps=t)


@pytest.fixture
def trajectories():
    rng = np.random.default_rng(7)
    n = 120
    t = 100.0 + np.arange(n) / 30.0
    T_gt = _random_walk(rng, n)
    noise = [se3_exp(np.concatenate([rng.normal(0, 0.003, 3), rng.normal(0, 0.002, 3)])) for _ in t]
    T_est = np.array([g @ e for g, e in zip(T_gt, noise, strict=True)])
    offset = make_T(so3_exp(np.array([0.3, -0.2, 1.0])), np.array([1.0, 2.0, -0.5]))
    return t, offset @ T_est, t, T_gt


def test_rpe_matches_evo_frame_delta(trajectories):
    t, T_est, t_gt, T_gt = trajectories
    ours = relative_pose_error(t, T_est, t_gt, T_gt, delta=30, delta_in_frames=True)
    for mode, ours_value in (
        (metrics.PoseRelation.translation_part, ours.trans_rmse),
        (metrics.PoseRelation.rotation_angle_deg, ours.rot_rmse_deg),
    ):
        rpe = metrics.RPE(mode, delta=30, delta_unit=metrics.Unit.frames, all_pairs=True)
        rpe.process_data((_evo(t_gt, T_gt), _evo(t, T_est)))
        assert ours_value == pytest.approx(rpe.get_statistic(metrics.StatisticsType.rmse), rel=1e-9)


def test_rpe_one_second_equals_30_frames_at_30hz(trajectories):
    t, T_est, t_gt, T_gt = trajectories
    by_time = relative_pose_error(t, T_est, t_gt, T_gt, delta=1.0)
    by_frames = relative_pose_error(t, T_est, t_gt, T_gt, delta=30, delta_in_frames=True)
    # the benchmark drops pairs whose end is the last pose: one pair fewer
    assert by_time.count == by_frames.count - 1
    assert by_time.trans_rmse == pytest.approx(by_frames.trans_rmse, rel=0.05)


def test_rpe_of_perfect_estimate_in_another_world_frame_is_zero(trajectories):
    t, _, t_gt, T_gt = trajectories
    other = make_T(so3_exp(np.array([0.0, 1.0, 0.0])), np.array([5.0, 0.0, 0.0])) @ T_gt
    rpe = relative_pose_error(t, other, t_gt, T_gt, delta=1.0)
    assert rpe.trans_rmse < 1e-12
    assert rpe.rot_rmse_deg < 1e-5


def test_rpe_none_when_sequence_shorter_than_window(trajectories):
    t, T_est, t_gt, T_gt = trajectories
    assert relative_pose_error(t[:10], T_est[:10], t_gt, T_gt, delta=1.0) is None


def test_ate_matches_evo_ape_with_alignment(trajectories):
    t, T_est, t_gt, T_gt = trajectories
    ate, count = absolute_trajectory_error(t, T_est, t_gt, T_gt)
    ref, est = sync.associate_trajectories(_evo(t_gt, T_gt), _evo(t, T_est), max_diff=0.02)
    est.align(ref, correct_scale=False)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    assert count == t.size
    assert ate == pytest.approx(ape.get_statistic(metrics.StatisticsType.rmse), rel=1e-6)


def test_align_rigid_recovers_a_known_transform():
    rng = np.random.default_rng(3)
    p = rng.normal(size=(50, 3))
    R = so3_exp(np.array([0.4, -1.1, 0.7]))
    t = np.array([0.5, -2.0, 3.0])
    R_fit, t_fit = align_rigid(p, p @ R.T + t)
    np.testing.assert_allclose(R_fit, R, atol=1e-12)
    np.testing.assert_allclose(t_fit, t, atol=1e-12)
