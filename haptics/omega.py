"""The omega.6 driver: :class:`HapticDevice` over the Force Dimension SDK binding.

``open`` loads the SDK (:func:`haptics.dhd.load_library` unless a library is given), opens the
device, checks its type (34/36: omega.6 right/left-handed), checks the controller memory
(SDK 3.10+), turns gravity compensation on and sets the force limit in the device
(``dhdSetMaxForce``, SDK 3.10+) as well as in software (:class:`ForceLimits`). Enabling forces
releases the brakes and starts the software ramp-in. Forces go out in the D frame converted to
the SDK frame (:mod:`haptics.frames`). ``close`` — and any SDK error or disconnect during
``read``/``set_force`` — sends zero force, stops (forces off, brakes on) and closes.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

from haptics.device import (
    OMEGA6_CAPABILITIES,
    DeviceCapabilities,
    DeviceIdentity,
    DeviceKind,
    HapticDevice,
)
from haptics.dhd import (
    DHD_DEVICE_OMEGA6,
    DHD_DEVICE_OMEGA6_LEFT,
    DHD_ERROR_NO_DEVICE_FOUND,
    UDEV_RULE,
    DhdLibrary,
    load_library,
)
from haptics.errors import (
    DeviceNotFoundError,
    DevicePermissionError,
    DeviceStateError,
    DhdError,
    UnsupportedDeviceError,
)
from haptics.force_shaping import ForceLimits, Vec3
from haptics.frames import position_sdk_to_D, vector_D_to_sdk, vector_sdk_to_D
from haptics.usb import force_dimension_usb_devices


@dataclass(frozen=True)
class OmegaConfig:
    """Configuration of the omega.6 driver.

    index          : device index for ``dhdOpenID`` (−1: the first device, ``dhdOpen``).
    limits         : software force limit [N] (also sent to the device) and ramp-in [s].
    accepted_types : SDK device types accepted (34, 36: omega.6).
    p_rest_SDK     : handle rest position [m, SDK frame] = origin of D.
    """

    index: int = -1
    limits: ForceLimits = field(default_factory=ForceLimits)
    accepted_types: tuple[int, ...] = (DHD_DEVICE_OMEGA6, DHD_DEVICE_OMEGA6_LEFT)
    p_rest_SDK: Vec3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not -1 <= self.index <= 127:
            raise ValueError(f"device index must be -1 (first device) or 0..127, got {self.index}")


class OmegaDevice(HapticDevice):
    """A Force Dimension omega.6 through ``libdhd`` (one thread only: see :class:`DhdLibrary`)."""

    def __init__(self, config: OmegaConfig | None = None, library: DhdLibrary | None = None):
        self.config = config if config is not None else OmegaConfig()
        super().__init__(self.config.limits)
        self._lib = library
        self._id = -1
        self._identity: DeviceIdentity | None = None
        self._capabilities = OMEGA6_CAPABILITIES

    @property
    def library(self) -> DhdLibrary | None:
        """The SDK binding (loaded by :meth:`open` when not given)."""
        return self._lib

    @property
    def identity(self) -> DeviceIdentity:
        if self._identity is None:
            raise DeviceStateError("the omega.6 identity is known once the device is open")
        return self._identity

    @property
    def capabilities(self) -> DeviceCapabilities:
        return self._capabilities

    def com_freq_kHz(self) -> float:
        """Communication rate reported by the SDK [kHz] (``dhdGetComFreq``)."""
        self._require_open()
        return self._lib_checked().com_freq_kHz(self._id)

    def _lib_checked(self) -> DhdLibrary:
        if self._lib is None:
            self._lib = load_library()
        return self._lib

    def _open(self) -> None:
        lib = self._lib_checked()
        if lib.device_count() < 1:
            raise self._not_found(None)
        try:
            self._id = lib.open(self.config.index)
        except DeviceNotFoundError as exc:
            raise self._not_found(exc) from exc
        try:
            self._configure(lib)
        except BaseException:
            self._shutdown(lib)
            raise

    def _configure(self, lib: DhdLibrary) -> None:
        ID = self._id
        system_type = lib.system_type(ID)
        name = lib.system_name(ID)
        if system_type not in self.config.accepted_types:
            raise UnsupportedDeviceError(
                f"the device found is a {name} (SDK type {system_type}), not an omega.6 "
                f"(types {', '.join(map(str, self.config.accepted_types))})"
            )
        if lib.has("dhdCheckControllerMemory"):
            lib.check_controller_memory(ID)
        lib.set_gravity_compensation(True, ID)
        in_device = lib.has("dhdSetMaxForce")
        if in_device:
            lib.set_max_force(self.config.limits.max_force_N, ID)
        lib.set_force(0.0, 0.0, 0.0, ID)
        self._capabilities = DeviceCapabilities(
            max_force_N=min(OMEGA6_CAPABILITIES.max_force_N, self.config.limits.max_force_N),
            workspace_radius_m=OMEGA6_CAPABILITIES.workspace_radius_m,
            max_stiffness_N_per_m=OMEGA6_CAPABILITIES.max_stiffness_N_per_m,
            max_damping_Ns_per_m=OMEGA6_CAPABILITIES.max_damping_Ns_per_m,
            device_force_limit=in_device,
        )
        self._identity = DeviceIdentity(
            kind=DeviceKind.OMEGA,
            name=name,
            system_type=system_type,
            sdk_version=lib.sdk_version(),
            library_path=lib.path,
        )

    @staticmethod
    def _not_found(cause: DeviceNotFoundError | None) -> DeviceNotFoundError:
        usb = force_dimension_usb_devices()
        code, sdk_message = (
            (cause.code, cause.sdk_message)
            if cause
            else (DHD_ERROR_NO_DEVICE_FOUND, "no device found")
        )
        if usb:
            return DevicePermissionError(
                "dhdOpen",
                code,
                sdk_message,
                f"a Force Dimension device is on USB ({usb[0].name}) but cannot be opened: "
                f"permission; install the udev rule {UDEV_RULE} in "
                "/etc/udev/rules.d/99-forcedimension.rules, then 'sudo udevadm control --reload' "
                "and replug",
            )
        if cause is not None:
            return cause
        return DeviceNotFoundError(
            "dhdGetDeviceCount",
            code,
            sdk_message,
            "no Force Dimension device on USB: check that it is switched on and plugged in",
        )

    def _shutdown(self, lib: DhdLibrary) -> None:
        """Zero force, stop, close; errors ignored (the device may be gone)."""
        for step in (
            lambda: lib.set_force(0.0, 0.0, 0.0, self._id),
            lambda: lib.stop(self._id),
            lambda: lib.close(self._id),
        ):
            with contextlib.suppress(DhdError):
                step()

    def _close(self) -> None:
        if self._lib is not None:
            self._shutdown(self._lib)

    def _read(self, t: float) -> tuple[Vec3, Vec3, int]:
        lib = self._lib_checked()
        try:
            p = lib.position(self._id)
            v = lib.linear_velocity(self._id)
            buttons = lib.button_mask(self._id)
        except DhdError:
            self.close()
            raise
        return position_sdk_to_D(*p, self.config.p_rest_SDK), vector_sdk_to_D(*v), buttons

    def _write_enable(self, on: bool) -> None:
        lib = self._lib_checked()
        try:
            lib.enable_force(on, self._id)
            if on:
                lib.set_brakes(False, self._id)
        except DhdError:
            self.close()
            raise

    def _write_force(self, f_D: Vec3) -> None:
        lib = self._lib_checked()
        try:
            lib.set_force(*vector_D_to_sdk(*f_D), self._id)
        except DhdError:
            self.close()
            raise
