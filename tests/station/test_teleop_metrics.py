"""Teleoperation figures from a flight log: the link's round trip, the energy the cue put
into the hand (by term and phase), the handle's ringing after a release (against damped
sines of known frequency and damping)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import FlightLogWriter
from drone_link.messages import HapticState, LinkTiming
from haptics.scripted_hand import HandWaypoint, ScriptedHand
from station.teleop.force_cue import ForceCueParams
from station.teleop_metrics import (
    DECAY_MIN_SWINGS,
    Release,
    releases_of,
    ringing,
    teleop_figures,
)

ZERO3 = (0.0, 0.0, 0.0)


def _damped(
    t: np.ndarray, zeta: float, hz: float, amplitude: float = 0.004, phase: float = 0.7
) -> np.ndarray:
    """A damped (ζ > 0) or growing (ζ < 0) cosine of damped frequency ``hz``."""
    wn = 2 * math.pi * hz / math.sqrt(1 - zeta**2)
    return amplitude * np.exp(-zeta * wn * t) * np.cos(2 * math.pi * hz * t + phase)


def _per_period(zeta: float) -> float:
    """The amplitude ratio over one period of a damped sine (the textbook log decrement)."""
    return math.exp(-2 * math.pi * zeta / math.sqrt(1 - zeta**2))


@pytest.mark.parametrize(("zeta", "hz"), [(0.02, 2.0), (0.05, 1.2), (0.15, 3.0), (-0.03, 1.5)])
def test_ringing_of_a_damped_sine_gives_its_frequency_and_decay(zeta: float, hz: float) -> None:
    """Sampled at 1 kHz with 20 µm of noise and a 2 mm offset, for 6 s."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 6.0, 1e-3)
    x = _damped(t, zeta, hz) + 0.002 + rng.normal(0.0, 2e-5, t.size)
    got = ringing(t, x)
    assert got.swings >= 3
    assert got.frequency_hz == pytest.approx(hz, rel=0.02)
    assert got.decay_ratio == pytest.approx(_per_period(zeta), rel=0.06)
    assert got.damping_ratio == pytest.approx(zeta, abs=0.01)


def test_the_return_stroke_is_no_swing_and_an_overdamped_return_rings_not() -> None:
    t = np.arange(0.0, 3.0, 1e-3)
    back = 0.03 * np.exp(-t / 0.1)  # the handle coming back from 30 mm, no overshoot
    assert ringing(t, back).swings == 0
    assert ringing(t, back).peak_to_peak == 0.0
    few = ringing(t, _damped(t, 0.3, 0.8))  # one or two swings: no ratio to take a median of
    assert 0 < few.swings < DECAY_MIN_SWINGS and few.decay_ratio == 0.0
    ring = back + np.where(t > 0.5, _damped(t - 0.5, 0.05, 2.0, 0.002, -math.pi / 2), 0.0)
    got = ringing(t, ring)
    assert got.peak_to_peak < 0.005  # the 30 mm stroke before the first extremum is not in
    assert got.frequency_hz == pytest.approx(2.0, rel=0.05)


def _paper_like_hand() -> ScriptedHand:
    """Push 1–2 s (out 1–1.3, back 2–2.3), push again 5–6 s; x of D."""
    out = (0.03, 0.0, 0.0)
    points = [(0.0, ZERO3), (1.0, ZERO3), (1.3, out), (2.0, out), (2.3, ZERO3), (5.0, ZERO3),
              (5.3, out), (6.0, out), (6.3, ZERO3)]  # fmt: skip
    return ScriptedHand([HandWaypoint(t, p, 1) for t, p in points])


def test_releases_come_from_the_hands_waypoints_and_end_at_the_next_push() -> None:
    releases = releases_of(_paper_like_hand(), t_stop_s=8.0)
    assert releases == (
        Release(1.0, 2.0, 2.3, 5.0, (1.0, 0.0, 0.0)),
        Release(5.0, 6.0, 6.3, 8.0, (1.0, 0.0, 0.0)),
    )
    assert releases_of(_paper_like_hand(), t_stop_s=4.0)[-1].until_s == 4.0


def _write_states(log: Path, t: np.ndarray, x: np.ndarray, f_x: np.ndarray) -> None:
    v = np.gradient(x, t)
    with FlightLogWriter(log) as writer:
        for k in range(0, t.size, 50):
            batch = [
                HapticState(t=float(t[i]), position=(float(x[i]), 0.0, 0.0),
                            velocity=(float(v[i]), 0.0, 0.0), force=(float(f_x[i]), 0.0, 0.0),
                            buttons=1)
                for i in range(k, min(k + 50, t.size))
            ]  # fmt: skip
            writer.write_haptic_batch([s.to_dict() for s in batch], [s.t for s in batch])


def test_the_ringing_is_measured_until_the_next_push_only(tmp_path: Path) -> None:
    """The handle rings at 3 Hz, ζ = 0.05, 2 mm after the release at 2.3 s; the next push
    (30 mm) starts at 5 s and must not count."""
    t = np.arange(0.0, 8.0, 1e-3)
    pushed = np.interp(
        t, [1.0, 1.3, 2.0, 2.3, 5.0, 5.3, 6.0, 6.3], [0, 0.03, 0.03, 0, 0, 0.03, 0.03, 0]
    )
    x = pushed + np.where(t >= 2.3, _damped(t - 2.3, 0.05, 3.0, 0.002), 0.0) * (t < 5.0)
    _write_states(tmp_path / "f.mcap", t, x, np.zeros_like(t))
    figures = teleop_figures(tmp_path / "f.mcap", releases_of(_paper_like_hand(), 8.0))
    first, last = figures["handle_releases"]
    assert first["frequency_hz"] == pytest.approx(3.0, rel=0.03)
    assert first["decay_ratio"] == pytest.approx(_per_period(0.05), rel=0.06)
    assert first["peak_to_peak_mm"] < 4.5  # the ringing (≤ 4 mm), not the 30 mm push
    assert last["swings"] == 0
    assert figures["handle_oscillation_mm"] == first["peak_to_peak_mm"]
    assert figures["handle_decay_ratio"] == first["decay_ratio"]


def test_the_energy_splits_by_term_and_by_phase(tmp_path: Path) -> None:
    """A force K_p p + K_d ṗ + 1 N on a handle that moves: the mismatch's share is the 1 N's
    work, ∫ 1 N · ṗ dt = Δx; the phases add up to the total."""
    cue = ForceCueParams()
    t = np.arange(0.0, 8.0, 1e-3)
    x = 0.02 * np.sin(2 * math.pi * 0.5 * t) ** 2 + 0.01 * t / 8.0
    v = np.gradient(x, t)
    f = cue.k_p_N_per_m * x + cue.k_d_Ns_per_m * v + 1.0
    _write_states(tmp_path / "e.mcap", t, x, f)
    figures = teleop_figures(tmp_path / "e.mcap", releases_of(_paper_like_hand(), 8.0), cue)
    terms, phases = figures["haptic_energy_terms_J"], figures["haptic_energy_phases_J"]
    assert terms["mismatch"] == pytest.approx(x[-1] - x[0], rel=0.01)
    assert terms["centring"] == pytest.approx(
        cue.k_p_N_per_m * (x[-1] ** 2 - x[0] ** 2) / 2, abs=1e-5
    )
    assert terms["damping"] == pytest.approx(
        cue.k_d_Ns_per_m * np.sum(v[:-1] ** 2 * 1e-3), rel=0.01
    )
    assert sum(terms.values()) == pytest.approx(figures["haptic_energy_in_J"], abs=1e-9)
    assert sum(phases.values()) == pytest.approx(figures["haptic_energy_in_J"], abs=1e-9)
    assert phases["outside"] != 0.0 and phases["pushing"] != 0.0


def test_energy_and_round_trip_from_a_log(tmp_path: Path) -> None:
    """A constant 2 N pushing the handle along at 0.1 m/s for 1 s puts 0.2 J into the hand."""
    log = tmp_path / "f.mcap"
    with FlightLogWriter(log) as writer:
        states = [
            HapticState(t=0.001 * k, position=(0.0001 * k, 0.0, 0.0), velocity=(0.1, 0.0, 0.0),
                        force=(2.0, 0.0, 0.0), buttons=1)
            for k in range(1001)
        ]  # fmt: skip
        for k in range(0, 1001, 50):
            batch = states[k : k + 50]
            writer.write_haptic_batch([s.to_dict() for s in batch], [s.t for s in batch])
        for k, rtt in enumerate((0.30, 0.31, 0.29)):
            writer.write(LinkTiming(t=0.3 * k, samples=10, rtt_p50_s=rtt))
    figures = teleop_figures(log)
    assert figures["haptic_energy_in_J"] == pytest.approx(0.2, rel=0.01)
    assert figures["link_rtt_ms"]["p50"] == pytest.approx(300.0)


def test_states_missing_from_the_log_are_skipped_not_held(tmp_path: Path) -> None:
    """Two 0.5 s runs of states 1 s apart: the gap between them counts for nothing."""
    log = tmp_path / "gap.mcap"
    with FlightLogWriter(log) as writer:
        for t0 in (0.0, 1.5):
            batch = [
                HapticState(t=t0 + 0.001 * k, position=(0.0, 0.0, 0.0),
                            velocity=(0.1, 0.0, 0.0), force=(2.0, 0.0, 0.0), buttons=1)
                for k in range(501)
            ]  # fmt: skip
            writer.write_haptic_batch([s.to_dict() for s in batch], [s.t for s in batch])
    figures = teleop_figures(log)
    assert figures["haptic_energy_in_J"] == pytest.approx(0.2, rel=0.01)
    assert figures["haptic_energy_coverage"] == pytest.approx(1.0 / 2.0, rel=0.01)


def test_a_log_without_handle_states_has_every_figure(tmp_path: Path) -> None:
    """The summary keys do not depend on whether the recorder got any handle state."""
    t = np.arange(0.0, 3.0, 1e-3)
    _write_states(tmp_path / "full.mcap", t, 0.01 * np.sin(t), np.zeros_like(t))
    with FlightLogWriter(tmp_path / "empty.mcap") as writer:
        writer.write(LinkTiming(t=0.0, samples=10, rtt_p50_s=0.3))
    empty = teleop_figures(tmp_path / "empty.mcap")
    assert set(empty) == set(teleop_figures(tmp_path / "full.mcap"))
    assert empty["haptic_energy_in_J"] == 0.0 and empty["handle_releases"] == []
