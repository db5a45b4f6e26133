"""``hapteleop render-sequence`` end to end: a TUM-layout sequence that ``vo-eval`` reads and
scores, and one-line errors for input it cannot use."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from drone_link.datasets.rerender import orbit_poses
from drone_link.datasets.tum import load_sequence, write_trajectory
from station.cli import main


def _trajectory(path: Path, amplitude_m: float = 0.1) -> Path:
    """A 1.7 s hand-held-like wobble at 100 Hz in TUM format."""
    poses = orbit_poses(170, rate_hz=100.0, period_s=1.2, amplitude_m=amplitude_m)
    write_trajectory(path, 50.0 + np.arange(170) / 100.0, poses)
    return path


@pytest.mark.integration
def test_rendered_sequence_is_read_and_scored_by_vo_eval(tmp_path, capsys):
    seq_dir = tmp_path / "seq"
    args = ["render-sequence", "--trajectory", str(_trajectory(tmp_path / "gt.txt"))]
    args += ["--out", str(seq_dir), "--size", "320x240", "--duration", "0"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    info = json.loads((seq_dir / "sequence.json").read_text())
    assert info["frames"] == 51 and info["size"] == "320x240"
    assert 0.5 < info["depth_valid_fraction"] <= 1.0
    seq = load_sequence(seq_dir)
    assert len(seq) == 51 and seq.groundtruth is not None
    assert seq.read_depth(0).shape == (240, 320)
    intrinsics = ",".join(str(v) for v in info["intrinsics"])
    assert f"--intrinsics {','.join(f'{v:.4f}' for v in info['intrinsics'])}" in printed
    vo = ["vo-eval", str(seq_dir), "--out", str(tmp_path / "traj.txt")]
    assert main([*vo, "--intrinsics", intrinsics, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["tracking_failures"] == 0
    assert report["rpe_1s"]["trans_rmse_m_per_s"] < 0.01  # ours: ≈ 0.002 on this motion
    assert report["rpe_1s"]["rot_rmse_deg_per_s"] < 0.5


def test_refuses_a_trajectory_that_leaves_the_arena(tmp_path, capsys):
    gt = _trajectory(tmp_path / "gt.txt")
    args = ["render-sequence", "--trajectory", str(gt), "--out", str(tmp_path / "s")]
    code = main([*args, "--start=2.95,0,1.2"])
    err = capsys.readouterr().err
    assert code != 0
    assert "from a surface of arena 'paper'" in err and "Traceback" not in err
    assert not (tmp_path / "s").exists()


def test_keeps_an_existing_sequence_without_force(tmp_path, capsys):
    gt = _trajectory(tmp_path / "gt.txt")
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "rgb.txt").write_text("# mine\n")
    code = main(["render-sequence", "--trajectory", str(gt), "--out", str(tmp_path / "s")])
    assert code != 0
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "s" / "rgb.txt").read_text() == "# mine\n"
