"""Benchmark: our dense RGB-D odometry vs OpenCV 5's ``cv2.Odometry`` on the same sequences.

Usage::

    .venv/bin/python scripts/bench_vo.py [--data ../shared/data] [--repeats 3]
    .venv/bin/python scripts/bench_vo.py --speed            # only the speed of ours, SUN3D
    .venv/bin/python scripts/bench_vo.py --ablation         # parameter variants of ours
    .venv/bin/python scripts/bench_vo.py --opencv-variants  # OpenCV under other settings
    .venv/bin/python scripts/bench_vo.py --only sun3d@320,fr1_xyz  # a subset of the sequences
    .venv/bin/python scripts/bench_vo.py --gt-check         # how far the real ground truth goes

Sequences: the real frames in ``../shared/data`` (freiburg1_xyz, 9 frames over 0.3 s; SUN3D,
50 frames) and real frames re-rendered along known trajectories (``orbit_poses``; one clean,
one with exposure flicker and 20 % depth dropouts, one 2.5× faster), each also at 320×240
(grey by 2×2 means, depth by the mean of the valid readings of each 2×2 block, so both stay
registered); and two pieces of the real freiburg1_desk camera motion (10 s and 13 s,
≈ 0.45 m/s) rendered in the paper arena by the simulator's camera with the Xtion noise model
at 640×480 and at 320×240 (``ARENA_PIECES``: exact ground truth, every frame rendered from
the scene, so no tracker is favoured as keyframe trackers are on re-rendered orbits).
freiburg1 frames are undistorted first (its k1 = 0.26 that every pinhole
tracker here ignores) and every real ground truth is interpolated at the image timestamps
(:mod:`drone_link.evaluation.undistortion`): the same input for every method. ``ours``
runs the default parameters (at 640×480 the finest level tracked is 320×240, Kerl's
real-time setting; at 320×240 input, full resolution); ``ours_full`` tracks down to 640×480.

Prints, per sequence and method, translational / rotational RPE over 1 s windows (TUM
``evaluate_rpe.py --fixed_delta``), or over 0.2 s windows divided by 0.2 s for fr1_xyz, too
short for 1 s (m/s and deg/s either way), ATE [m], and frames/s of the odometry alone (median
over ``--repeats`` runs; one thread: OpenCV and BLAS threads set to 1), then the ratios of our
RPE and speed to OpenCV's best mode in the same run. ``--speed``: median milliseconds per
frame of ours on SUN3D, median of ``--repeats`` runs: 640×480 input tracked to 320×240 and to
640×480, and 320×240 input; and on fr1_xyz with and without its depth timestamps.
``--ablation``: the RPE of ours with one parameter changed at a time. ``--opencv-variants``:
every OpenCV mode under a few other settings, real sequences.
``--only``: the main comparison on the named sequences only (comma-separated names as printed).
``--gt-check``: properties of the real ground truth that bound the real-sequence scores: the
frames where the SUN3D trajectory changes velocity (its SfM poses are linear in between), and
per method the ratio of estimated to ground-truth motion over 1 s (fr1: 0.2 s) windows,
translation and rotation separately, and, as a diagnostic only, the RPE of ours with the depth
rescaled by the inverse of its translation ratio (what a scale mismatch between the depth and
the ground truth costs); then, for fr1_xyz, the colour-depth time offsets and the RPE of every
method with each depth map moved to its colour image's time (by the ground truth, or by our own
causal velocity estimate) as a diagnostic of what unsynchronised depth costs.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import statistics
import time
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from drone_link.datasets.arena_sequence import StartPose, anchored_trajectory, render_frames
from drone_link.datasets.rerender import orbit_poses, rerender
from drone_link.datasets.tum import TUM_INTRINSICS, load_sequence, read_trajectory
from drone_link.estimation.dvo import DenseRgbdOdometry, DvoParams
from drone_link.estimation.dvo.pyramid import downsample_depth
from drone_link.estimation.dvo.reference import SelectionParams
from drone_link.evaluation.opencv_baseline import (
    OpenCvMode,
    OpenCvOdometry,
    OpenCvSettings,
)
from drone_link.evaluation.trajectory_metrics import (
    absolute_trajectory_error,
    relative_pose_error,
)
from drone_link.evaluation.undistortion import FR1_DISTORTION, undistort_rgbd
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import invert_T, poses_at, rotation_angle, se3_exp, se3_log
from drone_link.sim.arena import load_arena
from drone_link.sim.camera import CameraConfig, RgbdCamera

SUN3D_INTRINSICS = PinholeIntrinsics(570.342, 570.342, 320.0, 240.0)


@dataclass
class Sequence:
    name: str
    intrinsics: PinholeIntrinsics
    t: np.ndarray
    frames: list[tuple[np.ndarray, np.ndarray]]
    t_gt: np.ndarray
    T_gt: np.ndarray
    t_depth: np.ndarray | None = None
    """When each depth map was taken, where that is not the image's time (TUM)."""


def real_sequence(
    name: str,
    root: Path,
    scale: float,
    K: PinholeIntrinsics,
    distortion: tuple[float, ...] | None = None,
) -> Sequence:
    """Frames of a real sequence, undistorted when ``distortion`` is given, with the ground
    truth interpolated at the image timestamps (:mod:`drone_link.evaluation.undistortion`)
    and the depth timestamps (``TumSequence.t_depth``)."""
    seq = load_sequence(root, depth_scale=scale)
    frames = [(seq.read_gray(k), seq.read_depth(k)) for k in range(len(seq))]
    if distortion is not None:
        frames = undistort_rgbd(frames, K, distortion)
    assert seq.groundtruth is not None
    T_gt = poses_at(*seq.groundtruth, seq.t)
    return Sequence(name, K, seq.t, frames, seq.t.copy(), T_gt, seq.t_depth)


def synthetic_sequence(
    name: str, base: Sequence, n: int, period_s: float, rng: np.random.Generator | None
) -> Sequence:
    gray, depth = base.frames[0]
    poses = orbit_poses(n, period_s=period_s, amplitude_m=0.05, amplitude_rad=0.06)
    frames = []
    for T in poses:
        g, d = rerender(gray, depth, base.intrinsics, invert_T(T))
        if rng is not None:
            g = np.clip(g * rng.uniform(0.85, 1.15) + rng.uniform(-0.03, 0.03), 0.0, 1.0)
            d = np.where(rng.random(d.shape) < 0.2, 0.0, d)
        frames.append((g.astype(np.float32), d.astype(np.float32)))
    t = np.arange(n) / 30.0
    return Sequence(name, base.intrinsics, t, frames, t, poses)


ARENA_PIECES = {
    "arena_desk": (StartPose(), 0.0, 10.0),
    "arena_desk_b": (StartPose((-1.8, 1.2, 1.2), np.deg2rad(-40.0), np.deg2rad(20.0)), 10.0, 13.0),
}
"""Pieces of the real freiburg1_desk camera motion rendered in the paper arena:
``(start pose, offset [s], duration [s])``."""


def arena_sequence(name: str, trajectory: Path, width: int, seed: int) -> Sequence:
    """A piece of ``ARENA_PIECES`` rendered by the simulator's camera (Xtion noise) at
    ``width`` × ¾ width (:mod:`drone_link.datasets.arena_sequence`), exact ground truth."""
    start, offset, duration = ARENA_PIECES[name]
    t_src, T_src = read_trajectory(trajectory)
    t, T_CW = anchored_trajectory(t_src, T_src, start.T_CW(), 30.0, duration, offset)
    camera = RgbdCamera(CameraConfig(width=width, height=width * 3 // 4), load_arena("paper"))
    frames = [
        (
            cv2.cvtColor(f.rgb, cv2.COLOR_RGB2GRAY).astype(np.float32) / np.float32(255.0),
            f.depth_mm.astype(np.float32) * np.float32(1e-3),
        )
        for f in render_frames(camera, t, T_CW, np.random.default_rng(seed))
    ]
    suffix = "" if width >= 640 else f"@{width}"
    return Sequence(name + suffix, camera.intrinsics, t, frames, t, T_CW)


def half_resolution(seq: Sequence) -> Sequence:
    frames = [
        (
            cv2.resize(g, (g.shape[1] // 2, g.shape[0] // 2), interpolation=cv2.INTER_AREA),
            downsample_depth(d),
        )
        for g, d in seq.frames
    ]
    return replace(seq, name=seq.name + "@320", intrinsics=seq.intrinsics.scaled(1), frames=frames)


def run_ours(seq: Sequence, params: DvoParams) -> tuple[np.ndarray, list[float], int]:
    """(poses, seconds per frame in the odometry, failures)."""
    odo = DenseRgbdOdometry(seq.intrinsics, params)
    poses, times, fails = [], [], 0
    for k, (g, d) in enumerate(seq.frames):
        t0 = time.perf_counter()
        t_depth = None if seq.t_depth is None else float(seq.t_depth[k])
        r = odo.track(float(seq.t[k]), g, d, t_depth)
        times.append(time.perf_counter() - t0)
        poses.append(r.T_CkC0)
        fails += int(k > 0 and not r.ok)
    return np.array(poses), times, fails


def run_method(seq: Sequence, method: str) -> tuple[np.ndarray, float, int]:
    """(poses, total seconds in the odometry, failures)."""
    if method.startswith("ours"):
        if method == "ours_full":
            params = DvoParams(finest_level=0)
        else:
            params = DvoParams.for_width(seq.intrinsics.width)
        poses, times, fails = run_ours(seq, params)
        return poses, sum(times), fails
    return run_opencv(seq, OpenCvMode[method], OpenCvSettings())


def run_opencv(
    seq: Sequence, mode: OpenCvMode, settings: OpenCvSettings
) -> tuple[np.ndarray, float, int]:
    """(poses, total seconds in ``cv2.Odometry``, failures)."""
    cv_odo = OpenCvOdometry(seq.intrinsics, mode, settings)
    poses, busy = [], 0.0
    for g, d in seq.frames:
        g8 = np.clip(g * 255.0 + 0.5, 0, 255).astype(np.uint8)
        t0 = time.perf_counter()
        poses.append(cv_odo.track(g8, d))
        busy += time.perf_counter() - t0
    return np.array(poses), busy, cv_odo.failures


SHORT_DELTA_S = 0.2
"""RPE window [s] of sequences too short for 1 s windows (fr1_xyz, 0.3 s)."""


def score(seq: Sequence, poses: np.ndarray) -> tuple[str, float, float, float]:
    delta = 1.0 if seq.t[-1] - seq.t[0] > 1.5 else SHORT_DELTA_S
    rpe = relative_pose_error(seq.t, poses, seq.t_gt, seq.T_gt, delta=delta)
    assert rpe is not None
    kind, trans, rot = f"{delta:g}s", rpe.trans_rmse / delta, rpe.rot_rmse_deg / delta
    ate = absolute_trajectory_error(seq.t, poses, seq.t_gt, seq.T_gt)
    return kind, trans, rot, ate[0] if ate else float("nan")


ABLATION = {
    "defaults": DvoParams(),
    "no prior term": DvoParams(prior_accel_m_s2=0.0, prior_accel_rad_s2=0.0),
    "prior term 1 m/s², 1 rad/s²": DvoParams(prior_accel_m_s2=1.0, prior_accel_rad_s2=1.0),
    "no depth term": DvoParams(depth_weight=0.0),
    "depth term, weight 1": DvoParams(depth_weight=1.0),
    "no depth nor prior term": DvoParams(
        depth_weight=0.0, prior_accel_m_s2=0.0, prior_accel_rad_s2=0.0
    ),
    "12000 pixels per level": DvoParams(selection=SelectionParams(max_pixels=12000)),
    "4000 pixels per level": DvoParams(selection=SelectionParams(max_pixels=4000)),
    "frame-to-frame (no keyframes)": DvoParams(keyframe_max_translation_m=0.0),
    "no brightness model": DvoParams(estimate_brightness=False),
    "no keyframe refinement": DvoParams(refine_keyframes=False),
    "depth-edge window 3x3 at every level": DvoParams(
        selection=SelectionParams(depth_edge_margin_rad=0.0)
    ),
    "neither (defaults before 2026-12-12 19:00)": DvoParams(
        refine_keyframes=False, selection=SelectionParams(depth_edge_margin_rad=0.0)
    ),
    "depth-edge margin 0.0105 rad (6 px)": DvoParams(
        selection=SelectionParams(depth_edge_margin_rad=0.0105)
    ),
    "no depth-edge test": DvoParams(selection=SelectionParams(max_depth_step=1.0)),
    "full resolution": DvoParams(finest_level=0),
    "full resolution, 3x3 depth-edge window": DvoParams(
        finest_level=0, selection=SelectionParams(depth_edge_margin_rad=0.0)
    ),
    "full resolution, 24000 pixels": DvoParams(
        finest_level=0, selection=SelectionParams(max_pixels=24000)
    ),
    "previous defaults": DvoParams(
        depth_weight=0.0,
        prior_accel_m_s2=0.0,
        prior_accel_rad_s2=0.0,
        selection=SelectionParams(max_pixels=12000, depth_edge_margin_rad=0.0),
        refine_keyframes=False,
    ),
}

OPENCV_VARIANTS = {
    "defaults": OpenCvSettings(),
    "max depth 6 m": OpenCvSettings(max_depth_m=6.0),
    "ICP depth difference 0.1 m": OpenCvSettings(max_depth_diff_m=0.1),
    "ICP on 20 % of pixels": OpenCvSettings(max_points_part=0.2),
}


def opencv_variants(sequences: list[Sequence]) -> None:
    """RPE of every OpenCV mode under other settings: is the baseline configured fairly?"""
    print(f"{'OpenCV settings':28s} {'mode':10s} " + " ".join(f"{s.name:>16s}" for s in sequences))
    for name, settings in OPENCV_VARIANTS.items():
        for mode in OpenCvMode:
            cells = []
            for seq in sequences:
                poses, _, _ = run_opencv(seq, mode, settings)
                kind, trans, _, _ = score(seq, poses)
                cells.append(f"{trans:10.4f} {kind:>5s}")
            print(f"{name:28s} {mode.name:10s} " + " ".join(cells))


def motion_ratios(seq: Sequence, poses: np.ndarray, lag: int) -> tuple[float, float]:
    """(translation, rotation) travelled over ``lag``-frame windows, estimate / truth."""
    est = [invert_T(poses[k]) @ poses[k + lag] for k in range(len(poses) - lag)]
    gt = [invert_T(seq.T_gt[k]) @ seq.T_gt[k + lag] for k in range(len(poses) - lag)]
    trans = sum(np.linalg.norm(T[:3, 3]) for T in est) / sum(np.linalg.norm(T[:3, 3]) for T in gt)
    rot = sum(rotation_angle(T[:3, :3]) for T in est) / sum(rotation_angle(T[:3, :3]) for T in gt)
    return float(trans), float(rot)


def gt_check(sequences: list[Sequence]) -> None:
    """Where the real ground truth changes velocity, and motion ratios estimate / truth."""
    for seq in sequences:
        p = seq.T_gt[:, :3, 3]
        accel = np.linalg.norm(p[2:] - 2.0 * p[1:-1] + p[:-2], axis=1)
        knots = [int(k) + 1 for k in np.flatnonzero(accel > 1e-4)]
        print(f"{seq.name}: ground-truth velocity changes (> 0.1 mm/frame²) at frames {knots}")
        lag = round((1.0 if seq.t[-1] - seq.t[0] > 1.5 else SHORT_DELTA_S) * 30.0)
        ratios = {
            method: motion_ratios(seq, run_method(seq, method)[0], lag)
            for method in ["ours", "RGB", "DEPTH", "RGB_DEPTH"]
        }
        for method, (trans, rot) in ratios.items():
            print(
                f"  {method:10s} over {lag} frames: translation x{trans:.3f}, rotation x{rot:.3f}"
            )
        scale = 1.0 / ratios["ours"][0]
        scaled = replace(seq, frames=[(g, d * scale) for g, d in seq.frames])
        _, rpe, _, _ = score(scaled, run_method(scaled, "ours")[0])
        print(f"  diagnostic: ours with the depth x{scale:.3f}: RPE {rpe:.4f} m/s")


def depth_timing(seq: Sequence, root: Path) -> None:
    """What the colour-depth time offset of a TUM sequence costs (diagnostic): every method on
    the frames as recorded (ours with and without the depth timestamps), then with every depth
    map moved from its own timestamp to its colour image's, by the ground-truth motion or by
    our own velocity (backward difference of our trajectory without the depth timestamps:
    what a causal tracker knows), re-rendered (:func:`rerender`)."""
    assert seq.t_depth is not None
    print(f"{seq.name}: colour - depth time [ms] {np.round(1000.0 * (seq.t - seq.t_depth), 1)}")
    groundtruth = load_sequence(root).groundtruth
    assert groundtruth is not None
    T_depth = poses_at(*groundtruth, seq.t_depth)
    blind = replace(seq, t_depth=None)
    ours = run_method(blind, "ours")[0]
    moved: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {
        "re-rendered in place (control)": [],
        "moved by ground truth": [],
        "moved by our own velocity": [],
    }
    for k, (g, d) in enumerate(seq.frames):
        step = invert_T(ours[k - 1]) @ ours[k] if k > 0 else np.eye(4)
        dt = seq.t[k] - seq.t[k - 1] if k > 0 else 1.0
        motions = (
            np.eye(4),
            invert_T(seq.T_gt[k]) @ T_depth[k],
            se3_exp(se3_log(step) * (seq.t_depth[k] - seq.t[k]) / dt),
        )
        for frames, T_SD in zip(moved.values(), motions, strict=True):
            frames.append((g, rerender(g, d, seq.intrinsics, T_SD)[1]))
    cases = {"as recorded, depth times given to ours": seq, "as recorded, not given": blind}
    cases |= {name: replace(blind, frames=frames) for name, frames in moved.items()}
    for name, s in cases.items():
        rpe = [score(s, run_method(s, m)[0])[1] for m in ("ours", "ours_full", "RGB", "RGB_DEPTH")]
        print(
            f"  {name:40s} RPE m/s: ours {rpe[0]:.4f}, ours_full {rpe[1]:.4f}, "
            f"RGB {rpe[2]:.4f}, RGB_DEPTH {rpe[3]:.4f}"
        )


def ablation(sequences: list[Sequence]) -> None:
    print(f"{'variant':32s} " + " ".join(f"{s.name:>16s}" for s in sequences))
    for name, params in ABLATION.items():
        cells = []
        for seq in sequences:
            poses, _, _ = run_ours(seq, params)
            kind, trans, _, _ = score(seq, poses)
            cells.append(f"{trans:10.4f} {kind:>5s}")
        print(f"{name:32s} " + " ".join(cells))


def depth_timing_speed(seq: Sequence, repeats: int) -> None:
    """Median ms per frame of ours on a sequence with depth timestamps, told them or not,
    interleaved: the cost of moving the depth (:mod:`drone_link.estimation.dvo.depth_timing`)."""
    told, blind = [], []
    for _ in range(repeats):
        told.extend(run_ours(seq, DvoParams())[1][2:])
        blind.extend(run_ours(replace(seq, t_depth=None), DvoParams())[1][2:])
    ms, ms_blind = 1000.0 * statistics.median(told), 1000.0 * statistics.median(blind)
    print(
        f"ours on {seq.name}, depth timestamps given: {ms:.2f} ms/frame; not given "
        f"{ms_blind:.2f} ms/frame, ratio x{ms / ms_blind:.2f}"
    )


def speed(seq: Sequence, repeats: int) -> None:
    """Median ms per frame of ours, and of the previous defaults (photometric cost only,
    12000 pixels) interleaved in the same run: their ratio survives a loaded machine."""
    previous = ABLATION["previous defaults"]
    coarse = {"n_levels": 3, "finest_level": 0}
    cases = (
        ("640x480 input tracked to 320x240", seq, {}),
        ("640x480 input tracked to 640x480", seq, {"finest_level": 0}),
        ("320x240 input", half_resolution(seq), coarse),
    )
    for name, s, change in cases:
        new, old = [], []
        for _ in range(repeats):
            new.append(statistics.median(run_ours(s, replace(DvoParams(), **change))[1]))
            old.append(statistics.median(run_ours(s, replace(previous, **change))[1]))
        ms, ms_old = 1000.0 * statistics.median(new), 1000.0 * statistics.median(old)
        print(
            f"ours on {seq.name}, {name}: {ms:.2f} ms/frame ({1000.0 / ms:.0f} fps); "
            f"previous defaults {ms_old:.2f} ms/frame, ratio x{ms / ms_old:.2f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = Path(__file__).resolve().parents[1]
    parser.add_argument("--data", type=Path, default=here.parent / "shared" / "data")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--speed", action="store_true", help="only the speed of ours")
    parser.add_argument("--ablation", action="store_true", help="parameter variants of ours")
    parser.add_argument(
        "--opencv-variants", action="store_true", help="OpenCV under other settings"
    )
    parser.add_argument(
        "--gt-check", action="store_true", help="what the real ground truth can resolve"
    )
    parser.add_argument(
        "--only", default="", help="comma-separated sequence names (default: all sixteen)"
    )
    args = parser.parse_args()
    cv2.setNumThreads(1)
    rng = np.random.default_rng(2013)
    fr1 = real_sequence(
        "fr1_xyz",
        args.data / "tum_fr1_xyz_first10",
        5000.0,
        TUM_INTRINSICS["fr1"],
        FR1_DISTORTION,
    )
    sun = real_sequence("sun3d", args.data / "sun3d_fragment1", 1000.0, SUN3D_INTRINSICS)
    if args.speed:
        speed(sun, args.repeats)
        depth_timing_speed(fr1, 5 * args.repeats)
        return
    if args.ablation:
        ablation([fr1, sun, synthetic_sequence("orbit_fr1_fast", fr1, 60, 1.2, None)])
        return
    if args.gt_check:
        gt_check([fr1, sun])
        depth_timing(fr1, args.data / "tum_fr1_xyz_first10")
        return
    if args.opencv_variants:
        opencv_variants([fr1, sun, half_resolution(fr1), half_resolution(sun)])
        return
    sequences = [
        fr1,
        sun,
        synthetic_sequence("orbit_fr1", fr1, 90, 3.0, None),
        synthetic_sequence("orbit_sun3d", sun, 90, 3.0, None),
        synthetic_sequence("orbit_sun3d_flicker_holes", sun, 90, 3.0, rng),
        synthetic_sequence("orbit_fr1_fast", fr1, 60, 1.2, None),
    ]
    sequences += [half_resolution(s) for s in sequences]
    desk = args.data / "tum_fr1_desk_groundtruth" / "groundtruth.txt"
    if desk.is_file():
        sequences += [
            arena_sequence(name, desk, width, seed)
            for width in (640, 320)
            for seed, name in enumerate(ARENA_PIECES)
        ]
    else:
        print(f"{desk} missing: the arena sequences are left out")
    if args.only:
        wanted = set(args.only.split(","))
        unknown = wanted - {s.name for s in sequences}
        if unknown:
            parser.error(f"unknown sequence(s) {', '.join(sorted(unknown))}")
        sequences = [s for s in sequences if s.name in wanted]
    methods = ["ours", "RGB", "DEPTH", "RGB_DEPTH"]
    header = f"{'sequence':28s} {'method':10s} {'RPE':5s} {'m/s':>8s} {'deg/s':>8s} {'ATE m':>8s}"
    print(header + f" {'fps':>7s} {'fails':>5s}")
    ratios_err, ratios_fps = [], []
    for seq in sequences:
        rows = {}
        for method in methods + (["ours_full"] if seq.intrinsics.width >= 640 else []):
            fps_runs = []
            for _ in range(args.repeats):
                poses, busy, fails = run_method(seq, method)
                fps_runs.append(len(seq.frames) / busy)
            kind, trans, rot, ate = score(seq, poses)
            fps = statistics.median(fps_runs)
            rows[method] = (trans, fps)
            print(
                f"{seq.name:28s} {method:10s} {kind:5s} {trans:8.4f} {rot:8.3f} {ate:8.4f} "
                f"{fps:7.1f} {fails:5d}"
            )
        best = min(methods[1:4], key=lambda m: rows[m][0])
        ratios_err.append(rows["ours"][0] / rows[best][0])
        ratios_fps.append(rows["ours"][1] / rows[best][1])
        print(
            f"{'':28s} ours/OpenCV-{best}: RPE x{ratios_err[-1]:.2f}, speed x{ratios_fps[-1]:.2f}"
        )
    print(
        f"median over sequences: RPE ratio {statistics.median(ratios_err):.2f} "
        f"(worst {max(ratios_err):.2f}), speed ratio {statistics.median(ratios_fps):.2f}"
    )
    speed(sun, args.repeats)
    depth_timing_speed(fr1, 5 * args.repeats)


if __name__ == "__main__":
    main()
