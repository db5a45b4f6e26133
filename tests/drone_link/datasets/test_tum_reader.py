"""TUM RGB-D reader: lists, association, depth scale, trajectories, intrinsics, errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from drone_link.datasets.association import associate
from drone_link.datasets.tum import (
    TUM_INTRINSICS,
    DatasetError,
    TumSequenceWriter,
    load_sequence,
    parse_intrinsics,
    read_trajectory,
    write_trajectory,
)
from drone_link.frames import so3_exp
from drone_link.se3 import make_T


def test_associate_is_greedy_nearest_and_one_to_one():
    a = [0.00, 0.033, 0.066, 0.10]
    b = [0.005, 0.030, 0.036, 0.20]
    # 0.033 is nearest to 0.030 (3 ms) and 0.036 (3 ms): each b is used once
    assert associate(a, b, 0.02) == [(0, 0), (1, 1)] or associate(a, b, 0.02) == [(0, 0), (1, 2)]
    assert associate(a, b, 0.001) == []
    pairs = associate(a, b, 0.04)
    assert len({j for _, j in pairs}) == len(pairs)
    assert (2, 2) in pairs or (2, 1) in pairs


@pytest.mark.dataset
def test_fr1_xyz_has_nine_associated_pairs(shared_data):
    seq = load_sequence(shared_data / "tum_fr1_xyz_first10")
    assert len(seq) == 9  # README: 10 frames, 9 pairs associate within 0.02 s
    depth = seq.read_depth(0)
    raw = cv2.imread(str(seq.depth_paths[0]), cv2.IMREAD_UNCHANGED)
    np.testing.assert_allclose(depth, raw / 5000.0, rtol=1e-6)
    gray = seq.read_gray(0)
    assert gray.shape == (480, 640) and gray.dtype == np.float32 and 0.0 <= gray.min() <= 1.0
    assert seq.groundtruth is not None and seq.groundtruth[1].shape[1:] == (4, 4)


@pytest.mark.dataset
def test_sun3d_depth_is_in_millimetres(shared_data):
    seq = load_sequence(shared_data / "sun3d_fragment1", depth_scale=1000.0)
    assert len(seq) == 50
    valid = seq.read_depth(0)[seq.read_depth(0) > 0]
    assert 0.3 < np.median(valid) < 6.0  # an office at metres, not 5× too near


def test_trajectory_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    t = np.array([1.0, 1.5, 2.25])
    T = np.array([make_T(so3_exp(rng.normal(size=3)), rng.normal(size=3)) for _ in t])
    path = tmp_path / "traj.txt"
    write_trajectory(path, t, T)
    t2, T2 = read_trajectory(path)
    np.testing.assert_allclose(t2, t)
    np.testing.assert_allclose(T2, T, atol=1e-8)
    # TUM quaternion order is qx qy qz qw
    first = path.read_text().splitlines()[1].split()
    assert len(first) == 8


def test_parse_intrinsics():
    assert parse_intrinsics("FR2") == TUM_INTRINSICS["fr2"]
    K = parse_intrinsics("570.3,570.3,320,240")
    assert (K.fx, K.cy) == (570.3, 240.0)
    for bad in ("fr4", "1,2,3", "a,b,c,d", "-1,1,1,1"):
        with pytest.raises(DatasetError):
            parse_intrinsics(bad)


def _write_sequence(root: Path, n: int = 3, depth_dtype=np.uint16) -> None:
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    rgb_lines, depth_lines = [], []
    for k in range(n):
        t = 10.0 + k / 30.0
        cv2.imwrite(str(root / "rgb" / f"{k}.png"), np.full((8, 8, 3), 50 * k, np.uint8))
        cv2.imwrite(str(root / "depth" / f"{k}.png"), np.full((8, 8), 50, depth_dtype))
        rgb_lines.append(f"{t:.6f} rgb/{k}.png")
        depth_lines.append(f"{t + 0.005:.6f} depth/{k}.png")
    (root / "rgb.txt").write_text("# colour\n" + "\n".join(rgb_lines) + "\n")
    (root / "depth.txt").write_text("\n".join(depth_lines) + "\n")


def test_errors_name_the_problem(tmp_path):
    with pytest.raises(DatasetError, match="not a directory"):
        load_sequence(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match=r"rgb\.txt: file not found"):
        load_sequence(tmp_path / "empty")
    _write_sequence(tmp_path / "eight_bit", depth_dtype=np.uint8)
    seq = load_sequence(tmp_path / "eight_bit")
    assert len(seq) == 3 and seq.groundtruth is None
    with pytest.raises(DatasetError, match="16-bit"):
        seq.read_depth(0)
    bad = tmp_path / "bad_list"
    _write_sequence(bad)
    (bad / "depth.txt").write_text("abc depth/0.png\n")
    with pytest.raises(DatasetError, match="bad timestamp"):
        load_sequence(bad)


def test_sequence_writer_round_trips_through_the_reader(tmp_path):
    rng = np.random.default_rng(3)
    rgb = [rng.integers(0, 256, (6, 8, 3), dtype=np.uint8) for _ in range(3)]
    depth = [np.where(rng.random((6, 8)) < 0.2, 0.0, rng.uniform(0.5, 6.0, (6, 8))) for _ in rgb]
    t = np.array([0.0, 1.0 / 30.0, 2.0 / 30.0])
    T = np.array([make_T(so3_exp([0.0, 0.1 * k, 0.0]), [k, 0.0, 1.0]) for k in range(3)])
    writer = TumSequenceWriter(tmp_path / "seq")
    for k in range(3):
        writer.add(float(t[k]), rgb[k], depth[k])
    assert not (tmp_path / "seq" / "rgb.txt").exists()  # no lists before close
    writer.close((t, T))
    seq = load_sequence(tmp_path / "seq")
    np.testing.assert_allclose(seq.t, t, atol=1e-6)
    for k in range(3):
        bgr = cv2.imread(str(seq.rgb_paths[k]))
        np.testing.assert_array_equal(bgr[..., ::-1], rgb[k])
        np.testing.assert_allclose(seq.read_depth(k), depth[k], atol=0.5 / 5000.0 + 1e-7)
    assert seq.groundtruth is not None
    np.testing.assert_allclose(seq.groundtruth[1], T, atol=1e-8)


def test_sequence_writer_refuses_depth_beyond_16_bits(tmp_path):
    writer = TumSequenceWriter(tmp_path / "seq")
    with pytest.raises(DatasetError, match="16-bit"):
        writer.add(0.0, np.zeros((2, 2, 3), np.uint8), np.full((2, 2), 14.0))
