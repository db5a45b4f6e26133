"""The dense RGB-D odometry run over a recorded sequence and scored against its ground truth
(``hapteleop vo-eval``): the camera model of the sequence, the tracking pass, the TUM
benchmark's errors.

Poses are 4×4 ``T_CkC0`` (camera k to the first camera) as the odometry returns them; times
in seconds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from drone_link.datasets.tum import TUM_INTRINSICS, DatasetError, TumSequence, parse_intrinsics
from drone_link.estimation.dvo import DenseRgbdOdometry
from drone_link.evaluation.trajectory_metrics import (
    absolute_trajectory_error,
    relative_pose_error,
)
from drone_link.evaluation.undistortion import RgbdUndistorter
from drone_link.intrinsics import PinholeIntrinsics

Progress = Callable[[int, int], None]
"""Called with ``(frames done, frames in all)`` during :func:`track_sequence`."""


def sequence_intrinsics(text: str, width: int, height: int) -> PinholeIntrinsics:
    """The camera of ``--intrinsics`` ``text`` (a TUM preset, or ``FX,FY,CX,CY`` [px]) for
    images of ``width`` × ``height`` [px]; raises :class:`DatasetError` for a bad ``text`` and
    when a preset is for another image size."""
    intrinsics = parse_intrinsics(text)
    if text.strip().lower() not in TUM_INTRINSICS:
        return replace(intrinsics, width=width, height=height)
    if (width, height) != (intrinsics.width, intrinsics.height):
        raise DatasetError(
            f"images are {width}x{height} but the {text} preset is for "
            f"{intrinsics.width}x{intrinsics.height}; pass FX,FY,CX,CY"
        )
    return intrinsics


@dataclass(frozen=True, eq=False)
class TrackedSequence:
    """The odometry's pass over the first ``len(t)`` frames of a sequence.

    t         : (N,) colour timestamps [s].
    T_CkC0    : (N, 4, 4) camera poses.
    failures  : frames after the first that did not track.
    keyframes : frames that became keyframes.
    busy_s    : time spent in the odometry (wall clock) [s].
    """

    t: np.ndarray
    T_CkC0: np.ndarray
    failures: int
    keyframes: int
    busy_s: float

    @property
    def fps(self) -> float | None:
        """Frames tracked per second of odometry time (None when none was measured)."""
        return len(self.t) / self.busy_s if self.busy_s > 0.0 else None


def track_sequence(
    seq: TumSequence,
    odometry: DenseRgbdOdometry,
    frames: int,
    undistort: RgbdUndistorter | None = None,
    progress: Progress | None = None,
) -> TrackedSequence:
    """Track the first ``frames`` frames of ``seq`` (undistorted first when ``undistort`` is
    given), with the depth timestamps when the sequence has them; raises
    :class:`DatasetError` for a frame whose colour and depth sizes differ."""
    poses = np.empty((frames, 4, 4))
    failures = keyframes = 0
    busy = 0.0
    for k in range(frames):
        gray, depth = seq.read_gray(k), seq.read_depth(k)
        if gray.shape != depth.shape:
            raise DatasetError(f"frame {k}: colour {gray.shape} and depth {depth.shape} differ")
        if undistort is not None:
            gray, depth = undistort(gray, depth)
        t_depth = None if seq.t_depth is None else float(seq.t_depth[k])
        t0 = time.perf_counter()
        result = odometry.track(float(seq.t[k]), gray, depth, t_depth)
        busy += time.perf_counter() - t0
        poses[k] = result.T_CkC0
        failures += int(k > 0 and not result.ok)
        keyframes += int(result.keyframe)
        if progress is not None:
            progress(k + 1, frames)
    return TrackedSequence(seq.t[:frames], poses, failures, keyframes, busy)


def trajectory_scores(
    t: np.ndarray, T_est: np.ndarray, t_gt: np.ndarray, T_gt: np.ndarray
) -> dict[str, Any]:
    """The benchmark's errors of the estimate ``(t, T_est)`` against ``(t_gt, T_gt)``:
    ``rpe_1s`` (1 s windows, m/s and deg/s), ``rpe_frame`` (frame to frame, scaled by the mean
    frame period to m/s and deg/s) and ``ate_rmse_m``; each None when the sequence is too
    short for it."""
    rpe = relative_pose_error(t, T_est, t_gt, T_gt, delta=1.0)
    frame_dt = float(np.mean(np.diff(t))) if t.size > 1 else 0.0
    rpe_frame = relative_pose_error(t, T_est, t_gt, T_gt, delta=1, delta_in_frames=True)
    ate = absolute_trajectory_error(t, T_est, t_gt, T_gt)
    return {
        "rpe_1s": None
        if rpe is None
        else {
            "trans_rmse_m_per_s": rpe.trans_rmse,
            "rot_rmse_deg_per_s": rpe.rot_rmse_deg,
            "windows": rpe.count,
        },
        "rpe_frame": None
        if rpe_frame is None or frame_dt <= 0.0
        else {
            "trans_rmse_m_per_s": rpe_frame.trans_rmse / frame_dt,
            "rot_rmse_deg_per_s": rpe_frame.rot_rmse_deg / frame_dt,
            "pairs": rpe_frame.count,
        },
        "ate_rmse_m": None if ate is None else ate[0],
    }
