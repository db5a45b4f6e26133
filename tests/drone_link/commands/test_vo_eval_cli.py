"""``hapteleop vo-eval`` end to end on real and re-rendered TUM-layout sequences."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from drone_link.datasets.rerender import orbit_poses, rerender
from drone_link.datasets.tum import (
    TUM_INTRINSICS,
    load_sequence,
    read_trajectory,
    write_trajectory,
)
from drone_link.se3 import invert_T, tum_from_T
from station.cli import main


def _write_rerendered_sequence(shared_data: Path, root: Path, n: int = 36) -> np.ndarray:
    """A TUM-layout sequence of one real fr1 frame seen along a known orbit; returns poses."""
    seq = load_sequence(shared_data / "tum_fr1_xyz_first10")
    gray, depth = seq.read_gray(0), seq.read_depth(0)
    K = TUM_INTRINSICS["fr1"]
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    poses = orbit_poses(n)
    rgb, dep, gt = [], [], ["# timestamp tx ty tz qx qy qz qw"]
    for k, T in enumerate(poses):
        t = 100.0 + k / 30.0
        g, d = rerender(gray, depth, K, invert_T(T))
        cv2.imwrite(str(root / "rgb" / f"{k:04d}.png"), np.rint(g * 255).astype(np.uint8))
        cv2.imwrite(str(root / "depth" / f"{k:04d}.png"), np.rint(d * 5000).astype(np.uint16))
        rgb.append(f"{t:.6f} rgb/{k:04d}.png")
        dep.append(f"{t + 0.004:.6f} depth/{k:04d}.png")
        p, q = tum_from_T(T)
        gt.append(f"{t:.6f} " + " ".join(f"{x:.9f}" for x in (*p, *q)))
    (root / "rgb.txt").write_text("\n".join(rgb) + "\n")
    (root / "depth.txt").write_text("\n".join(dep) + "\n")
    (root / "groundtruth.txt").write_text("\n".join(gt) + "\n")
    return poses


@pytest.mark.dataset
def test_vo_eval_on_a_rerendered_sequence_reports_small_errors(shared_data, tmp_path, capsys):
    poses = _write_rerendered_sequence(shared_data, tmp_path / "seq")
    out = tmp_path / "traj.txt"
    assert main(["vo-eval", str(tmp_path / "seq"), "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["frames"] == len(poses)
    assert report["tracking_failures"] == 0
    assert report["rpe_1s"]["windows"] == len(poses) - 31
    assert report["rpe_1s"]["trans_rmse_m_per_s"] < 0.005
    assert report["rpe_1s"]["rot_rmse_deg_per_s"] < 0.2
    assert report["ate_rmse_m"] < 0.003
    t, T = read_trajectory(out)
    assert t.size == len(poses)
    np.testing.assert_allclose(T[0], np.eye(4), atol=1e-9)  # first camera at the origin
    np.testing.assert_allclose(T[-1][:3, 3], poses[-1][:3, 3], atol=0.005)


@pytest.mark.dataset
def test_vo_eval_text_output_and_max_frames_on_real_data(shared_data, tmp_path, capsys):
    out = tmp_path / "t.txt"
    code = main(
        [
            "vo-eval",
            str(shared_data / "tum_fr1_xyz_first10"),
            "--out",
            str(out),
            "--max-frames",
            "5",
            "--intrinsics",
            "517.3,516.5,318.6,255.3",
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "frames: 5" in text
    assert "sequence shorter than 1 s" in text
    assert "RPE (frame to frame, 4)" in text
    assert len(out.read_text().splitlines()) == 6


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--intrinsics", "fr9"], "expected fr1, fr2, fr3"),
    ],
)
def test_vo_eval_bad_arguments_give_one_line_errors(tmp_path, capsys, argv, message):
    (tmp_path / "seq").mkdir()
    code = main(["vo-eval", str(tmp_path / "seq"), "--out", str(tmp_path / "o.txt"), *argv])
    assert code == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_vo_eval_missing_layout(tmp_path, capsys):
    assert main(["vo-eval", str(tmp_path / "nope"), "--out", str(tmp_path / "o.txt")]) == 1
    assert "not a directory" in capsys.readouterr().err
    (tmp_path / "seq").mkdir()
    assert main(["vo-eval", str(tmp_path / "seq"), "--out", str(tmp_path / "o.txt")]) == 1
    assert "rgb.txt: file not found" in capsys.readouterr().err


def test_vo_eval_rejects_a_preset_of_the_wrong_size(tmp_path, capsys):
    seq = tmp_path / "small"
    (seq / "rgb").mkdir(parents=True)
    (seq / "depth").mkdir()
    cv2.imwrite(str(seq / "rgb" / "0.png"), np.zeros((240, 320, 3), np.uint8))
    cv2.imwrite(str(seq / "depth" / "0.png"), np.zeros((240, 320), np.uint16))
    (seq / "rgb.txt").write_text("1.0 rgb/0.png\n")
    (seq / "depth.txt").write_text("1.0 depth/0.png\n")
    assert main(["vo-eval", str(seq), "--out", str(tmp_path / "o.txt")]) == 1
    assert "pass FX,FY,CX,CY" in capsys.readouterr().err


def test_distortion_option_defaults_to_the_fr1_coefficients_only_for_fr1() -> None:
    from drone_link.commands.vo_eval import VoEvalError, parse_distortion
    from drone_link.evaluation.undistortion import FR1_DISTORTION

    assert parse_distortion("auto", "fr1") == FR1_DISTORTION
    assert parse_distortion("auto", "fr2") is None
    assert parse_distortion("auto", "570,570,320,240") is None
    assert parse_distortion("none", "fr1") is None
    assert parse_distortion("0.1,0,0,0,0", "fr1") == (0.1, 0.0, 0.0, 0.0, 0.0)
    for bad in ("0.1,0.2", "a,b,c,d,e", "nan,0,0,0,0"):
        with pytest.raises(VoEvalError, match="K1,K2,P1,P2,K3"):
            parse_distortion(bad, "fr1")


@pytest.mark.integration
def test_tracking_option_reaches_the_odometry(tmp_path, capsys):
    """``--tracking frame-to-frame`` makes every frame a keyframe; the default keeps few."""
    seq, gt = tmp_path / "seq", tmp_path / "gt.txt"
    poses = orbit_poses(120, rate_hz=100.0, period_s=1.2, amplitude_m=0.05)
    write_trajectory(gt, np.arange(120) / 100.0, poses)
    render = ["render-sequence", "--trajectory", str(gt), "--out", str(seq), "--duration", "0"]
    assert main([*render, "--size", "320x240"]) == 0
    info = json.loads((seq / "sequence.json").read_text())
    intrinsics = ",".join(str(v) for v in info["intrinsics"])
    reports = {}
    for tracking in ("keyframe", "frame-to-frame"):
        capsys.readouterr()
        argv = ["vo-eval", str(seq), "--out", str(tmp_path / f"{tracking}.txt")]
        argv += ["--intrinsics", intrinsics, "--tracking", tracking, "--json"]
        assert main(argv) == 0
        reports[tracking] = json.loads(capsys.readouterr().out)
    frames = reports["keyframe"]["frames"]
    assert reports["frame-to-frame"]["keyframes"] == frames
    assert reports["keyframe"]["keyframes"] < frames // 2
    assert reports["keyframe"]["tracking"] == "keyframe"
