"""Cost of one arena-map redraw (docs/gui.md, *Arena map*): the map panel offscreen at the
station's size, a full path ring and 40 avoidance points; each iteration moves the vehicle,
refreshes the panel and paints it (``grab``). Prints the medians of refresh + paint and of a
paint alone (the baseline, same run) in ms, then what the map adds to the telemetry model's
ingest of a message (ground truth and estimate at 100 Hz, obstacle at 33 Hz; medians of 5 runs
with and without the map fed) in µs.

    QT_QPA_PLATFORM=offscreen .venv/bin/python scripts/bench_map.py [--n 300]

``--3d`` also times the 3-D view (``ui.map_view_3d``) against the top-down one, alternated in
the same run: refresh + render (``grab`` / ``grabFramebuffer``), process CPU time (OpenGL
driver threads included) and wall time, medians in ms. It needs an OpenGL context, i.e. a
display (Xvfb: Mesa's llvmpipe renders in software):

    Xvfb :91 -screen 0 1600x1000x24 &
    DISPLAY=:91 QT_QPA_PLATFORM=xcb .venv/bin/python scripts/bench_map.py --3d
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=300, help="iterations (default 300)")
    parser.add_argument(
        "--3d", dest="three_d", action="store_true", help="also time the 3-D view (needs GL)"
    )
    args = parser.parse_args()
    from drone_link.messages import GroundTruth, Obstacle
    from drone_link.sim.arena import load_arena
    from drone_link.sim.camera import CameraConfig
    from station.window.telemetry_model import TelemetryModel
    from ui.app import make_application
    from ui.map_panel import MapPanel

    make_application()
    model = TelemetryModel()
    model.arena_map.set_arena(load_arena("paper"))
    clock = [0.0]
    panel = MapPanel(CameraConfig().geometry, clock=lambda: clock[0])
    panel.resize(460, 580)
    points = tuple((1.0 + 0.02 * i, -0.4 + 0.02 * i, 0.0) for i in range(40))
    t = 0.0
    for _ in range(model.arena_map.config.path_points + 10):  # fill the path ring
        t += model.arena_map.config.path_step_s
        model.ingest(GroundTruth(t=t, position=(math.cos(t), math.sin(t), 1.0), yaw=t), t)
    both, paint = [], []
    for _ in range(args.n):
        t += 0.05
        clock[0] += 0.05
        model.ingest(GroundTruth(t=t, position=(math.cos(t), math.sin(t), 1.0), yaw=t), t)
        model.ingest(Obstacle(t=t, v_obs=(-0.2, 0.1, 0.0), points=points), t)
        a = time.perf_counter()
        panel.refresh(model)
        panel.grab()
        b = time.perf_counter()
        panel.grab()
        c = time.perf_counter()
        both.append(b - a)
        paint.append(c - b)
    print(
        f"map redraw (refresh + paint): median {np.median(both) * 1e3:.2f} ms; "
        f"paint alone: median {np.median(paint) * 1e3:.2f} ms; "
        f"{args.n} iterations, load average {os.getloadavg()[0]:.1f}"
    )
    if args.three_d:
        _compare_3d(model, panel, clock, points, t, args.n)
    ingest_us: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(5):  # alternated, so both see the same load
        for fed in (False, True):
            ingest_us[fed].append(_ingest_us(fed))
    print(
        f"ingest per message: {np.median(ingest_us[False]):.2f} us without the map, "
        f"{np.median(ingest_us[True]):.2f} us with it"
    )


def _compare_3d(model, panel, clock: list[float], points, t: float, n: int) -> None:
    """Top-down and 3-D redraws alternated on the same model: CPU and wall medians [ms]."""
    from drone_link.messages import GroundTruth, Obstacle
    from ui.map_view_3d import MapView3D, gl_unavailable

    reason = gl_unavailable()
    if reason is not None:
        raise SystemExit(f"bench_map.py --3d: {reason} (run under Xvfb, see --help)")
    from drone_link.sim.camera import CameraConfig

    view = MapView3D(CameraConfig().geometry, clock=lambda: clock[0])
    view.resize(460, 580)
    view.show()
    panel.show()
    if view.view.grabFramebuffer().isNull():  # the first frame also compiles shaders
        raise SystemExit("bench_map.py --3d: the 3-D view renders nothing here")
    renders = {"top-down": (panel, panel.grab), "3-D": (view, view.view.grabFramebuffer)}
    cpu: dict[str, list[float]] = {k: [] for k in renders}
    wall: dict[str, list[float]] = {k: [] for k in renders}
    for _ in range(n):
        t += 0.05
        clock[0] += 0.05
        model.ingest(GroundTruth(t=t, position=(math.cos(t), math.sin(t), 1.0), yaw=t), t)
        model.ingest(Obstacle(t=t, v_obs=(-0.2, 0.1, 0.0), points=points), t)
        for name, (widget, render) in renders.items():
            c0, w0 = time.process_time(), time.perf_counter()
            widget.refresh(model)
            render()
            cpu[name].append(time.process_time() - c0)
            wall[name].append(time.perf_counter() - w0)
    ratio = np.median(cpu["3-D"]) / np.median(cpu["top-down"])
    for name in renders:
        print(
            f"{name:>8} refresh + render: CPU median {np.median(cpu[name]) * 1e3:.2f} ms, "
            f"wall median {np.median(wall[name]) * 1e3:.2f} ms"
        )
    print(f"3-D / top-down CPU: {ratio:.2f}; {n} iterations each, alternated, 460x580 px")


def _ingest_us(fed: bool) -> float:
    """Mean time [µs] of ``TelemetryModel.ingest`` over 20 s of telemetry."""
    from drone_link.messages import Estimate, GroundTruth, Message, Obstacle
    from station.window.telemetry_model import TelemetryModel

    messages: list[Message] = []
    for i in range(2000):
        t = 0.01 * i
        messages += [GroundTruth(t=t, position=(0.0, 0.0, 1.0)), Estimate(t=t, v=(0.1, 0, 0))]
        if i % 3 == 0:
            messages.append(Obstacle(t=t, points=((1.0, 0.0, 0.0),) * 8))
    model = TelemetryModel()
    if not fed:
        model.arena_map.ingest = lambda message: None  # type: ignore[method-assign]
    start = time.perf_counter()
    for m in messages:
        model.ingest(m, m.t)
    return (time.perf_counter() - start) / len(messages) * 1e6


if __name__ == "__main__":
    main()
