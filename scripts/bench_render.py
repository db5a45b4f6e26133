"""Benchmark of the simulated RGB-D camera and the obstacle avoidance, on one core.

Prints, for 640×480 and 320×240, the median wall and CPU time per noiseless render and per
capture (render + noise), the frame rates they allow, the avoidance update per frame, and the
ratio of a render to a baseline measured in the same run: rotating the rays with one BLAS matmul
(the least any ray caster must do per frame). ``--profile`` adds a pyinstrument report.

    .venv/bin/python scripts/bench_render.py [--frames 60] [--profile]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from drone_link.control.obstacle_avoidance import ObstacleAvoidance  # noqa: E402
from drone_link.frames import R_QW_from_euler  # noqa: E402
from drone_link.sim.arena import load_arena  # noqa: E402
from drone_link.sim.camera import CameraConfig, RgbdCamera  # noqa: E402


def _median_ms(fn: Callable[[int], object], frames: int) -> tuple[float, float]:
    wall, cpu = [], []
    for k in range(frames):
        w0, c0 = time.perf_counter(), time.process_time()
        fn(k)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return 1e3 * float(np.median(wall)), 1e3 * float(np.median(cpu))


def _bench_size(arena, width: int, height: int, poses, rng) -> dict[str, tuple[float, float]]:
    """Median (wall, cpu) ms of each measured step at one image size."""
    camera = RgbdCamera(CameraConfig(width=width, height=height), arena)
    avoidance = ObstacleAvoidance(camera.intrinsics, camera.R_CQ, camera.p_QC_Q)
    rays = np.ones((3, width * height), np.float32)
    out = np.empty_like(rays)
    R32 = poses[0][0].astype(np.float32)
    depth = camera.capture(0.0, *poses[0], rng).depth.depth_mm
    rows = {
        "baseline: ray matmul": lambda k: np.matmul(R32, rays, out=out),
        "render (noiseless)": lambda k: camera.render(*poses[k]),
        "capture (with noise)": lambda k: camera.capture(k / 30.0, *poses[k], rng),
        "avoidance update": lambda k: avoidance.update(k / 30.0, depth, 0.0, 0.0),
    }
    for fn in rows.values():
        fn(0)  # warm-up
    return {name: _median_ms(fn, len(poses)) for name, fn in rows.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60, help="frames per measurement")
    parser.add_argument("--profile", action="store_true", help="pyinstrument the VGA capture")
    args = parser.parse_args()
    if args.frames < 3:
        parser.error("--frames must be at least 3")
    cv2.setNumThreads(1)
    arena = load_arena("paper")
    rng = np.random.default_rng(0)
    # A path toward the box: the box, the floor and two walls in view.
    poses = [
        (
            R_QW_from_euler(0.03 * math.sin(k), -0.02, math.radians(-45.0) + 0.01 * k),
            np.array([-2.0 + 0.01 * k, 0.1, 1.0]),
        )
        for k in range(args.frames)
    ]
    print(f"{'size':>8} {'what':>22} {'wall ms':>8} {'cpu ms':>8} {'fps(cpu)':>9}")
    for width, height in ((640, 480), (320, 240)):
        results = _bench_size(arena, width, height, poses, rng)
        for name, (wall, cpu) in results.items():
            print(f"{width}x{height:<4} {name:>22} {wall:8.2f} {cpu:8.2f} {1e3 / cpu:9.1f}")
        ratio = results["render (noiseless)"][1] / results["baseline: ray matmul"][1]
        print(f"{width}x{height:<4} {'render / baseline':>22} {ratio:8.1f}x (cpu)")
    if args.profile:
        from pyinstrument import Profiler

        camera = RgbdCamera(CameraConfig(), arena)
        profiler = Profiler()
        with profiler:
            for k in range(args.frames):
                camera.capture(k / 30.0, *poses[k], rng)
        print(profiler.output_text(unicode=True, color=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
