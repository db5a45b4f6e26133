"""The energy budget keeps the cue passive: a property over arbitrary force/velocity
sequences, and a delayed spring on a hand-held handle that oscillates without it."""

from __future__ import annotations

import collections
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.teleop.passivity import PassiveCue, PassivityError, PassivityParams
from station.teleop.passivity_mode import PassivityMode

vec = st.tuples(*[st.floats(-20.0, 20.0)] * 3)


@settings(max_examples=200, deadline=None)
@given(
    steps=st.lists(st.tuples(vec, st.tuples(*[st.floats(-0.5, 0.5)] * 3)), max_size=200),
    mode=st.sampled_from([PassivityMode.OBSERVER, PassivityMode.TANK]),
    damper=st.floats(0.0, 2.0),
)
def test_never_more_energy_out_than_in(steps, mode, damper) -> None:
    params = PassivityParams(mode=mode)
    cue = PassiveCue(params)
    dt = 1e-3
    budget = params.initial_J if mode is PassivityMode.TANK else 0.0
    for f, v in steps:
        out = cue.step(f, v, dt, damper_power_W=damper)
        budget += damper * dt if mode is PassivityMode.TANK else 0.0
        fv = sum(a * b for a, b in zip(f, v, strict=True))
        if fv <= 0.0:  # the hand puts energy in: the force is never touched
            assert out == f
        assert cue.state().energy_J >= -1e-12
        assert cue.delivered_J <= budget + 1e-9
    if mode is PassivityMode.TANK:
        assert cue.state().energy_J <= params.cap_J + 1e-12


def test_off_passes_everything_and_counts_it() -> None:
    cue = PassiveCue(PassivityParams(mode=PassivityMode.OFF))
    assert cue.step((1.0, 0.0, 0.0), (0.5, 0.0, 0.0), 0.01) == (1.0, 0.0, 0.0)
    assert cue.delivered_J == pytest.approx(0.005)


def test_auto_follows_the_round_trip_with_hysteresis() -> None:
    cue = PassiveCue(PassivityParams(mode=PassivityMode.AUTO, auto_rtt_s=0.05))
    assert cue.active is PassivityMode.OFF
    cue.on_round_trip(math.nan)
    assert cue.active is PassivityMode.OFF
    cue.on_round_trip(0.2)
    assert cue.active is PassivityMode.TANK
    cue.on_round_trip(0.045)  # within the hysteresis band
    assert cue.active is PassivityMode.TANK
    cue.on_round_trip(0.01)
    assert cue.active is PassivityMode.OFF


def test_bad_params_are_refused() -> None:
    with pytest.raises(PassivityError):
        PassivityParams(initial_J=1.0, cap_J=0.5)
    with pytest.raises(PassivityError):
        PassivityParams(auto_rtt_s=math.nan)
    with pytest.raises(PassivityError):
        PassiveCue(PassivityParams()).set_mode(PassivityMode.AUTO)


def _held_handle_with_a_delayed_spring(mode: PassivityMode, delay_s: float) -> np.ndarray:
    """A 0.2 kg handle held by a hand (k 200 N/m, b 5 N·s/m; the mock's defaults) feels a
    400 N/m spring rendered from a position ``delay_s`` old, released from 20 mm at t = 0.
    Semi-implicit Euler at 1 kHz; returns the position [m] over 6 s."""
    m, k_h, b_h, k, dt = 0.2, 200.0, 5.0, 400.0, 1e-3
    cue = PassiveCue(PassivityParams(mode=mode))
    lag = round(delay_s / dt)
    history = collections.deque([0.02] * (lag + 1), maxlen=lag + 1)
    x, v = 0.02, 0.0
    xs = []
    for _ in range(6000):
        f_spring = -k * history[0]
        f = cue.step((f_spring, 0.0, 0.0), (v, 0.0, 0.0), dt)[0]
        v += dt * (f - k_h * x - b_h * v) / m
        x += dt * v
        history.append(x)
        xs.append(x)
    return np.array(xs)


@pytest.mark.parametrize("mode", [PassivityMode.OBSERVER, PassivityMode.TANK])
def test_a_delayed_spring_oscillates_plain_and_settles_passive(mode: PassivityMode) -> None:
    plain = _held_handle_with_a_delayed_spring(PassivityMode.OFF, 0.3)
    passive = _held_handle_with_a_delayed_spring(mode, 0.3)
    late = slice(4000, 6000)
    # Plain: the delay pumps energy in, the handle swings wider than it started.
    assert np.ptp(plain[late]) > 0.04
    # Passive: it settles (well below the 20 mm it started from).
    assert np.ptp(passive[late]) < 0.005
