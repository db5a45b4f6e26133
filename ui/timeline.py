"""The replay timeline: play/pause, speed (±0.1×…±10×), a scrub slider with the flight's
markers above it, a typed time, "Whole flight", export.

A passive view with signals: the window connects them to the
:class:`station.replay.replay_model.ReplayModel` and calls :meth:`Timeline.show_position` at its
refresh rate. The slider counts milliseconds of log time from the start of the log.

The markers (:mod:`station.replay.markers`: mode changes, collisions, pushes, operator
requests) are ticks on a strip over the slider, at the slider's positions of their times, in
the colours of :data:`ui.flight_plots.MARKER_COLOURS`; a click on or next to one (within
:data:`CLICK_PX`) seeks to it, the tooltip names it.

The typed-time field takes the keyboard only while it is edited: Enter (with an accepted or a
refused time) and Esc give the focus back to the window, so Space, ←/→, Home and End control
the playback again without a click elsewhere.
"""

from __future__ import annotations

from collections.abc import Sequence

from PySide6.QtCore import QEvent, QPoint, QRect, Qt, Signal
from PySide6.QtGui import QColor, QHelpEvent, QKeyEvent, QMouseEvent, QPainter, QPaintEvent
from PySide6.QtWidgets import (
    QComboBox,
    QHBoxLayout,
    QLineEdit,
    QPushButton,
    QSlider,
    QStyle,
    QStyleOptionSlider,
    QToolTip,
    QVBoxLayout,
    QWidget,
)

from station.replay.markers import Marker
from station.replay.playback_clock import SPEEDS, ReplayError, format_time, parse_time
from ui.flight_plots import MARKER_COLOURS
from ui.live_label import live_label

CLICK_PX = 6
"""A click this close to a marker [px] jumps to it."""
STRIP_HEIGHT_PX = 14


def speed_label(speed: float) -> str:
    """``1×``, ``0.5×``, ``−2×`` (reverse)."""
    return ("−" if speed < 0 else "") + f"{abs(speed):g}×"


class TimeEdit(QLineEdit):
    """The typed-time field: Esc gives the focus back (Enter does in :meth:`Timeline._typed`)."""

    def keyPressEvent(self, event: QKeyEvent) -> None:
        if event.key() == Qt.Key.Key_Escape:
            self.clearFocus()
            return
        super().keyPressEvent(event)


class MarkerStrip(QWidget):
    """The markers as ticks over ``slider``'s groove; a click near one emits its time."""

    marker_clicked = Signal(float)
    """Log time [s] of the marker clicked."""

    def __init__(
        self, slider: QSlider, start_s: float, end_s: float, markers: Sequence[Marker]
    ) -> None:
        super().__init__()
        self.slider = slider
        self.start_s, self.end_s = start_s, end_s
        self.markers = tuple(markers)
        self.setFixedHeight(STRIP_HEIGHT_PX)
        self.setMouseTracking(True)

    def _groove(self) -> tuple[int, int]:
        """(x of the slider's minimum, of its maximum) [px] in this widget (the centre of the
        handle at either end)."""
        option = QStyleOptionSlider()
        self.slider.initStyleOption(option)
        style = self.slider.style()
        groove = style.subControlRect(
            QStyle.ComplexControl.CC_Slider, option, QStyle.SubControl.SC_SliderGroove, self.slider
        )
        handle = style.subControlRect(
            QStyle.ComplexControl.CC_Slider, option, QStyle.SubControl.SC_SliderHandle, self.slider
        )
        left = self.mapFromGlobal(self.slider.mapToGlobal(QPoint(groove.left(), 0))).x()
        half = handle.width() // 2
        return left + half, left + groove.width() - 1 - half

    def marker_x(self, marker: Marker) -> int:
        """The x of ``marker`` [px] in this widget."""
        a, b = self._groove()
        span = self.end_s - self.start_s
        fraction = (marker.t_s - self.start_s) / span if span > 0 else 0.0
        return round(a + min(1.0, max(0.0, fraction)) * (b - a))

    def marker_at(self, x: int) -> Marker | None:
        """The marker nearest ``x`` [px] within :data:`CLICK_PX`, if any."""
        best = min(self.markers, key=lambda m: abs(self.marker_x(m) - x), default=None)
        if best is None or abs(self.marker_x(best) - x) > CLICK_PX:
            return None
        return best

    def paintEvent(self, event: QPaintEvent) -> None:
        painter = QPainter(self)
        for marker in self.markers:
            x = self.marker_x(marker)
            painter.fillRect(
                QRect(x - 1, 1, 3, self.height() - 2), QColor(MARKER_COLOURS[marker.kind])
            )
        painter.end()

    def mousePressEvent(self, event: QMouseEvent) -> None:
        marker = self.marker_at(round(event.position().x()))
        if marker is not None and event.button() == Qt.MouseButton.LeftButton:
            self.marker_clicked.emit(marker.t_s)

    def event(self, event: QEvent) -> bool:
        if event.type() == QEvent.Type.ToolTip and isinstance(event, QHelpEvent):
            marker = self.marker_at(event.pos().x())
            if marker is None:
                QToolTip.hideText()
            else:
                QToolTip.showText(event.globalPos(), f"{format_time(marker.t_s)}  {marker.label}")
            return True
        return super().event(event)


class Timeline(QWidget):
    """See the module docstring."""

    play_toggled = Signal()
    speed_chosen = Signal(float)
    seek_requested = Signal(float)
    """Log time [s] the operator scrubbed to or typed (typed times are log times too)."""
    export_csv_requested = Signal()
    save_png_requested = Signal()
    whole_flight_requested = Signal()

    def __init__(
        self,
        start_s: float,
        end_s: float,
        markers: Sequence[Marker] = (),
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.start_s, self.end_s = start_s, end_s
        self.play_button = QPushButton("▶ Play")
        self.speed_box = QComboBox()
        for speed in SPEEDS:
            self.speed_box.addItem(speed_label(speed), speed)
        self.speed_box.setCurrentIndex(SPEEDS.index(1.0))
        self.slider = QSlider(Qt.Orientation.Horizontal)
        self.slider.setRange(0, max(1, round((end_s - start_s) * 1000.0)))
        self.time_edit = TimeEdit()
        self.time_edit.setPlaceholderText("go to (s or m:ss)")
        self.time_edit.setFixedWidth(130)
        self.time_edit.setFocusPolicy(Qt.FocusPolicy.ClickFocus)  # Space is play/pause
        self.position_label = live_label(f"{format_time(end_s)} / {format_time(end_s)}  ▶ −10×")
        self.whole_button = QPushButton("Whole flight")
        self.whole_button.setToolTip("show the whole flight in the plots (key 0; + and − zoom)")
        self.csv_button = QPushButton("Export CSV…")
        self.png_button = QPushButton("Save PNG…")
        self.markers = MarkerStrip(self.slider, start_s, end_s, markers)
        buttons = (
            self.play_button,
            self.speed_box,
            self.slider,
            self.whole_button,
            self.csv_button,
            self.png_button,
        )
        for widget in buttons:
            widget.setFocusPolicy(Qt.FocusPolicy.NoFocus)  # Space stays play/pause
        track = QVBoxLayout()
        track.setSpacing(0)
        track.addWidget(self.markers)
        track.addWidget(self.slider)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.play_button)
        layout.addWidget(self.speed_box)
        layout.addLayout(track, 1)
        layout.addWidget(self.position_label)
        layout.addWidget(self.time_edit)
        layout.addWidget(self.whole_button)
        layout.addWidget(self.csv_button)
        layout.addWidget(self.png_button)
        self.error = ""
        """The last refused typed time (shown as the field's tooltip)."""

        self.play_button.clicked.connect(self.play_toggled)
        self.speed_box.activated.connect(lambda i: self.speed_chosen.emit(SPEEDS[i]))
        self.slider.sliderMoved.connect(self._scrubbed)
        self.slider.actionTriggered.connect(self._slider_action)
        self.time_edit.returnPressed.connect(self._typed)
        self.markers.marker_clicked.connect(self.seek_requested)
        self.whole_button.clicked.connect(self.whole_flight_requested)
        self.csv_button.clicked.connect(self.export_csv_requested)
        self.png_button.clicked.connect(self.save_png_requested)

    def _scrubbed(self, value: int) -> None:
        self.seek_requested.emit(self.start_s + value / 1000.0)

    def _slider_action(self, action: int) -> None:
        if action != QSlider.SliderAction.SliderMove.value:  # page steps, arrow keys
            self._scrubbed(self.slider.sliderPosition())

    def _typed(self) -> None:
        self.time_edit.clearFocus()  # the keys control the playback again
        try:
            t = parse_time(self.time_edit.text())
        except ReplayError as exc:
            self.error = str(exc)
            self.time_edit.setStyleSheet("background:#ffcdd2")
            self.time_edit.setToolTip(self.error)
            return
        self.error = ""
        self.time_edit.setStyleSheet("")
        self.time_edit.setToolTip("")
        self.seek_requested.emit(t)

    def show_position(self, t_s: float, playing: bool, speed: float) -> None:
        """Show the current log time, the play state and the speed."""
        if not self.slider.isSliderDown():
            value = round((t_s - self.start_s) * 1000.0)
            if self.slider.value() != value:
                self.slider.blockSignals(True)
                self.slider.setValue(value)
                self.slider.blockSignals(False)
        state = "▶" if playing else "❚❚"
        self.position_label.setText(
            f"{format_time(t_s)} / {format_time(self.end_s)}  {state} {speed_label(speed)}"
        )
        self.play_button.setText("❚❚ Pause" if playing else "▶ Play")
        index = SPEEDS.index(speed) if speed in SPEEDS else -1
        if index >= 0 and self.speed_box.currentIndex() != index:
            self.speed_box.setCurrentIndex(index)
