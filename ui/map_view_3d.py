"""The arena map in 3-D (``pyqtgraph.opengl``): the room and boxes as wire frames, the vehicle
with its heading, camera wedge and drop line to the floor, the recent path, the avoidance's
points and the v_obs arrow, from the same :class:`~station.window.arena_map.ArenaMap` as the
top-down :class:`ui.map_panel.MapPanel` (geometry: :mod:`station.window.arena_scene`).

Needs PyOpenGL and an OpenGL context (a display; Qt's ``offscreen`` platform has none here):
:func:`gl_unavailable` says why not. Like the top-down map it redraws at most ``max_rate_hz``
and only when the map changed, and :class:`ui.map_tabs.MapTabs` refreshes it only while its
tab is shown. The camera orbits with the mouse (drag) and zooms (wheel); it starts looking at
the room from the south-west, 30° above the horizon. Its cost against the top-down map:
docs/gui.md, *Arena map*.
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Callable

import numpy as np
import pyqtgraph as pg
from PySide6.QtGui import QOffscreenSurface, QOpenGLContext, QVector3D
from PySide6.QtWidgets import QWidget

from drone_link.vehicle.info import CameraGeometry
from station.window.arena_map import ArenaShape, horizontal_fov_rad
from station.window.arena_scene import arena_edges, path_scene, vehicle_scene
from station.window.telemetry_model import TelemetryModel
from ui.map_panel import DEFAULT_FOV_RANGE_M, DEFAULT_RADIUS_M
from ui.redraw_gate import RedrawGate

INSTALL_HINT = "pip install 'hapteleop[map3d]'"


def gl_unavailable() -> str | None:
    """Why the 3-D view cannot run here (no PyOpenGL, no OpenGL context), or None."""
    if importlib.util.find_spec("OpenGL") is None:
        return f"the 3-D map needs PyOpenGL: {INSTALL_HINT}"
    context = QOpenGLContext()
    if not context.create():
        return "the 3-D map needs OpenGL, and no OpenGL context can be made on this display"
    surface = QOffscreenSurface()
    surface.create()
    ok = context.makeCurrent(surface)
    context.doneCurrent()
    return None if ok else "the 3-D map needs OpenGL, and no OpenGL context works here"


def _rgba(colour: str, alpha: float = 1.0) -> tuple[float, float, float, float]:
    c = pg.mkColor(colour)
    return (c.redF(), c.greenF(), c.blueF(), alpha)


WALL = _rgba("#000000")
BOX = _rgba("#8d6e63")
PATH = _rgba("#616161")
VEHICLE = _rgba("#1565c0")
FOV = _rgba("#1565c0", 0.6)
DROP = _rgba("#1565c0", 0.4)
V_OBS = _rgba("#ef6c00")
POINT = _rgba("#c62828")
_EMPTY = np.zeros((0, 3))


class MapView3D(QWidget):
    """See the module docstring; same ``refresh(model)`` as :class:`ui.map_panel.MapPanel`.

    Parameters
    ----------
    geometry : the camera when the drone has not described it; the drone's ``camera_info``
        wins. None and no ``camera_info``: no wedge.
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
        import pyqtgraph.opengl as gl
        from PySide6.QtWidgets import QVBoxLayout

        super().__init__(parent)
        self.geometry_fallback = geometry
        self.gate = RedrawGate(clock, max_rate_hz)
        self.view = gl.GLViewWidget()
        self.view.setBackgroundColor("w")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.view)

        def lines(colour: tuple[float, ...], width: float, mode: str = "lines"):
            item = gl.GLLinePlotItem(pos=_EMPTY, color=colour, width=width, mode=mode)
            item.setGLOptions("translucent")
            self.view.addItem(item)
            return item

        self.walls = lines(WALL, 1.5)
        self.boxes = lines(BOX, 2.0)
        self.path = lines(PATH, 1.0, "line_strip")
        self.fov = lines(FOV, 1.0)
        self.drop = lines(DROP, 1.0)
        self.vehicle = lines(VEHICLE, 2.5)
        self.v_obs = lines(V_OBS, 2.5)
        self.points = gl.GLScatterPlotItem(pos=_EMPTY, color=POINT, size=6.0, pxMode=True)
        self.points.setGLOptions("translucent")
        self.view.addItem(self.points)
        self._arena: ArenaShape | None = None
        self._floor_up_m = 0.0
        self._look_at(np.zeros(3), 8.0)

    def _look_at(self, centre: np.ndarray, distance_m: float) -> None:
        self.view.setCameraPosition(
            pos=QVector3D(*map(float, centre)), distance=distance_m, elevation=30, azimuth=-120
        )

    def _show_arena(self, arena: ArenaShape | None) -> None:
        self._arena = arena
        if arena is None:
            self.walls.setData(pos=_EMPTY)
            self.boxes.setData(pos=_EMPTY)
            self._floor_up_m = 0.0
            return
        room, boxes = arena_edges(arena)
        self.walls.setData(pos=room)
        self.boxes.setData(pos=boxes)
        lo, hi = room.min(axis=0), room.max(axis=0)
        self._floor_up_m = float(lo[2])
        self._look_at(0.5 * (lo + hi), 1.6 * float(np.max(hi - lo)))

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
        path = path_scene(m)
        self.path.setData(pos=path if len(path) >= 2 else _EMPTY)
        info = model.vehicle_info
        radius = info.body_radius_m if info is not None and info.body_radius_m > 0 else 0.0
        geometry = model.geometry or self.geometry_fallback
        camera = None
        if geometry is not None:
            cam = model.camera_info
            depth = cam.depth_max_m if cam is not None and cam.depth_max_m > 0 else 0.0
            fov = horizontal_fov_rad(geometry)
            camera = (geometry.heading_rad, fov, depth or DEFAULT_FOV_RANGE_M)
        scene = vehicle_scene(m, max(radius, DEFAULT_RADIUS_M), camera, self._floor_up_m)
        if scene is None:
            for item in (self.vehicle, self.fov, self.v_obs, self.drop, self.points):
                item.setData(pos=_EMPTY)
            return
        self.vehicle.setData(pos=scene.glyph)
        self.fov.setData(pos=scene.fov)
        self.v_obs.setData(pos=scene.v_obs)
        self.drop.setData(pos=scene.drop)
        self.points.setData(pos=scene.points)
        if self._arena is None:  # follow the vehicle; the orbit and the distance stay
            self.view.setCameraPosition(pos=QVector3D(*map(float, scene.drop[0])))
