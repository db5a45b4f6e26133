"""Round-trip time, clock offset, one-way delays, jitter and loss of the link, pure logic.

The station's heartbeat carries its send time t1 (station wall clock); the drone's heartbeat
echoes it with the drone's receive time t2 and is stamped with its own send time t3 (drone
wall clock); the station reads it at t4. As in NTP ([R-NTP] RFC 5905 §8):

    rtt    = (t4 − t1) − (t3 − t2)
    offset = ((t2 − t1) + (t3 − t4)) / 2        drone clock − station clock

The offset of the sample with the smallest round trip in the window is the estimate (its
error is at most half that round trip). With it, the one-way delay of every message follows
from its two stamps: uplink = t_drone_recv − t_station_send − offset, downlink =
t_station_recv − t_drone_send + offset. Jitter is RFC 3550's interarrival jitter ([R-RTP]
§6.4.1) of the downlink transit times: J += (|D| − J) / 16.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DelaySample:
    """One heartbeat exchange: t1 station send, t2 drone receive, t3 drone send, t4 station
    receive [s] (t1, t4 on the station's wall clock; t2, t3 on the drone's)."""

    t1: float
    t2: float
    t3: float
    t4: float

    @property
    def rtt_s(self) -> float:
        """Round-trip time [s] without the drone's holding time."""
        return (self.t4 - self.t1) - (self.t3 - self.t2)

    @property
    def offset_s(self) -> float:
        """Drone clock − station clock [s] (exact when both directions take the same time)."""
        return 0.5 * ((self.t2 - self.t1) + (self.t3 - self.t4))


@dataclass(frozen=True)
class LinkDelay:
    """What the station knows of the link's timing over the last window."""

    samples: int
    """Heartbeat exchanges in the window (0: all but the jitter unknown, NaN)."""
    rtt_p50_s: float
    rtt_p99_s: float
    offset_s: float
    """Drone clock − station clock [s], from the fastest exchange in the window."""
    uplink_p50_s: float
    """Station → drone one-way delay [s] (median over the exchanges)."""
    downlink_p50_s: float
    """Drone → station one-way delay [s] (median over every message received)."""
    jitter_s: float
    """RFC 3550 interarrival jitter of the downlink [s]."""


class LinkDelayEstimator:
    """Collects heartbeat exchanges and downlink transits; :meth:`snapshot` summarises them."""

    def __init__(self, window: int = 100, transit_window: int = 2000) -> None:
        self._samples: collections.deque[DelaySample] = collections.deque(maxlen=window)
        self._transits: collections.deque[float] = collections.deque(maxlen=transit_window)
        self._last_transit: float | None = None
        self._jitter = 0.0
        self._last_echo: float | None = None

    def on_heartbeat(self, echo_t: float, echo_rx: float, stamp: float, t_recv: float) -> None:
        """A drone heartbeat that echoes station time ``echo_t`` received by the drone at
        ``echo_rx``, sent at ``stamp`` and received here at ``t_recv``. A heartbeat that
        echoes nothing (``echo_t`` ≤ 0) or the same station beat again adds no sample."""
        if echo_t <= 0.0 or echo_t == self._last_echo:
            return
        self._last_echo = echo_t
        self._samples.append(DelaySample(echo_t, echo_rx, stamp, t_recv))

    def on_message(self, stamp: float, t_recv: float) -> None:
        """Any drone message sent at ``stamp`` (drone clock) and received at ``t_recv``."""
        transit = t_recv - stamp
        if self._last_transit is not None:
            self._jitter += (abs(transit - self._last_transit) - self._jitter) / 16.0
        self._last_transit = transit
        self._transits.append(transit)

    def snapshot(self) -> LinkDelay:
        """The figures over the current window."""
        if not self._samples:
            nan = math.nan
            return LinkDelay(0, nan, nan, nan, nan, nan, self._jitter)
        rtts = np.array([s.rtt_s for s in self._samples])
        best = self._samples[int(np.argmin(rtts))]
        offset = best.offset_s
        uplink = np.array([s.t2 - s.t1 - offset for s in self._samples])
        downlink = np.asarray(self._transits, dtype=float) + offset
        p50, p99 = (float(v) for v in np.percentile(rtts, [50, 99]))
        return LinkDelay(
            samples=len(self._samples),
            rtt_p50_s=p50,
            rtt_p99_s=p99,
            offset_s=offset,
            uplink_p50_s=float(np.median(uplink)),
            downlink_p50_s=float(np.median(downlink)) if downlink.size else math.nan,
            jitter_s=self._jitter,
        )
