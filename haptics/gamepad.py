"""A gamepad on the Linux joystick API (joydev, ``/dev/input/js*``) as the trainee's hand.

The kernel's joydev interface (``linux/joystick.h``) delivers 8-byte records, native endian::

    struct js_event { __u32 time; /* ms */  __s16 value; __u8 type; __u8 number; };

``type`` is :data:`JS_EVENT_BUTTON` (value 0/1) or :data:`JS_EVENT_AXIS` (value −32767..32767),
or-ed with :data:`JS_EVENT_INIT` for the synthetic events that report the initial state right
after ``open``. The ioctls are built with the kernel's generic ``_IOC`` layout (x86-64, arm64,
riscv; ``dir << 30 | size << 16 | type << 8 | nr``, ``_IOC_READ`` = 2):

=====================  ======================================  ==============
``JSIOCGAXES``         ``_IOR('j', 0x11, __u8)``               ``0x80016a11``
``JSIOCGBUTTONS``      ``_IOR('j', 0x12, __u8)``               ``0x80016a12``
``JSIOCGNAME(128)``    ``_IOC(_IOC_READ, 'j', 0x13, 128)``     ``0x80806a13``
=====================  ======================================  ==============

Pieces: :func:`decode_events` and :func:`apply_events` (pure), :class:`GamepadState`,
:class:`GamepadReader` (non-blocking reader on a path; a disconnect is a state change),
:func:`find_gamepads`, :func:`check_joystick` (validation at the CLI edge) and the pure
:class:`GamepadMapping` from stick deflections to a hand target in the device frame D
(x away from the operator, y to the operator's left, z up; docs/mapping.md). What the
buttons do is the station's business (``station.window.gamepad_buttons``).
"""

from __future__ import annotations

import dataclasses
import errno
import math
import os
import re
import struct
from collections.abc import Collection, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from haptics.errors import HapticsError
from haptics.vectors import Vec3

JS_EVENT_BUTTON = 0x01
"""``type`` bit of a button press (value 1) or release (value 0)."""
JS_EVENT_AXIS = 0x02
"""``type`` bit of an axis move (value −32767..32767)."""
JS_EVENT_INIT = 0x80
"""``type`` bit of the synthetic initial-state events sent on open."""
AXIS_MAX = 32767
"""Full deflection of an axis (the driver may also report −32768)."""

EVENT = struct.Struct("=IhBB")
"""``struct js_event``: u32 time [ms], s16 value, u8 type, u8 number; native byte order."""
EVENT_SIZE = EVENT.size

_IOC_READ = 2
_IOC_NRSHIFT, _IOC_TYPESHIFT, _IOC_SIZESHIFT, _IOC_DIRSHIFT = 0, 8, 16, 30


def ioc(direction: int, type_char: str, nr: int, size: int) -> int:
    """The kernel's ``_IOC(dir, type, nr, size)`` (generic layout, see the module docstring)."""
    return (
        direction << _IOC_DIRSHIFT
        | size << _IOC_SIZESHIFT
        | ord(type_char) << _IOC_TYPESHIFT
        | nr << _IOC_NRSHIFT
    )


JSIOCGAXES = ioc(_IOC_READ, "j", 0x11, 1)
"""Number of axes (one ``__u8``)."""
JSIOCGBUTTONS = ioc(_IOC_READ, "j", 0x12, 1)
"""Number of buttons (one ``__u8``)."""
NAME_LENGTH = 128
"""Buffer length used with :func:`jsiocgname`."""


def jsiocgname(length: int) -> int:
    """``JSIOCGNAME(len)``: the device name into a buffer of ``length`` bytes."""
    return ioc(_IOC_READ, "j", 0x13, length)


JOYSTICK_DIR = Path("/dev/input")
"""Where joydev creates its ``js<N>`` nodes."""
_JS_NAME = re.compile(r"js(\d+)")


class GamepadError(HapticsError):
    """A gamepad cannot be opened or read (the message says why and how to fix it)."""


class NotAJoystickError(GamepadError):
    """The path opened but does not answer the joystick ioctls (not a joydev node)."""


class JsEvent(NamedTuple):
    """One decoded ``struct js_event``."""

    time_ms: int
    value: int
    type: int
    number: int


def decode_events(data: bytes) -> tuple[list[JsEvent], bytes]:
    """Split ``data`` into whole events and the incomplete tail (kept for the next read)."""
    whole = len(data) - len(data) % EVENT_SIZE
    events = [JsEvent._make(fields) for fields in EVENT.iter_unpack(data[:whole])]
    return events, data[whole:]


@dataclass(frozen=True)
class GamepadState:
    """What a gamepad reports.

    name      : device name (``JSIOCGNAME``; the file name for a stand-in without the ioctls).
    axes      : axis positions normalised to −1..1 (raw / 32767, −32768 clipped to −1).
    buttons   : button bit mask (bit i = button i pressed).
    n_axes    : number of axes (``JSIOCGAXES``, or grown from the events seen).
    n_buttons : number of buttons (``JSIOCGBUTTONS``, or grown from the events seen).
    connected : False once the device went away (unplugged: ENODEV; a stand-in's writer: EOF).
    time_ms   : driver time stamp of the last event applied [ms] (wraps at 2³²).
    """

    name: str
    axes: tuple[float, ...] = ()
    buttons: int = 0
    n_axes: int = 0
    n_buttons: int = 0
    connected: bool = True
    time_ms: int = 0

    def axis(self, number: int) -> float:
        """Axis ``number`` in −1..1; 0 for an axis the device does not have."""
        return self.axes[number] if 0 <= number < len(self.axes) else 0.0

    def button(self, number: int) -> bool:
        """True while button ``number`` is pressed."""
        return bool(self.buttons >> number & 1)


def apply_events(state: GamepadState, events: Iterable[JsEvent]) -> GamepadState:
    """The state after ``events`` (initial-state events count like the others)."""
    axes = list(state.axes)
    buttons, n_buttons, time_ms = state.buttons, state.n_buttons, state.time_ms
    for event in events:
        kind = event.type & ~JS_EVENT_INIT
        if kind == JS_EVENT_AXIS:
            if event.number >= len(axes):
                axes.extend([0.0] * (event.number + 1 - len(axes)))
            axes[event.number] = max(-1.0, event.value / AXIS_MAX)
        elif kind == JS_EVENT_BUTTON:
            bit = 1 << event.number
            buttons = buttons | bit if event.value else buttons & ~bit
            n_buttons = max(n_buttons, event.number + 1)
        else:
            continue
        time_ms = event.time_ms
    return dataclasses.replace(
        state,
        axes=tuple(axes),
        buttons=buttons,
        n_axes=max(state.n_axes, len(axes)),
        n_buttons=n_buttons,
        time_ms=time_ms,
    )


@dataclass(frozen=True)
class GamepadInfo:
    """What the joystick ioctls say about a device."""

    name: str
    n_axes: int
    n_buttons: int


def _open_error(path: Path, exc: OSError) -> GamepadError:
    if isinstance(exc, FileNotFoundError):
        why = "no such device (is the pad plugged in and the joydev module loaded?)"
    elif isinstance(exc, PermissionError):
        why = "permission denied (add your user to the group 'input', then log in again)"
    else:
        why = exc.strerror or str(exc)
    return GamepadError(f"cannot open {path}: {why}")


def _query_info(fd: int) -> GamepadInfo | None:
    """The ioctls' answers; None when the file does not know them (ENOTTY, EINVAL)."""
    import fcntl  # POSIX only: imported where used

    try:
        n_axes = fcntl.ioctl(fd, JSIOCGAXES, b"\0")[0]
        n_buttons = fcntl.ioctl(fd, JSIOCGBUTTONS, b"\0")[0]
        raw = fcntl.ioctl(fd, jsiocgname(NAME_LENGTH), bytes(NAME_LENGTH))
    except OSError as exc:
        if exc.errno in (errno.ENOTTY, errno.EINVAL):
            return None
        raise
    name = raw.split(b"\0", 1)[0].decode("utf-8", errors="replace")
    return GamepadInfo(name, n_axes, n_buttons)


def check_joystick(path: str | os.PathLike[str]) -> GamepadInfo:
    """Open ``path``, ask the joystick ioctls, close; raise :class:`GamepadError` (missing,
    no permission) or :class:`NotAJoystickError` with a one-line reason."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise _open_error(path, exc) from exc
    try:
        info = _query_info(fd)
    except OSError as exc:
        raise _open_error(path, exc) from exc
    finally:
        os.close(fd)
    if info is None:
        raise NotAJoystickError(
            f"{path} is not a joystick device (expected a joydev node such as /dev/input/js0)"
        )
    return info


def find_gamepads(directory: str | os.PathLike[str] = JOYSTICK_DIR) -> list[Path]:
    """The ``js<N>`` entries of ``directory``, by N; empty when the directory is missing."""
    try:
        names = os.listdir(directory)
    except OSError:
        return []
    found = [(int(m.group(1)), n) for n in names if (m := _JS_NAME.fullmatch(n))]
    return [Path(directory) / n for _, n in sorted(found)]


class GamepadReader:
    """Non-blocking reader of one joystick path (a joydev node, or a FIFO fed with js_event
    records, which lacks the ioctls: the name is then the file name and the counts grow from
    the events).

    :meth:`open` raises :class:`GamepadError`; :meth:`poll` never raises: it drains whatever is
    available (partial records are kept until complete) and a disconnect (ENODEV, EOF, any read
    error) closes the file and returns a state with ``connected`` False.
    """

    READ_SIZE = 64 * EVENT_SIZE

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._fd: int | None = None
        self._tail = b""
        self._state = GamepadState(self.path.name, connected=False)

    @property
    def state(self) -> GamepadState:
        """The latest state (``connected`` False before :meth:`open` and after a disconnect)."""
        return self._state

    @property
    def is_open(self) -> bool:
        return self._fd is not None

    def open(self) -> GamepadState:
        """Open the path, read the ioctls and the initial-state events."""
        self.close()
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_NONBLOCK)
        except OSError as exc:
            raise _open_error(self.path, exc) from exc
        try:
            info = _query_info(fd)
        except OSError as exc:
            os.close(fd)
            raise _open_error(self.path, exc) from exc
        if info is None:
            info = GamepadInfo(self.path.name, 0, 0)
        self._fd, self._tail = fd, b""
        self._state = GamepadState(
            info.name, (0.0,) * info.n_axes, 0, info.n_axes, info.n_buttons, connected=True
        )
        return self.poll()

    def poll(self) -> GamepadState:
        """Apply every event available now; never blocks, never raises."""
        fd = self._fd
        if fd is None:
            return self._state
        events: list[JsEvent] = []
        lost = False
        while True:
            try:
                chunk = os.read(fd, self.READ_SIZE)
            except BlockingIOError:
                break
            except OSError:
                lost = True
                break
            if not chunk:
                lost = True
                break
            new, self._tail = decode_events(self._tail + chunk)
            events += new
            if len(chunk) < self.READ_SIZE:
                break
        if events:
            self._state = apply_events(self._state, events)
        if lost:
            self.close()
        return self._state

    def close(self) -> None:
        """Close the file (the state keeps its last values with ``connected`` False)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        self._state = dataclasses.replace(self._state, connected=False)

    def __enter__(self) -> GamepadReader:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def shape_axis(value: float, dead_zone: float) -> float:
    """Dead zone, rescaled so the output is continuous: 0 for ``|value| ≤ dead_zone``, then
    linear from 0 at the zone's edge to ±1 at full deflection (``value`` clipped to −1..1)."""
    a = min(abs(value), 1.0)
    if a <= dead_zone:
        return 0.0
    return math.copysign((a - dead_zone) / (1.0 - dead_zone), value)


@dataclass(frozen=True)
class AxisBinding:
    """A joystick axis (``number``) and the ``sign`` (+1/−1) of the D axis it drives for a
    positive raw value."""

    number: int
    sign: float

    def __post_init__(self) -> None:
        if self.number < 0 or self.sign not in (1.0, -1.0):
            raise ValueError(f"AxisBinding needs number >= 0 and sign ±1, got {self}")


@dataclass(frozen=True)
class GamepadMapping:
    """Stick deflections → hand target in D [m]. Defaults: an Xbox-style pad under xpad (axes
    0 LX right +, 1 LY down +, 2 LT, 3 RX, 4 RY down +, 5 RT). What the buttons do is the
    station's (``station.window.gamepad_buttons``).

    x              : push the left stick away (LY < 0) → +x_D, away from the operator.
    y              : left stick to the left (LX < 0) → +y_D, to the operator's left.
    z              : right stick up (RY < 0) → +z_D, up. Under hid-generic the right stick's y
                     is often axis 3: ``AxisBinding(3, -1.0)``.
    dead_zone      : per axis, fraction of full deflection ignored around centre (rescaled).
    deflection     : full deflection, as a fraction of the workspace radius.
    deadman_button : button that must be held for a target (None: no such button).
    """

    x: AxisBinding = AxisBinding(1, -1.0)
    y: AxisBinding = AxisBinding(0, -1.0)
    z: AxisBinding = AxisBinding(4, -1.0)
    dead_zone: float = 0.15
    deflection: float = 0.8
    deadman_button: int | None = None

    def __post_init__(self) -> None:
        if not 0.0 <= self.dead_zone < 1.0:
            raise ValueError(f"GamepadMapping.dead_zone must be in [0, 1), got {self.dead_zone}")
        if not 0.0 < self.deflection <= 1.0:
            raise ValueError(f"GamepadMapping.deflection must be in (0, 1], got {self.deflection}")
        if self.deadman_button is not None and self.deadman_button < 0:
            raise ValueError(
                f"GamepadMapping.deadman_button must be >= 0 or None, got {self.deadman_button}"
            )

    def centred_axes(self, state: GamepadState) -> frozenset[int]:
        """The mapped axes now inside the dead zone."""
        bindings = (self.x, self.y, self.z)
        return frozenset(b.number for b in bindings if abs(state.axis(b.number)) <= self.dead_zone)

    def target_D(
        self, state: GamepadState, radius_m: float, armed: Collection[int] | None = None
    ) -> Vec3 | None:
        """The hand target [m, D], each component within ``deflection · radius_m``; None (let
        go) when every mapped axis is inside the dead zone, the dead-man button is released,
        or the pad is disconnected. With ``armed``, an axis outside it counts as centred: the
        caller arms an axis once it has been seen centred (:meth:`centred_axes`), so a stick
        held over at plug-in or a trigger resting at −1 on a mapped axis commands nothing."""
        if not state.connected:
            return None
        if self.deadman_button is not None and not state.button(self.deadman_button):
            return None
        scale = self.deflection * radius_m
        x, y, z = (
            b.sign * shape_axis(state.axis(b.number), self.dead_zone) * scale
            if armed is None or b.number in armed
            else 0.0
            for b in (self.x, self.y, self.z)
        )
        if x == 0.0 and y == 0.0 and z == 0.0:
            return None
        return (x, y, z)


GAMEPAD_LAYOUTS: dict[str, GamepadMapping] = {
    "xpad": GamepadMapping(),
    "generic": GamepadMapping(z=AxisBinding(3, -1.0)),
}
"""Axis layouts by name: ``xpad`` (Xbox-style pads, axes 0 LX, 1 LY, 2 LT, 3 RX, 4 RY, 5 RT)
and ``generic`` (many ``hid-generic`` pads: the right stick on ``ABS_Z``/``ABS_RZ``, i.e. axes
2 RX and 3 RY)."""
