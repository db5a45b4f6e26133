"""``hapteleop render-sequence``: render a TUM-format RGB-D sequence in a simulator arena along
a recorded camera trajectory, with exact ground truth (for ``vo-eval`` and benchmarks)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from drone_link.cli.arguments import (
    SEED_MAX,
    CommandError,
    finite_floats,
    float_in,
    input_file,
    output_dir,
    seed,
)
from drone_link.cli.progress import progress_bar

NAME = "render-sequence"
HELP = "render a TUM RGB-D sequence in an arena along a camera trajectory (exact ground truth)"
ORDER = 61

SIZES = {"640x480": (640, 480), "320x240": (320, 240)}
MAX_RATE_HZ = 1000.0
"""Highest ``--rate`` [frames/s]."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--trajectory",
        type=Path,
        required=True,
        help="camera trajectory to follow, TUM format (e.g. a TUM groundtruth.txt)",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="sequence folder")
    parser.add_argument("--arena", default="paper", help="arena name or file (default paper)")
    parser.add_argument("--size", choices=tuple(SIZES), default="640x480", help="image size")
    parser.add_argument(
        "--start",
        type=finite_floats(3, "X,Y,Z"),
        default="-1.7,0.3,1.3",
        metavar="X,Y,Z",
        help="first camera position in the arena, W/NWU [m] (default -1.7,0.3,1.3; pass "
        "negative values as --start=-1.7,0.3,1.3)",
    )
    parser.add_argument(
        "--yaw",
        type=float_in(-360.0, 360.0, unit="deg"),
        default=-10.0,
        help="first heading [deg], 0 = north (default -10)",
    )
    parser.add_argument(
        "--pitch",
        type=float_in(-90.0, 90.0, unit="deg"),
        default=20.0,
        help="first pitch below the horizon [deg] (20)",
    )
    parser.add_argument(
        "--offset",
        type=float_in(0.0, unit="s"),
        default=0.0,
        metavar="S",
        help="skip S seconds of the trajectory",
    )
    parser.add_argument(
        "--duration",
        type=float_in(0.0, unit="s"),
        default=10.0,
        metavar="S",
        help="seconds (default 10; 0 = all)",
    )
    parser.add_argument(
        "--rate",
        type=float_in(0.0, MAX_RATE_HZ, low_open=True, unit="Hz"),
        default=30.0,
        help=f"frames per second, at most {MAX_RATE_HZ:g} (30)",
    )
    parser.add_argument(
        "--noise",
        choices=("xtion", "none"),
        default="xtion",
        help="depth noise: the Xtion model (default) or exact depth in millimetres",
    )
    parser.add_argument(
        "--seed", type=seed, default=0, help=f"noise seed, 0 to {SEED_MAX} (default 0)"
    )
    parser.add_argument("--force", action="store_true", help="overwrite an existing sequence")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from drone_link.datasets.arena_sequence import (
        StartPose,
        anchored_trajectory,
        check_fits,
        render_frames,
    )
    from drone_link.datasets.tum import TumSequenceWriter, read_trajectory
    from drone_link.sim.arena import load_arena
    from drone_link.sim.camera import NOISELESS, CameraConfig, RgbdCamera

    out = output_dir(args.out)
    if (out / "rgb.txt").exists() and not args.force:
        raise CommandError(f"{out} already holds a sequence (use --force to overwrite)")
    t_src, T_src = read_trajectory(input_file(args.trajectory))
    if t_src.size < 2:
        raise CommandError(f"{args.trajectory}: needs at least two poses")
    start = StartPose(
        position_m=args.start,
        yaw_rad=float(np.deg2rad(args.yaw)),
        pitch_down_rad=float(np.deg2rad(args.pitch)),
    )
    t, T_CW = anchored_trajectory(t_src, T_src, start.T_CW(), args.rate, args.duration, args.offset)
    arena = load_arena(args.arena)
    check_fits(arena, T_CW)
    width, height = SIZES[args.size]
    config = CameraConfig(width=width, height=height)
    if args.noise == "none":
        config = CameraConfig(width=width, height=height, noise=NOISELESS)
    camera = RgbdCamera(config, arena)
    writer = TumSequenceWriter(out)
    rng = np.random.default_rng(args.seed)
    valid = 0.0
    show = sys.stderr.isatty() or t.size >= 100
    begin = time.perf_counter()
    for k, frame in enumerate(render_frames(camera, t, T_CW, rng)):
        writer.add(frame.t, frame.rgb, frame.depth_mm.astype(np.float32) * np.float32(1e-3))
        valid += float(np.count_nonzero(frame.depth_mm)) / frame.depth_mm.size
        if show and (k + 1 == t.size or k % 10 == 0):
            progress_bar(k + 1, t.size, begin)
    writer.close((t, T_CW))
    K = camera.intrinsics
    info = {
        "frames": int(t.size),
        "seconds": float(t[-1]),
        "size": args.size,
        "intrinsics": [K.fx, K.fy, K.cx, K.cy],
        "depth_scale": writer.depth_scale,
        "depth_valid_fraction": valid / t.size,
        "mean_speed_m_s": float(
            np.linalg.norm(np.diff(T_CW[:, :3, 3], axis=0), axis=1).sum() / max(t[-1], 1e-9)
        ),
        "arena": arena.name,
        "trajectory": str(args.trajectory),
        "noise": args.noise,
        "seed": args.seed,
    }
    (out / "sequence.json").write_text(json.dumps(info, indent=2) + "\n")
    intr = ",".join(f"{v:.4f}" for v in info["intrinsics"])
    print(
        f"{info['frames']} frames ({info['seconds']:.1f} s, {args.size}) written to {out}; "
        f"valid depth {100.0 * info['depth_valid_fraction']:.0f} %, mean speed "
        f"{info['mean_speed_m_s']:.2f} m/s"
    )
    print(f"evaluate with: hapteleop vo-eval {out} --out traj.txt --intrinsics {intr}")
    return 0
