"""Figures of teleoperation over a delayed link, from a flight log, pure logic.

* ``link_rtt_ms``: p50 and p99 of the round trips the recorder measured
  (``/station/link_timing``, docs/protocol.md *Delay, jitter and loss*) over the flight.
* ``haptic_energy_in_J``: the net energy the cue put into the operator's hand,
  ∫ f·ṗ dt over the handle's states (``/haptic/state``: the force sent and the handle
  velocity, D, on the haptic loop's own clock ``t_station``): positive when the handle pushed
  the hand more than the hand pushed it. Intervals longer than ``MAX_STEP_S`` are states the
  recorder lost: skipped, and ``haptic_energy_coverage`` says what share of the flight the
  sum covers.
* ``handle_oscillation_mm``: after each release of a push (|p| falls below
  ``RELEASED_M`` after having been above ``PUSHED_M``), the peak-to-peak of the handle's
  x over the next ``AFTER_RELEASE_S``; the largest over the releases, with the dominant
  frequency of that window [Hz].
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drone_link.flightlog import FlightLogReader
from drone_link.flightlog.schemas import decode_haptic_batch
from drone_link.messages import HapticState, LinkTiming

PUSHED_M = 0.015
RELEASED_M = 0.005
AFTER_RELEASE_S = 2.0
MAX_STEP_S = 0.01
"""Longest interval between two logged handle states integrated over [s] (the loop runs at
1 kHz; a longer one is states the recorder lost, skipped and reported as coverage < 1)."""


def handle_oscillation(t: np.ndarray, p_D: np.ndarray) -> tuple[float, float]:
    """(peak-to-peak [m], dominant frequency [Hz]) of the handle's x in the windows after its
    releases (module docstring): the window with the largest swing; (0, 0) without a release."""
    radius = np.linalg.norm(p_D, axis=1)
    best = (0.0, 0.0)
    pushed = False
    k = 0
    while k < t.size:
        if radius[k] > PUSHED_M:
            pushed = True
        elif pushed and radius[k] < RELEASED_M:
            pushed = False
            window = (t >= t[k]) & (t < t[k] + AFTER_RELEASE_S)
            x = p_D[window, 0]
            swing = float(np.ptp(x)) if x.size else 0.0
            if swing > best[0]:
                best = (swing, _dominant_hz(t[window], x))
            k = int(np.searchsorted(t, t[k] + AFTER_RELEASE_S))
            continue
        k += 1
    return best


def _dominant_hz(t: np.ndarray, x: np.ndarray) -> float:
    if x.size < 8:
        return 0.0
    dt = float(np.median(np.diff(t)))
    spectrum = np.abs(np.fft.rfft(x - x.mean()))
    freqs = np.fft.rfftfreq(x.size, dt)
    return float(freqs[1 + int(np.argmax(spectrum[1:]))])


def teleop_figures(log: Path, t_end_s: float | None = None) -> dict[str, object]:
    """``link_rtt_ms``, ``haptic_energy_in_J``, ``handle_oscillation_mm`` and
    ``handle_oscillation_hz`` of the flight in ``log`` up to drone time ``t_end_s``."""
    rtts: list[float] = []
    states: list[HapticState] = []
    stamps: list[float] = []
    with FlightLogReader(log) as reader:
        for entry in reader.iter_messages([LinkTiming.TOPIC, HapticState.TOPIC], None, t_end_s):
            if entry.topic == HapticState.TOPIC:
                states += decode_haptic_batch(entry.raw)
                stamps += entry.raw["t_station"]
            elif isinstance(entry.message, LinkTiming):
                rtts.append(entry.message.rtt_p50_s)
    rtt = (
        {"p50": float(np.percentile(rtts, 50) * 1e3), "p99": float(np.percentile(rtts, 99) * 1e3)}
        if rtts
        else None
    )
    if len(states) < 2:
        return {"link_rtt_ms": rtt, "haptic_energy_in_J": 0.0, "handle_oscillation_mm": 0.0}
    t = np.array(stamps, dtype=float)  # the haptic loop's own clock [s]
    p = np.array([s.position for s in states])
    v = np.array([s.velocity for s in states])
    f = np.array([s.force for s in states])
    dt = np.diff(t, append=t[-1])
    recorded = dt <= MAX_STEP_S  # a longer step is states the log lacks, not one state held
    energy = float(np.nansum(np.einsum("ij,ij->i", f, v)[recorded] * dt[recorded]))
    swing, hz = handle_oscillation(t, p)
    span = float(t[-1] - t[0])
    return {
        "link_rtt_ms": rtt,
        "haptic_energy_in_J": energy,
        "haptic_energy_coverage": float(dt[recorded].sum() / span) if span > 0 else 0.0,
        "handle_oscillation_mm": swing * 1e3,
        "handle_oscillation_hz": hz,
    }
