"""The ctypes binding against the simulated SDK, loaded through HAPTELEOP_DHD_LIBRARY."""

from __future__ import annotations

import threading
from ctypes import c_byte
from pathlib import Path
from typing import Any

import pytest

from haptics import dhd
from haptics.dhd import DHD_MOTOR_SATURATED, DHD_TIMEGUARD, DhdLibrary, load_library
from haptics.errors import (
    DeviceDisconnectedError,
    DeviceInUseError,
    DeviceNotFoundError,
    DhdError,
    MissingSymbolError,
)

NO_ID = {"dhdGetSDKVersion", "dhdErrorGetLast", "dhdErrorGetLastStr", "dhdErrorGetStr",
         "dhdGetDeviceCount", "dhdOpen", "dhdGetTime"}  # fmt: skip


def test_every_symbol_is_declared_and_the_id_is_a_c_byte(sdk: DhdLibrary) -> None:
    for name, restype, argtypes, _ in dhd._REQUIRED + dhd._OPTIONAL:
        func = getattr(sdk._cdll, name)
        assert func.restype is restype, name
        assert func.argtypes == list(argtypes), name
        if name not in NO_ID:
            assert func.argtypes[-1] is c_byte, name


def test_version_open_and_state_in_the_sdk_frame(sdk: DhdLibrary, hooks: Any) -> None:
    assert sdk.sdk_version() == (3, 17, 0, 9999)
    assert sdk.device_count() == 1
    ID = sdk.open()
    assert ID == 0
    assert sdk.system_type(ID) == dhd.DHD_DEVICE_OMEGA6
    assert sdk.system_name(ID) == "omega.6"
    assert sdk.com_freq_kHz(ID) == 4.0
    hooks.setPosition(0.01, -0.02, 0.03)
    assert sdk.position(ID) == (0.01, -0.02, 0.03)
    assert sdk.linear_velocity(ID) == (0.0, 0.0, 0.0)
    hooks.setButtons(0b101)
    assert sdk.button_mask(ID) == 0b101
    assert sdk.button(0, ID) and not sdk.button(1, ID) and sdk.button(2, ID)
    hooks.setManualTime(1, 12.5)
    assert sdk.time() == 12.5
    sdk.close(ID)


def test_timeguard_and_saturation_are_successes(sdk: DhdLibrary, hooks: Any) -> None:
    ID = sdk.open()
    sdk.set_max_force(12.0, ID)
    assert sdk.max_force(ID) == 12.0
    sdk.enable_force(True, ID)
    sdk.set_brakes(False, ID)
    assert sdk.set_force(20.0, 0.0, 0.0, ID) == DHD_MOTOR_SATURATED
    assert sdk.force(ID) == (12.0, 0.0, 0.0)
    hooks.setSuccessCode(DHD_TIMEGUARD)
    assert sdk.set_force(1.0, 0.0, 0.0, ID) == DHD_TIMEGUARD
    assert sdk.position(ID) == (0.0, 0.0, 0.0)


def test_no_device_raises_device_not_found_with_the_sdk_text(sdk: DhdLibrary, hooks: Any):
    hooks.setDeviceCount(0)
    with pytest.raises(DeviceNotFoundError) as info:
        sdk.open()
    assert info.value.code == dhd.DHD_ERROR_NO_DEVICE_FOUND
    assert info.value.function == "dhdOpen"
    assert info.value.sdk_message == "no compatible Force Dimension device found"
    assert "udev" in str(info.value) and dhd.UDEV_RULE in str(info.value)


def test_device_in_use_and_open_errors_are_typed(sdk: DhdLibrary, hooks: Any) -> None:
    sdk.open(0)
    with pytest.raises(DeviceInUseError) as info:
        sdk.open(0)
    assert info.value.code == dhd.DHD_ERROR_DEVICE_IN_USE
    with pytest.raises(DhdError, match="invalid device index"):
        sdk.open(3)


def test_disconnect_raises_on_the_next_call(sdk: DhdLibrary, hooks: Any) -> None:
    ID = sdk.open()
    hooks.disconnect()
    with pytest.raises(DeviceDisconnectedError) as info:
        sdk.position(ID)
    assert info.value.code == dhd.DHD_ERROR_TIMEOUT
    assert "cable" in str(info.value)
    with pytest.raises(DeviceDisconnectedError):
        sdk.set_force(0.0, 0.0, 0.0, ID)


def test_error_strings_and_thread_local_last_error(sdk: DhdLibrary, hooks: Any) -> None:
    assert sdk.error_string(dhd.DHD_ERROR_TIMEOUT) == "timeout: the device did not respond"
    sdk.open()
    hooks.disconnect()

    def fail_elsewhere() -> None:
        with pytest.raises(DeviceDisconnectedError):
            sdk.stop(0)

    thread = threading.Thread(target=fail_elsewhere)
    thread.start()
    thread.join()
    assert sdk.last_error("none").code == 0


def test_old_sdk_lacks_the_optional_symbols(
    monkeypatch: pytest.MonkeyPatch, fake_lib_paths: tuple[Path, Path], old_hooks: Any
) -> None:
    monkeypatch.setenv(dhd.ENV_LIBRARY, str(fake_lib_paths[1]))
    old = load_library()
    assert old.sdk_version() == (3, 9, 1, 0)
    assert not old.has("dhdSetMaxForce") and not old.has("dhdCheckControllerMemory")
    ID = old.open()
    with pytest.raises(MissingSymbolError, match=r"3\.10"):
        old.set_max_force(12.0, ID)
    assert old.position(ID) == (0.0, 0.0, 0.0)
