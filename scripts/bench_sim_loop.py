"""Speed of the whole simulator (physics + IMU + rendering + estimation + avoidance + control +
flight log) against a reference loop measured in the same run, optionally under a CPU quota
that emulates a slower machine.

    .venv/bin/python scripts/bench_sim_loop.py [--scenario paper] [--duration 60]
        [--repeats 1] [--camera 320x240] [--cpu-quota 45]

Per repeat, ``hapteleop simulate`` runs as a child process (30 Hz camera, odometry on, batch
mode) and the reference loop ``s = 0; for i in range(10**7): s += i`` runs in another child
just before and again just after it (the load of a shared machine moves between the two; the
ratio uses their median, i.e. their mean); with ``--cpu-quota PCT`` all three run in one
cgroup limited to PCT % of one core (cgroup v2 ``cpu.max`` or v1 ``cpu.cfs_quota_us``; needs
root). Prints the reference loop's time before and after the simulator and their median [s],
the simulator's CPU time (user + system of the whole process) per simulated second, its ratio
to that median (the target of issue 15 is ≤ 0.17) and the real-time factor, medians over the
repeats.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

REFERENCE = "import time\nt = time.process_time()\ns = 0\nfor i in range(10**7): s += i\n"
REFERENCE += "print(time.process_time() - t)\n"
PERIOD_US = 100_000


@contextlib.contextmanager
def cpu_quota(percent: float | None) -> Iterator[Path | None]:
    """A fresh cgroup limited to ``percent`` % of one core (None: no cgroup); its
    ``cgroup.procs`` path, removed on exit."""
    if percent is None:
        yield None
        return
    quota = int(PERIOD_US * percent / 100.0)
    name = f"hapteleop-bench-{os.getpid()}"
    v2 = Path("/sys/fs/cgroup/cgroup.controllers").exists()
    group = Path("/sys/fs/cgroup" if v2 else "/sys/fs/cgroup/cpu") / name
    group.mkdir()
    try:
        if v2:
            (group / "cpu.max").write_text(f"{quota} {PERIOD_US}\n")
        else:
            (group / "cpu.cfs_period_us").write_text(f"{PERIOD_US}\n")
            (group / "cpu.cfs_quota_us").write_text(f"{quota}\n")
        yield group / "cgroup.procs"
    finally:
        for _ in range(50):  # the children have exited; the kernel may need a moment
            try:
                group.rmdir()
                break
            except OSError:
                time.sleep(0.1)


def run_child(argv: list[str], procs: Path | None) -> tuple[str, float, float]:
    """Run ``argv`` (in the cgroup of ``procs``); its stdout, CPU time (user + system) [s]
    and wall time [s]."""

    def enter_group() -> None:
        if procs is not None:
            procs.write_text(f"{os.getpid()}\n")

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall0 = time.perf_counter()
    out = subprocess.run(
        argv, preexec_fn=enter_group, check=True, capture_output=True, text=True
    ).stdout
    wall = time.perf_counter() - wall0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return out, cpu, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--camera", default="320x240", choices=("320x240", "640x480"))
    parser.add_argument("--cpu-quota", type=float, help="percent of one core (needs root)")
    args = parser.parse_args()
    hapteleop = str(Path(sys.executable).with_name("hapteleop"))
    rows = []
    with cpu_quota(args.cpu_quota) as procs, tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.repeats):
            before = float(run_child([sys.executable, "-c", REFERENCE], procs)[0])
            sim = [hapteleop, "simulate", "--scenario", args.scenario, "--seed", str(seed)]
            sim += ["--duration", str(args.duration), "--camera", args.camera]
            sim += ["--out", tmp, "--force", "--quiet"]
            _, cpu, _ = run_child(sim, procs)
            after = float(run_child([sys.executable, "-c", REFERENCE], procs)[0])
            reference = statistics.median((before, after))
            summary = json.loads((Path(tmp) / "summary.json").read_text())
            per_s = cpu / summary["duration_s"]
            rows.append(
                (before, after, reference, per_s, per_s / reference, summary["realtime_factor"])
            )
    quota = "no quota" if args.cpu_quota is None else f"CPU quota {args.cpu_quota:g} %"
    print(
        f"scenario {args.scenario}, {args.duration:g} s simulated, camera {args.camera} at "
        f"30 Hz, {quota}, median of {args.repeats}"
    )
    names = (
        "reference loop before [s]",
        "reference loop after [s]",
        "reference loop [s]",
        "CPU per simulated s [s]",
        "ratio",
        "real-time factor",
    )
    for i, name in enumerate(names):
        print(f"{name:>26} {statistics.median(r[i] for r in rows):8.3f}")


if __name__ == "__main__":
    main()
