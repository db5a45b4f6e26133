"""The arena map: a top-down view of the vehicle in its room (paper Fig. 9, the global view).

Drawn from the :class:`station.window.arena_map.ArenaMap` of the telemetry model, east to the right
and north up: the room's walls (black) and the boxes (brown), the vehicle as an arrowhead
along its heading, the camera's horizontal field of view (a wedge to the depth range), the
recent path (grey), the depth minima the avoidance uses (red dots) and the v_obs arrow
(orange, where v_obs would carry the vehicle in one second). The title says whether the pose
is the simulator's truth or dead-reckoned from the estimate (amber: it drifts).

Cost: a fixed set of items made once; :meth:`MapPanel.refresh` runs at most ``max_rate_hz``
(20 Hz) and only when the map changed, and then sets the data of its six items. The view range
is fixed to the room (no auto-range); without an arena it follows the vehicle with
hysteresis, so it rarely moves. No grid: its translucent lines made a paint 20 times dearer
(docs/gui.md, *Arena map*).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QPointF, Qt
from PySide6.QtGui import QPen, QPolygonF
from PySide6.QtWidgets import QGraphicsPolygonItem, QWidget

from drone_link.vehicle.info import CameraGeometry
from station.window.arena_map import (
    ArenaShape,
    PoseSource,
    arena_outlines,
    fov_wedge,
    horizontal_fov_rad,
    map_xy,
    vehicle_glyph,
)
from station.window.telemetry_model import TelemetryModel
from ui.redraw_gate import RedrawGate

WALL_PEN = pg.mkPen("k", width=2)
BOX_PEN = pg.mkPen("#8d6e63", width=2)
PATH_PEN = pg.mkPen("#616161")
VEHICLE_PEN = pg.mkPen("#1565c0", width=2)
FOV_PEN = pg.mkPen("#1565c0")
FOV_BRUSH = pg.mkBrush(21, 101, 192, 40)
V_OBS_PEN = pg.mkPen("#ef6c00", width=2)
POINT_BRUSH = pg.mkBrush("#c62828")

TITLES = {
    PoseSource.NONE: "map — no pose yet",
    PoseSource.TRUTH: "map — true pose (simulation)",
    PoseSource.DEAD_RECKONED: "<span style='color:#ef6c00'><b>map — DEAD-RECKONED, drifts</b>"
    "</span>",
}
DEFAULT_FOV_RANGE_M = 3.0
"""Wedge length when the camera does not give its depth range [m]."""
DEFAULT_RADIUS_M = 0.25
"""Vehicle glyph size when the vehicle does not give its body radius [m]."""
FOLLOW_HALF_M = 3.0
"""Without an arena: half-size of the view around the vehicle [m]."""


class MapPanel(pg.PlotWidget):
    """See the module docstring.

    Parameters
    ----------
    geometry : the camera when the drone has not described it (a replay's metadata); the
        drone's ``camera_info`` wins. None and no ``camera_info``: no wedge.
    max_rate_hz : most redraws per second.
    clock : monotonic clock [s] of the rate limit.
    """

    def __init__(
        self,
        geometry: CameraGeometry | None = None,
        *,
        max_rate_hz: float = 20.0,
        clock: Callable[[], float] = time.monotonic,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent, background="w")
        self.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        self.geometry_fallback = geometry
        self.gate = RedrawGate(clock, max_rate_hz)
        self._title = ""
        plot = self.getPlotItem()
        plot.setMenuEnabled(False)
        plot.hideButtons()
        plot.setMouseEnabled(False, False)
        plot.disableAutoRange()
        plot.setAspectLocked(True)
        plot.setLabel("bottom", "east [m]")
        plot.setLabel("left", "north [m]")
        self.walls = self._curve(WALL_PEN)
        self.boxes = self._curve(BOX_PEN)
        self.path = self._curve(PATH_PEN)
        self.fov = QGraphicsPolygonItem()
        self.fov.setPen(FOV_PEN)
        self.fov.setBrush(FOV_BRUSH)
        plot.addItem(self.fov)
        self.vehicle = self._curve(VEHICLE_PEN)
        self.v_obs = self._curve(V_OBS_PEN)
        self.points = pg.ScatterPlotItem(size=5, pen=None, brush=POINT_BRUSH)
        plot.addItem(self.points)
        self._arena: ArenaShape | None = None
        self._view: tuple[float, float, float, float] | None = None
        self._set_title(TITLES[PoseSource.NONE])

    def _curve(self, pen: QPen) -> pg.PlotCurveItem:
        """A polyline item (NaN rows break it), lighter than a PlotDataItem."""
        curve = pg.PlotCurveItem(pen=pen, connect="finite")
        self.getPlotItem().addItem(curve)
        return curve

    def _set_title(self, text: str) -> None:
        if text != self._title:
            self._title = text
            self.getPlotItem().setTitle(text, size="9pt")

    def _show_arena(self, arena: ArenaShape | None) -> None:
        self._arena = arena
        if arena is None:
            self.walls.setData([], [])
            self.boxes.setData([], [])
            return
        walls, boxes = arena_outlines(arena)
        self.walls.setData(walls[:, 0], walls[:, 1])
        self.boxes.setData(boxes[:, 0], boxes[:, 1])
        self._set_view(walls[:, 0].min(), walls[:, 0].max(), walls[:, 1].min(), walls[:, 1].max())

    def _set_view(self, e0: float, e1: float, n0: float, n1: float) -> None:
        view = (e0, e1, n0, n1)
        if view != self._view:
            self._view = view
            self.getPlotItem().setRange(xRange=(e0, e1), yRange=(n0, n1), padding=0.05)

    def _follow(self, xy: np.ndarray) -> None:
        """Without an arena: keep the vehicle inside the middle of the view."""
        e, n = float(xy[0]), float(xy[1])
        if self._view is not None:
            e0, e1, n0, n1 = self._view
            margin = 0.25 * (e1 - e0)
            if e0 + margin <= e <= e1 - margin and n0 + margin <= n <= n1 - margin:
                return
        h = FOLLOW_HALF_M
        self._set_view(e - h, e + h, n - h, n + h)

    @property
    def redraws(self) -> int:
        """Redraws done (tests read it to check the rate limit)."""
        return self.gate.redraws

    def refresh(self, model: TelemetryModel) -> None:
        """Redraw from ``model.arena_map`` when it changed, at most ``max_rate_hz``."""
        m = model.arena_map
        if m.arena is not self._arena:
            self._show_arena(m.arena)
        if not self.gate.due(m.revision):
            return
        self._set_title(TITLES[m.source])
        path = m.path_xy()
        self.path.setData(path[:, 0], path[:, 1])
        pose = m.pose
        if pose is None:
            for item in (self.vehicle, self.v_obs):
                item.setData([], [])
            self.fov.setPolygon(QPolygonF())
            self.points.setData([], [])
            return
        info = model.vehicle_info
        radius = info.body_radius_m if info is not None and info.body_radius_m > 0 else 0.0
        glyph = vehicle_glyph(pose, max(radius, DEFAULT_RADIUS_M))
        self.vehicle.setData(glyph[:, 0], glyph[:, 1])
        geometry = model.geometry or self.geometry_fallback
        if geometry is None:
            self.fov.setPolygon(QPolygonF())
        else:
            cam = model.camera_info
            depth = cam.depth_max_m if cam is not None and cam.depth_max_m > 0 else 0.0
            wedge = fov_wedge(
                pose,
                geometry.heading_rad,
                horizontal_fov_rad(geometry),
                depth or DEFAULT_FOV_RANGE_M,
            )
            self.fov.setPolygon(QPolygonF([QPointF(e, n) for e, n in wedge]))
        arrow = m.v_obs_arrow_xy()
        self.v_obs.setData(arrow[:, 0], arrow[:, 1])
        points = m.obstacle_points_xy()
        self.points.setData(points[:, 0], points[:, 1])
        if self._arena is None:
            self._follow(map_xy(np.array([pose.x_W, pose.y_W])))
