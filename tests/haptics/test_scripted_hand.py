"""Scripted hand trajectories, and a scripted training scenario on the mock device."""

from __future__ import annotations

import math

import numpy as np
import pytest

from haptics.force_shaping import ForceLimits
from haptics.mock import MockDevice, MockParams
from haptics.scripted_hand import HandWaypoint, Interpolation, ScriptedHand, min_jerk


def test_min_jerk_boundary_conditions_and_symmetry() -> None:
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == 0.5
    taus = np.linspace(0.0, 1.0, 101)
    s = np.array([min_jerk(float(x)) for x in taus])
    ds = np.gradient(s, taus, edge_order=2)
    np.testing.assert_allclose(ds, 30 * taus**2 * (1 - taus) ** 2, atol=2e-3)
    np.testing.assert_allclose(s + s[::-1], 1.0, atol=1e-12)


def test_targets_hold_outside_and_interpolate_inside() -> None:
    wps = [HandWaypoint(1.0, (0.0, 0.0, 0.0)), HandWaypoint(3.0, (0.04, -0.02, 0.0))]
    linear = ScriptedHand(wps, Interpolation.LINEAR)
    smooth = ScriptedHand(wps)
    assert linear.duration == 2.0
    assert linear.target(0.0) == (0.0, 0.0, 0.0)
    assert linear.target(9.0) == (0.04, -0.02, 0.0)
    assert linear.target(2.0) == pytest.approx((0.02, -0.01, 0.0))
    assert smooth.target(1.5)[0] == pytest.approx(0.04 * 0.103515625)


def test_buttons_and_grip_change_at_waypoint_times() -> None:
    hand = ScriptedHand(
        [
            HandWaypoint(0.0, (0.0, 0.0, 0.0)),
            HandWaypoint(1.0, (0.0, 0.0, 0.0), buttons=0b1),
            HandWaypoint(2.0, (0.0, 0.0, 0.0), grip=False),
        ]
    )
    assert hand.buttons(0.999) == 0 and hand.buttons(1.0) == 1 and hand.buttons(2.5) == 0
    assert hand.grip(1.999) and not hand.grip(2.0)
    dev = MockDevice()
    hand.apply(dev, 1.5)
    assert dev.hand_target == (0.0, 0.0, 0.0)
    hand.apply(dev, 2.5)
    assert dev.hand_target is None


@pytest.mark.parametrize(
    "wps",
    [
        [],
        [HandWaypoint(0.0, (0.0, 0.0, 0.0)), HandWaypoint(0.0, (0.01, 0.0, 0.0))],
        [HandWaypoint(0.0, (math.nan, 0.0, 0.0))],
    ],
)
def test_invalid_scripts_are_rejected(wps: list[HandWaypoint]) -> None:
    with pytest.raises(ValueError):
        ScriptedHand(wps)


def test_scenario_hand_pushes_then_releases_and_the_cue_recentres_the_handle() -> None:
    """The trainee pushes 3 cm forward against a centring spring (K_p = −20 N/m,
    docs/references.md [R-HAPTIC-CUE-LAB]), holds, then lets go: the rendered spring brings
    the handle back to rest."""
    k_h, K_p = 200.0, -20.0
    hand = ScriptedHand(
        [
            HandWaypoint(0.0, (0.0, 0.0, 0.0)),
            HandWaypoint(1.0, (0.03, 0.0, 0.0)),
            HandWaypoint(3.0, (0.03, 0.0, 0.0), grip=False),
        ]
    )
    dev = MockDevice(MockParams(hand_stiffness_N_per_m=k_h, limits=ForceLimits(12.0, 0.0)))
    dev.open()
    dev.read(0.0)
    dev.enable_force(True, 0.0)
    x_hold = None
    for t in np.arange(0.0, 6.0, 1e-3):
        t = float(t)
        hand.apply(dev, t)
        state = dev.read(t)
        dev.set_force(tuple(K_p * c for c in state.position), t)
        if x_hold is None and t >= 2.999:
            x_hold = state.position[0]
    assert x_hold == pytest.approx(0.03 * k_h / (k_h - K_p), rel=1e-3)
    assert abs(dev.position_D[0]) < 1e-4
