"""Haptic panel: the handle in its workspace (top view and height), the force vector, and the
dead-man and force-enable states.

Drawing convention of the top view (the operator looks down at the device): D's x (away from
the operator) points up the screen, D's y (to the operator's left) points left, so
``screen = centre + scale · (−y_D, −x_D)``. The bar on the right is z_D (up is up).
"""

from __future__ import annotations

import math

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QPainter, QPen
from PySide6.QtWidgets import QGridLayout, QLabel, QVBoxLayout, QWidget

from drone_link.messages import HapticState
from haptics.device import OMEGA6_CAPABILITIES
from station.window.telemetry_model import LoopHealth, TelemetryModel
from ui.live_label import live_label

Vec3 = tuple[float, float, float]


LOOP_WIDEST = "loop 0000 Hz · p99.9 00.00 ms · 0000 > 5 ms · NOT real-time, CPU 00"
LOOP_P999_LIMIT_S = 1.5e-3
"""p99.9 period above which the loop line turns amber (the loop's target at 1 kHz)."""
PASSIVITY_WIDEST = "passivity observer · 0000.000 J left · 0000.000 J taken out"


def passivity_text(loop: LoopHealth) -> str:
    """The passivity layer and its energy budget, one line."""
    if loop.passivity == "off":
        return "passivity off"
    return (
        f"passivity {loop.passivity} · {loop.energy_J:.3f} J left · "
        f"{loop.dissipated_J:.3f} J taken out"
    )


def led_style(on: bool, colour: str = "#2e7d32") -> str:
    """Style sheet of a small status label: filled ``colour`` when on, grey when off."""
    background = colour if on else "#9e9e9e"
    return f"background:{background}; color:white; font-weight:bold; padding:2px 6px"


class WorkspaceView(QWidget):
    """Top view (x–y) and height bar (z) of the handle in D, with its force vector."""

    def __init__(
        self,
        radius_m: float = OMEGA6_CAPABILITIES.workspace_radius_m,
        max_force_N: float = OMEGA6_CAPABILITIES.max_force_N,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.radius_m = radius_m
        self.max_force_N = max_force_N
        self.handle_D: Vec3 | None = None
        self.force_D: Vec3 = (0.0, 0.0, 0.0)
        self.target_D: Vec3 | None = None
        self._drawn: tuple[int, ...] | None = None
        self.setMinimumSize(180, 150)

    def set_state(self, handle_D: Vec3 | None, force_D: Vec3) -> None:
        """Handle position [m, D] (None: unknown) and force sent [N, D]; repaints only when
        the drawing moves by a pixel or more."""
        self.handle_D, self.force_D = handle_D, force_D
        key = self._drawing_key()
        if key != self._drawn:
            self._drawn = key
            self.update()

    def _drawing_key(self) -> tuple[int, ...] | None:
        """Pixel positions of what :meth:`paintEvent` draws from the state."""
        if self.handle_D is None:
            return None
        _, r, _ = self._disc()
        s = r / self.radius_m
        x, y, z = self.handle_D
        fx, fy, _ = self.force_D
        s_f = 2.0 * r / self.max_force_N
        return tuple(round(v) for v in (s * x, s * y, s * z, s_f * fx, s_f * fy))

    # --- geometry --------------------------------------------------------------------------
    def _disc(self) -> tuple[QPointF, float, QRectF]:
        """Centre and radius [px] of the top view, and the z bar's rectangle."""
        w, h = self.width(), self.height()
        bar_w = 18.0
        r = max(10.0, min(w - bar_w - 30.0, h - 20.0) / 2.0)
        centre = QPointF(10.0 + r, h / 2.0)
        bar = QRectF(w - bar_w - 6.0, h / 2.0 - r, bar_w, 2.0 * r)
        return centre, r, bar

    def to_screen(self, x_D: float, y_D: float) -> QPointF:
        """Screen point of a top-view position [m, D]."""
        centre, r, _ = self._disc()
        s = r / self.radius_m
        return QPointF(centre.x() - s * y_D, centre.y() - s * x_D)

    def from_screen(self, point: QPointF) -> tuple[float, float]:
        """Top-view position (x_D, y_D) [m] of a screen point."""
        centre, r, _ = self._disc()
        s = self.radius_m / r
        return (centre.y() - point.y()) * s, (centre.x() - point.x()) * s

    # --- painting --------------------------------------------------------------------------
    def paintEvent(self, event) -> None:
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        centre, r, bar = self._disc()
        p.fillRect(self.rect(), QColor("#fafafa"))
        p.setPen(QPen(QColor("#607d8b"), 1.5))
        p.setBrush(QColor("#eceff1"))
        p.drawEllipse(centre, r, r)
        p.setPen(QPen(QColor("#b0bec5"), 1, Qt.PenStyle.DashLine))
        p.drawLine(QPointF(centre.x() - r, centre.y()), QPointF(centre.x() + r, centre.y()))
        p.drawLine(QPointF(centre.x(), centre.y() - r), QPointF(centre.x(), centre.y() + r))
        p.setPen(QColor("#455a64"))
        p.drawText(QPointF(centre.x() + 4, centre.y() - r + 12), "+x away")
        p.drawText(QPointF(centre.x() - r + 2, centre.y() - 4), "+y")
        p.setPen(QPen(QColor("#607d8b"), 1.0))
        p.setBrush(QColor("#eceff1"))
        p.drawRect(bar)
        p.drawText(QPointF(bar.left() - 2, bar.top() - 3), "z")
        if self.target_D is not None:
            p.setPen(QPen(QColor("#6a1b9a"), 2, Qt.PenStyle.DashLine))
            p.setBrush(Qt.BrushStyle.NoBrush)
            p.drawEllipse(self.to_screen(self.target_D[0], self.target_D[1]), 9.0, 9.0)
        if self.handle_D is None:
            return
        x, y, z = self.handle_D
        h = self.to_screen(x, y)
        fx, fy, _ = self.force_D
        s_f = 2.0 * r / self.max_force_N  # full force = two radii long
        tip = QPointF(h.x() - s_f * fy, h.y() - s_f * fx)
        if math.hypot(fx, fy) > 1e-3:
            p.setPen(QPen(QColor("#d84315"), 3))
            p.drawLine(h, tip)
            p.setBrush(QColor("#d84315"))
            p.drawEllipse(tip, 3.0, 3.0)
        p.setPen(QPen(QColor("#0d47a1"), 1.5))
        p.setBrush(QColor("#1e88e5"))
        p.drawEllipse(h, 6.0, 6.0)
        zc = bar.center().y() - (bar.height() / 2.0) * max(-1.0, min(1.0, z / self.radius_m))
        p.setBrush(QColor("#1e88e5"))
        p.drawRect(QRectF(bar.left(), zc - 2.0, bar.width(), 4.0))


class HapticPanel(QWidget):
    """Workspace view plus numbers and the dead-man / force-enable indicators."""

    def __init__(self, deadman_button: int = 0, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.deadman_button = deadman_button
        self.workspace = WorkspaceView()
        self.position_label = live_label("p_D [mm]: +000.0 +000.0 +000.0", "p_D: –")
        self.force_label = live_label("|f| = 00.0 N  (+00.0, +00.0, +00.0)", "f: –")
        self.loop_label = live_label(LOOP_WIDEST, "loop: –")
        self.loop_label.setToolTip(
            "haptic servo loop: achieved rate, p99.9 period over the last 10 s, periods > 5 ms "
            "since start, real-time scheduling and the CPU it is pinned to"
        )
        self.passivity_label = live_label(PASSIVITY_WIDEST, "passivity: –")
        self.passivity_label.setToolTip(
            "passivity layer of the force cue under delay (docs/haptics.md): off, observer or "
            "tank; the energy it has left and what it took out of the cue"
        )
        self.deadman_label = QLabel("DEAD-MAN")
        self.force_enable_label = QLabel("FORCES")
        grid = QGridLayout()
        grid.addWidget(self.deadman_label, 0, 0)
        grid.addWidget(self.force_enable_label, 0, 1)
        grid.addWidget(self.position_label, 1, 0, 1, 2)
        grid.addWidget(self.force_label, 2, 0, 1, 2)
        grid.addWidget(self.loop_label, 3, 0, 1, 2)
        grid.addWidget(self.passivity_label, 4, 0, 1, 2)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(QLabel("<b>Haptic device</b>"))
        layout.addWidget(self.workspace, 1)
        layout.addLayout(grid)
        self._texts: dict[QLabel, str] = {}
        self._styles: dict[QLabel, str] = {}
        self.set_deadman(False)
        self.set_force_enabled(False)

    def _set_text(self, label: QLabel, text: str) -> None:
        if self._texts.get(label) != text:
            self._texts[label] = text
            label.setText(text)

    def _set_style(self, label: QLabel, style: str) -> None:
        """``setStyleSheet`` re-polishes the label and its layout even for the same sheet."""
        if self._styles.get(label) != style:
            self._styles[label] = style
            label.setStyleSheet(style)

    def set_deadman(self, pressed: bool) -> None:
        """Show whether the dead-man button is held."""
        self._set_text(self.deadman_label, "DEAD-MAN held" if pressed else "DEAD-MAN released")
        self._set_style(self.deadman_label, led_style(pressed))

    def set_force_enabled(self, on: bool) -> None:
        """Show whether forces are rendered."""
        self._set_text(self.force_enable_label, "FORCES on" if on else "FORCES off")
        self._set_style(self.force_enable_label, led_style(on, "#ef6c00"))

    def deadman_pressed(self, state: HapticState) -> bool:
        """True when bit ``deadman_button`` of the button mask is set."""
        return bool((state.buttons >> self.deadman_button) & 1)

    def set_loop(self, loop: LoopHealth | None) -> None:
        """Show the loop's health; amber when it is not real-time or misses its timing."""
        if loop is None:
            self._set_text(self.loop_label, "loop: –")
            self._set_style(self.loop_label, "")
            self._set_text(self.passivity_label, "passivity: –")
            return
        where = "real-time" if loop.realtime else "NOT real-time"
        if loop.cpu is not None:
            where += f", CPU {loop.cpu}"
        self._set_text(
            self.loop_label,
            f"loop {loop.rate_hz:4.0f} Hz · p99.9 {1e3 * loop.p999_s:.2f} ms · "
            f"{loop.gaps} > 5 ms · {where}",
        )
        ok = loop.realtime and loop.p999_s <= LOOP_P999_LIMIT_S
        self._set_style(self.loop_label, "" if ok else "background:#ffb300")
        self._set_text(self.passivity_label, passivity_text(loop))

    def refresh(self, model: TelemetryModel, text: bool = True) -> None:
        """Show the newest haptic state and the force-enable flag; with ``text`` also the
        handle's and the force's numbers and the loop's health (the window asks for those at
        its text rate: numbers that change 30 times a second cannot be read)."""
        state = model.haptic
        self.set_force_enabled(model.force_enabled)
        if text:
            self.set_loop(model.loop)
        if state is None:
            self.workspace.set_state(None, (0.0, 0.0, 0.0))
            self.set_deadman(False)
            return
        self.workspace.set_state(state.position, state.force)
        self.set_deadman(self.deadman_pressed(state))
        if not text:
            return
        x, y, z = (1e3 * c for c in state.position)
        self._set_text(self.position_label, f"p_D [mm]: {x:+6.1f} {y:+6.1f} {z:+6.1f}")
        f = math.sqrt(sum(c * c for c in state.force))
        self._set_text(
            self.force_label,
            f"|f| = {f:4.1f} N  ({', '.join(f'{c:+.1f}' for c in state.force)})",
        )
