"""Build the station window offscreen, feed it the synthetic stream for a few seconds of
simulated time, and save a screenshot.

    .venv/bin/python scripts/screenshot_station.py [--out docs/screenshots/station_synthetic.png]
        [--seconds 6] [--training] [--lost] [--realtime-factor F]

The stream (:mod:`drone_link.sim.synthetic_stream`) is fed in real time through the bridge's inbox,
as the link thread would; ``--lost`` stops it one second before the picture so the LINK LOST
banner and the STALE badge show; ``--realtime-factor`` stamps the drone's statuses with a
slower clock, so the window lowers its display rates and shows its "host busy" note.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


class _NoActions:
    """Stand-in for the link: records nothing, refuses nothing."""

    def arm(self) -> None: ...
    def take_off(self) -> None: ...
    def land(self) -> None: ...
    def emergency_stop(self) -> None: ...
    def set_hand_target(self, p_D) -> None: ...
    def reset_training(self, arena: str, scenario: str) -> None: ...
    def apply_settings(self, settings) -> None: ...


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "docs/screenshots/station_synthetic.png")
    parser.add_argument("--seconds", type=float, default=6.0, help="stream duration [s]")
    parser.add_argument("--training", action="store_true", help="show the training pad")
    parser.add_argument("--lost", action="store_true", help="stop the stream before the shot")
    parser.add_argument(
        "--realtime-factor",
        type=float,
        default=1.0,
        metavar="F",
        help="drone clock / wall clock in the statuses (< 0.97: the display steps down)",
    )
    args = parser.parse_args()
    if not 0.0 < args.realtime_factor <= 10.0:
        parser.error(f"--realtime-factor must be in (0, 10], got {args.realtime_factor}")
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

    import dataclasses

    import numpy as np

    from drone_link.messages import ColorImage, DepthImage, DroneStatus
    from drone_link.sim.synthetic_stream import HandleGains, SyntheticConfig, SyntheticStream
    from station.settings import Settings
    from station.teleop.force_cue import ForceCueParams
    from station.teleop.mapping import MappingParams
    from ui.app import available_arenas, available_scenarios, make_application
    from ui.bridge import StationBridge
    from ui.main_window import StationWindow

    app = make_application()
    config = SyntheticConfig(
        HandleGains(MappingParams().k_v, MappingParams().k_psi, ForceCueParams().k_p_N_per_m)
    )
    print("rendering the synthetic camera frames ...", flush=True)
    stream = SyntheticStream(config, np.random.default_rng(7))
    bridge = StationBridge()
    window = StationWindow(
        bridge,
        _NoActions(),
        Settings(plot_window_s=10.0),
        geometry=config.camera.geometry,
        training=args.training,
        arenas=available_arenas(),
        scenarios=available_scenarios(),
        settings_file=Path(os.devnull),
    )
    window.resize(1600, 1000)
    window.show()
    bridge.inbox.post_force_enabled(True)
    print(f"streaming {args.seconds:.0f} s ...", flush=True)
    t0 = time.monotonic()
    stop_at = args.seconds - (1.0 if args.lost else 0.0)
    while (elapsed := time.monotonic() - t0) < args.seconds:
        if elapsed < stop_at:
            for item in stream.until(elapsed + 10.0):
                if isinstance(item, DroneStatus):
                    item = dataclasses.replace(item, realtime_factor=args.realtime_factor)
                if isinstance(item, DepthImage | ColorImage):
                    bridge.inbox.post_frame(item)
                else:
                    bridge.inbox.post(item)
        app.processEvents()
        time.sleep(0.005)
    window.refresh()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not window.grab().save(str(args.out)):
        print(f"could not write {args.out}", file=sys.stderr)
        return 1
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
