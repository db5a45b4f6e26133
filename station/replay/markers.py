"""Timeline markers of a replay: the moments an analyst jumps to, found in a log's topics.

From a :class:`~station.replay.flight_series.FlightSeries` (no Qt, nothing read twice):

* ``mode``: the drone's flight mode changed (``/drone/status`` ``mode``), at the first status
  in the new mode;
* ``collision``: the drone's collision count increased (``/drone/status`` ``collisions``);
* ``push``: the obstacle avoidance pushed (``/drone/obstacle``): one marker per stretch where
  the horizontal ``|v_obs|`` exceeds ``push_threshold_mps``, at its peak; stretches closer than
  ``push_merge_s`` are one push;
* ``request``: the operator asked for a mode (``/station/mode``: arm, take off, land,
  emergency stop).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from station.replay.flight_series import FlightSeries
from station.replay.playback_clock import ReplayError


class MarkerKind(StrEnum):
    """What a marker marks."""

    MODE = "mode"
    COLLISION = "collision"
    PUSH = "push"
    REQUEST = "request"


@dataclass(frozen=True)
class Marker:
    """One marker: log time ``t_s`` [s], its kind and the text shown for it."""

    t_s: float
    kind: MarkerKind
    label: str


@dataclass(frozen=True)
class MarkerConfig:
    """push_threshold_mps : horizontal |v_obs| above which the avoidance counts as a push [m/s].
    push_merge_s       : pushes closer than this are one [s]."""

    push_threshold_mps: float = 0.15
    push_merge_s: float = 1.0

    def __post_init__(self) -> None:
        if not (self.push_threshold_mps > 0 and self.push_merge_s >= 0):
            raise ReplayError(f"invalid marker configuration {self}")


def _mode_markers(flight: FlightSeries) -> list[Marker]:
    s = flight.status
    return [
        Marker(float(s.t_s[i]), MarkerKind.MODE, f"{s.modes[i - 1]} → {s.modes[i]}")
        for i in range(1, len(s.modes))
        if s.modes[i] != s.modes[i - 1]
    ]


def _collision_markers(flight: FlightSeries) -> list[Marker]:
    s = flight.status
    up = np.flatnonzero(np.diff(s.collisions) > 0) + 1
    return [
        Marker(float(s.t_s[i]), MarkerKind.COLLISION, f"collision {int(s.collisions[i])}")
        for i in up
    ]


def _push_markers(flight: FlightSeries, config: MarkerConfig) -> list[Marker]:
    obstacle = flight.series["v_obs"]
    speed = np.hypot(obstacle.y[:, 0], obstacle.y[:, 1]) if len(obstacle.t_s) else np.zeros(0)
    above = np.nan_to_num(speed) > config.push_threshold_mps
    if not above.any():
        return []
    edges = np.diff(above.astype(np.int8), prepend=0, append=0)
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)  # [start, end)
    stretches: list[list[int]] = []
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        if stretches and obstacle.t_s[a] - obstacle.t_s[stretches[-1][1] - 1] < config.push_merge_s:
            stretches[-1][1] = b
        else:
            stretches.append([a, b])
    out = []
    for a, b in stretches:
        peak = a + int(np.nanargmax(speed[a:b]))
        text = f"push |v_obs| {speed[peak]:.2f} m/s"
        out.append(Marker(float(obstacle.t_s[peak]), MarkerKind.PUSH, text))
    return out


def _request_markers(flight: FlightSeries) -> list[Marker]:
    return [
        Marker(t, MarkerKind.REQUEST, f"operator: {request.replace('_', ' ')}")
        for t, request in flight.requests
    ]


def find_markers(flight: FlightSeries, config: MarkerConfig | None = None) -> list[Marker]:
    """Every marker of the flight, in time order (see the module docstring)."""
    config = config or MarkerConfig()
    markers = [
        *_mode_markers(flight),
        *_collision_markers(flight),
        *_push_markers(flight, config),
        *_request_markers(flight),
    ]
    return sorted(markers, key=lambda m: m.t_s)
