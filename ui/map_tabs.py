"""The arena map's two views in tabs: *top-down* (:class:`ui.map_panel.MapPanel`, shown by
default) and *3-D* (:class:`ui.map_view_3d.MapView3D`).

The 3-D view is made only when its tab is first chosen, so a station that never shows it
pays nothing for it (no OpenGL context, no items); where it cannot run (no PyOpenGL, no
OpenGL context) its tab says why in one line. Only the tab on screen is refreshed: the other
view catches up from the model when it is shown again.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QLabel, QTabWidget, QVBoxLayout, QWidget

from drone_link.vehicle.info import CameraGeometry
from station.window.telemetry_model import TelemetryModel
from ui.map_panel import MapPanel

if TYPE_CHECKING:
    from ui.map_view_3d import MapView3D

TOP_DOWN, VIEW_3D = 0, 1


class MapTabs(QTabWidget):
    """See the module docstring; ``refresh(model)`` as the views'."""

    def __init__(
        self,
        top_down: MapPanel,
        geometry: CameraGeometry | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.setDocumentMode(True)
        self.top_down = top_down
        self.view_3d: MapView3D | None = None
        """The 3-D view once made (:class:`ui.map_view_3d.MapView3D`), else None."""
        self.unavailable: str | None = None
        """Why the 3-D view cannot run here, once its tab was chosen (None: it runs)."""
        self._geometry, self._clock = geometry, clock
        self._holder = QWidget()
        self._holder_layout = QVBoxLayout(self._holder)
        self._holder_layout.setContentsMargins(0, 0, 0, 0)
        self.addTab(top_down, "top-down")
        self.addTab(self._holder, "3-D")
        self.currentChanged.connect(self._on_tab)

    def show_3d(self) -> None:
        """Choose the 3-D tab (making the view on first use)."""
        self.setCurrentIndex(VIEW_3D)

    def _on_tab(self, index: int) -> None:
        if index != VIEW_3D or self.view_3d is not None or self.unavailable is not None:
            return
        from ui.map_view_3d import MapView3D, gl_unavailable

        self.unavailable = gl_unavailable()
        layout = self._holder_layout
        if self.unavailable is not None:
            label = QLabel(self.unavailable)
            label.setWordWrap(True)
            label.setAlignment(Qt.AlignmentFlag.AlignCenter)
            layout.addWidget(label)
            return
        self.view_3d = MapView3D(self._geometry, clock=self._clock)
        self.view_3d.gate.min_interval_s = self.top_down.gate.min_interval_s
        layout.addWidget(self.view_3d)

    def set_max_rate_hz(self, max_rate_hz: float) -> None:
        """Most redraws per second of both views (the 3-D one takes it when made)."""
        self.top_down.gate.set_max_rate_hz(max_rate_hz)
        if self.view_3d is not None:
            self.view_3d.gate.set_max_rate_hz(max_rate_hz)

    def refresh(self, model: TelemetryModel) -> None:
        """Refresh the view on screen."""
        if self.currentIndex() == TOP_DOWN:
            self.top_down.refresh(model)
        elif self.view_3d is not None:
            self.view_3d.refresh(model)
