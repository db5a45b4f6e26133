"""Does the recorder slow the haptic loop or the GUI? The training session (simulated drone,
haptic process with the mock device and a scripted hand) runs twice for the same time, without
and with the recorder process, and prints the loop's period statistics (over its last 10 s),
the CPU each child process used and, with ``--with-gui``, the figures of
``scripts/bench_gui.py`` (the station window under a 30 Hz depth stream) run alongside, and
the shape of the log written (read with the ``mcap`` reader: chunks, how many overlap the one
before, their median span of log time, backward steps of log time per topic, drone time over
wall time).

    .venv/bin/python scripts/bench_recorder_impact.py [--seconds 30] [--with-gui]

The run without the recorder is the baseline; the ratios compare the two in the same run.
"""

from __future__ import annotations

import argparse
import itertools
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mcap.reader import make_reader

from drone_link.messages import ModeRequestKind
from drone_link.vehicle.description import default_vehicle
from station.experiment import demo_hand
from station.processes.haptic_server import HapticOptions
from station.processes.session import SessionConfig, StationSession
from station.teleop.haptic_loop import HapticLoopConfig

TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of ``pid`` so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


GUI_FIGURES = {
    "gui_cpu_pct": r"GUI process CPU without producer\s+([0-9.]+)",
    "gui_tick_p95_ms": r"\nload: [0-9.]+ s.*?tick median [0-9.]+ ms, p95 ([0-9.]+) ms",
}


def start_gui_bench(seconds: float) -> subprocess.Popen[str]:
    script = Path(__file__).with_name("bench_gui.py")
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    return subprocess.Popen(
        [sys.executable, str(script), "--seconds", str(seconds), "--idle-seconds", "2"],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )


def gui_figures(proc: subprocess.Popen[str]) -> dict[str, float]:
    out, _ = proc.communicate(timeout=300)
    found = {}
    for key, pattern in GUI_FIGURES.items():
        match = re.search(pattern, out, flags=re.S)
        found[key] = float(match.group(1)) if match else float("nan")
    return found


def run(seconds: float, record: Path | None, with_gui: bool) -> dict[str, float]:
    """One session of ``seconds`` after take-off; ``wall_s`` is its length after start-up."""
    loop = HapticLoopConfig()
    config = SessionConfig(
        drone_args=("--velocity-source", "oracle", "--start=-2.3,0,0"),
        haptic=HapticOptions(
            loop=loop, scripted_hand=demo_hand(loop, default_vehicle().mount.heading_rad)
        ),
        record=record,
    )
    with StationSession(config) as session:
        t_start = time.monotonic()
        client = session.haptic_client()
        client.request_mode(ModeRequestKind.ARM)
        time.sleep(1.0)
        client.request_mode(ModeRequestKind.TAKE_OFF)
        time.sleep(5.0)
        client.start_script()
        gui = start_gui_bench(seconds) if with_gui else None
        pids = session.pids
        cpu0 = {name: cpu_seconds(pid) for name, pid in pids.items()}
        t0 = time.monotonic()
        status = None
        while time.monotonic() - t0 < seconds:
            time.sleep(0.2)
            update = client.poll()
            status = update.status or status
        wall = time.monotonic() - t0
        cpu = {name: (cpu_seconds(pid) - cpu0[name]) / wall for name, pid in pids.items()}
        client.close()
        extra = gui_figures(gui) if gui is not None else {}
    extra["wall_s"] = time.monotonic() - t_start
    return {
        "p50_ms": status.p50_s * 1e3,
        "p99_ms": status.p99_s * 1e3,
        "p999_ms": status.p999_s * 1e3,
        "max_ms": status.max_s * 1e3,
        "gaps_5ms": status.gaps,
        "realtime": status.realtime,
        **{f"cpu_{name}": value for name, value in cpu.items()},
        **extra,
    }


def log_shape(path: Path, wall_s: float) -> str:
    """Chunks, overlaps, median chunk span, per-topic backward steps, drone / wall time."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        times: dict[str, list[int]] = {}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            times.setdefault(channel.topic, []).append(message.log_time)
    overlapping = sum(
        b.message_start_time < a.message_end_time for a, b in itertools.pairwise(chunks)
    )
    spans = [(c.message_end_time - c.message_start_time) * 1e-9 for c in chunks]
    backwards = sum(b < a for t in times.values() for a, b in itertools.pairwise(t))
    drone_s = (max(map(max, times.values())) - min(map(min, times.values()))) * 1e-9
    return (
        f"log: {len(chunks)} chunks, {overlapping} overlapping the one before, median span "
        f"{statistics.median(spans):.3f} s; {backwards} backward steps of log time within a "
        f"topic; drone time {drone_s:.1f} s over {wall_s:.1f} s of wall time"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--with-gui", action="store_true", help="run bench_gui.py alongside")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = run(args.seconds, None, args.with_gui)
        rec = run(args.seconds, Path(tmp) / "flight.mcap", args.with_gui)
        shape = log_shape(Path(tmp) / "flight.mcap", rec["wall_s"])
    print(f"training session, {args.seconds:.0f} s each, loop statistics over its last 10 s")
    print(f"{'figure':>14} {'no recorder':>12} {'recorder':>10} {'ratio':>7}")
    keys = ["p50_ms", "p99_ms", "p999_ms", "max_ms", "gaps_5ms", "cpu_haptic", "cpu_drone"]
    if args.with_gui:
        keys += list(GUI_FIGURES)
    for key in keys:
        a, b = base[key], rec[key]
        ratio = f"{b / a:7.2f}" if a else "      -"
        print(f"{key:>14} {a:12.3f} {b:10.3f} {ratio}")
    print(f"{'cpu_recorder':>14} {'-':>12} {rec['cpu_recorder']:10.3f}")
    print(f"loop under SCHED_FIFO: {base['realtime']} / {rec['realtime']}")
    print(shape)


if __name__ == "__main__":
    main()
