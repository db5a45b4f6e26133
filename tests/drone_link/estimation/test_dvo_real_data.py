"""Dense RGB-D odometry on the real frames of ../shared/data against ground truth and OpenCV."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.datasets.tum import TUM_INTRINSICS, load_sequence
from drone_link.estimation.dvo import DenseRgbdOdometry
from drone_link.evaluation.opencv_baseline import OpenCvMode, OpenCvOdometry, OpenCvSettings
from drone_link.evaluation.trajectory_metrics import (
    absolute_trajectory_error,
    relative_pose_error,
)
from drone_link.evaluation.undistortion import FR1_DISTORTION, undistort_rgbd
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import poses_at

pytestmark = pytest.mark.dataset

SUN3D = PinholeIntrinsics(570.342, 570.342, 320.0, 240.0)


@pytest.fixture(scope="module")
def sun3d(shared_data):
    seq = load_sequence(shared_data / "sun3d_fragment1", depth_scale=1000.0)
    return seq, [(seq.read_gray(k), seq.read_depth(k)) for k in range(len(seq))]


def _ours(seq, frames, K):
    odo = DenseRgbdOdometry(K)
    results = [odo.track(float(seq.t[k]), g, d) for k, (g, d) in enumerate(frames)]
    return results, np.array([r.T_CkC0 for r in results])


def _opencv(frames, K, mode):
    odo = OpenCvOdometry(K, mode)
    return np.array([odo.track(g, d) for g, d in frames])


@pytest.fixture(scope="module")
def sun3d_ours(sun3d):
    seq, frames = sun3d
    results, ours = _ours(seq, frames, SUN3D)
    t_gt, T_gt = seq.groundtruth
    return results, ours, relative_pose_error(seq.t, ours, t_gt, T_gt, delta=1.0)


def test_sun3d_tracks_every_frame_with_small_one_second_rpe(sun3d, sun3d_ours):
    seq, _ = sun3d
    results, ours, rpe = sun3d_ours
    assert all(r.ok for r in results[1:])
    assert rpe.count == 19
    assert rpe.trans_rmse < 0.045  # measured 0.035 m/s; OpenCV's best mode (RGB): 0.051
    ate = absolute_trajectory_error(seq.t, ours, *seq.groundtruth)
    assert ate[0] < 0.02  # measured 0.016 m


@pytest.mark.slow
def test_sun3d_one_second_rpe_beats_every_opencv_mode_by_20_percent(sun3d, sun3d_ours):
    seq, frames = sun3d
    t_gt, T_gt = seq.groundtruth
    best = min(
        relative_pose_error(seq.t, _opencv(frames, SUN3D, m), t_gt, T_gt, delta=1.0).trans_rmse
        for m in OpenCvMode
    )
    assert sun3d_ours[2].trans_rmse < 0.8 * best


def test_fr1_xyz_tracks_and_beats_opencv_over_0_2_s_windows(shared_data):
    """fr1_xyz (9 frames, 0.3 s), as ``scripts/bench_vo.py`` scores it: undistorted frames,
    ground truth at the image timestamps, RPE over 0.2 s windows."""
    seq = load_sequence(shared_data / "tum_fr1_xyz_first10")
    K = TUM_INTRINSICS["fr1"]
    frames = [(seq.read_gray(k), seq.read_depth(k)) for k in range(len(seq))]
    frames = undistort_rgbd(frames, K, FR1_DISTORTION)
    T_gt = poses_at(*seq.groundtruth, seq.t)
    results, ours = _ours(seq, frames, K)
    assert all(r.ok for r in results[1:])
    ours_rpe = relative_pose_error(seq.t, ours, seq.t, T_gt, delta=0.2)
    best = min(
        relative_pose_error(seq.t, _opencv(frames, K, m), seq.t, T_gt, delta=0.2).trans_rmse
        for m in OpenCvMode
    )
    # measured 0.0351 m/s against OpenCV RGB 0.0392 (2 windows: a regression guard)
    assert ours_rpe.trans_rmse < best
    assert ours_rpe.trans_rmse / 0.2 < 0.04
    assert absolute_trajectory_error(seq.t, ours, seq.t, T_gt)[0] < 0.005  # measured 3.7 mm


def test_opencv_settings_reach_cv2_odometry(sun3d):
    _, frames = sun3d
    odo = OpenCvOdometry(SUN3D, OpenCvMode.DEPTH, OpenCvSettings(max_depth_m=0.3))
    for g, d in frames[:3]:
        odo.track(g, d)
    assert odo.failures == 2  # nothing within 0.3 m: ICP has no points
    default = OpenCvOdometry(SUN3D, OpenCvMode.DEPTH)
    for g, d in frames[:3]:
        default.track(g, d)
    assert default.failures == 0
