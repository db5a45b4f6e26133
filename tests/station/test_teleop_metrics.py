"""Teleoperation figures from a flight log: the link's round trip, the energy the cue put
into the hand, the handle's swing after a release."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import FlightLogWriter
from drone_link.messages import HapticState, LinkTiming
from station.teleop_metrics import handle_oscillation, teleop_figures


def test_the_swing_after_a_release_and_its_frequency() -> None:
    t = np.arange(0.0, 6.0, 1e-3)
    x = np.where(t < 1.0, 0.03, 0.0)  # pushed, then released at 1 s ...
    ringing = (t >= 1.0) & (t < 3.0)
    x = x + np.where(ringing, 0.002 * np.sin(2 * math.pi * 3.0 * (t - 1.0)), 0.0)  # ... rings
    p = np.column_stack([x, np.zeros_like(t), np.zeros_like(t)])
    swing, hz = handle_oscillation(t, p)
    assert swing == pytest.approx(0.004, rel=0.02)
    assert hz == pytest.approx(3.0, abs=0.5)


def test_no_release_no_swing() -> None:
    t = np.arange(0.0, 2.0, 1e-3)
    p = np.column_stack([0.002 * np.sin(t), np.zeros_like(t), np.zeros_like(t)])
    assert handle_oscillation(t, p) == (0.0, 0.0)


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
