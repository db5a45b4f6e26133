"""Link and vehicle panel: connected / lost, latency, message rates, flight mode, estimator
health, collisions, whether the flight is being recorded, a badge when a simulated drone
runs slower than real time, a note while the window lowers its own refresh rate (host busy),
and the log of operator-visible messages (errors, refused
requests)."""

from __future__ import annotations

import math

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QFormLayout, QLabel, QListWidget, QVBoxLayout, QWidget

from drone_link.messages import (
    Command,
    DepthImage,
    Estimate,
    FlightMode,
    GroundTruth,
    Health,
    Obstacle,
    YawRate,
)
from station.processes.recorder_supervisor import RecordingState, RecordingStatus
from station.window.telemetry_model import Level, LinkHealth, LinkState, TelemetryModel
from ui.link_state import shown_link_state
from ui.live_label import live_label

LINK_COLOURS = {
    LinkState.WAITING: "#f9a825",
    LinkState.CONNECTED: "#2e7d32",
    LinkState.LOST: "#c62828",
}
HEALTH_COLOURS = {Health.OK: "#2e7d32", Health.DEGRADED: "#ef6c00", Health.FAILED: "#c62828"}
MODE_COLOURS = {FlightMode.EMERGENCY: "#c62828", FlightMode.FLYING: "#1565c0"}
RATE_NAMES = {
    DepthImage.TOPIC: "depth",
    Estimate.TOPIC: "est",
    GroundTruth.TOPIC: "truth",
    Obstacle.TOPIC: "obs",
    YawRate.TOPIC: "yaw",
    Command.TOPIC: "cmd",
}
"""Short names of the topics in the rates line."""
LEVEL_PREFIX = {Level.INFO: "", Level.WARNING: "warning: ", Level.ERROR: "ERROR: "}
SLOW_REALTIME_FACTOR = 0.95
"""Below this ``DroneStatus.realtime_factor`` the panel says the simulation is behind."""


def clock_text(realtime_factor: float) -> str:
    """The clock row: empty at real time, an amber badge when the drone's clock is slow."""
    if realtime_factor >= SLOW_REALTIME_FACTOR:
        return ""
    return badge(f"simulation at {realtime_factor:.1f}× real time", "#ef6c00")


def badge(text: str, colour: str) -> str:
    """Rich text of a coloured, bold word."""
    return f"<b><span style='color:{colour}'>{text}</span></b>"


def format_ms(seconds: float) -> str:
    """``12.3 ms`` or ``–`` for NaN/inf."""
    return f"{seconds * 1e3:.1f} ms" if math.isfinite(seconds) else "–"


def link_timing_text(link: LinkHealth) -> tuple[str, str]:
    """The round trip (p50 / p99) with the jitter, and the one-way delays with the loss
    (up / down) and the commands the drone found too old to act on; the messages'
    wall-clock latency while no heartbeat exchange is known."""
    delay = link.delay
    loss = f"loss {link.uplink_loss * 100:.1f} / {link.downlink_loss * 100:.1f} %"
    expired = link.drone.rejected_expired if link.drone is not None else 0
    if expired:
        loss += ", " + badge(f"{expired} commands arrived stale", "#b22222")
    if delay.samples == 0:
        return f"p50 {format_ms(link.latency_p50_s)}, p99 {format_ms(link.latency_p99_s)}", loss
    return (
        f"RTT {format_ms(delay.rtt_p50_s)} / {format_ms(delay.rtt_p99_s)}, "
        f"jitter {format_ms(delay.jitter_s)}",
        f"up {format_ms(delay.uplink_p50_s)} down {format_ms(delay.downlink_p50_s)}, {loss}",
    )


WAITING_FOR_CAMERA_INFO = "waiting for the drone's camera description"
"""The link row's note while the drone has not yet described its camera."""
REPLAY_COLOUR = "#455a64"
"""Colour of the link row's "replay" (a log has no live link)."""


class StatusPanel(QWidget):
    """See the module docstring; :meth:`refresh` at the bridge's rate. ``replay``: the panel
    shows a flight log, and the link row says "replay" instead of the link's state."""

    def __init__(self, parent: QWidget | None = None, *, replay: bool = False) -> None:
        super().__init__(parent)
        self.replay = replay
        self.link_label = live_label(
            (
                "<b>CONNECTED</b> (9999.9 s silent)",
                "<b>CONNECTED</b> " + badge(WAITING_FOR_CAMERA_INFO, "#b8860b"),
            )
        )
        self.latency_label = live_label("RTT 9999.9 / 9999.9 ms, jitter 999.9 ms", "–")
        self.one_way_label = live_label("up 9999.9 down 9999.9 ms, loss 99.9 / 99.9 %", "–")
        self.rates_label = live_label(
            "depth 100  est 1000  truth 1000  obs 100  yaw 1000  cmd 1000 Hz"
        )
        self.mode_label = QLabel("–")
        self.health_label = QLabel("–")
        self.collisions_label = QLabel("–")
        self.recording_label = QLabel("off")
        self.clock_label = QLabel("")
        self.display_label = QLabel("")
        self.detail_label = QLabel("")
        self.detail_label.setWordWrap(True)
        self.reason_label = QLabel("–")
        self.reason_label.setWordWrap(True)
        self.log_list = QListWidget()
        self.log_list.setMinimumHeight(60)
        self.log_list.setFocusPolicy(Qt.FocusPolicy.NoFocus)  # keys stay with the window
        form = QFormLayout()
        form.setVerticalSpacing(0)  # twelve rows in the bottom strip, none of them clipped
        form.addRow("Link", self.link_label)
        form.addRow("Latency", self.latency_label)
        form.addRow("One-way", self.one_way_label)
        form.addRow("Rates", self.rates_label)
        form.addRow("Mode", self.mode_label)
        form.addRow("Estimator", self.health_label)
        form.addRow("Collisions", self.collisions_label)
        form.addRow("Recording", self.recording_label)
        form.addRow("Clock", self.clock_label)
        form.addRow("Display", self.display_label)
        form.addRow("Detail", self.detail_label)
        form.addRow("Last autonomous", self.reason_label)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(QLabel("<b>Link and vehicle</b>"))
        layout.addLayout(form)
        layout.addWidget(self.log_list, 1)
        self._texts: dict[QLabel, str] = {}
        self._log_key: tuple[int, float] = (0, -math.inf)

    def _set(self, label: QLabel, text: str) -> None:
        if self._texts.get(label) != text:
            self._texts[label] = text
            label.setText(text)

    def refresh(self, model: TelemetryModel, now_s: float) -> None:
        """Show the link and vehicle state and new log entries."""
        state = shown_link_state(model, now_s)
        silence = now_s - model.last_rx_s
        age = (
            f" ({silence:.1f} s silent)"
            if state is LinkState.LOST and math.isfinite(silence)
            else ""
        )
        if self.replay:
            self._set(self.link_label, badge("replay", REPLAY_COLOUR) + " (recorded flight)")
        else:
            if model.camera_info is None and state is not LinkState.LOST:
                age += " " + badge(WAITING_FOR_CAMERA_INFO, "#b8860b")
            self._set(self.link_label, badge(state.value.upper(), LINK_COLOURS[state]) + age)
        link = model.link
        if link is not None:
            round_trip, one_way = link_timing_text(link)
            self._set(self.latency_label, round_trip)
            self._set(self.one_way_label, one_way)
        rates = model.rates_hz()
        text = "  ".join(f"{RATE_NAMES[topic]} {hz:.0f}" for topic, hz in rates.items())
        # On the drone's clock the rates freeze when data stops: do not show them then.
        self._set(self.rates_label, "–" if state is LinkState.LOST else text + " Hz")
        status = model.status
        if status is not None:
            stale = " <i>(last known)</i>" if state is LinkState.LOST else ""
            mode_colour = MODE_COLOURS.get(status.mode, "#222")
            self._set(self.mode_label, badge(status.mode.value, mode_colour) + stale)
            health_colour = HEALTH_COLOURS[status.health]
            self._set(self.health_label, badge(status.health.value, health_colour) + stale)
            self._set(self.collisions_label, str(status.collisions))
            self._set(self.clock_label, clock_text(status.realtime_factor))
            self._set(self.detail_label, status.detail)
            self._set(self.reason_label, status.reason or "–")
        self._refresh_log(model)

    def show_recording(self, status: RecordingStatus | None) -> None:
        """Recording state: red NOT RECORDING while the recorder is down (it restarts on a
        new segment), else the file being written; "off" without a recorder."""
        if status is None:
            text = "off"
        elif status.state is RecordingState.NOT_RECORDING:
            text = badge("NOT RECORDING", LINK_COLOURS[LinkState.LOST])
        else:
            lost = f" (segment {len(status.segments)})" if status.lost else ""
            text = f"{status.segments[-1].name}{lost}"
        self._set(self.recording_label, text)

    def show_display_note(self, note: str) -> None:
        """The window's note on its own refresh rate: "" at full rate, else an amber badge
        (e.g. "display at reduced rate: host busy")."""
        self._set(self.display_label, badge(note, "#ef6c00") if note else "")

    def _refresh_log(self, model: TelemetryModel) -> None:
        last = model.log[-1] if model.log else None
        key = (len(model.log), last.t_s if last is not None else -math.inf)
        if key == self._log_key:
            return
        self._log_key = key
        self.log_list.clear()
        for entry in model.log:
            repeat = f" (×{entry.count})" if entry.count > 1 else ""
            self.log_list.addItem(f"{LEVEL_PREFIX[entry.level]}{entry.text}{repeat}")
        self.log_list.scrollToBottom()
