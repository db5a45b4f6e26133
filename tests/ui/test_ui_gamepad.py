"""The gamepad in the training window: a FIFO fed with js_event records stands in for
/dev/input/js0 (directory override); the pad's target follows the stick, centring lets go, a
disconnect lets go and says so, a re-scan finds a new pad; ``train --gamepad`` rejects a path
that is not a joystick with one line."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from PySide6.QtCore import Qt

from haptics.device import OMEGA6_CAPABILITIES
from haptics.gamepad import JS_EVENT_AXIS, JS_EVENT_BUTTON, JS_EVENT_INIT, GamepadMapping
from station.window.gamepad_buttons import GamepadChoice
from ui.gamepad_input import NO_GAMEPAD, add_gamepad

pytestmark = pytest.mark.gui
R = OMEGA6_CAPABILITIES.workspace_radius_m
REPO_ROOT = Path(__file__).resolve().parents[2]
LX, LY, RY = 0, 1, 4  # xpad axes


def axis(number: int, value: int, init: bool = False) -> bytes:
    return struct.pack("IhBB", 0, value, JS_EVENT_AXIS | (JS_EVENT_INIT if init else 0), number)


def button(number: int, pressed: bool, init: bool = False) -> bytes:
    kind = JS_EVENT_BUTTON | (JS_EVENT_INIT if init else 0)
    return struct.pack("IhBB", 0, int(pressed), kind, number)


class FifoPad:
    """A FIFO ``js<N>`` in a directory, with its writer end open (O_RDWR: never blocks)."""

    def __init__(self, directory: Path, n: int) -> None:
        self.path = directory / f"js{n}"
        os.mkfifo(self.path)
        self.fd: int | None = os.open(self.path, os.O_RDWR)
        self.write(b"".join(axis(k, 0, init=True) for k in range(6)))

    def write(self, data: bytes) -> None:
        assert self.fd is not None
        os.write(self.fd, data)

    def unplug(self) -> None:
        """Close the writer (the reader sees EOF) and remove the node, as the kernel does."""
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
        self.path.unlink()


@pytest.fixture
def fifo_pad(tmp_path: Path):
    made: list[FifoPad] = []

    def make(n: int = 0) -> FifoPad:
        made.append(FifoPad(tmp_path, n))
        return made[-1]

    yield make
    for p in made:
        if p.fd is not None:
            os.close(p.fd)


def _gamepad(window, directory: Path):
    # Re-scan every 50 ms: the test does not wait 2 s.
    choice = GamepadChoice(directory=directory)
    return add_gamepad(
        window.training, choice, window.controls.flight_actions, rescan_interval_ms=50
    )


def _training_with_pad(make_window, directory: Path, fifo_pad):
    """A training window, a pad js0 in ``directory`` and the gamepad input watching it."""
    window = make_window(training=True)
    stick = fifo_pad(0)
    return window, stick, _gamepad(window, directory), window.training.pad


def _targets(actions) -> list:
    return [args[0] for name, args in actions.calls if name == "set_hand_target"]


def test_stick_moves_the_pad_and_centring_lets_go(
    make_window, actions, qtbot, tmp_path, fifo_pad
) -> None:
    window, stick, gamepad, pad = _training_with_pad(make_window, tmp_path, fifo_pad)
    assert gamepad.status == "gamepad: js0"
    assert "gamepad: js0" in window.training.title.text()
    assert pad.target_D is None and _targets(actions) == []  # centred at open: nothing sent
    full = GamepadMapping().deflection * R
    with qtbot.waitSignal(pad.hand_target_changed, timeout=2000) as signal:
        stick.write(axis(LY, -32767))  # push away
    assert signal.args[0] == pytest.approx((full, 0.0, 0.0))
    assert pad.target_D == pytest.approx((full, 0.0, 0.0))
    assert _targets(actions)[-1] == pytest.approx((full, 0.0, 0.0))  # to set_hand_target
    stick.write(axis(LX, -32767) + axis(RY, -16384))  # full left too, right stick half up
    qtbot.waitUntil(lambda: pad.target_D is not None and pad.target_D[1] > 0, timeout=2000)
    x, y, z = pad.target_D
    assert (x * x + y * y) ** 0.5 == pytest.approx(R)  # clamped to the disc by the pad
    assert x == pytest.approx(y) and z == pytest.approx((16384 / 32767 - 0.15) / 0.85 * full)
    n_sent = len(_targets(actions))
    qtbot.wait(60)
    assert len(_targets(actions)) == n_sent  # a still stick sends nothing more
    with qtbot.waitSignal(pad.hand_target_changed, timeout=2000) as signal:
        stick.write(axis(LY, 0) + axis(LX, 1000) + axis(RY, 0))  # back inside the dead zone
    assert signal.args[0] is None and pad.target_D is None
    gamepad.stop()


def test_most_recent_input_wins(make_window, actions, qtbot, tmp_path, fifo_pad) -> None:
    window = make_window(training=True)
    stick = fifo_pad(0)
    _gamepad(window, tmp_path)
    pad = window.training.pad
    stick.write(axis(LY, 32767))  # pull toward the operator
    qtbot.waitUntil(lambda: pad.target_D is not None, timeout=2000)
    assert pad.target_D[0] < 0
    qtbot.keyPress(window, Qt.Key.Key_Left)
    assert _targets(actions)[-1] == pytest.approx((0.0, pad.key_deflection * R, 0.0))
    stick.write(axis(LY, -32767))
    qtbot.waitUntil(lambda: pad.target_D[0] > 0, timeout=2000)


def test_disconnect_lets_go_and_a_rescan_finds_a_new_pad(
    make_window, actions, qtbot, tmp_path, fifo_pad
) -> None:
    window, stick, gamepad, pad = _training_with_pad(make_window, tmp_path, fifo_pad)
    stick.write(axis(LX, 32767))
    qtbot.waitUntil(lambda: pad.target_D is not None, timeout=2000)
    with qtbot.waitSignal(gamepad.status_changed, timeout=2000) as signal:
        stick.unplug()
    assert signal.args == [NO_GAMEPAD]
    assert pad.target_D is None and _targets(actions)[-1] is None  # the hand let go
    assert window.training.title.text().endswith(NO_GAMEPAD)
    qtbot.wait(120)  # re-scans of an empty directory change nothing
    assert gamepad.status == NO_GAMEPAD
    new = fifo_pad(1)
    qtbot.waitUntil(lambda: gamepad.status == "gamepad: js1", timeout=2000)
    assert "gamepad: js1" in window.training.title.text()
    new.write(axis(RY, -32767))
    qtbot.waitUntil(lambda: pad.target_D is not None, timeout=2000)
    assert pad.target_D == pytest.approx((0.0, 0.0, GamepadMapping().deflection * R))
    gamepad.stop()


def test_a_stick_held_over_at_plug_in_counts_only_after_it_was_centred(
    make_window, actions, qtbot, tmp_path, fifo_pad
) -> None:
    window = make_window(training=True)
    stick = fifo_pad(0)
    stick.write(axis(RY, -32767, init=True))  # e.g. a trigger resting at full on axis 4
    gamepad = _gamepad(window, tmp_path)
    pad = window.training.pad
    stick.write(axis(LY, -32767))  # the left stick was centred at open: it counts
    qtbot.waitUntil(lambda: pad.target_D is not None, timeout=2000)
    full = GamepadMapping().deflection * R
    assert pad.target_D == pytest.approx((full, 0.0, 0.0))  # no climb from axis 4
    stick.write(axis(RY, 0))  # centred once (seen by a poll) ...
    qtbot.wait(60)
    assert pad.target_D == pytest.approx((full, 0.0, 0.0))
    stick.write(axis(RY, -32767))  # ... then pushed: now it counts
    qtbot.waitUntil(lambda: pad.target_D[2] > 0, timeout=2000)
    assert pad.target_D[2] == pytest.approx(full)
    gamepad.stop()


def test_buttons_trigger_the_window_flight_actions(
    make_window, actions, qtbot, tmp_path, fifo_pad
) -> None:
    window = make_window(training=True)
    stick = fifo_pad(0)
    stick.write(button(0, True, init=True))  # A held while the pad is plugged in
    gamepad = _gamepad(window, tmp_path)
    qtbot.wait(60)
    assert actions.names() == []  # a button held at open triggers nothing
    stick.write(button(0, False) + button(7, True))  # release A, press Start
    qtbot.waitUntil(lambda: "arm" in actions.names(), timeout=2000)
    stick.write(button(7, False) + button(0, True))  # A: take off
    qtbot.waitUntil(lambda: "take_off" in actions.names(), timeout=2000)
    stick.write(button(1, True))  # B: emergency stop, while A is still held
    qtbot.waitUntil(lambda: "emergency_stop" in actions.names(), timeout=2000)
    qtbot.wait(60)
    assert actions.names() == ["arm", "take_off", "emergency_stop"]  # held buttons: once each
    texts = [entry.text for entry in window.bridge.model.log]
    assert "take off requested" in texts and "EMERGENCY STOP requested" in texts
    gamepad.stop()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--gamepad", "/dev/null"],
            "/dev/null is not a joystick device (expected a joydev node such as /dev/input/js0)",
        ),
        (
            ["--gamepad-buttons", "7,0,2"],
            "gamepad buttons want four numbers >= 0 for arm,take-off,land,emergency-stop, "
            "got '7,0,2'",
        ),
    ],
)
def test_train_rejects_bad_gamepad_options_with_one_line(
    tmp_path: Path, args: list[str], message: str
) -> None:
    env = {**os.environ, "XDG_CONFIG_HOME": str(tmp_path)}
    result = subprocess.run(
        [sys.executable, "-m", "station.cli", "train", *args],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [f"hapteleop train: error: {message}"]
