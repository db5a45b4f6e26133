"""``hapteleop vo-eval``: run the dense RGB-D odometry on a TUM-format sequence and score it."""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drone_link.cli.arguments import CommandError, comma_floats, float_in, int_in, output_file
from drone_link.cli.progress import progress_bar

if TYPE_CHECKING:
    from drone_link.estimation.dvo import DvoParams

NAME = "vo-eval"
HELP = "run the dense RGB-D odometry on a TUM RGB-D sequence; score it against ground truth"
ORDER = 60


class VoEvalError(CommandError):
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
    """Track the sequence, write the trajectory, print the report."""
    from drone_link.datasets.tum import load_sequence, parse_intrinsics, write_trajectory
    from drone_link.estimation.dvo import DenseRgbdOdometry
    from drone_link.evaluation.undistortion import RgbdUndistorter
    from drone_link.evaluation.vo_sequence import (
        sequence_intrinsics,
        track_sequence,
        trajectory_scores,
    )

    output_file(args.out)
    parse_intrinsics(args.intrinsics)  # a bad --intrinsics before the sequence is read
    distortion = parse_distortion(args.distortion, args.intrinsics)
    seq = load_sequence(args.seq_dir, depth_scale=args.depth_scale)
    n = len(seq) if args.max_frames == 0 else min(args.max_frames, len(seq))
    h, w = seq.read_depth(0).shape
    intrinsics = sequence_intrinsics(args.intrinsics, w, h)
    odometry = DenseRgbdOdometry(intrinsics, tracker_params(args, w))
    undistort = None if distortion is None else RgbdUndistorter(intrinsics, distortion)
    start = time.perf_counter()
    show = sys.stderr.isatty() or n >= 100

    def progress(done: int, total: int) -> None:
        if show and (done == total or done % 10 == 1):
            progress_bar(done, total, start)

    tracked = track_sequence(seq, odometry, n, undistort, progress)
    write_trajectory(args.out, tracked.t, tracked.T_CkC0)
    report: dict[str, Any] = {
        "sequence": str(args.seq_dir),
        "frames": n,
        "tracking_failures": tracked.failures,
        "keyframes": tracked.keyframes,
        "tracking": args.tracking,
        "odometry_fps": tracked.fps,
        "trajectory": str(args.out),
    }
    if seq.groundtruth is not None:
        report |= trajectory_scores(tracked.t, tracked.T_CkC0, *seq.groundtruth)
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
