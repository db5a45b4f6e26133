"""The library behind ``hapteleop vo-eval``: the camera of a sequence and the scores."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.datasets.tum import TUM_INTRINSICS, DatasetError
from drone_link.evaluation.vo_sequence import sequence_intrinsics, trajectory_scores
from drone_link.se3 import make_T


def _straight_line(speed_m_s: float, rate_hz: float = 30.0, duration_s: float = 2.0):
    t = np.arange(round(duration_s * rate_hz) + 1) / rate_hz
    T = np.array([make_T(np.eye(3), np.array([speed_m_s * tk, 0.0, 0.0])) for tk in t])
    return t, T


def test_a_preset_keeps_its_calibration_and_numbers_take_the_image_size() -> None:
    assert sequence_intrinsics("fr1", 640, 480) == TUM_INTRINSICS["fr1"]
    own = sequence_intrinsics("300,300,160,120", 320, 240)
    assert (own.fx, own.cx, own.width, own.height) == (300.0, 160.0, 320, 240)
    with pytest.raises(DatasetError, match="pass FX,FY,CX,CY"):
        sequence_intrinsics("fr1", 320, 240)


def test_a_ten_percent_fast_estimate_is_off_by_a_tenth_of_the_speed() -> None:
    t, T_gt = _straight_line(0.5)
    _, T_est = _straight_line(0.55)
    scores = trajectory_scores(t, T_est, t, T_gt)
    # 0.05 m/s too fast: 0.05 m per 1 s window, 0.05/30 m per frame (scaled back to m/s)
    assert scores["rpe_1s"]["trans_rmse_m_per_s"] == pytest.approx(0.05, rel=1e-9)
    assert scores["rpe_frame"]["trans_rmse_m_per_s"] == pytest.approx(0.05, rel=1e-9)
    assert scores["rpe_1s"]["rot_rmse_deg_per_s"] == pytest.approx(0.0, abs=1e-9)
    assert scores["ate_rmse_m"] > 0.0


def test_a_sequence_shorter_than_a_second_has_no_one_second_score() -> None:
    t, T = _straight_line(0.5, duration_s=0.5)
    scores = trajectory_scores(t, T, t, T)
    assert scores["rpe_1s"] is None
    assert scores["rpe_frame"]["trans_rmse_m_per_s"] == pytest.approx(0.0, abs=1e-12)
