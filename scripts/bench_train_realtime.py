"""Does ``hapteleop train --demo`` keep real time on this machine? Drone time over wall time,
CPU of each station process and the haptic loop's period, from one unattended run.

    .venv/bin/python scripts/bench_train_realtime.py [--seconds 300] [--repeats 1]
        [--warmup 20] [--cpu-quota 200 | --emulate-reference 2.3] [--offscreen]
        [--keep-logs DIR]

Per repeat, ``hapteleop train --demo --gamepad none`` runs for ``--seconds`` under a fresh
Xvfb (or ``QT_QPA_PLATFORM=offscreen`` with ``--offscreen``), then closes itself
(``--quit-after``). With ``--cpu-quota PCT`` the station (its window, drone, haptic process,
recorder) and the X server run in one cgroup limited to PCT % of one core (200: both cores
of this machine; see ``scripts/bench_sim_loop.py``; needs root); ``--emulate-reference S``
sets that quota to ``200 × t_ref / S``, ``t_ref`` this machine's time of the reference loop
(``s += i`` 10⁷ times, measured first): a 2-core machine whose reference loop takes S
seconds. The group gets a real-time budget (``cpu.rt_runtime_us``) where the kernel has
one, so the haptic loop's SCHED_FIFO thread runs inside it, as on a real machine; that
thread is then outside the quota.

Figures over the run after ``--warmup`` seconds (the drone's start-up, the take-off) until
5 s before the end, read from the flight log with the official ``mcap`` reader and from
``/proc``:

* real-time factor: drone time over wall time, from the haptic states of the log, each
  stamped on the station's clock and placed on the drone's time axis by the recorder; also
  the worst 10 s window (target of ≥ 0.98 over the run);
* CPU of each process (user + system) in % of one core, and of the X server, also per second
  of drone time (a starved station shows its demand there rather than in % of a core);
* the haptic loop's period p50 / p99.9 / max [ms] from the states' station stamps (target:
  p99.9 ≤ 1.5 ms) and the number of periods above 5 ms;
* the load average (1 min) at the start and the end: other users of the machine show there.

With ``--repeats N`` each line is the median over the runs.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from bench_sim_loop import REFERENCE, cpu_quota
from mcap.reader import make_reader

from drone_link.messages import HapticState

REPO = Path(__file__).resolve().parents[1]
TICK_HZ = os.sysconf("SC_CLK_TCK")
TAIL_S = 5.0
"""Seconds before the end left out: the window closes and the drone lands."""
WORST_WINDOW_S = 10.0
ROLES = frozenset({"GUI", "drone", "haptic", "recorder"})
SPAWN_WAIT_S = 60.0
"""Longest wait after ``--warmup`` for every station process to be there [s]."""
GAP_S = 5e-3
RT_RUNTIME_US = 300_000
"""Real-time budget of the quota group per ``cpu.rt_period_us`` (1 s) and CPU."""


@dataclass(frozen=True)
class RunFigures:
    """One run: real-time factor over the window and its worst 10 s, CPU [% of one core] by
    process role, haptic period p50 / p99.9 / max [ms] and the periods over 5 ms."""

    realtime_factor: float
    worst_window: float
    cpu_percent: dict[str, float]
    period_ms: tuple[float, float, float]
    gaps: int
    load: tuple[float, float]


def marked_processes(marker: str) -> list[int]:
    """Pids whose environment holds ``marker`` (the station and every child it starts)."""
    found = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            with contextlib.suppress(OSError):
                if marker.encode() in Path(f"/proc/{pid}/environ").read_bytes():
                    found.append(int(pid))
    return found


def station_processes(marker: str, deadline: float) -> list[int]:
    """The station's processes once all of :data:`ROLES` are there (a loaded host spawns the
    haptic process and the recorder late), or what there is at ``deadline`` (monotonic [s]),
    with a warning naming the missing roles."""
    while True:
        pids = marked_processes(marker)
        missing = ROLES - {role(pid) for pid in pids}
        if not missing or time.monotonic() > deadline:
            break
        time.sleep(0.5)
    if missing:
        print(f"  warning: no {', '.join(sorted(missing))} process found", flush=True)
    return pids


def cpu_seconds(pid: int) -> float | None:
    """User + system time of ``pid`` [s] (all its threads), None once it has gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(stat[11]) + int(stat[12])) / TICK_HZ


def role(pid: int) -> str:
    """The station process ``pid`` is: drone and window by their command lines; the haptic
    process and the recorder (both multiprocessing children) by the flight log the recorder
    holds open."""
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        if b" drone" in cmd.replace(b"\0", b" "):
            return "drone"
        if b"train" in cmd:
            return "GUI"
        if b"resource_tracker" in cmd:
            return "resource tracker"
        fds = Path(f"/proc/{pid}/fd").iterdir()
        return "recorder" if any(os.readlink(fd).endswith(".mcap") for fd in fds) else "haptic"
    except OSError:
        return f"pid {pid}"


@contextlib.contextmanager
def display(offscreen: bool, procs: Path | None) -> Iterator[tuple[dict[str, str], int | None]]:
    """Environment for the window (an Xvfb display, or offscreen) and the X server's pid."""
    if offscreen:
        yield {"QT_QPA_PLATFORM": "offscreen"}, None
        return
    if shutil.which("Xvfb") is None:
        sys.exit("Xvfb is not installed (setup.sh installs it); or use --offscreen")
    number = next(n for n in range(140, 240) if not Path(f"/tmp/.X11-unix/X{n}").exists())

    def enter_group() -> None:
        if procs is not None:
            procs.write_text(f"{os.getpid()}\n")

    server = subprocess.Popen(
        ["Xvfb", f":{number}", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
        preexec_fn=enter_group,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 20.0
        while not Path(f"/tmp/.X11-unix/X{number}").exists():
            if server.poll() is not None or time.monotonic() > deadline:
                sys.exit("Xvfb did not start")
            time.sleep(0.1)
        yield {"DISPLAY": f":{number}"}, server.pid
    finally:
        server.terminate()
        server.wait(10)


def haptic_series(log: Path) -> tuple[np.ndarray, np.ndarray]:
    """Station stamps [s, Unix] and log (drone) times [s] of every haptic state of ``log``."""
    station, drone = [], []
    with log.open("rb") as f:
        for _, _, message in make_reader(f).iter_messages(topics=[HapticState.TOPIC]):
            batch = json.loads(message.data)
            station.extend(batch["t_station"])
            drone.extend(batch["t"])
    return np.asarray(station, float), np.asarray(drone, float)


def realtime_figures(
    station: np.ndarray, drone: np.ndarray, t0: float, t1: float
) -> tuple[float, float, tuple[float, float, float], int]:
    """Real-time factor over station times ``[t0, t1]``, its worst ``WORST_WINDOW_S`` window,
    and the period p50 / p99.9 / max [ms] and gaps over ``GAP_S`` of the states in it."""
    keep = (station >= t0) & (station <= t1)
    s, d = station[keep], drone[keep]
    if len(s) < 2:
        sys.exit("no haptic states recorded in the measured window")
    factor = float((d[-1] - d[0]) / (s[-1] - s[0]))
    edges = np.arange(s[0], s[-1] - WORST_WINDOW_S, WORST_WINDOW_S)
    i = np.searchsorted(s, edges)
    j = np.searchsorted(s, edges + WORST_WINDOW_S)
    worst = float(np.min((d[j - 1] - d[i]) / (s[j - 1] - s[i]))) if len(i) else factor
    periods = np.diff(s)
    p50, p999 = np.percentile(periods, (50.0, 99.9))
    stats = (1e3 * float(p50), 1e3 * float(p999), 1e3 * float(periods.max()))
    return factor, worst, stats, int(np.count_nonzero(periods > GAP_S))


def run_once(args: argparse.Namespace, procs: Path | None, tmp: Path) -> RunFigures:
    """One ``train --demo`` run (see the module docstring)."""
    marker = uuid.uuid4().hex
    logs = tmp / marker
    with display(args.offscreen, procs) as (screen, server_pid):
        env = {k: v for k, v in os.environ.items() if k not in ("QT_QPA_PLATFORM", "DISPLAY")}
        env |= screen | {"HAPTELEOP_BENCH_RUN": marker, "XDG_CONFIG_HOME": str(tmp / "cfg")}
        cmd = [sys.executable, "-m", "station.cli", "train", "--demo", "--gamepad", "none"]
        cmd += ["--log-dir", str(logs), "--quit-after", f"{args.seconds:g}"]

        def enter_group() -> None:
            if procs is not None:
                procs.write_text(f"{os.getpid()}\n")

        load0 = os.getloadavg()[0]
        wall0 = time.time()
        station = subprocess.Popen(
            cmd,
            cwd=REPO,
            env=env,
            preexec_fn=enter_group,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        start: dict[int, float] = {}
        end: dict[int, float] = {}
        try:
            time.sleep(args.warmup)
            pids = station_processes(marker, time.monotonic() + SPAWN_WAIT_S)
            pids += [server_pid] if server_pid else []
            start = {pid: t for pid in pids if (t := cpu_seconds(pid)) is not None}
            t_start = time.time()
            time.sleep(max(wall0 + args.seconds - TAIL_S - t_start, 1.0))
            end = {pid: t for pid in start if (t := cpu_seconds(pid)) is not None}
            t_end = time.time()
            roles = {pid: "X server" if pid == server_pid else role(pid) for pid in end}
            load1 = os.getloadavg()[0]
            _, err = station.communicate(timeout=args.seconds + 120.0)
        finally:
            if station.poll() is None:
                station.kill()
    if station.returncode != 0:
        sys.exit(f"train exited {station.returncode}: {err.strip()[-1000:]}")
    cpu: dict[str, float] = {}
    for pid in end:  # summed by role, should two processes look alike
        share = 100.0 * (end[pid] - start[pid]) / (t_end - t_start)
        cpu[roles[pid]] = cpu.get(roles[pid], 0.0) + share
    (log,) = logs.glob("*.mcap")
    if args.keep_logs is not None:
        args.keep_logs.mkdir(parents=True, exist_ok=True)
        log = Path(shutil.copy2(log, args.keep_logs))
    stamps, drone = haptic_series(log)
    factor, worst, period, gaps = realtime_figures(stamps, drone, t_start, t_end)
    print(
        f"  run of {args.seconds:g} s (started {time.strftime('%H:%M:%S', time.gmtime(wall0))} "
        f"UTC): real time x{factor:.3f} (worst {WORST_WINDOW_S:g} s: x{worst:.3f}), haptic "
        f"p99.9 {period[1]:.3f} ms, load {load0:.2f} -> {load1:.2f}",
        flush=True,
    )
    return RunFigures(factor, worst, cpu, period, gaps, (load0, load1))


def reference_time(runs: int = 5) -> float:
    """This machine's time of the reference loop [s]: the fastest of ``runs`` child processes
    (no quota). A single run varies from one start to the next (the previous run's teardown,
    the CPU's clock; docs/robustness.md); the fastest is the machine's speed."""
    times = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, "-c", REFERENCE], check=True, capture_output=True)
        times.append(float(out.stdout))
    return min(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=300.0, help="length of a run [s]")
    parser.add_argument("--repeats", type=int, default=1, help="runs (medians printed)")
    parser.add_argument(
        "--warmup", type=float, default=20.0, help="start-up left out of the figures [s]"
    )
    quota = parser.add_mutually_exclusive_group()
    quota.add_argument("--cpu-quota", type=float, help="per cent of one core (needs root)")
    quota.add_argument(
        "--emulate-reference",
        type=float,
        metavar="S",
        help="quota of a 2-core machine whose reference loop takes S seconds (needs root)",
    )
    parser.add_argument("--offscreen", action="store_true", help="no Xvfb: Qt offscreen")
    parser.add_argument("--keep-logs", type=Path, metavar="DIR", help="copy the flight logs here")
    args = parser.parse_args()
    if not (args.seconds > args.warmup + TAIL_S + 10.0 and args.warmup >= 0.0):
        parser.error(f"--seconds must exceed --warmup + {TAIL_S + 10.0:g}")
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    for value in (args.cpu_quota, args.emulate_reference):
        if value is not None and not value > 0.0:
            parser.error("--cpu-quota and --emulate-reference must be > 0")
    t_ref = reference_time()
    percent = args.cpu_quota
    if args.emulate_reference is not None:
        percent = 200.0 * t_ref / args.emulate_reference
    where = "no quota" if percent is None else f"CPU quota {percent:.0f} % of one core"
    print(
        f"train --demo, {os.cpu_count()} CPUs, reference loop {t_ref:.2f} s, {where}, "
        f"{'offscreen' if args.offscreen else 'Xvfb'}, figures from {args.warmup:g} s to "
        f"{TAIL_S:g} s before the end",
        flush=True,
    )
    runs = []
    with cpu_quota(percent) as procs, tempfile.TemporaryDirectory(prefix="bench-train-") as tmp:
        rt_runtime = None if procs is None else procs.parent / "cpu.rt_runtime_us"
        if rt_runtime is not None and rt_runtime.exists():
            rt_runtime.write_text(f"{RT_RUNTIME_US}\n")
        for _ in range(args.repeats):
            runs.append(run_once(args, procs, Path(tmp)))
    med = statistics.median
    p50, p999, pmax = (med(r.period_ms[k] for r in runs) for k in range(3))
    rows = [
        ("real-time factor (drone / wall)", f"{med(r.realtime_factor for r in runs):.3f}"),
        (f"worst {WORST_WINDOW_S:g} s window", f"{med(r.worst_window for r in runs):.3f}"),
        ("haptic period p50 / p99.9 / max", f"{p50:.3f} / {p999:.3f} / {pmax:.2f} ms"),
        ("haptic periods > 5 ms", f"{med(r.gaps for r in runs):g}"),
    ]
    for name in sorted({name for r in runs for name in r.cpu_percent}):
        share = med(r.cpu_percent.get(name, 0.0) for r in runs)
        per_drone_s = med(r.cpu_percent.get(name, 0.0) / 100.0 / r.realtime_factor for r in runs)
        rows.append((f"CPU {name}", f"{share:5.1f} % of one core, {per_drone_s:.3f} s / drone s"))
    rows.append(("CPU all of them", f"{med(sum(r.cpu_percent.values()) for r in runs):5.1f} %"))
    loads = (med(r.load[0] for r in runs), med(r.load[1] for r in runs))
    rows.append(("load average (1 min) start / end", f"{loads[0]:.2f} / {loads[1]:.2f}"))
    print(f"median of {len(runs)} run(s):")
    for label, value in rows:
        print(f"  {label:<34} {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
