"""``hapteleop vo-eval``: run the dense RGB-D odometry on a TUM-format sequence and score it."""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from station.commands._arguments import comma_floats, float_in, int_in, output_file
from station.commands._progress import progress_bar
from station.errors import StationError

if TYPE_CHECKING:
    from drone_link.estimation.dvo import DvoParams

NAME = "vo-eval"
HELP = "run the dense RGB-D odometry on a TUM RGB-D sequence; score it against ground truth"
ORDER = 60


class VoEvalError(StationError):
    """Bad input to ``vo-eval``."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("seq_dir", type=Path, help="sequence directory (rgb.txt, depth.txt, ...)")
    parser.add_argument(
        "--out", type=Path, required=True, help="camera trajectory to write (TUM format)"
    )
    parser.add_argument(
        "--max-frames",
        type=int_in(0),
        default=0,
        metavar="N",
        help="use only the first N frames (default 0: all)",
    )
    parser.add_argument(
        "--intrinsics",
        default="fr1",
        help="fr1, fr2, fr3 (TUM presets, 640x480) or FX,FY,CX,CY in pixels (default fr1)",
    )
    parser.add_argument(
        "--depth-scale",
        type=float_in(0.0, low_open=True),
        default=5000.0,
        help="depth PNG units per metre (TUM 5000, default; SUN3D and others 1000)",
    )
    parser.add_argument(
        "--distortion",
        default="auto",
        help="lens distortion K1,K2,P1,P2,K3 (OpenCV order) to undo, 'none', or 'auto' "
        "(default: the TUM freiburg1 coefficients with --intrinsics fr1, none otherwise)",
    )
    parser.add_argument(
        "--tracking",
        choices=("keyframe", "frame-to-frame"),
        default="keyframe",
        help="track against keyframes (default; best on rendered data) or against every "
        "previous frame (better on the real SUN3D and fr1 frames here: docs/estimation.md)",
    )
    parser.add_argument(
        "--finest-level",
        type=int,
        choices=(0, 1),
        default=None,
        help="finest pyramid level tracked: 0 full resolution, 1 half (default: 1 for images "
        "wider than 320 px, else 0)",
    )
    parser.add_argument("--json", action="store_true", help="print the results as JSON")


def parse_distortion(text: str, intrinsics_name: str) -> tuple[float, ...] | None:
    """The distortion coefficients of ``--distortion`` (None: no undistortion)."""
    from drone_link.evaluation.undistortion import FR1_DISTORTION

    value = text.strip().lower()
    if value == "none":
        return None
    if value == "auto":
        return FR1_DISTORTION if intrinsics_name.strip().lower() == "fr1" else None
    coefficients = comma_floats(value, 5)
    if coefficients is None:
        raise VoEvalError(f"--distortion wants K1,K2,P1,P2,K3, 'none' or 'auto', got {text!r}")
    return coefficients


def tracker_params(args: argparse.Namespace, width: int) -> DvoParams:
    """The odometry's parameters at image ``width`` (:meth:`DvoParams.for_width`) with
    ``--tracking`` and ``--finest-level``."""
    from drone_link.estimation.dvo import DvoParams

    params = DvoParams.for_width(width)
    if args.finest_level is not None:
        params = replace(params, finest_level=args.finest_level)
    if args.tracking == "frame-to-frame":
        params = replace(params, keyframe_max_translation_m=0.0)
    return params


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from drone_link.datasets.tum import (
        TUM_INTRINSICS,
        load_sequence,
        parse_intrinsics,
        write_trajectory,
    )
    from drone_link.estimation.dvo import DenseRgbdOdometry
    from drone_link.evaluation.trajectory_metrics import (
        absolute_trajectory_error,
        relative_pose_error,
    )
    from drone_link.evaluation.undistortion import RgbdUndistorter

    output_file(args.out)
    intrinsics = parse_intrinsics(args.intrinsics)
    distortion = parse_distortion(args.distortion, args.intrinsics)
    seq = load_sequence(args.seq_dir, depth_scale=args.depth_scale)
    n = len(seq) if args.max_frames == 0 else min(args.max_frames, len(seq))
    first_depth = seq.read_depth(0)
    h, w = first_depth.shape
    if args.intrinsics.strip().lower() in TUM_INTRINSICS:
        if (w, h) != (intrinsics.width, intrinsics.height):
            raise VoEvalError(
                f"images are {w}x{h} but the {args.intrinsics} preset is for "
                f"{intrinsics.width}x{intrinsics.height}; pass FX,FY,CX,CY"
            )
    else:
        intrinsics = replace(intrinsics, width=w, height=h)
    odometry = DenseRgbdOdometry(intrinsics, tracker_params(args, w))
    undistort = None if distortion is None else RgbdUndistorter(intrinsics, distortion)
    poses = np.empty((n, 4, 4))
    failures = keyframes = 0
    busy = 0.0
    start = time.perf_counter()
    show = sys.stderr.isatty() or n >= 100
    for k in range(n):
        gray = seq.read_gray(k)
        depth = first_depth if k == 0 else seq.read_depth(k)
        if gray.shape != depth.shape:
            raise VoEvalError(f"frame {k}: colour {gray.shape} and depth {depth.shape} differ")
        if undistort is not None:
            gray, depth = undistort(gray, depth)
        t0 = time.perf_counter()
        t_depth = None if seq.t_depth is None else float(seq.t_depth[k])
        result = odometry.track(float(seq.t[k]), gray, depth, t_depth)
        busy += time.perf_counter() - t0
        poses[k] = result.T_CkC0
        failures += int(k > 0 and not result.ok)
        keyframes += int(result.keyframe)
        if show and (k + 1 == n or k % 10 == 0):
            progress_bar(k + 1, n, start)
    t = seq.t[:n]
    write_trajectory(args.out, t, poses)
    report: dict[str, Any] = {
        "sequence": str(args.seq_dir),
        "frames": n,
        "tracking_failures": failures,
        "keyframes": keyframes,
        "tracking": args.tracking,
        "odometry_fps": n / busy if busy > 0.0 else None,
        "trajectory": str(args.out),
    }
    if seq.groundtruth is not None:
        t_gt, T_gt = seq.groundtruth
        rpe = relative_pose_error(t, poses, t_gt, T_gt, delta=1.0)
        frame_dt = float(np.mean(np.diff(t))) if n > 1 else 0.0
        rpe_frame = relative_pose_error(t, poses, t_gt, T_gt, delta=1, delta_in_frames=True)
        ate = absolute_trajectory_error(t, poses, t_gt, T_gt)
        report["rpe_1s"] = (
            None
            if rpe is None
            else {
                "trans_rmse_m_per_s": rpe.trans_rmse,
                "rot_rmse_deg_per_s": rpe.rot_rmse_deg,
                "windows": rpe.count,
            }
        )
        report["rpe_frame"] = (
            None
            if rpe_frame is None or frame_dt <= 0.0
            else {
                "trans_rmse_m_per_s": rpe_frame.trans_rmse / frame_dt,
                "rot_rmse_deg_per_s": rpe_frame.rot_rmse_deg / frame_dt,
                "pairs": rpe_frame.count,
            }
        )
        report["ate_rmse_m"] = None if ate is None else ate[0]
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        _print_report(report)
    return 0


def _print_report(report: dict[str, Any]) -> None:
    print(
        f"frames: {report['frames']}  tracking failures: {report['tracking_failures']}  "
        f"keyframes: {report['keyframes']} ({report['tracking']})"
    )
    fps = report["odometry_fps"]
    print(f"odometry: {fps:.1f} frames/s" if fps is not None else "odometry: n/a")
    if "rpe_1s" in report:
        rpe = report["rpe_1s"]
        if rpe is None:
            print("RPE (1 s windows): sequence shorter than 1 s")
        else:
            print(
                f"RPE (1 s windows, {rpe['windows']}): {rpe['trans_rmse_m_per_s']:.4f} m/s, "
                f"{rpe['rot_rmse_deg_per_s']:.3f} deg/s"
            )
        rpe = report["rpe_frame"]
        if rpe is not None:
            print(
                f"RPE (frame to frame, {rpe['pairs']}): {rpe['trans_rmse_m_per_s']:.4f} m/s, "
                f"{rpe['rot_rmse_deg_per_s']:.3f} deg/s"
            )
        ate = report["ate_rmse_m"]
        print(f"ATE RMSE: {ate:.4f} m" if ate is not None else "ATE: fewer than 3 matched poses")
    print(f"trajectory written to {report['trajectory']}")
