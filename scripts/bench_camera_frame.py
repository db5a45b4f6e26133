"""Cost of colouring one depth frame for the station's camera view.

    .venv/bin/python scripts/bench_camera_frame.py [--repeats 300] [--width 640 --height 480]

Median over ``--repeats`` of each way, on a random frame (seeded): uint16 mm → 32-bit
pixels through the 65 536-entry table, by ``np.take`` into a preallocated buffer (the former
way; it converts the indices to int64 first, a temporary of 8 bytes per pixel) and by
:func:`station.window.depth_colormap.apply_table` (one compiled pass); both are checked to
give the same pixels. Prints the load average too: the figures follow the machine's load.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np

from station.window.depth_colormap import apply_table, depth_index_table
from ui.camera_view import depth_palette


def median_ms(call: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``call`` [ms] (after one untimed call)."""
    call()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300, help="timed calls of each way")
    parser.add_argument("--width", type=int, default=640, help="frame width [px]")
    parser.add_argument("--height", type=int, default=480, help="frame height [px]")
    args = parser.parse_args()
    if args.repeats < 1 or args.width < 1 or args.height < 1:
        parser.error("--repeats, --width and --height must be >= 1")

    rng = np.random.default_rng(0)
    shape = (args.height, args.width)
    depth = rng.integers(0, 6000, shape).astype(np.uint16)
    table = depth_palette()[depth_index_table(500.0, 5000.0)]
    by_take, by_kernel = np.empty(shape, np.uint32), np.empty(shape, np.uint32)
    take_ms = median_ms(lambda: np.take(table, depth, out=by_take), args.repeats)
    kernel_ms = median_ms(lambda: apply_table(depth, table, by_kernel), args.repeats)
    np.testing.assert_array_equal(by_take, by_kernel)

    load = os.getloadavg()[0]
    print(f"{args.width}×{args.height}, median of {args.repeats} (load average {load:.1f}):")
    print(f"  np.take {take_ms:.3f} ms, compiled look-up {kernel_ms:.3f} ms per frame")
    print(f"  ratio {kernel_ms / take_ms:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
