"""CPU cost of the haptic process: per cent of one core over a window.

    .venv/bin/python scripts/bench_haptic_cpu.py [--seconds 20] [--runs 1] [--spin S]
        [--profile OUT.txt]

Starts :class:`station.processes.haptic_client.HapticProcess` as ``hapteleop train --demo``
configures
it (mock device, the demo's scripted hand, 1 kHz, SCHED_FIFO where permitted, loop pinned to
the last CPU; no drone link), with one subscriber polling its state at 20 Hz as the GUI and
the recorder do. After 2 s of warm-up it reads the process's user + system time from
``/proc/PID/stat`` over ``--seconds`` and prints it as per cent of one core (user and system
time apart, and the loop thread's own share from ``/proc/PID/task/PID/stat``), with the
loop's period p50 / p99.9 from its status, and the p99.9 and max of the periods over the
first second of the states it received (from its start: late cycles while numba's kernels
load would show there). ``--runs`` repeats the measurement (fresh
process) and prints the median. ``--spin``: the pacer's ``spin_s`` [s] instead of the
default of :class:`~station.teleop.haptic_loop.HapticLoopConfig`. ``--profile``: record the first
run's window with ``py-spy record --nonblocking`` (needs py-spy and ptrace permission) into
collapsed stacks (py-spy's ``raw`` format: one line per stack with its sample count).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drone_link.vehicle.description import default_vehicle
from station.experiment import demo_hand
from station.processes.haptic_client import HapticClient, HapticProcess
from station.processes.haptic_server import HapticOptions, HapticProcessConfig
from station.teleop.haptic_loop import HapticLoopConfig

WARMUP_S = 2.0


@dataclass(frozen=True)
class CpuTimes:
    """CPU time [s]: the whole process in user and system mode, and its loop thread."""

    user_s: float
    system_s: float
    loop_thread_s: float

    def __sub__(self, other: CpuTimes) -> CpuTimes:
        return CpuTimes(
            self.user_s - other.user_s,
            self.system_s - other.system_s,
            self.loop_thread_s - other.loop_thread_s,
        )


def _user_system(stat: Path) -> tuple[float, float]:
    fields = stat.read_text().rsplit(")", 1)[1].split()
    tick = os.sysconf("SC_CLK_TCK")
    return int(fields[11]) / tick, int(fields[12]) / tick


def cpu_times(pid: int) -> CpuTimes:
    """CPU times of process ``pid`` (all threads) and of its main thread (the haptic loop)."""
    user, system = _user_system(Path(f"/proc/{pid}/stat"))
    loop = sum(_user_system(Path(f"/proc/{pid}/task/{pid}/stat")))
    return CpuTimes(user, system, loop)


def measure(seconds: float, spin_s: float | None, profile: Path | None):
    """Per cent of one core the haptic process used over ``seconds`` (total, user, system,
    loop thread), and its last status."""
    alpha = default_vehicle().mount.heading_rad  # no drone here to describe its camera
    loop = HapticLoopConfig(alpha_rad=alpha)
    if spin_s is not None:
        loop = dataclasses.replace(loop, spin_s=spin_s)
    with tempfile.TemporaryDirectory(prefix="bench-haptic-cpu-") as tmp:
        config = HapticProcessConfig(
            control_url=f"ipc://{tmp}/c",
            state_url=f"ipc://{tmp}/s",
            options=HapticOptions(loop=loop, scripted_hand=demo_hand(loop, alpha)),
        )
        proc = HapticProcess(config).start()
        status = None
        spy = None
        try:
            with HapticClient(config.control_url, config.state_url) as client:
                client.start_script()
                end = time.monotonic() + WARMUP_S
                stamps: list[float] = []
                while time.monotonic() < end:
                    time.sleep(0.05)
                    stamps += [s.t for s in client.poll().states]
                if profile is not None:
                    cmd = ["py-spy", "record", "--pid", str(proc.pid), "--duration"]
                    cmd += [str(round(seconds)), "--rate", "200", "--nonblocking"]
                    cmd += ["--format", "raw", "--output", str(profile)]
                    spy = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
                t0, cpu0 = time.monotonic(), cpu_times(proc.pid)
                while time.monotonic() - t0 < seconds:
                    time.sleep(0.05)
                    status = client.poll().status or status
                used, wall = cpu_times(proc.pid) - cpu0, time.monotonic() - t0
        finally:
            if spy is not None:
                spy.wait(seconds + 30.0)
            proc.stop()
    per_cent = [100.0 * v / wall for v in (used.user_s, used.system_s, used.loop_thread_s)]
    return per_cent, status, first_second(stamps)


def first_second(stamps: list[float]) -> str:
    """p99.9 and max of the loop's periods [ms] over the first second of states received."""
    t = np.asarray(stamps)
    periods_ms = 1e3 * np.diff(t[t < t[0] + 1.0]) if t.size else np.zeros(0)
    if periods_ms.size < 2:
        return "first second: no states"
    p999, worst = np.percentile(periods_ms, 99.9), periods_ms.max()
    return f"first second p99.9 {p999:.3f} ms, max {worst:.3f} ms"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="measurement window [s]")
    parser.add_argument("--runs", type=int, default=1, help="repetitions (median printed)")
    parser.add_argument("--spin", type=float, help="the pacer's spin_s [s]")
    parser.add_argument("--profile", type=Path, help="py-spy collapsed stacks of the window")
    args = parser.parse_args()
    if not (args.seconds > 0.0 and args.runs >= 1):
        parser.error("--seconds must be > 0 and --runs >= 1")
    print(
        f"haptic process CPU, {os.cpu_count()} CPUs, load average "
        f"{', '.join(f'{v:.2f}' for v in os.getloadavg())}",
        flush=True,
    )
    results = []
    for run in range(args.runs):
        (user, system, loop), status, first = measure(
            args.seconds, args.spin, args.profile if run == 0 else None
        )
        percent = user + system
        results.append(percent)
        timing = "no status"
        if status is not None:
            timing = (
                f"period p50 {1e3 * status.p50_s:.3f} ms, p99.9 {1e3 * status.p999_s:.3f} ms, "
                f"realtime {status.realtime}, cpu {status.cpu}"
            )
        print(
            f"run {run + 1}: {percent:5.1f} % of a core over {args.seconds:g} s (user {user:.1f}, "
            f"system {system:.1f}; loop thread {loop:.1f}) ({timing}; {first})"
        )
    print(f"median {statistics.median(results):.1f} % of a core over {args.runs} run(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
