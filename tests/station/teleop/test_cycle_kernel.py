"""The compiled servo cycle (station.teleop.cycle_kernel) against an independent reference:
the paper's eq. 6–10 and the force cue of §3.3 written out here in plain Python, the
software limit and ramp-in; the mock's compiled cycle against the same mock read and written
through the generic device path; and the kernels compiled before the first cycle."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drone_link.messages import Estimate, FlightMode, Health
from drone_link.vehicle.description import default_vehicle
from haptics.device import DeviceCapabilities, DeviceIdentity, DeviceKind, HapticDevice
from haptics.force_shaping import ForceLimits, Vec3
from haptics.mock import MockDevice
from station.experiment import demo_hand
from station.teleop.cycle_kernel import ROW_CMD, ROW_F, ROW_P, ROW_SIZE
from station.teleop.force_cue import ForceCueParams
from station.teleop.haptic_loop import HapticLoop, HapticLoopConfig
from station.teleop.mapping import MappingParams, command_from_device
from station.teleop.passivity import PassivityParams
from station.teleop.passivity_mode import PassivityMode

REPO = Path(__file__).resolve().parents[3]
RAMP = ForceLimits(max_force_N=12.0, ramp_time_s=0.5)
OFF = PassivityParams(mode=PassivityMode.OFF)


def _deadband(x: float, d: float) -> float:
    return math.copysign(max(abs(x) - d, 0.0), x)


def _clip(x: float, limit: float) -> float:
    return min(max(x, -limit), limit)


def eq_6_to_10(p: Vec3, alpha: float, m: MappingParams) -> tuple[Vec3, float]:
    """The paper's eq. 6–10 with the per-axis deadband and the limits, as docs/mapping.md
    states them."""
    forward = _clip(m.k_v * _deadband(p[0], m.deadband_m), m.v_forward_max)
    v_z = _clip(-m.k_v * _deadband(p[2], m.deadband_m), m.v_vertical_max)
    yaw = _clip(-m.k_psi * _deadband(p[1], m.deadband_m), m.yaw_rate_max)
    return (forward * math.cos(alpha), forward * math.sin(alpha), v_z), yaw


def reference_force(
    p: Vec3,
    v: Vec3,
    deadman: bool,
    estimate: Estimate | None,
    age_s: float,
    mode: FlightMode | None,
    alpha: float,
    cfg: HapticLoopConfig,
    t: float,
    t_enable: float,
) -> tuple[Vec3, tuple[Vec3, float]]:
    """(the force sent [N], the command): f = K_p p + K_d ṗ − w K_e M⁺(c − ĉ), saturated at
    12 N, ramped in over 0.5 s from ``t_enable``."""
    m, cue = cfg.mapping, cfg.cue
    c_v, c_r = eq_6_to_10(p, alpha, m) if deadman else ((0.0, 0.0, 0.0), 0.0)
    f = [cue.k_p_N_per_m * p[k] + cue.k_d_Ns_per_m * v[k] for k in range(3)]
    flying = mode is None or mode is FlightMode.FLYING
    if deadman and flying and estimate is not None and estimate.health is not Health.FAILED:
        if age_s <= cue.fade_start_s:
            w = 1.0
        elif age_s >= cue.stale_after_s:
            w = 0.0
        else:
            w = 1.0 - (age_s - cue.fade_start_s) / (cue.stale_after_s - cue.fade_start_s)
        e = [c_v[k] - estimate.v[k] for k in range(3)]
        e_r = c_r - estimate.omega[2]
        m_plus = (
            (e[0] * math.cos(alpha) + e[1] * math.sin(alpha)) / m.k_v,
            -e_r / m.k_psi,
            -e[2] / m.k_v,
        )
        f = [f[k] - w * cue.k_e_N_per_m * m_plus[k] for k in range(3)]
    norm = math.sqrt(sum(x * x for x in f))
    scale = (1.0 if norm <= 12.0 else 12.0 / norm) * min(1.0, max(0.0, (t - t_enable) / 0.5))
    return (f[0] * scale, f[1] * scale, f[2] * scale), (c_v, c_r)


class HeldHandle(HapticDevice):
    """A device whose handle is where the test puts it (the generic, SDK-like path)."""

    def __init__(self) -> None:
        super().__init__(RAMP)
        self.reading: tuple[Vec3, Vec3, int] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0)
        self.written: Vec3 | None = None

    identity = DeviceIdentity(kind=DeviceKind.OMEGA, name="held handle")
    capabilities = DeviceCapabilities(12.0, 0.075, 5000.0, 30.0)

    def _open(self) -> None:
        pass

    def _close(self) -> None:
        pass

    def _read(self, t: float) -> tuple[Vec3, Vec3, int]:
        return self.reading

    def _write_enable(self, on: bool) -> None:
        pass

    def _write_force(self, f_D: Vec3) -> None:
        self.written = f_D


coordinate = st.floats(-0.1, 0.1)
speed = st.floats(-1.0, 1.0)


@settings(max_examples=300, deadline=None)
@given(
    p=st.tuples(coordinate, coordinate, coordinate),
    v=st.tuples(speed, speed, speed),
    buttons=st.sampled_from([0, 1, 2, 3]),
    alpha=st.floats(-math.pi, math.pi),
    v_exec=st.tuples(speed, speed, speed),
    r_exec=speed,
    age=st.floats(0.0, 0.3),
    health=st.sampled_from([None, Health.OK, Health.DEGRADED, Health.FAILED]),
    mode=st.sampled_from([None, FlightMode.FLYING, FlightMode.TAKING_OFF, FlightMode.LANDING]),
    deadband=st.floats(0.0, 0.02),
    k_e=st.floats(0.0, 400.0),
)
def test_one_cycle_is_the_papers_command_and_cue(
    p, v, buttons, alpha, v_exec, r_exec, age, health, mode, deadband, k_e
) -> None:
    cfg = HapticLoopConfig(
        alpha_rad=alpha,
        mapping=MappingParams(deadband_m=deadband),
        cue=ForceCueParams(k_e_N_per_m=k_e),
        passivity=OFF,
    )
    device = HeldHandle()
    device.open()
    t, t_enable = 10.0, 9.8
    device.enable_force(True, t_enable)
    loop = HapticLoop(device, cfg)
    estimate = None
    if health is not None:
        estimate = Estimate(t=0.0, v=v_exec, omega=(0.0, 0.0, r_exec), health=health)
        loop.update_estimate(estimate, t - age)
    if mode is not None:
        loop.update_mode(mode)
    device.reading = (p, v, buttons)
    out = loop.step(t)
    deadman = bool(buttons & 1)
    f_ref, (c_v, c_r) = reference_force(p, v, deadman, estimate, age, mode, alpha, cfg, t, t_enable)
    np.testing.assert_allclose(out.command.v_des, c_v, rtol=1e-12, atol=1e-15)
    assert out.command.yaw_rate == pytest.approx(c_r, rel=1e-12, abs=1e-15)
    np.testing.assert_allclose(out.state.force, f_ref, rtol=1e-9, atol=1e-12)
    assert device.written == out.state.force  # what the device got is what the row says
    assert out.deadman is deadman and out.sent  # the first cycle is on the command grid


@settings(max_examples=300, deadline=None)
@given(
    p=st.tuples(coordinate, coordinate, coordinate),
    alpha=st.floats(-math.pi, math.pi),
    deadband=st.floats(0.0, 0.02),
)
def test_the_mapping_entry_points_are_eq_6_to_10(p, alpha, deadband) -> None:
    params = MappingParams(deadband_m=deadband)
    v_ref, r_ref = eq_6_to_10(p, alpha, params)
    v, r = command_from_device(np.array(p), alpha, params)
    np.testing.assert_allclose(v, v_ref, rtol=1e-12, atol=1e-15)
    assert r == pytest.approx(r_ref, rel=1e-12, abs=1e-15)
    v_batch, r_batch = command_from_device(np.array([p, p]), alpha, params)
    np.testing.assert_allclose(v_batch, [v_ref, v_ref], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r_batch, [r_ref, r_ref], rtol=1e-12, atol=1e-15)


class ThroughTheInterface(HapticDevice):
    """A mock read and written through the generic device path only (not the mock's kernel)."""

    def __init__(self, mock: MockDevice) -> None:
        super().__init__(mock.params.limits)
        self.mock = mock

    identity = DeviceIdentity(kind=DeviceKind.MOCK, name="mock via the interface")

    @property
    def capabilities(self) -> DeviceCapabilities:
        return self.mock.capabilities

    def _open(self) -> None:
        self.mock.open()

    def _close(self) -> None:
        self.mock.close()

    def _read(self, t: float) -> tuple[Vec3, Vec3, int]:
        return self.mock.read_unchecked(t)

    def _write_enable(self, on: bool) -> None:
        pass

    def _write_force(self, f_D: Vec3) -> None:
        self.mock._write_force(f_D)


@pytest.mark.parametrize("passivity", [PassivityMode.OFF, PassivityMode.OBSERVER])
def test_the_mock_cycle_equals_the_mock_through_the_device_interface(passivity) -> None:
    alpha = default_vehicle().mount.heading_rad
    cfg = HapticLoopConfig(alpha_rad=alpha, passivity=PassivityParams(mode=passivity))
    hand = demo_hand(cfg, alpha)
    fast, slow_mock = MockDevice(), MockDevice()
    slow = ThroughTheInterface(slow_mock)
    loops = []
    for device in (fast, slow):
        device.open()
        device.enable_force(True, 0.0)
        loops.append(HapticLoop(device, cfg))
    loops[0].start_script(hand, 0.0)
    rows = np.zeros((2, 3000, ROW_SIZE))
    for k in range(3000):
        t = 1e-3 * k
        hand.apply(slow_mock, t)  # the Python caller of the same compiled trajectory
        if k % 20 == 0:  # a drone half as fast as commanded, 50 Hz
            c = rows[0, k - 1, ROW_CMD : ROW_CMD + 3] if k else np.zeros(3)
            v = (0.5 * c[0], 0.5 * c[1], 0.5 * c[2])
            for loop in loops:
                loop.update_estimate(Estimate(t=t, v=v), t)
        for i, loop in enumerate(loops):
            loop.step_into(t, rows[i, k])
    np.testing.assert_array_equal(rows[0], rows[1])
    assert np.abs(rows[0, :, ROW_P : ROW_P + 3]).max() > 0.01  # the hand moved the handle
    assert np.abs(rows[0, :, ROW_F : ROW_F + 3]).max() > 0.5  # and forces were rendered


def test_the_kernels_are_compiled_before_the_first_cycle() -> None:
    # A fresh interpreter: the first cycle after the loop is built costs what the others do,
    # not numba's compile or cache load (tens of ms of CPU or more).
    code = """
import time
from haptics.mock import MockDevice
from station.teleop.haptic_loop import HapticLoop, HapticLoopConfig
import numpy as np
from station.teleop.cycle_kernel import ROW_SIZE
device = MockDevice()
device.open()
loop = HapticLoop(device, HapticLoopConfig(alpha_rad=0.5))
row = np.zeros(ROW_SIZE)
costs = []
for k in range(200):
    c0 = time.thread_time()
    loop.step_into(1e-3 * k, row)
    costs.append(time.thread_time() - c0)
print(costs[0], sorted(costs)[100])
"""
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    )
    first_s, median_s = map(float, out.stdout.split())
    assert first_s < 2e-3, (first_s, median_s)
