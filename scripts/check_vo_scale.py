"""Is the translation scale deficit of the odometry on SUN3D ours or the data's?

Usage::

    .venv/bin/python scripts/check_vo_scale.py [--data ../shared/data]          # everything
    .venv/bin/python scripts/check_vo_scale.py --part ratios                    # ≈ 1 min
    .venv/bin/python scripts/check_vo_scale.py --part depth                     # seconds
    .venv/bin/python scripts/check_vo_scale.py --part profile --lags 10 --free all  # ≈ 3 min

Three checks (the sequences of ``scripts/bench_vo.py``, same preparation):

* ``ratios``: translation and rotation travelled over 1 s windows, estimate / ground truth
  (``bench_vo.motion_ratios``), of ours with the motion prior, the depth term, keyframe
  refinement switched off one at a time, tracked to full resolution, and of OpenCV's modes, on
  SUN3D and on the re-rendered orbits (exact ground truth, depth consistent with the motion by
  construction). A pipeline bias shows on the orbits; a mismatch between SUN3D's depth and its
  ground truth shows on SUN3D only.
* ``depth``: what the pyramid's 2 × 2 mean of valid depths does to depth, at the pixels the
  tracker selects: its ratio to the harmonic mean (what a plane's inverse-depth interpolation
  would give) and to the median of the block, per level.
* ``profile``: an independent check of the SUN3D ground-truth scale, without our tracker: frame
  i warped into frame j (full resolution, bilinear, scipy ``least_squares`` with a Cauchy loss
  over 8000 random well-textured pixels of i away from depth edges, Gaussian blur 3 → 1.5 → 0
  px) with the ground-truth relative pose whose translation is scaled by s ∈ [0.6, 1.4], the
  affine brightness always free and, with ``--free direction`` the translation direction,
  ``--free all`` also the rotation, refitted at every s. The s of least photometric cost
  (parabola through the three lowest samples) says which translation the images and the depth
  of i agree with; pooled over all pairs by summing the cost curves, each normalised by its
  minimum. Pairs only at the ground truth's knots (frames 0, 5, 10, …; SUN3D's poses are
  interpolated in between). The same on the re-rendered SUN3D orbit (pairs every 10 frames)
  is the control: there the answer must be 1.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import statistics
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
from bench_vo import (
    SUN3D_INTRINSICS,
    Sequence,
    half_resolution,
    motion_ratios,
    real_sequence,
    run_method,
    run_ours,
    score,
    synthetic_sequence,
)
from scipy.optimize import least_squares

from drone_link.datasets.tum import TUM_INTRINSICS
from drone_link.estimation.dvo import DvoParams
from drone_link.estimation.dvo.pyramid import build_pyramid
from drone_link.estimation.dvo.reference import edge_radius_px, select_pixels
from drone_link.evaluation.undistortion import FR1_DISTORTION
from drone_link.frames import so3_exp
from drone_link.se3 import invert_T

SCALES = np.linspace(0.6, 1.4, 17)
"""Translation scales s of the profile."""

RATIO_VARIANTS = {
    "defaults": {},
    "no prior term": {"prior_accel_m_s2": 0.0, "prior_accel_rad_s2": 0.0},
    "no depth term": {"depth_weight": 0.0},
    "no prior nor depth term": {
        "depth_weight": 0.0,
        "prior_accel_m_s2": 0.0,
        "prior_accel_rad_s2": 0.0,
    },
    "no keyframe refinement": {"refine_keyframes": False},
    "full resolution": {"finest_level": 0},
}


def ratios(sequences: list[Sequence]) -> None:
    """Motion ratios estimate / truth over 1 s windows, ours' variants and OpenCV."""
    for seq in sequences:
        full = seq.intrinsics.width >= 640
        base = DvoParams.for_width(seq.intrinsics.width)
        for name, change in RATIO_VARIANTS.items():
            if not full and "finest_level" in change:
                continue
            poses = run_ours(seq, replace(base, **change))[0]
            trans, rot = motion_ratios(seq, poses, 30)
            rpe = score(seq, poses)[1]
            print(
                f"{seq.name:14s} ours, {name:24s} translation x{trans:.3f} rotation x{rot:.3f} "
                f"RPE {rpe:.4f} m/s",
                flush=True,
            )
        for method in ("RGB", "DEPTH", "RGB_DEPTH"):
            trans, rot = motion_ratios(seq, run_method(seq, method)[0], 30)
            print(
                f"{seq.name:14s} OpenCV {method:23s} translation x{trans:.3f} rotation x{rot:.3f}",
                flush=True,
            )


def depth_means(seq: Sequence) -> None:
    """Pyramid depth (2 × 2 means of valid readings) against the harmonic mean and the median
    of the same level-0 block, at the pixels the tracker selects on each level."""
    params = DvoParams()
    for level in range(1, params.n_levels):
        to_harmonic, to_median = [], []
        for gray, depth in seq.frames:
            grays, depths = build_pyramid(gray, depth, params.n_levels)
            K = seq.intrinsics.scaled(level)
            radius = edge_radius_px(params.selection, K)
            idx = select_pixels(grays[level], depths[level], params.selection, radius)[0]
            w = grays[level].shape[1]
            f = 2**level
            blocks = depth[: depths[level].shape[0] * f, : w * f].reshape(-1, f, w, f)
            blocks = blocks.transpose(0, 2, 1, 3).reshape(-1, f * f)[idx]
            ok = blocks > 0.0
            harmonic = ok.sum(1) / np.where(ok, 1.0 / np.where(ok, blocks, 1.0), 0.0).sum(1)
            median = np.nanmedian(np.where(ok, blocks, np.nan), axis=1)
            mean = depths[level].ravel()[idx]
            to_harmonic.append(mean / harmonic)
            to_median.append(mean / median)
        to_harmonic = np.concatenate(to_harmonic)
        to_median = np.concatenate(to_median)
        print(
            f"{seq.name} level {level}: pyramid depth / harmonic mean of the block: mean "
            f"x{to_harmonic.mean():.5f} (1st-99th percentile "
            f"{np.percentile(to_harmonic, 1):.4f}-{np.percentile(to_harmonic, 99):.4f}); "
            f"/ median: mean x{to_median.mean():.5f}"
        )


def _bilinear(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, img.shape[1] - 1.001)
    v = np.clip(v, 0.0, img.shape[0] - 1.001)
    u0 = u.astype(int)
    v0 = v.astype(int)
    a = u - u0
    b = v - v0
    top = img[v0, u0] * (1.0 - a) + img[v0, u0 + 1] * a
    bottom = img[v0 + 1, u0] * (1.0 - a) + img[v0 + 1, u0 + 1] * a
    return top * (1.0 - b) + bottom * b


def scale_profile(
    seq: Sequence, i: int, j: int, free: str, rng: np.random.Generator
) -> tuple[float, np.ndarray]:
    """``(|t_ij| [m], cost at each of SCALES)``: photometric cost of frame i warped into j
    with the ground-truth relative pose, translation × s (module docstring)."""
    K = seq.intrinsics
    g_i, d_i = seq.frames[i]
    g_j = seq.frames[j][0]
    T = invert_T(seq.T_gt[j]) @ seq.T_gt[i]
    m_gt = float(np.linalg.norm(T[:3, 3]))
    d = T[:3, 3] / m_gt
    e1 = np.cross(d, np.eye(3)[np.argmin(np.abs(d))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    gx = cv2.Sobel(g_i, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
    gy = cv2.Sobel(g_i, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
    mask = (d_i > 0.3) & (d_i < 6.0) & (np.hypot(gx, gy) > 0.02)
    kernel = np.ones((9, 9), np.uint8)
    near = np.where(d_i > 0.0, d_i, np.float32(1e6))
    mask &= cv2.dilate(d_i, kernel) - cv2.erode(near, kernel) < 0.05 * d_i
    v, u = np.nonzero(mask)
    pick = rng.choice(v.size, min(8000, v.size), replace=False)
    v, u = v[pick], u[pick]
    z = d_i[v, u].astype(float)
    P = np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z], axis=1)
    n_rot = 3 if free == "all" else 0
    n_dir = 2 if free in ("all", "direction") else 0

    def residual(x: np.ndarray, m: float, gi: np.ndarray, gj: np.ndarray) -> np.ndarray:
        R = so3_exp(x[:3]) @ T[:3, :3] if n_rot else T[:3, :3]
        tx, ty = (x[n_rot], x[n_rot + 1]) if n_dir else (0.0, 0.0)
        t = m * (d + tx * e1 + ty * e2) / np.sqrt(1.0 + tx * tx + ty * ty)
        Q = P @ R.T + t
        uu = K.fx * Q[:, 0] / Q[:, 2] + K.cx
        vv = K.fy * Q[:, 1] / Q[:, 2] + K.cy
        inside = (uu > 2) & (uu < K.width - 3) & (vv > 2) & (vv < K.height - 3)
        r = _bilinear(gj, uu, vv) - (1.0 + x[-2]) * gi[v, u] - x[-1]
        return np.where(inside, r, 0.0)

    blurred = [
        (cv2.GaussianBlur(g_i, (0, 0), s), cv2.GaussianBlur(g_j, (0, 0), s)) if s else (g_i, g_j)
        for s in (3.0, 1.5, 0.0)
    ]
    x_scale = [0.01] * n_rot + [0.05] * n_dir + [0.05, 0.02]
    costs = []
    for s in SCALES:
        x = np.zeros(n_rot + n_dir + 2)
        for gi, gj in blurred:
            sol = least_squares(
                residual, x, args=(m_gt * s, gi, gj), loss="cauchy", f_scale=0.02, x_scale=x_scale
            )
            x = sol.x
        costs.append(sol.cost)
    return m_gt, np.array(costs)


def best_scale(costs: np.ndarray) -> float:
    """The s of least cost: vertex of the parabola through the lowest sample and its two
    neighbours (the end sample when the minimum is at an end)."""
    k = int(np.argmin(costs))
    if k in (0, costs.size - 1):
        return float(SCALES[k])
    c0, c1, c2 = costs[k - 1 : k + 2]
    h = SCALES[1] - SCALES[0]
    return float(SCALES[k] + 0.5 * h * (c0 - c2) / (c0 - 2.0 * c1 + c2))


def profile(seq: Sequence, lag: int, step: int, free: str) -> None:
    """Best translation scale per frame pair (i, i + lag), i = 0, step, 2 step, …, pooled."""
    rng = np.random.default_rng(0)
    ours = run_ours(seq, DvoParams())[0]
    pooled = np.zeros(SCALES.size)
    bests, ours_ratios = [], []
    for i in range(0, len(seq.frames) - lag, step):
        m_gt, costs = scale_profile(seq, i, i + lag, free, rng)
        pooled += costs / costs.min()
        bests.append(best_scale(costs))
        m_ours = float(np.linalg.norm((invert_T(ours[i + lag]) @ ours[i])[:3, 3]))
        ours_ratios.append(m_ours / m_gt)
        print(
            f"  {seq.name} {i:2d} -> {i + lag:2d}: |t_gt| {1000.0 * m_gt:6.1f} mm, "
            f"best s {bests[-1]:.3f}, cost(s=1) / min {costs[SCALES.size // 2] / costs.min():.3f}"
            f"; ours |t| / |t_gt| {ours_ratios[-1]:.3f}",
            flush=True,
        )
    print(
        f"{seq.name}, lag {lag}, free {free}: pooled best s {best_scale(pooled):.3f}, "
        f"median of pairs {statistics.median(bests):.3f} over {len(bests)} pairs; "
        f"ours: median {statistics.median(ours_ratios):.3f}, correlation with best s "
        f"{np.corrcoef(bests, ours_ratios)[0, 1]:.2f}",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = Path(__file__).resolve().parents[1]
    parser.add_argument("--data", type=Path, default=here.parent / "shared" / "data")
    parser.add_argument("--part", choices=("all", "ratios", "depth", "profile"), default="all")
    parser.add_argument("--lags", default="5,10", help="frame lags of the profile pairs")
    parser.add_argument(
        "--free",
        choices=("none", "direction", "all"),
        default="all",
        help="pose parameters refitted at every scale of the profile (brightness always)",
    )
    args = parser.parse_args()
    cv2.setNumThreads(1)
    sun = real_sequence("sun3d", args.data / "sun3d_fragment1", 1000.0, SUN3D_INTRINSICS)
    fr1 = real_sequence(
        "fr1_xyz",
        args.data / "tum_fr1_xyz_first10",
        5000.0,
        TUM_INTRINSICS["fr1"],
        FR1_DISTORTION,
    )
    orbit = synthetic_sequence("orbit_sun3d", sun, 90, 3.0, None)
    if args.part in ("all", "ratios"):
        ratios(
            [
                sun,
                half_resolution(sun),
                orbit,
                synthetic_sequence("orbit_fr1", fr1, 90, 3.0, None),
                synthetic_sequence("orbit_fr1_fast", fr1, 60, 1.2, None),
            ]
        )
    if args.part in ("all", "depth"):
        depth_means(sun)
    if args.part in ("all", "profile"):
        for lag in (int(x) for x in args.lags.split(",")):
            profile(sun, lag, 5, args.free)
        profile(orbit, 10, 10, args.free)


if __name__ == "__main__":
    main()
