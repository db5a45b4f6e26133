"""ctypes binding to the Force Dimension SDK (``libdhd``), and the loader that finds it.

Importing this module never needs the SDK; :func:`load_library` finds and loads it:

1. ``HAPTELEOP_DHD_LIBRARY``: the path of the shared library itself (``libdhd.so.3``; the
   regulation library ``libdrd.so.3`` also works, it exports every dhd symbol). No fallback
   when it is set: a wrong path is an error.
2. ``FDSDK``: the SDK root; looked up in ``lib/release/lin-x86_64-gcc/``, ``lib/`` (Linux) or
   ``bin/`` (Windows, ``dhd64.dll``).
3. The system: :data:`SYSTEM_DIRS`, then the dynamic linker's path (``ctypes.util.find_library``).

Every symbol used is declared with ``argtypes`` and ``restype``. The SDK headers are C++ with
default arguments (``char ID = -1``): through ctypes the ID is always passed, as ``c_byte``
(−1 = the default device). Status-returning calls get an ``errcheck``: −1 raises a
:class:`~haptics.errors.DhdError` subclass built from the thread's last error
(``dhdErrorGetLast`` / ``dhdErrorGetLastStr``); 0, 1 (``DHD_TIMEGUARD``) and 2
(``DHD_MOTOR_SATURATED``) are successes. ``dhdSetMaxForce``, ``dhdGetMaxForce`` and
``dhdCheckControllerMemory`` (SDK 3.10+) are optional: :meth:`DhdLibrary.has` tells.

A :class:`DhdLibrary` reuses its out-parameter buffers: use one per thread.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from ctypes import POINTER, byref, c_byte, c_char_p, c_double, c_int, c_ubyte, c_uint
from pathlib import Path
from typing import Any

from haptics.errors import (
    DeviceDisconnectedError,
    DeviceInUseError,
    DeviceNotFoundError,
    DhdError,
    MissingSymbolError,
    SdkNotFoundError,
)

ENV_LIBRARY = "HAPTELEOP_DHD_LIBRARY"
"""Environment variable: path of ``libdhd.so.3`` (or ``dhd64.dll``) itself."""
ENV_SDK_ROOT = "FDSDK"
"""Environment variable: root of the unpacked Force Dimension SDK."""

DEFAULT_ID = -1
"""Device ID meaning "the default (last opened) device"."""

DHD_TIMEGUARD = 1
DHD_MOTOR_SATURATED = 2
DHD_DEVICE_OMEGA6 = 34
"""omega.6 right-handed (``DHD_DEVICE_OMEGA33`` in older headers)."""
DHD_DEVICE_OMEGA6_LEFT = 36
"""omega.6 left-handed (``DHD_DEVICE_OMEGA33_LEFT``)."""

# Error numbers of the ``dhd_errors`` enum.
DHD_ERROR_COM = 2
DHD_ERROR_NO_DRIVER_FOUND = 4
DHD_ERROR_NO_DEVICE_FOUND = 5
DHD_ERROR_TIMEOUT = 7
DHD_ERROR_DEVICE_NOT_READY = 12
DHD_ERROR_DEVICE_IN_USE = 20

UDEV_RULE = 'SUBSYSTEM=="usb", ATTRS{idVendor}=="1451", MODE="0666"'
"""udev rule giving non-root users access to Force Dimension devices (USB vendor 0x1451)."""

UDEV_HINT = (
    "check that the device is switched on and plugged in; as a non-root user on Linux, "
    f"install the udev rule {UDEV_RULE} in /etc/udev/rules.d/99-forcedimension.rules, then "
    "'sudo udevadm control --reload' and replug (docs/haptics.md)"
)

_ERRORS: dict[int, tuple[type[DhdError], str]] = {
    DHD_ERROR_COM: (DeviceDisconnectedError, "the device stopped answering: check cable and power"),
    DHD_ERROR_TIMEOUT: (
        DeviceDisconnectedError,
        "the device stopped answering: check cable and power",
    ),
    DHD_ERROR_NO_DRIVER_FOUND: (
        DeviceNotFoundError,
        "the SDK found no USB driver: install libusb-1.0 (apt-get install libusb-1.0-0)",
    ),
    DHD_ERROR_NO_DEVICE_FOUND: (DeviceNotFoundError, UDEV_HINT),
    DHD_ERROR_DEVICE_IN_USE: (
        DeviceInUseError,
        "another program has the device open: close it (another hapteleop, an SDK demo)",
    ),
    DHD_ERROR_DEVICE_NOT_READY: (
        DhdError,
        "the device is not ready: power-cycle it and let it finish its start-up",
    ),
}

if sys.platform == "win32":
    LIBRARY_NAMES: tuple[str, ...] = ("dhd64.dll",)
    SDK_SUBDIRS: tuple[str, ...] = ("bin", "lib")
    SYSTEM_DIRS: tuple[Path, ...] = ()
else:
    LIBRARY_NAMES = ("libdhd.so.3", "libdhd.so")
    SDK_SUBDIRS = ("lib/release/lin-x86_64-gcc", "lib")
    SYSTEM_DIRS = (Path("/usr/local/lib"), Path("/usr/lib/x86_64-linux-gnu"), Path("/usr/lib"))

Vec3 = tuple[float, float, float]
_P_DOUBLE = POINTER(c_double)
_P_INT = POINTER(c_int)

# (name, restype, argtypes, check): "status" raises on -1, "string" on NULL, "" returns as is.
_Signature = tuple[str, Any, tuple[Any, ...], str]
_REQUIRED: tuple[_Signature, ...] = (
    ("dhdGetSDKVersion", None, (_P_INT, _P_INT, _P_INT, _P_INT), ""),
    ("dhdErrorGetLast", c_int, (), ""),
    ("dhdErrorGetLastStr", c_char_p, (), ""),
    ("dhdErrorGetStr", c_char_p, (c_int,), ""),
    ("dhdGetDeviceCount", c_int, (), "status"),
    ("dhdOpen", c_int, (), "status"),
    ("dhdOpenID", c_int, (c_byte,), "status"),
    ("dhdClose", c_int, (c_byte,), "status"),
    ("dhdStop", c_int, (c_byte,), "status"),
    ("dhdGetSystemType", c_int, (c_byte,), "status"),
    ("dhdGetSystemName", c_char_p, (c_byte,), "string"),
    ("dhdGetComFreq", c_double, (c_byte,), ""),
    ("dhdGetTime", c_double, (), ""),
    ("dhdGetPosition", c_int, (_P_DOUBLE, _P_DOUBLE, _P_DOUBLE, c_byte), "status"),
    ("dhdGetLinearVelocity", c_int, (_P_DOUBLE, _P_DOUBLE, _P_DOUBLE, c_byte), "status"),
    ("dhdGetButton", c_int, (c_int, c_byte), "status"),
    ("dhdGetButtonMask", c_uint, (c_byte,), ""),
    ("dhdSetForce", c_int, (c_double, c_double, c_double, c_byte), "status"),
    ("dhdGetForce", c_int, (_P_DOUBLE, _P_DOUBLE, _P_DOUBLE, c_byte), "status"),
    ("dhdEnableForce", c_int, (c_ubyte, c_byte), "status"),
    ("dhdSetGravityCompensation", c_int, (c_int, c_byte), "status"),
    ("dhdSetBrakes", c_int, (c_int, c_byte), "status"),
)
_OPTIONAL: tuple[_Signature, ...] = (
    ("dhdSetMaxForce", c_int, (c_double, c_byte), "status"),
    ("dhdGetMaxForce", c_double, (c_byte,), ""),
    ("dhdCheckControllerMemory", c_int, (c_byte,), "status"),
)


def library_candidates(
    environ: Mapping[str, str], system_dirs: Sequence[Path] = SYSTEM_DIRS
) -> list[Path]:
    """Paths tried, in order, when ``HAPTELEOP_DHD_LIBRARY`` is not set."""
    dirs: list[Path] = []
    root = environ.get(ENV_SDK_ROOT)
    if root:
        dirs += [Path(root) / sub for sub in SDK_SUBDIRS]
    dirs += list(system_dirs)
    return [d / name for d in dirs for name in LIBRARY_NAMES]


def find_library(
    environ: Mapping[str, str] | None = None,
    system_dirs: Sequence[Path] = SYSTEM_DIRS,
    use_linker_path: bool = True,
) -> str:
    """Path (or linker name) of the SDK library, following the order in the module docstring.

    Raises :class:`SdkNotFoundError` saying where it looked and how to point at the SDK.
    """
    env = os.environ if environ is None else environ
    explicit = env.get(ENV_LIBRARY)
    if explicit:
        if not Path(explicit).is_file():
            raise SdkNotFoundError(
                f"{ENV_LIBRARY}={explicit} is not a file: set it to the path of "
                f"{LIBRARY_NAMES[0]} (e.g. $FDSDK/{SDK_SUBDIRS[0]}/{LIBRARY_NAMES[0]})"
            )
        return explicit
    candidates = library_candidates(env, system_dirs)
    for path in candidates:
        if path.is_file():
            return str(path)
    if use_linker_path:
        name = ctypes.util.find_library("dhd")
        if name:
            return name
    looked = ", ".join(str(p.parent) for p in candidates[:: len(LIBRARY_NAMES)])
    raise SdkNotFoundError(
        "Force Dimension SDK not found (looked in "
        f"{looked or 'no directory'} and the linker path): set {ENV_LIBRARY} to the path of "
        f"{LIBRARY_NAMES[0]}, or {ENV_SDK_ROOT} to the SDK root; or use --device mock"
    )


def load_library(path: str | os.PathLike[str] | None = None) -> DhdLibrary:
    """Load the SDK from ``path`` or from :func:`find_library`; raises :class:`SdkNotFoundError`."""
    target = str(path) if path is not None else find_library()
    try:
        cdll = ctypes.CDLL(target)
    except OSError as exc:
        hint = " (the SDK needs libusb-1.0: apt-get install libusb-1.0-0)"
        message = f"cannot load the Force Dimension SDK {target}: {exc}"
        raise SdkNotFoundError(message + hint if "libusb" in str(exc) else message) from exc
    return DhdLibrary(cdll, target)


class DhdLibrary:
    """The loaded SDK: typed wrappers of the dhd calls, in the SDK frame and SI units.

    Parameters
    ----------
    cdll : the loaded shared library.
    path : where it came from (reported by ``device-info``).
    """

    def __init__(self, cdll: ctypes.CDLL, path: str) -> None:
        self.path = path
        self._cdll = cdll
        missing = [name for name, *_ in _REQUIRED if not hasattr(cdll, name)]
        if missing:
            raise SdkNotFoundError(
                f"{path} is not a Force Dimension SDK library (missing {', '.join(missing)})"
            )
        self._f: dict[str, Any] = {}
        for signature in _REQUIRED:
            self._declare(*signature)
        for signature in _OPTIONAL:
            if hasattr(cdll, signature[0]):
                self._declare(*signature)
        self._x, self._y, self._z = c_double(), c_double(), c_double()
        self._out = (byref(self._x), byref(self._y), byref(self._z))
        f = self._f
        self._get_position = f["dhdGetPosition"]
        self._get_velocity = f["dhdGetLinearVelocity"]
        self._set_force = f["dhdSetForce"]
        self._get_button_mask = f["dhdGetButtonMask"]

    def _declare(self, name: str, restype: Any, argtypes: tuple[Any, ...], check: str) -> None:
        func = getattr(self._cdll, name)
        func.restype = restype
        func.argtypes = list(argtypes)
        if check == "status":
            func.errcheck = self._check_status
        elif check == "string":
            func.errcheck = self._check_string
        self._f[name] = func

    def _check_status(self, result: int, func: Callable[..., Any], args: tuple[Any, ...]) -> int:
        if result < 0:
            raise self.last_error(func.__name__)
        return result

    def _check_string(self, result: bytes | None, func: Callable[..., Any], args: Any) -> str:
        if result is None:
            raise self.last_error(func.__name__)
        return result.decode(errors="replace")

    def last_error(self, function: str) -> DhdError:
        """The typed exception for the calling thread's last SDK error after ``function`` failed."""
        code = int(self._f["dhdErrorGetLast"]())
        raw = self._f["dhdErrorGetLastStr"]()
        message = raw.decode(errors="replace") if raw else "unknown error"
        cls, hint = _ERRORS.get(code, (DhdError, ""))
        return cls(function, code, message, hint)

    def has(self, name: str) -> bool:
        """True when the SDK exports ``name`` (for the optional 3.10+ symbols)."""
        return name in self._f

    def _optional(self, name: str) -> Any:
        try:
            return self._f[name]
        except KeyError:
            message = f"{name} needs Force Dimension SDK 3.10+ ({self.path})"
            raise MissingSymbolError(message) from None

    # -- library ---------------------------------------------------------------------------
    def sdk_version(self) -> tuple[int, int, int, int]:
        """(major, minor, release, revision) of the SDK (``dhdGetSDKVersion``)."""
        v = [c_int() for _ in range(4)]
        self._f["dhdGetSDKVersion"](*(byref(c) for c in v))
        return (v[0].value, v[1].value, v[2].value, v[3].value)

    def error_string(self, code: int) -> str:
        """The SDK's text for an error number (``dhdErrorGetStr``)."""
        raw = self._f["dhdErrorGetStr"](code)
        return raw.decode(errors="replace") if raw else ""

    def time(self) -> float:
        """The SDK's clock [s] (``dhdGetTime``)."""
        return float(self._f["dhdGetTime"]())

    def device_count(self) -> int:
        """Number of devices connected (``dhdGetDeviceCount``)."""
        return int(self._f["dhdGetDeviceCount"]())

    def open(self, index: int = DEFAULT_ID) -> int:
        """Open the first device (``index`` −1: ``dhdOpen``) or device ``index``; returns its ID."""
        if index < 0:
            return int(self._f["dhdOpen"]())
        return int(self._f["dhdOpenID"](index))

    # -- device ----------------------------------------------------------------------------
    def close(self, ID: int = DEFAULT_ID) -> None:
        """``dhdClose``."""
        self._f["dhdClose"](ID)

    def stop(self, ID: int = DEFAULT_ID) -> None:
        """``dhdStop``: forces off, brakes on."""
        self._f["dhdStop"](ID)

    def system_type(self, ID: int = DEFAULT_ID) -> int:
        """``dhdGetSystemType`` (34/36: omega.6 right/left-handed)."""
        return int(self._f["dhdGetSystemType"](ID))

    def system_name(self, ID: int = DEFAULT_ID) -> str:
        """``dhdGetSystemName``."""
        return str(self._f["dhdGetSystemName"](ID))

    def com_freq_kHz(self, ID: int = DEFAULT_ID) -> float:
        """Communication refresh rate [kHz] (``dhdGetComFreq``)."""
        return float(self._f["dhdGetComFreq"](ID))

    def check_controller_memory(self, ID: int = DEFAULT_ID) -> None:
        """``dhdCheckControllerMemory`` (3.10+): raises if the controller memory is corrupt."""
        self._optional("dhdCheckControllerMemory")(ID)

    def enable_force(self, on: bool, ID: int = DEFAULT_ID) -> None:
        """``dhdEnableForce``."""
        self._f["dhdEnableForce"](1 if on else 0, ID)

    def set_gravity_compensation(self, on: bool, ID: int = DEFAULT_ID) -> None:
        """``dhdSetGravityCompensation``."""
        self._f["dhdSetGravityCompensation"](1 if on else 0, ID)

    def set_brakes(self, on: bool, ID: int = DEFAULT_ID) -> None:
        """``dhdSetBrakes``."""
        self._f["dhdSetBrakes"](1 if on else 0, ID)

    def set_max_force(self, max_force_N: float, ID: int = DEFAULT_ID) -> None:
        """``dhdSetMaxForce`` [N] (3.10+)."""
        self._optional("dhdSetMaxForce")(max_force_N, ID)

    def max_force(self, ID: int = DEFAULT_ID) -> float:
        """``dhdGetMaxForce`` [N] (3.10+; negative: no limit)."""
        return float(self._optional("dhdGetMaxForce")(ID))

    def button(self, index: int, ID: int = DEFAULT_ID) -> bool:
        """``dhdGetButton``: state of button ``index``."""
        return bool(self._f["dhdGetButton"](index, ID))

    def button_mask(self, ID: int = DEFAULT_ID) -> int:
        """``dhdGetButtonMask``: bit i = button i pressed."""
        return int(self._get_button_mask(ID))

    def position(self, ID: int = DEFAULT_ID) -> Vec3:
        """Handle position [m] in the SDK frame (``dhdGetPosition``)."""
        self._get_position(*self._out, ID)
        return (self._x.value, self._y.value, self._z.value)

    def linear_velocity(self, ID: int = DEFAULT_ID) -> Vec3:
        """Handle velocity [m/s] in the SDK frame (``dhdGetLinearVelocity``)."""
        self._get_velocity(*self._out, ID)
        return (self._x.value, self._y.value, self._z.value)

    def force(self, ID: int = DEFAULT_ID) -> Vec3:
        """Force applied [N] in the SDK frame (``dhdGetForce``)."""
        self._f["dhdGetForce"](*self._out, ID)
        return (self._x.value, self._y.value, self._z.value)

    def set_force(self, fx: float, fy: float, fz: float, ID: int = DEFAULT_ID) -> int:
        """``dhdSetForce`` [N, SDK frame]; returns 0, ``DHD_TIMEGUARD`` or ``DHD_MOTOR_SATURATED``.

        A saturated force (2) is a success: the device applied its maximum.
        """
        return int(self._set_force(fx, fy, fz, ID))
