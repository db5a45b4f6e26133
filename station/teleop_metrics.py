"""Figures of teleoperation over a delayed link, from a flight log.

* ``link_rtt_ms``: p50 and p99 of the round trips the recorder measured
  (``/station/link_timing``, docs/protocol.md *Delay, jitter and loss*) over the flight.
* ``haptic_energy_in_J``: the net energy the cue put into the operator's hand,
  ∫ f·ṗ dt over the handle's states (``/haptic/state``: the force sent and the handle
  velocity, D, on the haptic loop's own clock ``t_station``): positive when the handle pushed
  the hand more than the hand pushed it. Intervals longer than ``MAX_STEP_S`` are states the
  recorder lost: skipped, and ``haptic_energy_coverage`` says what share of the flight the
  sum covers. ``haptic_energy_terms_J`` splits it by the cue's terms (centring K_p p, damping
  K_d ṗ, and the rest, the mismatch term: f − K_p p − K_d ṗ), ``haptic_energy_phases_J`` by
  the scripted hand's schedule (``pushing``: from a push's start until the hand moves back;
  ``returning``: the hand's move back to the centre; ``after_release``: the release windows
  below; ``outside``: the rest: take-off, the hover before the first push, landing).
* The handle's ringing after each release of a push (:class:`Release`, from the scripted
  hand's waypoints, :func:`releases_of`): the handle's displacement along the push,
  from the moment the hand's target is back at the centre until the next push starts, cut
  into swings between the extrema the signal reverses from by more than ``HYSTERESIS_M``
  (:func:`ringing`). ``handle_oscillation_mm``: the largest peak-to-peak after the first
  extremum over the releases, ``handle_oscillation_hz`` its frequency (from the spacing of
  the extrema), ``handle_decay_ratio`` the largest decay ratio per period over the releases
  (below 1: the ringing dies out; 1 or more: it is sustained or grows), ``handle_releases``
  each release's figures.

Times: the hand's schedule and the states' log times are the drone's time as heard on the
station (the recorder's log time, the experiment's hand); the states' own stamps (the loop's
clock) time the swings and the energy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drone_link.flightlog import FlightLogReader
from drone_link.flightlog.schemas import decode_haptic_batch
from drone_link.messages import HapticState, LinkTiming
from haptics.scripted_hand import ScriptedHand
from station.teleop.force_cue import ForceCueParams

HYSTERESIS_M = 5e-4
"""A swing counts once the handle has reversed by this much from an extremum [m] (the mock's
handle is noiseless; the cue's estimate noise moves it by ≈ 0.01 mm)."""
DECAY_MIN_SWINGS = 4
"""Fewest swings a decay ratio is given for (three successive ratios to take the median of)."""
_PHASES = ("pushing", "returning", "after_release", "outside")
MAX_STEP_S = 0.01
"""Longest interval between two logged handle states integrated over [s] (the loop runs at
1 kHz; a longer one is states the recorder lost, skipped and reported as coverage < 1)."""


@dataclass(frozen=True)
class Release:
    """One release of a push by the scripted hand (drone time [s]): the push's move out
    starts at ``push_start_s``, its move back at ``return_s``; the hand's target is back at
    the centre at ``t_s`` and stays there until ``until_s``; ``direction_D`` is the unit
    vector of the push's target in D."""

    push_start_s: float
    return_s: float
    t_s: float
    until_s: float
    direction_D: tuple[float, float, float]


@dataclass(frozen=True)
class Ringing:
    """The swings of a signal (:func:`ringing`).

    swings          : number of swings (half periods between successive extrema).
    peak_to_peak    : max − min of the signal from its first extremum on [signal unit].
    frequency_hz    : 1 / (2 · mean time between successive extrema after the first, which
        may be where the return stroke ended) [Hz] (0: fewer than 2 extrema).
    decay_ratio     : the amplitude ratio over one period: the median of (A_{i+1}/A_i)² over
        the successive swing heights A (peak to peak between extrema); 0 with fewer than
        ``DECAY_MIN_SWINGS``. For a damped sine, e^(−2πζ/√(1 − ζ²)), whatever its offset; the median
        keeps one odd swing (a small first one, a kick from the drone) from ruling it.
    damping_ratio   : ζ from the logarithmic decrement δ = −ln(decay_ratio),
        ζ = δ / √(4π² + δ²) (1 without a decay ratio; negative when it grows).
    """

    swings: int
    peak_to_peak: float
    frequency_hz: float
    decay_ratio: float
    damping_ratio: float


def _extrema(x: np.ndarray, hysteresis: float) -> list[int]:
    """Indices of the extrema that ``x`` reverses from by more than ``hysteresis``."""
    out: list[int] = []
    k_max = k_min = 0
    rising: bool | None = None
    for k in range(1, x.size):
        if x[k] > x[k_max]:
            k_max = k
        if x[k] < x[k_min]:
            k_min = k
        if rising is not False and x[k] < x[k_max] - hysteresis:
            if rising is True or k_max > 0:
                out.append(k_max)
            rising, k_min = False, k
        elif rising is not True and x[k] > x[k_min] + hysteresis:
            if rising is False or k_min > 0:
                out.append(k_min)
            rising, k_max = True, k
    return out


def ringing(t: np.ndarray, x: np.ndarray, hysteresis: float = HYSTERESIS_M) -> Ringing:
    """The swings of ``x`` at times ``t`` [s] (any unit; ``hysteresis`` in the same). The
    start of the signal is no extremum (the handle is still on its way back there)."""
    ext = _extrema(x, hysteresis)
    if not ext:
        return Ringing(0, 0.0, 0.0, 0.0, 1.0)
    heights = np.abs(np.diff(x[ext]))
    ptp = float(np.ptp(x[ext[0] :]))
    timed = ext[1:] if len(ext) > 2 else ext  # the first extremum may be the stroke's end
    hz = 0.0 if len(timed) < 2 else 0.5 * (len(timed) - 1) / float(t[timed[-1]] - t[timed[0]])
    if heights.size < DECAY_MIN_SWINGS:
        return Ringing(int(heights.size), ptp, hz, 0.0, 1.0)
    decay = float(np.median((heights[1:] / heights[:-1]) ** 2))
    delta = -math.log(decay)
    return Ringing(int(heights.size), ptp, hz, decay, delta / math.hypot(2 * math.pi, delta))


def releases_of(hand: ScriptedHand, t_stop_s: float) -> tuple[Release, ...]:
    """The releases of ``hand``'s pushes: each waypoint at the centre that follows one off
    it, until the next waypoint (where the next push's move starts) or ``t_stop_s``."""
    w = hand.waypoints
    out = []
    start = 0.0
    for i in range(1, len(w)):
        off = any(c != 0.0 for c in w[i - 1].p_D)
        if not off:
            start = w[i - 1].t
        elif all(c == 0.0 for c in w[i].p_D):
            until = w[i + 1].t if i + 1 < len(w) else t_stop_s
            norm = math.sqrt(sum(c * c for c in w[i - 1].p_D))
            u = (w[i - 1].p_D[0] / norm, w[i - 1].p_D[1] / norm, w[i - 1].p_D[2] / norm)
            if w[i].t < t_stop_s:
                out.append(Release(start, w[i - 1].t, w[i].t, min(until, t_stop_s), u))
    return tuple(out)


def _release_figures(
    t_log: np.ndarray, t: np.ndarray, p: np.ndarray, releases: Sequence[Release]
) -> list[dict[str, float]]:
    rows = []
    for r in releases:
        window = (t_log >= r.t_s) & (t_log < r.until_s)
        got = ringing(t[window], p[window] @ np.asarray(r.direction_D))
        rows.append(
            {
                "t_s": r.t_s,
                "until_s": r.until_s,
                "peak_to_peak_mm": got.peak_to_peak * 1e3,
                "frequency_hz": got.frequency_hz,
                "swings": got.swings,
                "decay_ratio": got.decay_ratio,
                "damping_ratio": got.damping_ratio,
            }
        )
    return rows


def teleop_figures(
    log: Path,
    releases: Sequence[Release] = (),
    cue: ForceCueParams | None = None,
    t_end_s: float | None = None,
) -> dict[str, Any]:
    """The figures of the module docstring for the flight in ``log`` up to drone time
    ``t_end_s``, with the hand's ``releases`` and the cue's gains ``cue`` (the lab's by
    default)."""
    cue = cue if cue is not None else ForceCueParams()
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
        return {
            "link_rtt_ms": rtt,
            "haptic_energy_in_J": 0.0,
            "haptic_energy_coverage": 0.0,
            "haptic_energy_terms_J": dict.fromkeys(("centring", "damping", "mismatch"), 0.0),
            "haptic_energy_phases_J": dict.fromkeys(_PHASES, 0.0),
            "handle_oscillation_mm": 0.0,
            "handle_oscillation_hz": 0.0,
            "handle_decay_ratio": 0.0,
            "handle_releases": [],
        }
    t = np.array(stamps, dtype=float)  # the haptic loop's own clock [s]
    t_log = np.array([s.t for s in states])
    p = np.array([s.position for s in states])
    v = np.array([s.velocity for s in states])
    f = np.array([s.force for s in states])
    dt = np.diff(t, append=t[-1])
    recorded = dt <= MAX_STEP_S  # a longer step is states the log lacks, not one state held
    dt_used = np.where(recorded, dt, 0.0)
    centring, damping = cue.k_p_N_per_m * p, cue.k_d_Ns_per_m * v
    terms = {"centring": centring, "damping": damping, "mismatch": f - centring - damping}
    work = {name: np.einsum("ij,ij->i", g, v) * dt_used for name, g in terms.items()}
    total = np.einsum("ij,ij->i", f, v) * dt_used
    phases = {name: np.zeros(t.size, dtype=bool) for name in _PHASES[:3]}
    for r in releases:
        phases["pushing"] |= (t_log >= r.push_start_s) & (t_log < r.return_s)
        phases["returning"] |= (t_log >= r.return_s) & (t_log < r.t_s)
        phases["after_release"] |= (t_log >= r.t_s) & (t_log < r.until_s)
    outside = ~(phases["pushing"] | phases["returning"] | phases["after_release"])
    per_release = _release_figures(t_log, t, p, releases)
    worst = max(per_release, key=lambda row: row["peak_to_peak_mm"], default=None)
    span = float(t[-1] - t[0])
    return {
        "link_rtt_ms": rtt,
        "haptic_energy_in_J": float(np.nansum(total)),
        "haptic_energy_coverage": float(dt_used.sum() / span) if span > 0 else 0.0,
        "haptic_energy_terms_J": {name: float(np.nansum(w)) for name, w in work.items()},
        "haptic_energy_phases_J": dict(
            zip(
                _PHASES,
                (float(np.nansum(total[m])) for m in (*phases.values(), outside)),
                strict=True,
            )
        ),
        "handle_oscillation_mm": worst["peak_to_peak_mm"] if worst else 0.0,
        "handle_oscillation_hz": worst["frequency_hz"] if worst else 0.0,
        "handle_decay_ratio": max((row["decay_ratio"] for row in per_release), default=0.0),
        "handle_releases": per_release,
    }
