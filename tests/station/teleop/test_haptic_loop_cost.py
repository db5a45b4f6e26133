"""CPU cost of the 1 kHz servo loop, as ratios measured in the same run (opt-in
benchmarks, ``-m benchmark -s``, figures in docs/haptics.md): the pacer's CPU time against the
wall time it paces, a cycle's CPU time (the compiled cycle with the scripted hand, as the
haptic process runs it) against a reference loop of pure-Python additions (thread CPU time,
best of several rounds, so other load on the machine does not count)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from drone_link.vehicle.description import default_vehicle
from haptics.mock import MockDevice
from station.experiment import demo_hand
from station.teleop.cycle_kernel import ROW_SIZE
from station.teleop.haptic_loop import HapticLoop, HapticLoopConfig, Pacer

ADDITIONS = 10_000


def _reference() -> None:
    x = 0
    for i in range(ADDITIONS):
        x += i


def _best_cpu_s(f, rounds: int = 9) -> float:
    best = float("inf")
    for _ in range(rounds):
        c0 = time.thread_time()
        f()
        best = min(best, time.thread_time() - c0)
    return best


@pytest.mark.benchmark
def test_the_pacer_sleeps_most_of_each_period() -> None:
    pacer = Pacer(1e-3, HapticLoopConfig().spin_s)
    pacer.wait()
    c0, w0 = time.thread_time(), time.perf_counter()
    for _ in range(1000):
        pacer.wait()
    cpu_fraction = (time.thread_time() - c0) / (time.perf_counter() - w0)
    print(f"pacer CPU: {100 * cpu_fraction:.1f} % of the wall time it paces")
    assert cpu_fraction < 0.05  # with the 0.2 ms spin of before: 0.08–0.12 here, loaded


@pytest.mark.benchmark
def test_a_loop_cycle_costs_less_than_a_hundred_and_fifty_python_additions() -> None:
    alpha = default_vehicle().mount.heading_rad
    config = HapticLoopConfig(alpha_rad=alpha)
    device = MockDevice()
    device.open()
    device.enable_force(True, 0.0)
    loop = HapticLoop(device, config)
    loop.start_script(demo_hand(config, alpha), -10.0)  # the hand moves, holds the dead-man
    rows = np.zeros((1000, ROW_SIZE))
    clock = [10.0]

    def cycles() -> None:
        t = clock[0]
        for k in range(1000):
            t += 1e-3
            loop.step_into(t, rows[k])
        clock[0] = t

    per_cycle = _best_cpu_s(cycles) / 1000
    per_addition = _best_cpu_s(_reference) / ADDITIONS
    print(f"one loop cycle: {per_cycle / per_addition:.0f} pure-Python additions")
    assert per_cycle < 150 * per_addition  # 450-550 in pure Python (docs/haptics.md)
