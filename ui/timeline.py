"""The replay timeline: play/pause, speed (±0.1×…±10×), a scrub slider, a typed time, export.

A passive view with signals: the window connects them to the
:class:`station.replay.replay_model.ReplayModel` and calls :meth:`Timeline.show_position` at its
refresh rate. The slider counts milliseconds of log time from the start of the log.

The typed-time field takes the keyboard only while it is edited: Enter (with an accepted or a
refused time) and Esc give the focus back to the window, so Space, ←/→, Home and End control
the playback again without a click elsewhere.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QKeyEvent
from PySide6.QtWidgets import (
    QComboBox,
    QHBoxLayout,
    QLineEdit,
    QPushButton,
    QSlider,
    QWidget,
)

from station.replay.playback_clock import SPEEDS, ReplayError, format_time, parse_time
from ui.live_label import live_label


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


class Timeline(QWidget):
    """See the module docstring."""

    play_toggled = Signal()
    speed_chosen = Signal(float)
    seek_requested = Signal(float)
    """Log time [s] the operator scrubbed to or typed (typed times are log times too)."""
    export_csv_requested = Signal()
    save_png_requested = Signal()

    def __init__(self, start_s: float, end_s: float, parent: QWidget | None = None) -> None:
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
        self.csv_button = QPushButton("Export CSV…")
        self.png_button = QPushButton("Save PNG…")
        buttons = (self.play_button, self.speed_box, self.slider, self.csv_button, self.png_button)
        for widget in buttons:
            widget.setFocusPolicy(Qt.FocusPolicy.NoFocus)  # Space stays play/pause
        layout = QHBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.play_button)
        layout.addWidget(self.speed_box)
        layout.addWidget(self.slider, 1)
        layout.addWidget(self.position_label)
        layout.addWidget(self.time_edit)
        layout.addWidget(self.csv_button)
        layout.addWidget(self.png_button)
        self.error = ""
        """The last refused typed time (shown as the field's tooltip)."""

        self.play_button.clicked.connect(self.play_toggled)
        self.speed_box.activated.connect(lambda i: self.speed_chosen.emit(SPEEDS[i]))
        self.slider.sliderMoved.connect(self._scrubbed)
        self.slider.actionTriggered.connect(self._slider_action)
        self.time_edit.returnPressed.connect(self._typed)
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
