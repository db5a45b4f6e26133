"""The joystick-API gamepad: event decoding, ioctl numbers (against the kernel header), the
non-blocking reader on a real FIFO (INIT events, split records, disconnect), the scan, the
stick → hand-target mapping and the ``--gamepad`` option's validation."""

from __future__ import annotations

import contextlib
import os
import shutil
import struct
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from haptics.gamepad import (
    EVENT_SIZE,
    GAMEPAD_LAYOUTS,
    JS_EVENT_AXIS,
    JS_EVENT_BUTTON,
    JS_EVENT_INIT,
    JSIOCGAXES,
    JSIOCGBUTTONS,
    AxisBinding,
    GamepadError,
    GamepadMapping,
    GamepadReader,
    GamepadState,
    JsEvent,
    NotAJoystickError,
    apply_events,
    check_joystick,
    decode_events,
    find_gamepads,
    jsiocgname,
    shape_axis,
)

R = 0.075
INIT_AXIS = JS_EVENT_AXIS | JS_EVENT_INIT
INIT_BUTTON = JS_EVENT_BUTTON | JS_EVENT_INIT


def js(time_ms: int, value: int, type_: int, number: int) -> bytes:
    """One ``struct js_event`` packed by hand (native order and sizes, as the kernel writes)."""
    return struct.pack("IhBB", time_ms, value, type_, number)


# --- decoding ------------------------------------------------------------------------------
def test_decode_matches_hand_packed_records_and_keeps_the_tail() -> None:
    data = js(1000, -32767, INIT_AXIS, 1) + js(1001, 1, JS_EVENT_BUTTON, 3) + js(7, 5, 2, 0)
    events, tail = decode_events(data + b"\x01\x02\x03")
    assert struct.calcsize("IhBB") == EVENT_SIZE == 8
    assert events == [
        JsEvent(1000, -32767, INIT_AXIS, 1),
        JsEvent(1001, 1, JS_EVENT_BUTTON, 3),
        JsEvent(7, 5, JS_EVENT_AXIS, 0),
    ]
    assert tail == b"\x01\x02\x03"
    assert decode_events(b"")[0] == []


def test_apply_events_normalises_axes_and_tracks_buttons() -> None:
    events, _ = decode_events(
        js(1, 32767, INIT_AXIS, 0)
        + js(1, -32768, INIT_AXIS, 1)
        + js(1, 0, INIT_BUTTON, 4)
        + js(5, 16384, JS_EVENT_AXIS, 3)
        + js(6, 1, JS_EVENT_BUTTON, 4)
        + js(7, 1, JS_EVENT_BUTTON, 0)
        + js(8, 0, JS_EVENT_BUTTON, 0)
    )
    state = apply_events(GamepadState("pad"), events)
    assert state.axes == pytest.approx((1.0, -1.0, 0.0, 16384 / 32767), abs=1e-15)
    assert state.axes[1] == -1.0  # −32768 clipped, never beyond −1
    assert state.buttons == 1 << 4 and state.button(4) and not state.button(0)
    assert (state.n_axes, state.n_buttons, state.time_ms) == (4, 5, 8)
    assert state.axis(9) == 0.0  # an axis the pad does not have


# --- ioctl numbers against <linux/joystick.h> ------------------------------------------------
C_PROGRAM = r"""
#include <stdio.h>
#include <linux/joystick.h>
int main(void) {
    printf("%lu %lu %lu %lu\n", (unsigned long)JSIOCGAXES, (unsigned long)JSIOCGBUTTONS,
           (unsigned long)JSIOCGNAME(128), (unsigned long)JSIOCGNAME(64));
    printf("%zu %d %d %d\n", sizeof(struct js_event), JS_EVENT_BUTTON, JS_EVENT_AXIS,
           JS_EVENT_INIT);
    return 0;
}
"""


def test_ioctl_numbers_match_the_kernel_header(tmp_path: Path) -> None:
    if shutil.which("gcc") is None:
        pytest.skip("gcc not found: cannot compile the <linux/joystick.h> reference")
    source = tmp_path / "js.c"
    source.write_text(C_PROGRAM)
    build = subprocess.run(
        ["gcc", str(source), "-o", str(tmp_path / "js")], capture_output=True, text=True
    )
    if build.returncode != 0 and "joystick.h" in build.stderr:
        pytest.skip("linux/joystick.h not found (apt-get install linux-libc-dev)")
    assert build.returncode == 0, build.stderr
    lines = subprocess.run([str(tmp_path / "js")], capture_output=True, text=True).stdout
    numbers, layout = (list(map(int, line.split())) for line in lines.splitlines())
    assert numbers == [JSIOCGAXES, JSIOCGBUTTONS, jsiocgname(128), jsiocgname(64)]
    assert layout == [EVENT_SIZE, JS_EVENT_BUTTON, JS_EVENT_AXIS, JS_EVENT_INIT]
    assert (JSIOCGAXES, JSIOCGBUTTONS, jsiocgname(128)) == (0x80016A11, 0x80016A12, 0x80806A13)


# --- the reader on a real FIFO -----------------------------------------------------------------
@pytest.fixture
def fifo(tmp_path: Path) -> Iterator[tuple[Path, int]]:
    """A FIFO ``js0`` and a writer end (O_RDWR never blocks, and keeps the FIFO open)."""
    path = tmp_path / "js0"
    os.mkfifo(path)
    writer = os.open(path, os.O_RDWR)
    yield path, writer
    with contextlib.suppress(OSError):  # closed already by a test that disconnects
        os.close(writer)


def test_reader_applies_init_events_split_records_and_reports_the_disconnect(fifo) -> None:
    path, writer = fifo
    os.write(writer, js(10, -16384, INIT_AXIS, 1) + js(10, 0, INIT_AXIS, 0) + js(10, 1, 0x81, 2))
    reader = GamepadReader(path)
    state = reader.open()
    assert state.connected and state.name == "js0"  # a FIFO has no JSIOCGNAME: file name
    assert state.axes == pytest.approx((0.0, -16384 / 32767)) and state.buttons == 0b100
    assert reader.poll() == state  # nothing new: EAGAIN, same state
    record = js(20, 32767, JS_EVENT_AXIS, 0)
    os.write(writer, record[:3])
    assert reader.poll() == state  # a partial record waits for the rest
    os.write(writer, record[3:] + js(21, 0, JS_EVENT_BUTTON, 2))
    state = reader.poll()
    assert state.axes[0] == 1.0 and state.buttons == 0 and state.time_ms == 21
    os.close(writer)
    gone = reader.poll()  # EOF: the writer went away, like an unplugged pad (ENODEV)
    assert not gone.connected and not reader.is_open
    assert gone.axes == state.axes  # last values kept
    assert reader.poll() == gone  # later polls: same state, no exception


def test_reader_drains_more_than_one_read_of_events(fifo) -> None:
    path, writer = fifo
    reader = GamepadReader(path)
    reader.open()
    n = 3 * GamepadReader.READ_SIZE // EVENT_SIZE + 5
    os.write(writer, b"".join(js(k, k, JS_EVENT_AXIS, k % 6) for k in range(n)))
    state = reader.poll()
    assert state.time_ms == n - 1 and state.n_axes == 6
    assert state.axes[(n - 1) % 6] == pytest.approx((n - 1) / 32767)
    reader.close()


def test_opening_errors_are_one_line_gamepad_errors(tmp_path: Path, fifo) -> None:
    with pytest.raises(GamepadError, match="no such device"):
        GamepadReader(tmp_path / "js9").open()
    with pytest.raises(NotAJoystickError, match="not a joystick device"):
        check_joystick("/dev/null")
    with pytest.raises(NotAJoystickError):
        check_joystick(fifo[0])  # answers reads but not the joystick ioctls
    with pytest.raises(GamepadError, match="no such device"):
        check_joystick(tmp_path / "missing")


def test_find_gamepads_sorts_by_number_and_ignores_other_nodes(tmp_path: Path) -> None:
    for name in ("js10", "js2", "event0", "js0", "jsx", "mouse0"):
        (tmp_path / name).touch()
    assert find_gamepads(tmp_path) == [tmp_path / n for n in ("js0", "js2", "js10")]
    assert find_gamepads(tmp_path / "absent") == []


# --- mapping ---------------------------------------------------------------------------------
def pad(**axes: float) -> GamepadState:
    """An xpad layout state: LX LY LT RX RY RT (triggers at rest = −1)."""
    order = ("lx", "ly", "lt", "rx", "ry", "rt")
    values = {"lt": -1.0, "rt": -1.0} | axes
    return GamepadState("pad", tuple(values.get(k, 0.0) for k in order), 0, 6, 11)


def test_dead_zone_is_rescaled_and_continuous() -> None:
    assert shape_axis(0.15, 0.15) == 0.0 and shape_axis(-0.1, 0.15) == 0.0
    assert shape_axis(0.575, 0.15) == pytest.approx(0.5)
    assert shape_axis(-1.0, 0.15) == -1.0 and shape_axis(1.5, 0.15) == 1.0
    assert shape_axis(0.15 + 1e-9, 0.15) == pytest.approx(0.0, abs=1e-8)  # no jump at the edge


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(0.0, 0.9))
def test_dead_zone_is_monotone_and_bounded(a: float, b: float, dz: float) -> None:
    lo, hi = sorted((a, b))
    assert -1.0 <= shape_axis(lo, dz) <= shape_axis(hi, dz) <= 1.0


def test_each_stick_direction_moves_the_target_the_documented_way() -> None:
    m = GamepadMapping()
    full = m.deflection * R
    assert m.target_D(pad(ly=-1.0), R) == pytest.approx((full, 0.0, 0.0))  # away: +x_D
    assert m.target_D(pad(ly=1.0), R) == pytest.approx((-full, 0.0, 0.0))  # toward: −x_D
    assert m.target_D(pad(lx=-1.0), R) == pytest.approx((0.0, full, 0.0))  # left: +y_D
    assert m.target_D(pad(lx=1.0), R) == pytest.approx((0.0, -full, 0.0))  # right: −y_D
    assert m.target_D(pad(ry=-1.0), R) == pytest.approx((0.0, 0.0, full))  # right up: +z_D
    assert m.target_D(pad(rx=1.0, lt=1.0, rt=1.0), R) is None  # unmapped axes do nothing
    x, y, z = m.target_D(pad(ly=-0.575, lx=0.1), R)
    assert (x, y, z) == pytest.approx((0.5 * full, 0.0, 0.0))  # lx inside the dead zone


def test_centred_sticks_disconnect_and_deadman_let_go() -> None:
    m = GamepadMapping()
    assert m.target_D(pad(), R) is None
    assert m.target_D(pad(lx=0.14, ly=-0.14, ry=0.1), R) is None  # all within the dead zone
    moved = pad(ly=-1.0)
    assert m.target_D(GamepadState("pad", moved.axes, connected=False), R) is None
    held = GamepadMapping(deadman_button=5)
    assert held.target_D(moved, R) is None
    pressed = GamepadState("pad", moved.axes, buttons=1 << 5)
    assert held.target_D(pressed, R) == pytest.approx((held.deflection * R, 0.0, 0.0))


def test_targets_are_clamped_to_the_deflection() -> None:
    m = GamepadMapping(deflection=1.0)
    events, _ = decode_events(js(0, -32768, JS_EVENT_AXIS, 1) + js(0, -32768, JS_EVENT_AXIS, 4))
    x, _, z = m.target_D(apply_events(pad(), events), R)
    assert x == z == R  # −32768 is one count past full deflection: still R, never more


def test_mapping_is_configurable_and_validated() -> None:
    generic = GamepadMapping(z=AxisBinding(3, -1.0), dead_zone=0.0, deflection=0.5)
    assert generic.target_D(pad(rx=-0.5), R) == pytest.approx((0.0, 0.0, 0.25 * R))
    for bad in ({"dead_zone": 1.0}, {"dead_zone": -0.1}, {"deflection": 0.0}):
        with pytest.raises(ValueError):
            GamepadMapping(**bad)
    with pytest.raises(ValueError):
        GamepadMapping(deadman_button=-1)
    with pytest.raises(ValueError):
        AxisBinding(0, 2.0)


def test_only_armed_axes_drive_the_target() -> None:
    m = GamepadMapping()
    full = m.deflection * R
    held = pad(ly=-1.0, ry=-1.0)  # both sticks over at plug-in
    assert m.centred_axes(held) == frozenset({0})  # lx centred, ly and ry not
    assert m.target_D(held, R, armed=m.centred_axes(held)) is None
    assert m.target_D(held, R, armed={1}) == pytest.approx((full, 0.0, 0.0))
    assert m.target_D(held, R) == pytest.approx((full, 0.0, full))  # no latch: every axis


def test_layouts_put_the_right_stick_where_the_drivers_do() -> None:
    full = GamepadMapping().deflection * R
    xpad, generic = GAMEPAD_LAYOUTS["xpad"], GAMEPAD_LAYOUTS["generic"]
    up_on_4, up_on_3 = pad(ry=-1.0), GamepadState("pad", (0.0, 0.0, 0.0, -1.0))
    assert xpad.target_D(up_on_4, R) == pytest.approx((0.0, 0.0, full))
    assert xpad.target_D(up_on_3, R) is None  # axis 3 is RX under xpad
    assert generic.target_D(up_on_3, R) == pytest.approx((0.0, 0.0, full))
