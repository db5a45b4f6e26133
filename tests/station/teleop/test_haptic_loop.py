"""The servo loop's logic on the mock device (explicit time), its pacer and period statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.messages import Command, Estimate, FlightMode
from haptics.force_shaping import ForceLimits
from haptics.mock import MockDevice, MockParams
from station.teleop.force_cue import ForceCueParams
from station.teleop.haptic_loop import (
    HapticLoop,
    HapticLoopConfig,
    HapticLoopError,
    Pacer,
)
from station.teleop.passivity import PassivityParams
from station.teleop.passivity_mode import PassivityMode

DT = 1e-3
ALPHA = math.radians(45.0)


def _device(**kwargs) -> MockDevice:
    dev = MockDevice(MockParams(limits=ForceLimits(ramp_time_s=0.0), **kwargs))
    dev.open()
    dev.enable_force(True, 0.0)
    return dev


def _run(loop: HapticLoop, t0: float, seconds: float, each=None):
    out = None
    for k in range(round(seconds / DT)):
        t = t0 + k * DT
        if each is not None:
            each(t)
        out = loop.step(t)
    return out


def test_before_the_camera_is_described_the_loop_commands_nothing_and_renders_no_cue() -> None:
    dev = _device()
    dev.set_hand_target((0.04, 0.0, 0.0))
    dev.set_buttons(1)
    sent: list[Command] = []
    loop = HapticLoop(dev, HapticLoopConfig(), sent.append)
    out = _run(loop, 0.0, 1.0)
    assert dev.position_D[0] > 0.03  # the hand pushed the handle away ...
    assert sent and all(c.v_des == (0.0, 0.0, 0.0) and c.yaw_rate == 0.0 for c in sent)
    assert out.state.force == (0.0, 0.0, 0.0) and out.deadman  # ... held, and nothing followed
    loop.set_config(HapticLoopConfig(alpha_rad=ALPHA))  # the drone's camera_info arrived
    out = _run(loop, 1.0, 0.1)
    assert out.command.v_des[0] > 0.1 and out.state.force[0] < 0.0


def test_held_handle_settles_where_hand_and_centring_spring_balance() -> None:
    dev = _device()
    dev.set_hand_target((0.03, 0.0, 0.0))
    dev.set_buttons(1)
    sent: list[Command] = []
    loop = HapticLoop(dev, HapticLoopConfig(alpha_rad=ALPHA), sent.append)
    out = _run(loop, 0.0, 3.0)
    # 200 N/m · (0.03 − p) = 20 N/m · p  →  p = 6 / 220 m (no estimate: no mismatch term)
    p = 6.0 / 220.0
    assert out.state.position[0] == pytest.approx(p, rel=1e-4)
    assert out.state.force[0] == pytest.approx(-20.0 * p, rel=1e-3)
    forward = 10.0 * (p - 0.005)
    assert sent[-1].v_des == pytest.approx(
        (forward * math.cos(ALPHA), forward * math.sin(ALPHA), 0.0), rel=1e-3
    )
    # commands go to the link at 100 Hz, not at the servo rate
    assert len(sent) == pytest.approx(300, abs=1)


def test_released_deadman_sends_zero_commands_and_keeps_centring() -> None:
    dev = _device()
    dev.set_hand_target((0.03, 0.0, 0.0))
    dev.set_buttons(0)
    sent: list[Command] = []
    loop = HapticLoop(dev, HapticLoopConfig(alpha_rad=ALPHA), sent.append)
    loop.update_estimate(Estimate(t=0.0, v=(-1.0, 0.0, 0.0)), 0.0)
    out = _run(loop, 0.0, 1.0, each=lambda t: loop.update_estimate(Estimate(t=t), t))
    assert not out.deadman
    assert all(c.v_des == (0.0, 0.0, 0.0) and c.yaw_rate == 0.0 for c in sent)
    assert out.cue.mismatch == (0.0, 0.0, 0.0)
    assert out.state.force[0] == pytest.approx(-20.0 * out.state.position[0], abs=1e-3)


def test_mismatch_fades_when_the_estimate_stops_arriving() -> None:
    dev = _device()
    dev.set_hand_target((0.035, 0.0, 0.0))
    dev.set_buttons(1)
    loop = HapticLoop(dev, HapticLoopConfig(alpha_rad=ALPHA))
    _run(loop, 0.0, 2.0)
    loop.update_estimate(Estimate(t=2.0), 2.0)  # the drone is at rest: full mismatch
    weights = {}
    for k in range(300):
        t = 2.0 + k * DT
        weights[k] = loop.step(t).cue.weight
    assert weights[50] == 1.0 and weights[99] == 1.0
    assert weights[150] == pytest.approx(0.5, abs=0.02)
    assert weights[200] == 0.0 and weights[299] == 0.0


def test_no_pull_on_the_handle_during_the_autonomous_take_off_and_landing() -> None:
    # The hand holds the handle 35 mm away (dead-man held) while the vehicle climbs (take-off),
    # then flies at rest, then descends (landing): the mismatch term pulls only while FLYING.
    dev = _device()
    dev.set_hand_target((0.035, 0.0, 0.0))
    dev.set_buttons(1)
    loop = HapticLoop(dev, HapticLoopConfig(alpha_rad=ALPHA))
    _run(loop, 0.0, 1.0)
    phases = (
        (FlightMode.TAKING_OFF, (0.0, 0.0, -0.5)),
        (FlightMode.FLYING, (0.0, 0.0, 0.0)),
        (FlightMode.LANDING, (0.0, 0.0, 0.4)),
    )
    forces = {}
    for i, (mode, v) in enumerate(phases):
        t0 = 1.0 + i
        loop.update_mode(mode)
        out = _run(loop, t0, 1.0, each=lambda t, v=v: loop.update_estimate(Estimate(t=t, v=v), t))
        forces[mode] = out
    for mode in (FlightMode.TAKING_OFF, FlightMode.LANDING):
        out = forces[mode]
        assert out.cue.mismatch == (0.0, 0.0, 0.0)
        assert out.state.force == pytest.approx((-20.0 * out.state.position[0], 0.0, 0.0), abs=1e-3)
    flying = forces[FlightMode.FLYING]
    assert flying.cue.weight == 1.0
    assert flying.state.force[0] < -20.0 * flying.state.position[0] - 1.0  # pulled back


def test_force_is_saturated_at_the_device_limit_keeping_its_direction() -> None:
    dev = _device()
    dev.set_hand_target((0.06, 0.0, 0.06))
    dev.set_buttons(1)
    cfg = HapticLoopConfig(alpha_rad=ALPHA, cue=ForceCueParams(k_e_N_per_m=2000.0))
    loop = HapticLoop(dev, cfg)
    dev.reset((0.06, 0.0, 0.06))
    loop.update_estimate(Estimate(t=0.0), 0.0)
    out = loop.step(0.0)
    f = np.asarray(out.state.force)
    assert np.linalg.norm(out.cue.total) > 12.0
    assert np.linalg.norm(f) == pytest.approx(12.0)
    np.testing.assert_allclose(f / 12.0, np.asarray(out.cue.total) / np.linalg.norm(out.cue.total))


def test_closed_loop_push_back_while_the_drone_accelerates() -> None:
    # A first-order vehicle v̇ = (c − v)/τ: the cue pushes back while v lags c and
    # vanishes (to the centring spring) once the vehicle has caught up.
    dev = _device()
    dev.set_hand_target((0.04, 0.0, 0.0))
    dev.set_buttons(1)
    sent: list[Command] = []
    loop = HapticLoop(dev, HapticLoopConfig(alpha_rad=ALPHA), sent.append)
    v = np.zeros(3)
    tau = 0.3
    mismatch_x, lag = [], []
    for k in range(4000):
        t = k * DT
        out = loop.step(t)
        c = np.asarray(out.command.v_des)
        v += DT * (c - v) / tau
        if k % 33 == 0:  # 30 Hz estimate
            loop.update_estimate(Estimate(t=t, v=tuple(v)), t)
        mismatch_x.append(out.cue.mismatch[0])
        lag.append(float(np.dot(c - v, (math.cos(ALPHA), math.sin(ALPHA), 0.0))))
    mismatch_x, lag = np.asarray(mismatch_x), np.asarray(lag)
    accelerating = slice(100, 600)
    assert np.all(mismatch_x[accelerating] < -0.3)  # pushed back toward the operator
    assert np.all(lag[accelerating] > 0.0)  # the vehicle is slower than commanded
    assert abs(mismatch_x[-1]) < 0.05
    # the vehicle ends up flying along the camera heading α
    assert math.atan2(v[1], v[0]) == pytest.approx(ALPHA, abs=1e-6)
    assert np.linalg.norm(v) > 0.15


def test_config_is_validated() -> None:
    for kwargs in (
        {"rate_hz": 5.0},
        {"command_rate_hz": 2000.0},
        {"spin_s": 2e-3},
        {"deadman_button": 40},
        {"alpha_rad": math.nan},
    ):
        with pytest.raises(HapticLoopError):
            HapticLoopConfig(**kwargs)


class FakeClock:
    """A clock that only sleep() and each reading (cost 10 µs) advance."""

    def __init__(self) -> None:
        self.now = 0.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        self.now += 1e-5
        return self.now

    def sleep(self, s: float) -> None:
        self.sleeps.append(s)
        self.now += s


def test_pacer_wakes_at_the_deadlines_after_a_short_spin() -> None:
    clock = FakeClock()
    pacer = Pacer(1e-3, 2e-4, clock=clock, sleep=clock.sleep)
    t0 = pacer.wait()
    wakes = [pacer.wait() for _ in range(50)]
    for k, w in enumerate(wakes, start=1):
        assert t0 + k * 1e-3 <= w < t0 + k * 1e-3 + 2e-5
    assert all(0.0 < s <= 1e-3 - 2e-4 for s in clock.sleeps)
    assert pacer.overruns == 0


def test_pacer_restarts_its_grid_after_a_stall_instead_of_bursting() -> None:
    clock = FakeClock()
    pacer = Pacer(1e-3, 2e-4, clock=clock, sleep=clock.sleep)
    pacer.wait()
    pacer.wait()
    clock.now += 0.01  # a 10 ms stall
    stalled = pacer.wait()
    nxt = pacer.wait()
    assert pacer.overruns == 1
    assert nxt - stalled == pytest.approx(1e-3, abs=3e-5)


@pytest.mark.parametrize("mode", [PassivityMode.OBSERVER, PassivityMode.TANK])
def test_the_passivity_layer_stops_a_cue_that_would_drive_the_handle(mode) -> None:
    """An estimate says the drone flies 0.6 m/s forward while the handle is centred (a late
    estimate after a release): the plain cue pulls the handle on by itself, giving the hand
    energy; the passive one gives at most its budget (a static pull is still felt: the layer
    limits energy, not force)."""

    def run(mode: PassivityMode) -> tuple[float, HapticLoop]:
        dev = _device()
        dev.set_hand_target((0.0, 0.0, 0.0))
        dev.set_buttons(1)
        config = HapticLoopConfig(alpha_rad=ALPHA, passivity=PassivityParams(mode=mode))
        loop = HapticLoop(dev, config)
        fast = (0.6 * math.cos(ALPHA), 0.6 * math.sin(ALPHA), 0.0)
        _run(loop, 0.0, 1.0, each=lambda t: loop.update_estimate(Estimate(t=t, v=fast), t))
        return dev.position_D[0], loop

    plain_x, plain = run(PassivityMode.OFF)
    passive_x, passive = run(mode)
    assert plain_x > 0.015  # pulled ≈ 20 mm forward against the hand
    assert plain.passivity_state().delivered_J > 0.02
    assert passive_x <= plain_x + 1e-3
    state = passive.passivity_state()
    assert state.active is mode and state.dissipated_J > 0.0
    budget = 0.05 + passive._passive.filled_J if mode is PassivityMode.TANK else 0.0
    assert state.delivered_J <= budget + 1e-9
    assert state.delivered_J < plain.passivity_state().delivered_J


def test_auto_passivity_follows_the_measured_round_trip() -> None:
    loop = HapticLoop(_device(), HapticLoopConfig(alpha_rad=ALPHA))
    assert loop.passivity_state().active is PassivityMode.OFF
    loop.on_round_trip(0.3)
    assert loop.passivity_state().active is PassivityMode.TANK
