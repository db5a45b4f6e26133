"""Runs the operator station: the processes of a
:class:`~station.processes.session.StationSession`, the
listen-only link to the drone, and the window fed by both through one bridge.

Used by ``hapteleop train`` (simulated drone child, mock device) and ``hapteleop fly`` (a
running drone, the omega.6 or the mock). A demo script (training) arms, takes off and lets a
scripted hand fly the paper's pattern, for unattended runs and screenshots; with a training
scenario its run (:mod:`ui.training_run`: task panel, scripted trainee, score card) takes the
demo script's place.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from PySide6.QtCore import QObject, QTimer, Signal

from drone_link.messages import DroneStatus, FlightMode
from station.errors import StationError
from station.experiment import demo_hand as demo_hand
from station.link_client import ClientConfig, LinkClient
from station.processes.child_process import launch
from station.processes.realtime import lower_thread_priority
from station.processes.session import SessionConfig, StationSession
from station.settings import Settings, settings_path
from station.teleop.haptic_loop import HapticLoopConfig
from station.training_sim import arena_named
from station.window.gamepad_buttons import GamepadChoice
from station.window.session_actions import HapticPoller, SessionActions
from station.window.telemetry_inbox import LinkPoller
from station.window.telemetry_model import Level
from ui.app import available_arenas, available_scenarios, make_application, run
from ui.bridge import StationBridge
from ui.gamepad_input import add_gamepad
from ui.main_window import StationWindow
from ui.training_run import ScenarioOptions, ScenarioRun


def default_log_dir(environ: dict[str, str] | None = None) -> Path:
    """``$XDG_DATA_HOME/hapteleop/flights`` (default ``~/.local/share/hapteleop/flights``)."""
    env = os.environ if environ is None else environ
    base = env.get("XDG_DATA_HOME", "")
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".local" / "share"
    return root / "hapteleop" / "flights"


def new_log_path(log_dir: Path) -> Path:
    """A fresh flight-log path in ``log_dir``, named after the local start time."""
    log_dir.mkdir(parents=True, exist_ok=True)
    stem = time.strftime("%Y%m%d-%H%M%S")
    path = log_dir / f"{stem}.mcap"
    n = 1
    while path.exists():
        path = log_dir / f"{stem}-{n}.mcap"
        n += 1
    return path


GUI_NICE = 10
"""Nice value added to the GUI thread once the window runs: on a shared host (``train``: the
simulated drone, the haptic process and the recorder on the same cores) the window yields, and
its ticks slow down instead of the vehicle's clock (docs/robustness.md)."""

ResetPlan = Callable[[str, str], tuple[tuple[str, ...], Path | None]]
"""Training reset: ``(arena, scenario) -> (drone arguments, new flight-log path or None)``."""


@dataclass(frozen=True)
class RunOptions:
    """``demo``: arm, take off and run the demo hand; ``quit_after_s``: close the window then;
    ``reset_plan``: how a training reset restarts the simulated flight (None: no reset);
    ``gamepad``: the gamepad that moves the training pad (None: none); ``scenario``: a
    training scenario to run (:mod:`ui.training_run`; its scripted trainee replaces the demo
    script)."""

    training: bool
    demo: bool = False
    quit_after_s: float | None = None
    reset_plan: ResetPlan | None = None
    gamepad: GamepadChoice | None = None
    scenario: ScenarioOptions | None = None


class TrainingReset(QObject):
    """Restarts the simulated flight off the GUI thread (it takes the drone's start-up time);
    a second request while one runs is refused; the outcome is emitted as :attr:`finished`
    (queued to the window's log: an error, or the new flight as information)."""

    finished = Signal(str, str)
    """A :class:`~station.window.telemetry_model.Level` value and the text for the log."""

    def __init__(self, session: StationSession, plan: ResetPlan) -> None:
        super().__init__()
        self.session = session
        self.plan = plan
        self._thread: threading.Thread | None = None

    def __call__(self, arena: str, scenario: str) -> None:
        if self._thread is not None and self._thread.is_alive():
            raise StationError("a reset is already running")
        drone_args, record = self.plan(arena, scenario)
        self._thread = threading.Thread(
            target=self._run, args=(drone_args, record), name="training-reset", daemon=True
        )
        self._thread.start()

    def _run(self, drone_args: tuple[str, ...], record: Path | None) -> None:
        try:
            self.session.restart_training(drone_args, record)
        except Exception as exc:  # shown in the window's log, never lost
            self.finished.emit(Level.ERROR.value, f"training reset failed: {exc}")
        else:
            where = ""
            if record is not None:  # the folder is long: the log names the file, stderr all
                print(f"station: recording to {record}", file=sys.stderr)
                where = f", recording to {record.name}"
            self.finished.emit(Level.INFO.value, f"training reset: new flight started{where}")


def check_display(environ: dict[str, str] | None = None) -> None:
    """Raise :class:`StationError` with the fix when Qt has nowhere to show the window."""
    env = os.environ if environ is None else environ
    if env.get("QT_QPA_PLATFORM") or env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"):
        return
    raise StationError(
        "no display found (DISPLAY is unset): run it on a desktop, under "
        "'xvfb-run -s \"-screen 0 1600x1000x24\" hapteleop ...', or headless with "
        "QT_QPA_PLATFORM=offscreen"
    )


def _take_off_once_armed(link: LinkClient, take_off: Callable[[], None], parent: QObject) -> QTimer:
    """The demo's take-off, asked when the drone reports ``armed`` (through a board the arm
    takes a MAVLink round trip, seconds on a loaded host); the timer lives with ``parent``."""
    timer = QTimer(parent)

    def check() -> None:
        got = link.latest(DroneStatus.TOPIC)
        status = None if got is None else got.message
        if isinstance(status, DroneStatus) and status.mode is FlightMode.ARMED:
            timer.stop()
            take_off()

    timer.timeout.connect(check)
    timer.start(200)
    return timer


def run_station(
    session_config: SessionConfig, settings: Settings, loop: HapticLoopConfig, options: RunOptions
) -> int:
    """Start the session, show the window until it closes, stop everything (no orphans).
    Returns the exit status: non-zero when recording was lost at any time (one line on
    stderr names the segment files)."""
    check_display()
    app = make_application()
    # Ctrl-C and SIGTERM close the window the normal way, so the finally below stops every
    # child in order (the handlers run on the 30 Hz bridge tick, in the GUI thread). Installed
    # before anything starts: a signal during start-up stops the station as cleanly.
    stop_requested = threading.Event()

    def request_stop(*_: object) -> None:
        stop_requested.set()
        app.quit()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, request_stop)
    print("station: starting the drone link, the haptic loop and the recorder ...", file=sys.stderr)
    session = StationSession(session_config).start()
    link = haptic = None
    try:
        assert session.drone is not None  # start() set it
        link = LinkClient(session.drone, config=ClientConfig(send_commands=False)).start()
        haptic = session.haptic_client()
        bridge = StationBridge()
        bridge.add_poller(LinkPoller(link))
        bridge.add_poller(HapticPoller(haptic))
        reset = None
        if options.training and options.reset_plan is not None:
            reset = TrainingReset(session, options.reset_plan)
        actions = SessionActions(haptic, loop, on_reset=reset)
        window = StationWindow(
            bridge,
            actions,
            settings,
            geometry=None,  # from the drone's /drone/camera_info
            training=options.training,
            arenas=available_arenas(),
            scenarios=available_scenarios(),
            settings_file=settings_path(),
            drone_url=session.drone.command_url if session.drone is not None else None,
        )
        bridge.model.arena_map.set_arena(arena_named(session_config.metadata.get("arena")))
        if reset is not None:
            reset.finished.connect(window.reset_finished)  # queued: emitted on the reset's thread
        if session.log_path is not None:
            print(f"station: recording to {session.log_path}", file=sys.stderr)
        if not options.training and window.drone_url is not None:
            print(f"station: waiting for the drone at {window.drone_url}", file=sys.stderr)
        if options.gamepad is not None and window.training is not None:
            gamepad = add_gamepad(window.training, options.gamepad, window.controls.flight_actions)
            print(f"station: {gamepad.status}", file=sys.stderr)
            app.aboutToQuit.connect(gamepad.stop)
        if options.scenario is not None:
            ScenarioRun(window, options.scenario)
        elif options.demo:
            QTimer.singleShot(1000, actions.arm)
            _take_off_once_armed(link, actions.take_off, window)
            QTimer.singleShot(8000, haptic.start_script)
        if options.quit_after_s is not None:
            QTimer.singleShot(int(options.quit_after_s * 1000), window.close)
        app.aboutToQuit.connect(bridge.stop)
        bridge.refreshed.connect(lambda: window.status.show_recording(session.recording_status()))
        if stop_requested.is_set():  # signalled while starting: no window
            code = 0
        else:
            QTimer.singleShot(0, lambda: stop_requested.is_set() and app.quit())
            launch(lambda: None)  # the launcher thread exists before the window yields
            lower_thread_priority(GUI_NICE)
            code = run(window)
    finally:
        if link is not None:
            link.stop()
        if haptic is not None:
            haptic.close()
        session.stop()
    loss = session.recording_loss()
    if loss is not None:
        print(f"station: {loss}", file=sys.stderr)
        return code or 1
    return code
