"""GUI-thread CPU per bridge tick of the station window, the stream stepped rather than paced.

    .venv/bin/python scripts/bench_gui_steps.py [--ticks 600] [--plot-hz 20 | --plot-hz 0]
        [--map top-down|3d]

The window runs offscreen (``QT_QPA_PLATFORM=offscreen``) on a clock advanced by hand: each
tick moves it by 1/30 s, posts what the synthetic stream (:mod:`drone_link.sim.synthetic_stream`,
640×480 depth and colour at 30 Hz, 100 Hz telemetry) produced up to then into the bridge's
inbox, runs the bridge's tick and lets Qt paint. So every run does the same work whatever
else the machine does (``scripts/bench_gui.py`` paces it in real time, and on a busy machine
its ticks fall below 30 Hz). After 300 ticks of warm-up (the 20 s plot window fills) it
prints the GUI thread's CPU time (``time.thread_time``) per tick over ``--ticks`` ticks, what
that is at 30 ticks a second in % of one core, and how many ticks redrew the plots.
``--plot-hz``: the plots' redraw limit (default the window's ``LIVE_PLOT_HZ``; 0: every tick).
``--map 3d`` shows the arena map's 3-D tab instead of the top-down one; it needs an OpenGL
context, i.e. a display (``Xvfb :91 &``, then ``DISPLAY=:91 QT_QPA_PLATFORM=xcb``), and
as OpenGL may render on threads of its own (Mesa's llvmpipe does) the process CPU per tick is
printed too.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from bench_gui import _NoActions

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

TICK_S = 1.0 / 30.0
WARMUP_TICKS = 300


class SteppedClock:
    """The station's clock, set by the benchmark."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=600, help="measured ticks (30 per s)")
    parser.add_argument("--plot-hz", type=float, help="plot redraw limit [Hz] (0: every tick)")
    parser.add_argument(
        "--map", choices=("top-down", "3d"), default="top-down", help="the map tab shown"
    )
    args = parser.parse_args()
    if args.ticks < 1 or (args.plot_hz is not None and args.plot_hz < 0.0):
        parser.error("--ticks must be >= 1 and --plot-hz >= 0")

    from drone_link.messages import ColorImage, DepthImage
    from drone_link.sim.synthetic_stream import HandleGains, SyntheticConfig, SyntheticStream
    from station.settings import Settings
    from station.teleop.force_cue import ForceCueParams
    from station.teleop.mapping import MappingParams
    from ui.app import make_application
    from ui.bridge import StationBridge
    from ui.main_window import StationWindow

    app = make_application()
    config = SyntheticConfig(
        HandleGains(MappingParams().k_v, MappingParams().k_psi, ForceCueParams().k_p_N_per_m),
        width=640,
        height=480,
    )
    stream = SyntheticStream(config, np.random.default_rng(3))
    clock = SteppedClock()
    bridge = StationBridge(clock=clock)
    window = StationWindow(
        bridge,
        _NoActions(),
        Settings(),
        geometry=config.camera.geometry,
        settings_file=None,
        start_on_show=False,
    )
    window.resize(1600, 1000)
    window.show()
    if args.plot_hz is not None:
        window.plots.max_hz = args.plot_hz or None
    if args.map == "3d":
        window.map_tabs.show_3d()
        if window.map_tabs.unavailable is not None:
            raise SystemExit(f"bench_gui_steps.py --map 3d: {window.map_tabs.unavailable}")

    def step(k: int) -> None:
        clock.now = k * TICK_S
        for item in stream.until(clock.now):
            if isinstance(item, DepthImage | ColorImage):
                bridge.inbox.post_frame(item)
            else:
                bridge.inbox.post(item)
        bridge.tick()
        app.processEvents()

    for k in range(WARMUP_TICKS):
        step(k)
    cpu0, process0, redraws0 = time.thread_time(), time.process_time(), window.plots.redraws
    for k in range(WARMUP_TICKS, WARMUP_TICKS + args.ticks):
        step(k)
    per_tick = (time.thread_time() - cpu0) / args.ticks
    process_per_tick = (time.process_time() - process0) / args.ticks
    limit = "every tick" if window.plots.max_hz is None else f"{window.plots.max_hz:g} Hz"
    print(
        f"plots at most {limit}, map {args.map}: {1e3 * per_tick:.2f} ms GUI-thread CPU per "
        f"tick, {100.0 * per_tick / TICK_S:.1f} % of one core at 30 ticks/s (process "
        f"{1e3 * process_per_tick:.2f} ms per tick), plots redrawn on "
        f"{window.plots.redraws - redraws0} of {args.ticks} ticks (load average "
        f"{os.getloadavg()[0]:.1f})"
    )
    window.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
