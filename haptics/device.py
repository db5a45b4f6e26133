"""The one interface every haptic device implements (omega.6, mock), in the device frame D.

Usage, in a servo loop of period ≈ 1 ms (times ``t`` [s] from the caller's clock)::

    with device:                       # open(); close() on exit, error or Ctrl-C
        device.enable_force(True, t)   # forces ramp in over ForceLimits.ramp_time_s
        while running:
            state = device.read(t)     # HandleState: position [m], velocity [m/s] in D
                                       # (read_unchecked: the same as a tuple, for the loop)
            device.set_force(f_D, t)   # every cycle, even zero (gravity compensation)

Forces pass through :class:`haptics.force_shaping.ForceShaper` (software norm limit and
ramp-in) before the subclass writes them; ``read`` reports the force actually sent.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import StrEnum
from types import TracebackType

import numpy as np

from haptics.errors import DeviceStateError
from haptics.force_shaping import ZERO, ForceLimits, ForceShaper, Vec3


@dataclass(frozen=True)
class HandleState:
    """What :meth:`HapticDevice.read` reports at time ``t`` [s] (the caller's clock), in D:
    handle ``position`` [m], ``velocity`` [m/s], the last ``force`` sent [N] and the ``buttons``
    bit mask (bit i = button i pressed). The device package's own type: the station turns it
    into the link's ``HapticState`` message (same field names)."""

    t: float
    position: Vec3
    velocity: Vec3
    force: Vec3
    buttons: int


class DeviceKind(StrEnum):
    """Which implementation is behind :class:`HapticDevice`."""

    OMEGA = "omega"
    MOCK = "mock"


@dataclass(frozen=True)
class DeviceIdentity:
    """What a device says it is.

    name         : device name (``dhdGetSystemName`` for the omega.6).
    system_type  : SDK device type (34 omega.6 right-handed, 36 left-handed); None for the mock.
    sdk_version  : (major, minor, release, revision) of the SDK; None for the mock.
    library_path : the SDK library loaded; None for the mock.
    """

    kind: DeviceKind
    name: str
    system_type: int | None = None
    sdk_version: tuple[int, int, int, int] | None = None
    library_path: str | None = None


@dataclass(frozen=True)
class DeviceCapabilities:
    """Physical limits of a device.

    max_force_N              : continuous force limit [N].
    workspace_radius_m       : radius of the translational workspace around the rest position [m].
    max_stiffness_N_per_m    : highest stable rendered stiffness [N/m].
    max_damping_Ns_per_m     : highest stable rendered damping [N·s/m].
    device_force_limit       : True when the limit is also enforced inside the device
                               (``dhdSetMaxForce``, SDK 3.10+), not only in software.
    """

    max_force_N: float
    workspace_radius_m: float
    max_stiffness_N_per_m: float
    max_damping_Ns_per_m: float
    device_force_limit: bool = False


OMEGA6_CAPABILITIES = DeviceCapabilities(
    max_force_N=12.0,  # Force Dimension omega.6 datasheet, continuous
    workspace_radius_m=0.075,  # ∅ ≈ 160 × 110 mm, recalled (docs/references.md [R-OMEGA6])
    max_stiffness_N_per_m=5000.0,
    max_damping_Ns_per_m=30.0,
)
"""Datasheet figures of the omega.6 (docs/haptics.md; sources: docs/references.md [R-OMEGA6])."""


class HapticDevice(ABC):
    """A 3-DoF force-feedback handle seen in the device frame D (see :mod:`haptics.frames`)."""

    def __init__(self, limits: ForceLimits) -> None:
        self._shaper = ForceShaper(limits)
        self._is_open = False

    # -- subclass hooks ------------------------------------------------------------------
    @abstractmethod
    def _open(self) -> None:
        """Connect and configure the device; raise a :class:`HapticsError` on failure."""

    @abstractmethod
    def _close(self) -> None:
        """Zero force, stop and disconnect; must not raise for an already broken device."""

    @abstractmethod
    def _read(self, t: float) -> tuple[Vec3, Vec3, int]:
        """(position [m, D], velocity [m/s, D], button bit mask) at time ``t`` [s]."""

    @abstractmethod
    def _write_enable(self, on: bool) -> None:
        """Switch the motors on or off."""

    @abstractmethod
    def _write_force(self, f_D: Vec3) -> None:
        """Send the (already limited) force ``f_D`` [N, D]."""

    @property
    @abstractmethod
    def identity(self) -> DeviceIdentity:
        """Name, type and SDK of the open device."""

    @property
    @abstractmethod
    def capabilities(self) -> DeviceCapabilities:
        """Force, workspace and rendering limits."""

    # -- public interface ----------------------------------------------------------------
    @property
    def is_open(self) -> bool:
        """True between a successful :meth:`open` and :meth:`close`."""
        return self._is_open

    @property
    def force_enabled(self) -> bool:
        """True while forces are enabled (the ramp may still be running)."""
        return self._shaper.enabled

    @property
    def limits(self) -> ForceLimits:
        """The software force limit and ramp-in."""
        return self._shaper.limits

    def open(self) -> None:
        """Connect to the device, forces disabled. Raises a :class:`HapticsError` subclass."""
        if self._is_open:
            return
        self._shaper.disable()
        self._shaper.shape(ZERO, 0.0)  # compiles (or loads) the shaper's kernel before a loop
        self._open()
        self._is_open = True

    def close(self) -> None:
        """Zero force, stop, disconnect. Safe to call twice or after an error."""
        if not self._is_open:
            return
        self._is_open = False
        self._shaper.disable()
        self._close()

    def read(self, t: float) -> HandleState:
        """Handle state at time ``t`` [s]: position, velocity in D, last force sent, buttons."""
        self._require_open()
        p_D, v_D, buttons = self._read(t)
        return HandleState(
            t=t, position=p_D, velocity=v_D, force=self._shaper.sent, buttons=buttons
        )

    def read_unchecked(self, t: float) -> tuple[Vec3, Vec3, int]:
        """(position [m, D], velocity [m/s, D], buttons) at time ``t`` [s]: :meth:`read`
        without the open check and without building a :class:`HandleState`, for the servo
        loop, which runs only between :meth:`open` and :meth:`close`."""
        return self._read(t)

    def enable_force(self, on: bool, t: float) -> None:
        """Enable (ramping in from time ``t`` [s]) or disable the forces."""
        self._require_open()
        if on:
            self._write_enable(True)
            self._shaper.enable(t)
        else:
            self._shaper.disable()
            self._write_force(ZERO)
            self._write_enable(False)

    def set_force(self, f_D: Vec3, t: float) -> Vec3:
        """Send ``f_D`` [N, D] after the limit and ramp; returns the force sent [N, D].

        Call it every cycle, with zero when there is nothing to render: the omega.6 applies
        gravity compensation only when a force command arrives.
        """
        self._require_open()
        f = self._shaper.shape(f_D, t)
        self._write_force(f)
        return f

    @property
    def shaper_state(self) -> np.ndarray:
        """The force shaper's state (:attr:`haptics.force_shaping.ForceShaper.state`: enable
        time, force sent, limit, ramp), for a compiled loop that shapes and renders in one call
        on the mock (:attr:`haptics.mock.MockDevice.state`); a device behind an SDK is written
        through :meth:`set_force` only."""
        return self._shaper.state

    def __enter__(self) -> HapticDevice:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _require_open(self) -> None:
        if not self._is_open:
            raise DeviceStateError(f"{type(self).__name__} is not open: call open() first")
