"""Period jitter of the 1 kHz haptic servo loop (docs/haptics.md, Loop timing).

    .venv/bin/python scripts/bench_haptic_loop.py [--seconds 60] [--with-load]
        [--baseline-seconds 10] [--sweep 1000,2000,4000] [--sweep-seconds 10] [--host-floor]

Phases, all in one run, each printing the loop period p50 / p99 / p99.9 / max [ms] and the
number of gaps > 5 ms (target: p99.9 ≤ 1.5 ms, no gap > 5 ms at 1 kHz):

1. baselines (``--baseline-seconds``): ``time.sleep(period)`` in a bare loop (the naive pacer),
   and the deadline pacer (:class:`station.teleop.haptic_loop.Pacer`, perf_counter sleep + the
   loop's default ``spin_s``) with no work;
2. the full loop (mock device, mapping, cue, saturation; no link) in this process alone;
3. the same loop as a *thread* of a process whose other thread runs pure-Python work, as a GUI
   thread would: what sharing the GIL does (``--baseline-seconds``);
4. the haptic process (:class:`station.processes.haptic_client.HapticProcess`, mock device) for
   ``--seconds``, measured from the timestamps of every published HapticState, under normal
   scheduling and with its loop thread at SCHED_FIFO ``--priority`` (the default of
   :class:`~station.processes.haptic_server.HapticOptions`; needs root or an rtprio limit),
   its loop pinned to the last CPU (the default ``loop_cpu``), then SCHED_FIFO not pinned;
5. with ``--with-load``: phase 4 again while ``scripts/bench_gui.py`` renders the station
   window (30 Hz depth + 100 Hz telemetry) in another process;
6. the rate sweep (SCHED_FIFO): the haptic process at each rate of ``--sweep`` for
   ``--sweep-seconds``;
   a rate is "stable" when its p99.9 ≤ 1.5 periods, the achieved rate (periods / time) is
   within 1 % and no period exceeds 5 ms.

With ``--host-floor`` (needs gcc and SCHED_FIFO permission), phase 4's SCHED_FIFO run is
repeated beside ``scripts/rt_pacer.c``: a bare C loop (SCHED_FIFO one priority above,
``mlockall``, ``clock_nanosleep`` to absolute deadlines, no work) at the same rate, pinned to
the same (last) CPU as the loop. It is the
machine's own floor: a stall there is the kernel's or the hypervisor's, and the phase prints
how many of the loop's gaps > 5 ms overlap one, with the hypervisor's steal time
(``/proc/stat``) over the phase.

With ``--gc-compare`` (needs SCHED_FIFO permission), this process then runs under SCHED_FIFO
for ``--baseline-seconds`` each: the bare pacer, the loop with automatic garbage collection,
and the loop with it disabled (as the haptic process runs it).

Ratios are against the deadline-pacer baseline of the same run (p99.9 / p99.9).
"""

from __future__ import annotations

import argparse
import gc
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from haptics.mock import MockDevice
from station.processes.haptic_client import HapticClient, HapticProcess
from station.processes.haptic_server import HapticOptions, HapticProcessConfig
from station.processes.realtime import LAST_CPU
from station.teleop.haptic_loop import HapticLoop, HapticLoopConfig, Pacer
from station.teleop.period_stats import PeriodStats

REPO = Path(__file__).resolve().parents[1]


def _summary(name: str, periods: np.ndarray, rate_hz: float, base_p999: float | None) -> float:
    p50, p99, p999 = np.percentile(periods, [50, 99, 99.9])
    gaps = int(np.sum(periods > 5e-3))
    ratio = f"  p99.9 ×{p999 / base_p999:.2f} of baseline" if base_p999 else ""
    print(
        f"{name:<50} {len(periods):>6} periods  p50 {1e3 * p50:6.3f}  p99 {1e3 * p99:6.3f}  "
        f"p99.9 {1e3 * p999:6.3f}  max {1e3 * periods.max():7.3f} ms  gaps>5ms {gaps:4d}"
        f"  rate {len(periods) / periods.sum():7.1f} Hz (target {rate_hz:.0f}){ratio}",
        flush=True,
    )
    return float(p999)


def _sleep_loop(seconds: float, period: float) -> np.ndarray:
    stats = PeriodStats(capacity=int(seconds / period) + 10)
    end = time.perf_counter() + seconds
    while (t := time.perf_counter()) < end:
        stats.tick(t)
        time.sleep(period)
    return stats.periods()


def _paced(seconds: float, period: float, work=None) -> np.ndarray:
    stats = PeriodStats(capacity=int(seconds / period) + 10)
    pacer = Pacer(period, HapticLoopConfig().spin_s)
    end = time.perf_counter() + seconds
    while (t := pacer.wait()) < end:
        stats.tick(t)
        if work is not None:
            work(t)
    return stats.periods()


def _loop_work(rate_hz: float):
    device = MockDevice()
    device.open()
    device.enable_force(True, time.perf_counter())
    device.set_hand_target((0.03, 0.0, 0.02))
    device.set_buttons(1)
    loop = HapticLoop(device, HapticLoopConfig(rate_hz=rate_hz))
    return loop.step


def _gil_contention(seconds: float, period: float, rate_hz: float) -> np.ndarray:
    result: list[np.ndarray] = []
    step = _loop_work(rate_hz)
    thread = threading.Thread(target=lambda: result.append(_paced(seconds, period, step)))
    thread.start()
    x = 0
    while thread.is_alive():  # a GUI thread busy in Python code (layout, model updates)
        for i in range(10000):
            x += i * i
    thread.join()
    return result[0]


def _process_periods(
    seconds: float, rate_hz: float, priority: int | None, cpu: int | None = LAST_CPU
) -> np.ndarray:
    return np.diff(_process_times(seconds, rate_hz, priority, cpu))


def _process_times(
    seconds: float, rate_hz: float, priority: int | None, cpu: int | None = LAST_CPU
) -> np.ndarray:
    """Timestamps [s, Unix] of every HapticState the haptic process published; ``cpu``: its
    ``loop_cpu`` (the default pins the loop to the last CPU, None: not pinned)."""
    with tempfile.TemporaryDirectory(prefix="bench-haptic-") as tmp:
        config = HapticProcessConfig(
            control_url=f"ipc://{tmp}/c",
            state_url=f"ipc://{tmp}/s",
            options=HapticOptions(
                loop=HapticLoopConfig(rate_hz=rate_hz), realtime_priority=priority, loop_cpu=cpu
            ),
        )
        proc = HapticProcess(config).start()
        times: list[float] = []
        realtime = False
        try:
            with HapticClient(config.control_url, config.state_url) as client:
                time.sleep(0.5)
                client.set_hand_target((0.03, 0.0, 0.02))
                client.poll()
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    time.sleep(0.05)
                    update = client.poll()
                    times += [s.t for s in update.states]
                    realtime = update.status.realtime if update.status else realtime
        finally:
            proc.stop()
    if priority is not None and not realtime:
        print(f"    (SCHED_FIFO {priority} not permitted here: normal scheduling)", flush=True)
    return np.asarray(times)


def _build_host_pacer(tmp: str) -> Path | None:
    exe = Path(tmp) / "rt_pacer"
    cmd = ["gcc", "-O2", "-o", str(exe), str(REPO / "scripts" / "rt_pacer.c")]
    try:
        subprocess.run(cmd, check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"    (host floor skipped: cannot build scripts/rt_pacer.c: {exc})", flush=True)
        return None
    return exe


def _steal_jiffies() -> int:
    """Time the hypervisor ran something else while this VM's CPUs wanted to run."""
    fields = Path("/proc/stat").read_text().splitlines()[0].split()
    return int(fields[8]) if len(fields) > 8 else 0


def _host_floor(seconds: float, rate_hz: float, priority: int) -> None:
    """The SCHED_FIFO haptic process beside ``scripts/rt_pacer.c`` (C, SCHED_FIFO, mlockall,
    clock_nanosleep to absolute deadlines, no work) for the same ``seconds``, both pinned to
    the last CPU (a stall of one virtual CPU hits both); prints both and how many of the
    loop's gaps > 5 ms overlap a stall of the C pacer (> 2 ms)."""
    with tempfile.TemporaryDirectory(prefix="bench-host-") as tmp:
        exe = _build_host_pacer(tmp)
        if exe is None:
            return
        cpu = max(os.sched_getaffinity(0))
        cmd = [str(exe), str(seconds + 2.0), str(rate_hz), str(priority + 1), "2.0", str(cpu)]
        steal0, tick = _steal_jiffies(), os.sysconf("SC_CLK_TCK")
        pacer = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
        times = _process_times(seconds, rate_hz, priority)
        out, _ = pacer.communicate(timeout=seconds + 30.0)
        steal_s = (_steal_jiffies() - steal0) / tick
    stalls = [tuple(map(float, ln.split()[1:])) for ln in out.splitlines() if ln.startswith("gap ")]
    summary = next(ln.split()[1:] for ln in out.splitlines() if ln.startswith("summary "))
    n, p50, p99, p999, mx, realtime, locked = summary
    print(
        f"{f'host floor: C pacer on CPU {cpu}, SCHED_FIFO, mlockall':<50} {int(n):>6} periods  p50 "
        f"{float(p50):6.3f}  p99 {float(p99):6.3f}  p99.9 {float(p999):6.3f}  max "
        f"{float(mx):7.3f} ms  gaps>5ms {sum(dt > 5.0 for _, dt in stalls):4d}"
        f"  (realtime {realtime == '1'}, locked {locked == '1'})",
        flush=True,
    )
    periods = np.diff(times)
    _summary(f"haptic process on CPU {cpu} too, SCHED_FIFO {priority}", periods, rate_hz, None)
    gaps = [(times[i], times[i + 1]) for i in np.flatnonzero(periods > 5e-3)]
    alone = [
        1e3 * (b - a)
        for a, b in gaps
        if not any(end - 1e-3 * dt < b and a < end for end, dt in stalls)
    ]
    print(
        f"    loop gaps > 5 ms that overlap a C-pacer stall > 2 ms: {len(gaps) - len(alone)} of "
        f"{len(gaps)}; hypervisor steal time during the phase {steal_s:.2f} s (both CPUs)",
        flush=True,
    )
    if alone:
        print(f"    the others [ms]: {', '.join(f'{g:.2f}' for g in alone)}", flush=True)


def _start_load(seconds: float) -> subprocess.Popen:
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    cmd = [sys.executable, str(REPO / "scripts" / "bench_gui.py")]
    cmd += ["--seconds", str(seconds + 10), "--idle-seconds", "1"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(6.0)  # window built and streaming
    return proc


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="haptic-process phases [s]")
    parser.add_argument("--baseline-seconds", type=float, default=10.0, help="phases 1–3 [s]")
    parser.add_argument("--with-load", action="store_true", help="also run under bench_gui.py")
    parser.add_argument("--sweep", default="1000,2000,4000", help="rates of the sweep [Hz]")
    parser.add_argument("--sweep-seconds", type=float, default=10.0, help="per sweep rate [s]")
    parser.add_argument("--rate", type=float, default=1000.0, help="servo rate [Hz]")
    parser.add_argument(
        "--priority", type=int, default=10, help="SCHED_FIFO priority of the real-time runs"
    )
    parser.add_argument(
        "--host-floor",
        action="store_true",
        help="run the C pacer scripts/rt_pacer.c beside the SCHED_FIFO process (needs gcc)",
    )
    parser.add_argument(
        "--gc-compare", action="store_true", help="in-process SCHED_FIFO runs, gc on and off"
    )
    args = parser.parse_args()
    rate, period = args.rate, 1.0 / args.rate
    print(
        f"haptic loop benchmark, {os.cpu_count()} CPUs, load average "
        f"{', '.join(f'{v:.2f}' for v in os.getloadavg())}",
        flush=True,
    )
    b = args.baseline_seconds
    _summary("baseline: time.sleep(period) loop", _sleep_loop(b, period), rate, None)
    base = _summary("baseline: deadline pacer, no work", _paced(b, period), rate, None)
    _summary("loop in this process", _paced(b, period, _loop_work(rate)), rate, base)
    _summary(
        "loop as a thread beside a busy Python thread", _gil_contention(b, period, rate), rate, base
    )
    rt = args.priority
    alone = (
        ("normal scheduling", None, LAST_CPU),
        (f"SCHED_FIFO {rt}", rt, LAST_CPU),
        (f"SCHED_FIFO {rt}, not pinned", rt, None),
    )
    for label, priority, cpu in alone:
        periods = _process_periods(args.seconds, rate, priority, cpu)
        _summary(f"haptic process, alone, {label}", periods, rate, base)
    if args.host_floor:
        _host_floor(args.seconds, rate, rt)
    if args.with_load:
        for label, priority in (("normal scheduling", None), (f"SCHED_FIFO {rt}", rt)):
            load = _start_load(args.seconds)
            try:
                periods = _process_periods(args.seconds, rate, priority)
                _summary(f"haptic process, GUI rendering, {label}", periods, rate, base)
            finally:
                load.terminate()
                load.wait(10)
    for sweep_rate in (float(r) for r in args.sweep.split(",") if r):
        periods = _process_periods(args.sweep_seconds, sweep_rate, rt)
        p999 = _summary(f"sweep: haptic process at {sweep_rate:.0f} Hz", periods, sweep_rate, base)
        rate_ok = abs(len(periods) / periods.sum() / sweep_rate - 1.0) < 0.01
        stable = rate_ok and p999 <= 1.5 / sweep_rate and periods.max() <= 5e-3
        print(f"    {sweep_rate:.0f} Hz: {'stable' if stable else 'NOT stable'}", flush=True)
    if args.gc_compare:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.priority))
        _summary("this process, SCHED_FIFO: pacer, no work", _paced(b, period), rate, base)
        periods = _paced(b, period, _loop_work(rate))
        _summary("this process, SCHED_FIFO: loop, gc on", periods, rate, base)
        gc.disable()
        periods = _paced(b, period, _loop_work(rate))
        _summary("this process, SCHED_FIFO: loop, gc off", periods, rate, base)
    return 0


if __name__ == "__main__":
    sys.exit(main())
