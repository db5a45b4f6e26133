"""``hapteleop camera-info``: the first thing to run with a real (or recorded) RGB-D camera.

Opens the ``--camera`` source as the drone side would, prints the ``/drone/camera_info`` it
would publish (intrinsics, distortion, depth unit and range, rate, model, and the vehicle's
mount), then reads frames for ``--duration`` seconds and reports the frame rate measured on
the frames' own stamps and the worst gap. Exit 0 when frames arrive; 1 with one line when
the source cannot be opened or falls silent for ``--silence`` seconds.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from drone_link.cli.arguments import float_in
from drone_link.cli.camera_options import add_camera_source_options, open_camera_from_args
from drone_link.vehicle import DEFAULT_VEHICLE

if TYPE_CHECKING:
    from drone_link.messages import CameraInfo

NAME = "camera-info"
HELP = "check an RGB-D camera source: the camera_info it publishes and the frame rate it gives"
ORDER = 21

READ_TIMEOUT_S = 0.1
"""Longest single wait for a frame [s]: the loop checks its deadline at least this often."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--camera`` and its sequence options, ``--vehicle``, ``--duration``, ``--silence``."""
    add_camera_source_options(parser)
    parser.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        metavar="NAME|FILE",
        help="vehicle description whose camera mode is asked of the device and whose mount is "
        f"published (default {DEFAULT_VEHICLE})",
    )
    parser.add_argument(
        "--duration",
        type=float_in(0.0, 3600.0, low_open=True, unit="s"),
        default=3.0,
        metavar="S",
        help="seconds of frames to measure the rate on (default: 3)",
    )
    parser.add_argument(
        "--silence",
        type=float_in(0.0, 60.0, low_open=True, unit="s"),
        default=1.0,
        metavar="S",
        help="seconds without a frame after which the camera counts as gone (default: 1)",
    )


def _print_camera_info(info: CameraInfo) -> None:
    fx, _, cx, _, fy, cy, *_ = info.K
    print(f"camera:     {info.model}")
    print(f"image:      {info.width} x {info.height} px at {info.rate_hz:.2f} Hz (nominal)")
    print(f"intrinsics: fx {fx:.3f}  fy {fy:.3f}  cx {cx:.3f}  cy {cy:.3f} px")
    print(f"distortion: {info.distortion_model} ({', '.join(f'{d:g}' for d in info.D)})")
    print(
        f"depth:      {1e3 * info.depth_scale_m:g} mm per unit, range "
        f"{info.depth_min_m:g} to {info.depth_max_m:g} m"
    )
    r = info.R_CQ
    print(
        "mount:      R_CQ rows "
        + "; ".join(" ".join(f"{v:+.3f}" for v in r[i : i + 3]) for i in (0, 3, 6))
    )
    print(f"            p_QC_Q ({', '.join(f'{v:+.3f}' for v in info.p_QC_Q)}) m")


def run(args: argparse.Namespace) -> int:
    """Open, describe, measure; see the module docstring."""
    import time

    import numpy as np

    from drone_link.camera.source import CameraSourceEndedError, CameraSourceError
    from drone_link.camera.watchdog import WatchedSource
    from drone_link.vehicle.description import load_vehicle
    from drone_link.vehicle.info import camera_info

    vehicle = load_vehicle(args.vehicle)
    source = WatchedSource(open_camera_from_args(args, vehicle.camera), silence_s=args.silence)
    try:
        print(f"source:     {args.camera}")
        _print_camera_info(camera_info(0.0, source.camera, vehicle.mount))
        print(f"reading:    {args.duration:g} s of frames", flush=True)
        stamps: list[float] = []
        height = width = 0
        ended = ""
        start = time.monotonic()
        while time.monotonic() - start < args.duration:
            try:
                frame = source.read(READ_TIMEOUT_S)
            except CameraSourceEndedError as exc:
                ended = f" ({exc})"
                break
            if frame is not None:
                stamps.append(frame[0].t)
                height, width = frame[0].depth_mm.shape
    finally:
        source.close()
    if len(stamps) < 2:
        raise CameraSourceError(
            f"camera {args.camera}: {len(stamps)} frame(s) in {args.duration:g} s"
        )
    intervals = np.diff(stamps)
    span = stamps[-1] - stamps[0]
    print(
        f"frames:     {len(stamps)} of {width} x {height} px over {span:.2f} s of stamps = "
        f"{(len(stamps) - 1) / span:.2f} Hz; median interval {1e3 * np.median(intervals):.1f} ms, "
        f"worst {1e3 * intervals.max():.1f} ms{ended}"
    )
    print(f"camera OK: {source.camera.model}")
    return 0
