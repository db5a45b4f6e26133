"""The omega.6 driver against the simulated SDK (manual clock: deterministic)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from haptics import omega
from haptics.device import HandleState
from haptics.dhd import DHD_ERROR_DEVICE_IN_USE, UDEV_RULE, DhdLibrary, load_library
from haptics.errors import (
    DeviceDisconnectedError,
    DeviceInUseError,
    DeviceNotFoundError,
    DevicePermissionError,
    DeviceStateError,
    UnsupportedDeviceError,
)
from haptics.force_shaping import ForceLimits
from haptics.omega import OmegaConfig, OmegaDevice

DT = 1e-3


def _loop(dev: OmegaDevice, hooks: Any, f_D: tuple[float, float, float], t: float, seconds: float):
    """Servo loop at 1 kHz on the fake's manual clock; returns (last state, end time)."""
    state = dev.read(t)
    for _ in range(round(seconds / DT)):
        hooks.advance(DT)
        t += DT
        state = dev.read(t)
        dev.set_force(f_D, t)
    return state, t


def test_open_configures_the_device(sdk: DhdLibrary, hooks: Any) -> None:
    dev = OmegaDevice(OmegaConfig(limits=ForceLimits(max_force_N=8.0)), library=sdk)
    dev.open()
    flags = hooks.flags()
    assert flags["open"] and flags["gravity"] and not flags["force"]
    assert hooks.getMaxForceRaw() == 8.0  # the limit is in the device too (dhdSetMaxForce)
    assert dev.identity.name == "omega.6" and dev.identity.system_type == 34
    assert dev.identity.sdk_version == (3, 17, 0, 9999)
    assert dev.capabilities.device_force_limit and dev.capabilities.max_force_N == 8.0
    dev.enable_force(True, 0.0)
    flags = hooks.flags()
    assert flags["force"] and not flags["brakes"]
    dev.close()
    assert not hooks.flags()["open"]


def test_default_construction_loads_through_the_environment(fake_env: Path, hooks: Any) -> None:
    with OmegaDevice() as dev:
        assert dev.library is not None and dev.library.path == str(fake_env)
        assert dev.com_freq_kHz() == 4.0


def test_positions_velocities_and_forces_convert_between_sdk_and_D(sdk, hooks: Any) -> None:
    hooks.setPosition(0.01, 0.02, 0.03)  # toward the operator, to the right, up
    with OmegaDevice(OmegaConfig(limits=ForceLimits(ramp_time_s=0.0)), library=sdk) as dev:
        state = dev.read(0.0)
        assert isinstance(state, HandleState)
        assert state.position == pytest.approx((-0.01, -0.02, 0.03))
        dev.enable_force(True, 0.0)
        sent = dev.set_force((1.0, 2.0, 3.0), 0.0)  # away, left, up in D
        assert sent == (1.0, 2.0, 3.0)
        assert hooks.commanded_force() == pytest.approx((-1.0, -2.0, 3.0))
        assert dev.read(0.0).force == (1.0, 2.0, 3.0)
        hooks.setHand(0.0, 0.0, 0.0, 0.0)
        hooks.advance(0.01)
        v_SDK = hooks.state()[1]
        assert dev.read(0.01).velocity == pytest.approx((-v_SDK[0], -v_SDK[1], v_SDK[2]))


def test_rest_position_is_the_origin_of_D(sdk: DhdLibrary, hooks: Any) -> None:
    hooks.setPosition(0.005, 0.0, -0.01)
    with OmegaDevice(OmegaConfig(p_rest_SDK=(0.005, 0.0, -0.01)), library=sdk) as dev:
        assert dev.read(0.0).position == pytest.approx((0.0, 0.0, 0.0))


def test_force_ramps_in_and_is_limited_in_software(sdk: DhdLibrary, hooks: Any) -> None:
    with OmegaDevice(OmegaConfig(limits=ForceLimits(12.0, 0.5)), library=sdk) as dev:
        assert dev.set_force((4.0, 0.0, 0.0), 0.0) == (0.0, 0.0, 0.0)  # forces not enabled
        dev.enable_force(True, 1.0)
        assert dev.set_force((4.0, 0.0, 0.0), 1.25) == pytest.approx((2.0, 0.0, 0.0))
        assert hooks.commanded_force() == pytest.approx((-2.0, 0.0, 0.0))
        sent = dev.set_force((30.0, 40.0, 0.0), 2.0)
        assert math.hypot(*sent) == pytest.approx(12.0)
        assert math.hypot(*hooks.commanded_force()) == pytest.approx(12.0)


def test_old_sdk_limits_in_software_only(
    monkeypatch: pytest.MonkeyPatch, fake_lib_paths: tuple[Path, Path], old_hooks: Any
) -> None:
    monkeypatch.setenv("HAPTELEOP_DHD_LIBRARY", str(fake_lib_paths[1]))
    config = OmegaConfig(limits=ForceLimits(max_force_N=5.0, ramp_time_s=0.0))
    with OmegaDevice(config, library=load_library()) as dev:
        assert not dev.capabilities.device_force_limit
        assert old_hooks.getMaxForceRaw() == 12.0  # device limit untouched
        dev.enable_force(True, 0.0)
        dev.set_force((0.0, 0.0, 20.0), 0.0)
        assert old_hooks.commanded_force() == pytest.approx((0.0, 0.0, 5.0))


def test_close_sends_zero_force_and_stops(sdk: DhdLibrary, hooks: Any) -> None:
    dev = OmegaDevice(OmegaConfig(limits=ForceLimits(ramp_time_s=0.0)), library=sdk)
    dev.open()
    dev.enable_force(True, 0.0)
    dev.set_force((3.0, 0.0, 0.0), 0.0)
    calls = hooks.getForceCalls()
    dev.close()
    assert hooks.getForceCalls() == calls + 1
    assert hooks.commanded_force() == (0.0, 0.0, 0.0)
    flags = hooks.flags()
    assert not flags["open"] and not flags["force"] and flags["brakes"]
    dev.close()  # twice is fine
    with pytest.raises(DeviceStateError):
        dev.read(0.0)


def test_an_exception_in_the_loop_closes_the_device(sdk: DhdLibrary, hooks: Any) -> None:
    with pytest.raises(RuntimeError), OmegaDevice(library=sdk) as dev:
        dev.enable_force(True, 0.0)
        raise RuntimeError("operator code failed")
    assert not hooks.flags()["open"]


def test_disconnect_during_the_loop_raises_and_closes(sdk: DhdLibrary, hooks: Any) -> None:
    dev = OmegaDevice(library=sdk)
    dev.open()
    dev.enable_force(True, 0.0)
    _loop(dev, hooks, (0.0, 0.0, 0.0), 0.0, 0.01)
    hooks.disconnect()
    with pytest.raises(DeviceDisconnectedError, match="cable"):
        dev.read(0.02)
    assert not dev.is_open


def test_wrong_device_type_is_refused_and_closed(sdk: DhdLibrary, hooks: Any) -> None:
    hooks.setSystemType(63)  # delta.3
    with pytest.raises(UnsupportedDeviceError, match=r"delta\.3 \(SDK type 63\), not an omega\.6"):
        OmegaDevice(library=sdk).open()
    assert not hooks.flags()["open"]


def test_no_device_and_device_in_use(
    monkeypatch: pytest.MonkeyPatch, sdk: DhdLibrary, hooks: Any
) -> None:
    monkeypatch.setattr(omega, "force_dimension_usb_devices", lambda: [])
    hooks.setDeviceCount(0)
    with pytest.raises(DeviceNotFoundError, match="switched on") as info:
        OmegaDevice(library=sdk).open()
    assert not isinstance(info.value, DevicePermissionError)
    hooks.setDeviceCount(1)
    hooks.setOpenError(DHD_ERROR_DEVICE_IN_USE)
    with pytest.raises(DeviceInUseError, match="another program"):
        OmegaDevice(library=sdk).open()


def test_device_on_usb_but_not_openable_is_a_permission_problem(
    monkeypatch: pytest.MonkeyPatch, sdk: DhdLibrary, hooks: Any
) -> None:
    monkeypatch.setattr(omega, "force_dimension_usb_devices", lambda: [Path("/sys/bus/usb/1-4")])
    hooks.setDeviceCount(0)
    with pytest.raises(DevicePermissionError) as info:
        OmegaDevice(library=sdk).open()
    assert UDEV_RULE in str(info.value) and "1-4" in str(info.value)


def test_gravity_compensation_holds_only_while_forces_are_sent(sdk: DhdLibrary, hooks: Any):
    with OmegaDevice(library=sdk) as dev:
        dev.enable_force(True, 0.0)
        state, t = _loop(dev, hooks, (0.0, 0.0, 0.0), 0.0, 0.3)
        assert abs(state.position[2]) < 1e-9  # weight compensated, handle floats
        hooks.advance(0.3)  # the loop stalls: no force command for 0.3 s
        assert dev.read(t + 0.3).position[2] < -0.02


def test_rendered_force_pushes_against_the_hand(sdk: DhdLibrary, hooks: Any) -> None:
    k_hand = 200.0
    hooks.setHand(0.0, 0.0, 0.0, k_hand)  # the operator's hand holds the handle at rest
    with OmegaDevice(library=sdk) as dev:
        dev.enable_force(True, 0.0)
        state, _ = _loop(dev, hooks, (2.0, 0.0, 0.0), 0.0, 2.0)
    # static equilibrium: F = k_hand * x, in D (+x away from the operator)
    assert state.position[0] == pytest.approx(2.0 / k_hand, rel=1e-3)
    assert hooks.state()[0][0] == pytest.approx(-2.0 / k_hand, rel=1e-3)


def test_identity_needs_an_open_device_and_index_is_checked() -> None:
    with pytest.raises(DeviceStateError):
        _ = OmegaDevice(library=None).identity
    with pytest.raises(ValueError):
        OmegaConfig(index=128)
