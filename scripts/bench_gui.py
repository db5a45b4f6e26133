"""CPU load of the station window under a 30 Hz depth stream and 100 Hz telemetry.

    .venv/bin/python scripts/bench_gui.py [--seconds 20] [--idle-seconds 5] [--size 640x480]
        [--hide plots|camera] [--map top-down|3d]

Runs the real window offscreen (``QT_QPA_PLATFORM=offscreen``; widgets still paint into
their backing store). A producer thread posts the synthetic stream
(:mod:`drone_link.sim.synthetic_stream`, frames rendered once beforehand) into the bridge's inbox in
real time, as the link thread would. Two phases in the same run:

1. baseline: the window idle (refresh timer running, no data) for ``--idle-seconds``;
2. load: the stream for ``--seconds``.

Printed per phase: the process CPU in % of one core (``time.process_time`` / wall: every
thread, Qt's own workers included), the GUI thread's CPU (``time.thread_time`` on it: ticks,
repaints, event handling) in % and per tick, the bridge ticks per second with the median /
p95 / max wall duration of one tick (model + view updates), and the repaints per second of
the camera and plot views with the median / p95 interval between repaints. Then the producer
thread's own CPU, the GUI process's CPU without it (the target: < 50 %), and the
load / baseline ratios. CPU time, not wall time, is the figure to read on a shared machine:
other processes stretch the wall-clock figures (the load average is printed).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import threading
import time

import numpy as np

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


class _NoActions:
    def arm(self) -> None: ...
    def take_off(self) -> None: ...
    def land(self) -> None: ...
    def emergency_stop(self) -> None: ...
    def set_hand_target(self, p_D) -> None: ...
    def reset_training(self, arena: str, scenario: str) -> None: ...
    def apply_settings(self, settings) -> None: ...


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="loaded phase [s]")
    parser.add_argument("--idle-seconds", type=float, default=5.0, help="baseline phase [s]")
    parser.add_argument("--size", default="640x480", help="depth image WxH (default 640x480)")
    parser.add_argument(
        "--hide", choices=("plots", "camera"), help="hide one view to see the other's share"
    )
    parser.add_argument(
        "--map",
        choices=("top-down", "3d"),
        default="top-down",
        help="the arena map's tab shown (3d needs an OpenGL context: a display such as Xvfb "
        "with QT_QPA_PLATFORM=xcb; docs/gui.md, Arena map)",
    )
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))

    from PySide6.QtCore import QEvent, QEventLoop, QObject, QTimer

    from drone_link.messages import ColorImage, DepthImage
    from drone_link.sim.synthetic_stream import HandleGains, SyntheticConfig, SyntheticStream
    from station.settings import Settings
    from station.teleop.force_cue import ForceCueParams
    from station.teleop.mapping import MappingParams
    from ui.app import make_application
    from ui.bridge import StationBridge
    from ui.main_window import StationWindow

    make_application()
    gains = HandleGains(MappingParams().k_v, MappingParams().k_psi, ForceCueParams().k_p_N_per_m)
    config = SyntheticConfig(gains, width=width, height=height)
    print(f"rendering {config.n_poses} synthetic {width}x{height} frames ...", flush=True)
    stream = SyntheticStream(config, np.random.default_rng(3))
    bridge = StationBridge()
    window = StationWindow(
        bridge,
        _NoActions(),
        Settings(),
        geometry=config.camera.geometry,
        settings_file=None,
    )
    window.resize(1600, 1000)
    window.show()
    if args.hide is not None:
        (window.plots if args.hide == "plots" else window.camera).hide()
    if args.map == "3d":
        window.map_tabs.show_3d()
        if window.map_tabs.unavailable is not None:
            raise SystemExit(f"bench_gui.py --map 3d: {window.map_tabs.unavailable}")

    paints: dict[str, list[float]] = {"camera": [], "plots": []}

    class PaintCounter(QObject):
        def __init__(self, name: str) -> None:
            super().__init__()
            self.name = name

        def eventFilter(self, obj, event) -> bool:
            if event.type() == QEvent.Type.Paint:
                paints[self.name].append(time.perf_counter())
            return False

    counters = [PaintCounter("camera"), PaintCounter("plots")]
    window.camera.graphics.viewport().installEventFilter(counters[0])
    window.plots.viewport().installEventFilter(counters[1])

    ticks: list[float] = []
    original_tick = bridge.tick

    def timed_tick() -> None:
        t0 = time.perf_counter()
        original_tick()
        ticks.append(time.perf_counter() - t0)

    bridge._timer.timeout.disconnect(bridge.tick)
    bridge._timer.timeout.connect(timed_tick)

    def run_phase(seconds: float, producer: threading.Thread | None) -> dict[str, float]:
        ticks.clear()
        for v in paints.values():
            v.clear()
        wall0, cpu0, gui0 = time.perf_counter(), time.process_time(), time.thread_time()
        if producer is not None:
            producer.start()
        loop = QEventLoop()  # not app.exec(): Qt 6's quit() would close the window
        QTimer.singleShot(round(seconds * 1e3), loop.quit)
        loop.exec()
        if producer is not None:
            producer.join()
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        gui = time.thread_time() - gui0
        out = {"wall": wall, "cpu_pct": 100.0 * cpu / wall, "ticks_hz": len(ticks) / wall}
        out["gui_pct"] = 100.0 * gui / wall
        out["gui_ms_per_tick"] = 1e3 * gui / max(1, len(ticks))
        out["tick_ms_median"] = 1e3 * statistics.median(ticks) if ticks else float("nan")
        out["tick_ms_p95"] = 1e3 * _percentile(ticks, 95)
        out["tick_ms_max"] = 1e3 * max(ticks) if ticks else float("nan")
        for name, times in paints.items():
            gaps = np.diff(times).tolist()
            out[f"{name}_fps"] = len(times) / wall
            out[f"{name}_gap_ms_median"] = 1e3 * statistics.median(gaps) if gaps else float("nan")
            out[f"{name}_gap_ms_p95"] = 1e3 * _percentile(gaps, 95)
        return out

    producer_cpu: list[float] = []

    def produce(seconds: float) -> None:
        cpu0, t0 = time.thread_time(), time.perf_counter()
        while (elapsed := time.perf_counter() - t0) < seconds:
            for item in stream.until(elapsed):
                if isinstance(item, DepthImage | ColorImage):
                    bridge.inbox.post_frame(item)
                else:
                    bridge.inbox.post(item)
            time.sleep(0.002)
        producer_cpu.append(time.thread_time() - cpu0)

    print(f"baseline: idle window for {args.idle_seconds:.0f} s ...", flush=True)
    idle = run_phase(args.idle_seconds, None)
    print(f"load: 30 Hz depth + 100 Hz telemetry for {args.seconds:.0f} s ...", flush=True)
    load = run_phase(args.seconds, threading.Thread(target=produce, args=(args.seconds,)))
    producer_pct = 100.0 * producer_cpu[0] / load["wall"]
    print(f"\nload average of the machine: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")

    for name, r in (("baseline (idle)", idle), ("load", load)):
        print(f"\n{name}: {r['wall']:.1f} s")
        print(f"  process CPU              {r['cpu_pct']:6.1f} % of one core")
        print(f"  GUI thread CPU           {r['gui_pct']:6.1f} % of one core")
        print(
            f"  GUI thread CPU per tick  {r['gui_ms_per_tick']:6.2f} ms (incl. repaints; "
            f"× 30 Hz = {3.0 * r['gui_ms_per_tick']:.1f} %)"
        )
        print(
            f"  bridge ticks             {r['ticks_hz']:6.1f} /s, tick median "
            f"{r['tick_ms_median']:.2f} ms, p95 {r['tick_ms_p95']:.2f} ms, "
            f"max {r['tick_ms_max']:.2f} ms"
        )
        for view in ("camera", "plots"):
            print(
                f"  {view:7s} repaints         {r[view + '_fps']:6.1f} /s, interval median "
                f"{r[view + '_gap_ms_median']:.1f} ms, p95 {r[view + '_gap_ms_p95']:.1f} ms"
            )
    gui_process_pct = load["cpu_pct"] - producer_pct
    per_tick_ratio = load["gui_ms_per_tick"] / idle["gui_ms_per_tick"]
    print(f"\nproducer thread CPU                {producer_pct:6.1f} % (synthetic link stand-in)")
    print(f"GUI process CPU without producer   {gui_process_pct:6.1f} % of one core (target < 50)")
    print(f"ratio load / baseline, process CPU {gui_process_pct / idle['cpu_pct']:6.1f}")
    print(f"ratio load / baseline, CPU per tick {per_tick_ratio:5.1f}")
    window.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
