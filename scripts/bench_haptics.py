"""Cost of one servo-loop cycle (read + set_force) on each device; prints medians [µs].

    bash tests/fixtures/build.sh && .venv/bin/python scripts/bench_haptics.py

Baseline, measured in the same run: one bare ctypes ``dhdGetPosition`` call on the fake SDK.
A 1 kHz servo loop has 1000 µs per cycle.
"""

from __future__ import annotations

import ctypes
import statistics
import time
from collections.abc import Callable
from pathlib import Path

from haptics.dhd import load_library
from haptics.force_shaping import ForceLimits
from haptics.mock import MockDevice, MockParams
from haptics.omega import OmegaConfig, OmegaDevice

FAKE = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "build" / "libdhd.so.3"
CYCLES = 20_000
REPEATS = 7


def _median_us(cycle: Callable[[int], None]) -> float:
    samples = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for i in range(CYCLES):
            cycle(i)
        samples.append((time.perf_counter() - t0) / CYCLES * 1e6)
    return statistics.median(samples)


def main() -> None:
    if not FAKE.is_file():
        raise SystemExit(f"{FAKE} missing: run bash tests/fixtures/build.sh")
    hooks = ctypes.CDLL(str(FAKE))
    hooks.fakeSetManualTime.argtypes = [ctypes.c_int, ctypes.c_double]
    hooks.fakeReset()
    hooks.fakeSetManualTime(1, 0.0)
    lib = load_library(FAKE)
    raw = lib._cdll.dhdGetPosition
    x, y, z = ctypes.c_double(), ctypes.c_double(), ctypes.c_double()
    bx, by, bz = ctypes.byref(x), ctypes.byref(y), ctypes.byref(z)

    omega = OmegaDevice(OmegaConfig(limits=ForceLimits(ramp_time_s=0.0)), library=lib)
    omega.open()
    baseline = _median_us(lambda i: raw(bx, by, bz, -1))
    omega.enable_force(True, 0.0)
    f = (1.0, 0.5, -0.2)

    def omega_cycle(i: int) -> None:
        omega.read(i * 1e-3)
        omega.set_force(f, i * 1e-3)

    omega_us = _median_us(omega_cycle)
    omega.close()

    mock = MockDevice(MockParams(limits=ForceLimits(ramp_time_s=0.0)))
    mock.open()
    mock.set_hand_target((0.01, 0.0, 0.0))
    mock.enable_force(True, 0.0)
    t = [0.0]

    def mock_cycle(i: int) -> None:
        t[0] += 1e-3
        mock.read(t[0])
        mock.set_force(f, t[0])

    mock_us = _median_us(mock_cycle)
    print(f"baseline bare dhdGetPosition (fake SDK): {baseline:7.2f} µs")
    print(
        f"omega.6 driver read+set_force (fake SDK): {omega_us:7.2f} µs  "
        f"({omega_us / baseline:.1f}× baseline)"
    )
    print(
        f"mock read+set_force, 1 ms step (2 substeps): {mock_us:7.2f} µs  "
        f"({mock_us / baseline:.1f}× baseline)"
    )
    print(f"share of a 1 kHz cycle: omega {omega_us / 10:.2f} %, mock {mock_us / 10:.2f} %")


if __name__ == "__main__":
    main()
