"""Messages that exist only on the link: the two heartbeats (the operator's mode requests,
:class:`~drone_link.messages.ModeRequest`, are also recorded, so they live with the messages).

They follow :class:`drone_link.messages.Message` (frozen dataclass, ``TOPIC``, ``t`` [s],
``to_dict`` / ``from_dict``) so the recorder can write them like any other message.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from drone_link.messages import Message, ModeRequest


@dataclass(frozen=True)
class StationHeartbeat(Message):
    """Station → drone liveness (10 Hz); ``t`` is the station's wall clock [s].

    ``echo_t`` is the ``t`` of the newest drone heartbeat the station received and
    ``echo_rx`` the station's wall time then (0 before the first): the drone's half of the
    exchange, from which it knows the clock offset and so each command's age.
    """

    TOPIC: ClassVar[str] = "/station/heartbeat"
    echo_t: float = 0.0
    echo_rx: float = 0.0


@dataclass(frozen=True)
class DroneHeartbeat(Message):
    """Drone → station liveness and link health (10 Hz); ``t`` is the drone's wall clock [s].

    ``watchdog`` is a :class:`drone_link.link.watchdog.WatchdogAction` value. The latency
    figures are the one-way command latency (drone receive time − station send stamp, both
    wall clocks) over the last accepted commands [s]; 0 when ``latency_samples`` is 0.
    The counters are cumulative since the server started. ``echo_t`` is the ``t`` of the
    newest station heartbeat the drone accepted and ``echo_rx`` the drone's wall time when it
    read it (0 before the first): with this heartbeat's send stamp and its receive time they
    give the station the round trip and the clock offset
    (:mod:`drone_link.link.link_delay`). ``uplink_lost`` counts the gaps in the accepted
    station sequence (messages lost on the way up), ``rejected_expired`` the commands that
    arrived older than their validity (not acted on); ``clock_offset`` is the drone's
    estimate of station clock − drone clock [s], from ``clock_samples`` exchanges (0: unknown).
    """

    TOPIC: ClassVar[str] = "/drone/heartbeat"
    watchdog: str = "hold"
    accepted: int = 0
    dropped_malformed: int = 0
    dropped_oversized: int = 0
    dropped_unknown_topic: int = 0
    dropped_version: int = 0
    rejected_stale: int = 0
    rejected_foreign: int = 0
    rejected_invalid: int = 0
    command_latency_p50: float = 0.0
    command_latency_p99: float = 0.0
    latency_samples: int = 0
    echo_t: float = 0.0
    echo_rx: float = 0.0
    uplink_lost: int = 0
    rejected_expired: int = 0
    clock_offset: float = 0.0
    clock_samples: int = 0


STATION_MESSAGES: tuple[type[Message], ...] = (StationHeartbeat, ModeRequest)
"""Link-only messages the station sends (the :class:`~drone_link.messages.Command` besides)."""
