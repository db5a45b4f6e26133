"""The operator station's main window.

Layout: a LINK LOST banner across the top (red, only while the link is lost; amber while
waiting for the first message, with the drone's address and, after 10 s, why it may not
answer), the camera view (large, left), the arena map (:mod:`ui.map_panel`) and the live plots
(right), and along the bottom the haptic panel, the training pad (training only), the link and
vehicle panel with the log, and the flight controls; the status bar (always visible) repeats
the link state, flight mode, frame age and latency.

Data comes in through one :class:`ui.bridge.StationBridge` (the views redraw on its
``refreshed`` signal, 30 Hz: the banner, the camera, the maps and the handle's drawing; the
plots at most at 10 Hz, the text of the panels and the status bar at 10 Hz); operator actions
go out through a :class:`station.window.operator_actions.StationActions`. An exception raised
by an action becomes a line in the log, never a traceback or a frozen window. The emergency
stop keys (Space, Esc) work from the window and every dialog it owns (:mod:`ui.stop_keys`);
Ctrl+Q quits from any of them. In training a first-run hint over the camera view explains the
first minute (:mod:`ui.first_run_hint`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

from PySide6.QtCore import Qt, Slot
from PySide6.QtGui import QAction, QCloseEvent, QKeyEvent, QKeySequence
from PySide6.QtWidgets import QApplication, QLabel, QMainWindow

from drone_link.messages import FlightMode
from station.settings import Settings, save_settings, settings_path
from station.training_sim import arena_named
from station.window.camera_projection import CameraGeometry
from station.window.display_rate import (
    DISPLAY_RATES,
    DisplayLevel,
    DisplayRates,
    DisplayRateState,
    next_display_state,
)
from station.window.operator_actions import StationActions
from station.window.telemetry_model import Level, LinkState
from ui.bridge import StationBridge
from ui.camera_view import CameraView, age_text
from ui.controls import FlightControls
from ui.first_run_hint import FirstRunHint, ui_state_path
from ui.haptic_panel import HapticPanel
from ui.link_state import NO_ANSWER_AFTER_S, shown_link_state, waiting_text
from ui.live_label import live_label
from ui.map_panel import MapPanel
from ui.map_tabs import MapTabs
from ui.plots import LIVE_PLOT_HZ, LivePlots
from ui.redraw_gate import RateGrid
from ui.settings_dialog import SettingsDialog
from ui.status_panel import LINK_COLOURS, StatusPanel, format_ms
from ui.stop_keys import StopKeyFilter
from ui.training_pad import TrainingPanel
from ui.window_layout import station_layout

TEXT_HZ = DISPLAY_RATES[DisplayLevel.FULL].text_hz
"""Rate of the panels' and the status bar's text [Hz]: numbers that change 30 times a second
cannot be read, and a state change (a mode, a STALE frame) shows within 0.1 s; the banner
(LINK LOST), the link state and the flight mode in the status bar keep the bridge's rate."""
DISPLAY_NOTES = {
    DisplayLevel.FULL: "",
    DisplayLevel.REDUCED: "display at reduced rate: host busy",
    DisplayLevel.MINIMAL: "display at minimal rate: host busy",
}
"""The status panel's note of each display level (:mod:`station.window.display_rate`)."""
BANNER_STYLE = "background:{colour}; color:white; font-size:22px; font-weight:bold; padding:6px"


class StationWindow(QMainWindow):
    """The station window (see the module docstring).

    Parameters
    ----------
    bridge : the data hand-off; the window starts its timer when shown.
    actions : where operator actions go.
    settings : current settings (the dialog edits them).
    geometry : camera intrinsics/extrinsics for drawing the obstacle minima (None: not drawn).
    training : show the training pad, arena choice and reset.
    arenas : arena names offered for training.
    scenarios : scenario names offered for training (none: no scenario box).
    settings_file : where accepted settings are saved (None: :func:`settings_path`); the
        window's remembered state (the first-run hint) goes beside it.
    drone_url : the drone's address, shown while waiting for it (None: not shown).
    start_on_show : start the bridge's refresh timer when the window is first shown (tests
        turn it off and call ``bridge.tick()`` themselves).
    """

    def __init__(
        self,
        bridge: StationBridge,
        actions: StationActions,
        settings: Settings,
        *,
        geometry: CameraGeometry | None = None,
        training: bool = False,
        arenas: Sequence[str] = (),
        scenarios: Sequence[str] = (),
        settings_file: Path | None = None,
        drone_url: str | None = None,
        start_on_show: bool = True,
    ) -> None:
        super().__init__()
        self.start_on_show = start_on_show
        self.bridge = bridge
        self.actions_sink = actions
        self.settings = settings
        self.settings_file = settings_file
        self.settings_dialog: SettingsDialog | None = None
        self.drone_url = drone_url
        self._waiting_since_s: float | None = None
        self._no_answer_logged = False
        self._resetting = False
        self.text_hz: float | None = TEXT_HZ
        """Rate of the panels' and the status bar's text [Hz] (None: every tick)."""
        self._text_grid = RateGrid()
        self.display = DisplayRateState()
        """Where the display-rate policy stands (its level gives the views' rates)."""
        self.setWindowTitle("hapteleop — operator station" + (" (training)" if training else ""))

        self.banner = QLabel("")
        self.banner.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.banner.setVisible(False)
        self.camera = CameraView(geometry)
        self.plots = LivePlots(settings.plot_window_s, max_hz=LIVE_PLOT_HZ)
        self.haptic = HapticPanel(settings.deadman_button)
        self.status = StatusPanel()
        self.controls = FlightControls()
        self.map = MapPanel(geometry, clock=bridge.now)
        self.map_tabs = MapTabs(self.map, geometry, clock=bridge.now)
        self.training = TrainingPanel(arenas, settings.arena, scenarios) if training else None

        bottom = [(self.haptic, 2), (self.status, 3), (self.controls, 2)]
        if self.training is not None:
            bottom.insert(1, (self.training, 2))
        central = station_layout(
            self.camera, self.plots, bottom, 290, above=[self.banner], side=self.map_tabs
        )
        self.setCentralWidget(central)

        self.status_link = live_label([f"<b>link {state.value}</b>" for state in LinkState])
        self.status_mode = live_label(["mode –", *(f"mode {mode.value}" for mode in FlightMode)])
        self.status_frame = live_label(["frame age 9999 ms STALE", "frame age > 999 s STALE"])
        self.status_latency = live_label("latency 9999.9 ms")
        for label in (self.status_link, self.status_mode, self.status_frame, self.status_latency):
            self.statusBar().addPermanentWidget(label)
        self._shown: dict[QLabel, str] = {}
        self.hint = (
            FirstRunHint(ui_state_path(settings_file or settings_path()), self.camera)
            if training
            else None
        )

        self.stop_keys = StopKeyFilter(self, self.controls.flight_actions["emergency_stop"].trigger)
        app = QApplication.instance()
        assert app is not None  # a window exists only inside the application
        app.installEventFilter(self.stop_keys)
        self._connect_actions()
        self.bridge.refreshed.connect(self.refresh)
        self.apply_display_rates(DISPLAY_RATES[self.display.level])
        self.resize(1600, 1000)
        self.refresh()

    # --- wiring ----------------------------------------------------------------------------
    def _connect_actions(self) -> None:
        a = self.actions_sink
        handlers: dict[str, Callable[[], object]] = {
            "arm": lambda: self.invoke("arm", a.arm),
            "take_off": lambda: self.invoke("take off", a.take_off),
            "land": lambda: self.invoke("land", a.land),
            "emergency_stop": lambda: self.invoke("EMERGENCY STOP", a.emergency_stop),
            "settings": self.open_settings,
        }
        for name, action in self.controls.flight_actions.items():
            action.triggered.connect(handlers[name])
            self.addAction(action)
        quit_action = QAction("Quit", self)
        quit_action.setShortcut(QKeySequence("Ctrl+Q"))
        quit_action.setShortcutContext(Qt.ShortcutContext.ApplicationShortcut)
        quit_action.triggered.connect(self.close)
        self.addAction(quit_action)
        toggle = QAction("Toggle colour image", self)
        toggle.setShortcut(QKeySequence("C"))
        toggle.triggered.connect(self.camera.colour_toggle.toggle)
        self.addAction(toggle)
        if self.training is not None:
            self.training.pad.hand_target_changed.connect(
                lambda p: self.invoke("hand target", lambda: a.set_hand_target(p), quiet=True)
            )
            self.training.reset_requested.connect(self.reset_training)
            reset = QAction("Reset training", self)
            reset.setShortcut(QKeySequence("Ctrl+R"))
            reset.triggered.connect(self.training.request_reset)
            self.addAction(reset)

    def invoke(self, what: str, call: Callable[[], None], quiet: bool = False) -> bool:
        """Run an operator action; an exception becomes an error line in the log."""
        model, now = self.bridge.model, self.bridge.now()
        try:
            call()
        except Exception as exc:  # the window reports every failure instead of crashing
            model.report(Level.ERROR, f"{what} failed: {exc}", now)
            self.refresh()
            return False
        if not quiet:
            model.report(Level.INFO, f"{what} requested", now)
            self.refresh()
        return True

    def reset_training(self, arena: str, scenario: str = "") -> None:
        """Restart the training flight in ``arena`` (with ``scenario``) and clear the display;
        the banner says so until :meth:`reset_finished`."""
        what = f"reset training in {arena!r}" + (f", scenario {scenario!r}" if scenario else "")
        if self.invoke(what, lambda: self.actions_sink.reset_training(arena, scenario)):
            self.bridge.model.arena_map.set_arena(arena_named(arena))
            self._resetting = True
            self._clear_display()

    @Slot(str, str)
    def reset_finished(self, level: str, text: str) -> None:
        """The reset's outcome (a :class:`Level` value and a text) for the log; the banner shows
        the link again; after a success the display is cleared once more, of the old drone's
        last messages (the model's drone time only moves forward, so the new flight's clock,
        restarted at 0, would be off the plots' window). Runs on the GUI thread (a queued
        signal brings it from the reset's)."""
        self._resetting = False
        if Level(level) is Level.INFO:
            self._clear_display()
        self.bridge.model.report(Level(level), text, self.bridge.now())
        self.refresh()

    def _clear_display(self) -> None:
        self.bridge.model.reset()
        self.plots.forget_y_ranges()
        self._text_grid.reset()
        self.refresh()

    # --- settings --------------------------------------------------------------------------
    def open_settings(self) -> SettingsDialog:
        """Show the settings dialog; accepted settings are saved and applied.

        The dialog is not modal: the flight controls and their shortcuts (the emergency stop)
        stay usable in the main window while it is open.
        """
        dialog = SettingsDialog(self.settings, self)
        dialog.setModal(False)
        dialog.accepted.connect(lambda: self.apply_settings(dialog.result_settings()))
        self.settings_dialog = dialog
        dialog.show()
        return dialog

    def apply_settings(self, settings: Settings) -> None:
        """Save ``settings`` to the config file, hand them to the actions, update the views."""
        now = self.bridge.now()
        try:
            moved = save_settings(settings, self.settings_file)
        except OSError as exc:
            self.bridge.model.report(Level.ERROR, f"settings not saved: {exc}", now)
        else:
            if moved is not None:
                self.bridge.model.report(
                    Level.WARNING, f"the old settings file was corrupt; kept as {moved}", now
                )
        if self.invoke("apply settings", lambda: self.actions_sink.apply_settings(settings)):
            self.settings = settings
            self.plots.set_window(settings.plot_window_s)
            self.haptic.deadman_button = settings.deadman_button

    # --- display ---------------------------------------------------------------------------
    def _set(self, label: QLabel, text: str) -> None:
        if self._shown.get(label) != text:
            self._shown[label] = text
            label.setText(text)

    def apply_display_rates(self, rates: DisplayRates) -> None:
        """Set the views' refresh rates (the one place that does; the banner, the link state,
        the mode, the STALE badge and the recording alarm are not rate-limited)."""
        self.camera.max_hz = rates.camera_hz
        self.map_tabs.set_max_rate_hz(rates.maps_hz)
        self.plots.max_hz = rates.plots_hz
        self.text_hz = rates.text_hz

    def _adapt_display(self, state: LinkState, now_s: float) -> None:
        """Step the display rates down while the simulated drone falls behind real time and
        back up once it keeps up (:func:`next_display_state`); a change is logged and noted."""
        status = self.bridge.model.status
        factor = (
            status.realtime_factor
            if status is not None and state is LinkState.CONNECTED and not self._resetting
            else None
        )
        before = self.display.level
        self.display = next_display_state(self.display, now_s, factor)
        level = self.display.level
        if level is before:
            return
        self.apply_display_rates(DISPLAY_RATES[level])
        self.status.show_display_note(DISPLAY_NOTES[level])
        rates = DISPLAY_RATES[level]
        detail = (
            f"camera {rates.camera_hz:g} Hz, maps {rates.maps_hz:g} Hz, "
            f"plots {rates.plots_hz:g} Hz, text {rates.text_hz:g} Hz"
        )
        if level < before:
            self.bridge.model.report(
                Level.WARNING,
                f"{DISPLAY_NOTES[level]} (simulation at {factor:.2f}× real time): {detail}",
                now_s,
            )
        else:
            what = (
                "display at full rate again" if level is DisplayLevel.FULL else DISPLAY_NOTES[level]
            )
            self.bridge.model.report(Level.INFO, f"{what}: {detail}", now_s)

    def refresh(self) -> None:
        """Redraw every panel from the model (the bridge calls this at 30 Hz; the views at
        the rates of :meth:`apply_display_rates`, which :meth:`_adapt_display` lowers on a
        starved host)."""
        model, now = self.bridge.model, self.bridge.now()
        state = shown_link_state(model, now)
        self._show_banner(state, now)
        self._adapt_display(state, now)
        text = self.text_hz is None or self._text_grid.due(now, self.text_hz)
        self.camera.refresh(model, now, text=text)
        self.plots.refresh(model, now)
        self.map_tabs.refresh(model)
        self.haptic.refresh(model, text=text)
        if self.training is not None:
            self.training.refresh(model)
        colour = LINK_COLOURS[state]
        self._set(
            self.status_link, f"<b><span style='color:{colour}'>link {state.value}</span></b>"
        )
        mode = model.status.mode.value if model.status is not None else "–"
        self._set(self.status_mode, f"mode {mode}")
        if not text:
            return
        self.status.refresh(model, now)
        age = model.frame_age_s()
        stale = " STALE" if model.frame_stale(now) and model.depth is not None else ""
        frame = "no frame" if math.isnan(age) else f"frame {age_text(age)}"
        self._set(self.status_frame, frame + stale)
        latency = format_ms(model.link.latency_p50_s) if model.link is not None else "–"
        self._set(self.status_latency, f"latency {latency}")

    def _show_banner(self, state: LinkState, now_s: float) -> None:
        if self._resetting:  # the old drone stops, the new one starts: neither is "lost"
            self._waiting_since_s = None
            self._no_answer_logged = False
            self._set(self.banner, "RESTARTING THE SIMULATED FLIGHT …")
            self._banner_colour(LINK_COLOURS[LinkState.WAITING])
            return
        if state is not LinkState.WAITING:
            self._waiting_since_s = None
            self._no_answer_logged = False
        if state is LinkState.CONNECTED:
            self.banner.setVisible(False)
            return
        if state is LinkState.LOST:
            silence_s = now_s - self.bridge.model.last_rx_s
            text = f"LINK LOST — no telemetry for {silence_s:.1f} s"
        else:
            if self._waiting_since_s is None:
                self._waiting_since_s = now_s
            waited_s = now_s - self._waiting_since_s
            text = waiting_text(self.drone_url, waited_s, self.training is not None)
            if waited_s >= NO_ANSWER_AFTER_S and not self._no_answer_logged:
                self._no_answer_logged = True
                self.bridge.model.report(Level.WARNING, text, now_s)
        self._set(self.banner, text)
        self._banner_colour(LINK_COLOURS[state])

    def _banner_colour(self, colour: str) -> None:
        style = BANNER_STYLE.format(colour=colour)
        if self.banner.styleSheet() != style:
            self.banner.setStyleSheet(style)
        self.banner.setVisible(True)

    # --- events ----------------------------------------------------------------------------
    def showEvent(self, event) -> None:
        super().showEvent(event)
        if self.start_on_show and not self.bridge.running:
            self.bridge.start()

    def closeEvent(self, event: QCloseEvent) -> None:
        self.bridge.stop()
        super().closeEvent(event)

    def keyPressEvent(self, event: QKeyEvent) -> None:
        pad = self.training.pad if self.training is not None else None
        if pad is None or event.isAutoRepeat() or not pad.press_key(Qt.Key(event.key())):
            super().keyPressEvent(event)

    def keyReleaseEvent(self, event: QKeyEvent) -> None:
        pad = self.training.pad if self.training is not None else None
        if pad is None or event.isAutoRepeat() or not pad.release_key(Qt.Key(event.key())):
            super().keyReleaseEvent(event)
