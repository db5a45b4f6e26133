"""QApplication set-up and the entry point the ``train`` / ``fly`` commands call.

Usage (the caller owns the link, the haptic loop and the simulator, on their own threads)::

    app = make_application()
    bridge = StationBridge()                      # its inbox: bridge.inbox.post(...)
    window = StationWindow(bridge, actions, settings, geometry=..., training=True,
                           arenas=available_arenas(), scenarios=available_scenarios())
    exit_code = run(window)                       # blocks in the Qt event loop
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import pyqtgraph as pg
from PySide6.QtWidgets import QApplication

from drone_link.assets import AssetError, assets_dir
from station.training_sim import SCENARIO_NAMES
from ui.main_window import StationWindow


def make_application(argv: Sequence[str] | None = None) -> QApplication:
    """The process's QApplication (created once), with pyqtgraph configured: no antialiasing
    of curves (several times cheaper to draw), black on white."""
    app = QApplication.instance()
    if not isinstance(app, QApplication):
        app = QApplication(list(argv) if argv is not None else sys.argv[:1])
        app.setApplicationName("hapteleop")
    pg.setConfigOptions(antialias=False, background="w", foreground="k")
    return app


def available_arenas() -> list[str]:
    """Names of the arenas under ``assets/arenas`` (empty when the assets are missing)."""
    try:
        root = assets_dir() / "arenas"
    except AssetError:
        return []
    return sorted(p.stem for p in root.glob("*.json"))


def available_scenarios() -> list[str]:
    """Names of the simulator's scenarios (:data:`station.training_sim.SCENARIO_NAMES`)."""
    return list(SCENARIO_NAMES)


def run(window: StationWindow) -> int:
    """Show ``window`` and run the event loop until it closes; returns the exit code."""
    app = make_application()
    window.show()
    return int(app.exec())
