"""The IPC of the haptic process: its message layout, codec and status message.

ZeroMQ, ``ipc://`` or loopback ``tcp://``; every payload one MessagePack map with ``"v"`` =
:data:`IPC_VERSION` (:func:`pack`, :func:`unpack`):

* control, GUI → loop, PUSH → PULL at ``control_url``: ``[b"control", {kind, ...}]`` with
  ``kind`` a :class:`~station.teleop.haptic_control.ControlKind` — the trainee's hand target on
  the mock device (the mock's dead-man bit is held while the hand holds the pad unless set
  explicitly), dead-man, force enable, loop configuration (gains, α), mode requests, start of
  a scripted hand, stop. Each is checked (:func:`~station.teleop.haptic_control.parse_control`)
  before it acts; a rejected one is reported on ``error``, logged (at most once a second)
  and counted in :attr:`LoopStatus.rejected`; larger than :data:`CONTROL_MAX_BYTES` are
  dropped by ZeroMQ, so a flood cannot stall the loop;
* state, loop → GUI and recorder, PUB at ``state_url``, at ``publish_hz`` (100 Hz):
  ``[b"batch", {states, seq, commands, cue}]`` with every :class:`HapticState` of the period
  (1 kHz, :func:`states_of_rows`), ``seq`` the loop cycle of the first of them (counted from 0,
  one state per cycle, so a subscriber counts the states it missed), the commands sent to the
  link and the cue terms of the last cycle (:func:`cue_to_dict`, with its ``t``); at
  ``status_hz`` (10 Hz) ``[b"status", {LoopStatus fields, modes}]`` with the last
  :data:`MODE_HISTORY` mode requests handed to the link (:class:`ModeRequest` fields and a
  sequence number ``seq`` from 1), repeated so that a subscriber that joined late (the
  recorder) still gets the first ones;
  ``[b"error", {text}]`` for rejected control messages.

Times ``t`` of the messages are the station's wall clock [s, Unix]
(:class:`~station.processes.haptic_server.StationClock`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import msgpack
import numpy as np

from station.errors import StationError
from station.teleop.cycle_kernel import ROW_BUTTONS, ROW_F, ROW_P, ROW_T, ROW_V
from station.teleop.force_cue import CueTerms

IPC_VERSION = 1
"""Version of the control/state IPC layout (independent of the package version)."""
MODE_HISTORY = 64
"""Mode requests repeated in every status message (a flight has a handful)."""
TOPIC_CONTROL, TOPIC_BATCH, TOPIC_STATUS, TOPIC_ERROR = b"control", b"batch", b"status", b"error"
CONTROL_MAX_BYTES = 1 << 16
"""Largest control message [bytes] (a loop configuration is ≈ 0.5 KB)."""


class HapticProcessError(StationError):
    """The haptic process could not start, or a control request is invalid."""


@dataclass(frozen=True)
class LoopStatus:
    """Health of the running loop (10 Hz): period statistics [s] over the last 10 s, gaps
    above 5 ms and overruns since start, dead-man / force / link state, estimate age [s],
    whether the loop thread runs with real-time (SCHED_FIFO) priority, the CPU it is
    pinned to (None: not pinned), the control messages rejected since start, and the camera
    heading α [rad] of eq. 9 the loop maps with (None until the drone's ``/drone/camera_info``
    has arrived: no motion, no cue)."""

    t: float
    cycles: int
    rate_hz: float
    p50_s: float
    p99_s: float
    p999_s: float
    max_s: float
    gaps: int
    overruns: int
    deadman: bool
    forces_on: bool
    link_lost: bool
    estimate_age_s: float
    realtime: bool
    cpu: int | None = None
    rejected: int = 0
    alpha_rad: float | None = None
    passivity: str = "off"
    """The passivity layer in use (:class:`station.teleop.passivity.PassivityMode`)."""
    energy_J: float = 0.0
    """Its energy left [J]; ``dissipated_J`` what it took out, ``delivered_J`` the net energy
    the cue's mismatch term gave the hand since the start [J]."""
    dissipated_J: float = 0.0
    delivered_J: float = 0.0


def pack(topic: bytes, body: Mapping[str, Any]) -> list[bytes]:
    """``[topic, msgpack({"v": IPC_VERSION, **body})]``."""
    return [topic, msgpack.packb({"v": IPC_VERSION, **body}, use_bin_type=True)]


def unpack(frames: list[bytes]) -> tuple[bytes, dict[str, Any]]:
    """Inverse of :func:`pack`; raises :class:`HapticProcessError` on a foreign message."""
    if len(frames) != 2:
        raise HapticProcessError(f"expected 2 frames, got {len(frames)}")
    try:
        body = msgpack.unpackb(frames[1], raw=False)
    except (ValueError, msgpack.UnpackException) as exc:
        raise HapticProcessError(f"undecodable IPC payload: {exc}") from exc
    if not isinstance(body, dict) or body.get("v") != IPC_VERSION:
        raise HapticProcessError(f"IPC payload of another version: {body!r:.80}")
    return frames[0], body


_CUE_FIELDS = tuple(f.name for f in dataclasses.fields(CueTerms))


def cue_to_dict(cue: CueTerms) -> dict[str, Any]:
    """JSON/msgpack-ready :class:`CueTerms` (tuples as lists)."""
    return {
        k: list(v) if isinstance(v, tuple) else v
        for k, v in ((k, getattr(cue, k)) for k in _CUE_FIELDS)
    }


def states_of_rows(rows: np.ndarray) -> list[dict[str, Any]]:
    """The states of the loop's cycle rows (``ROW_*`` of :mod:`station.teleop.cycle_kernel`)
    as :meth:`HapticState.to_dict` lays them out, vectors as tuples as MessagePack encodes
    them; built at the batch rate from one ``tolist`` of the rows."""
    t, p, v, f, b = ROW_T, ROW_P, ROW_V, ROW_F, ROW_BUTTONS
    return [
        {
            "t": r[t],
            "position": (r[p], r[p + 1], r[p + 2]),
            "velocity": (r[v], r[v + 1], r[v + 2]),
            "force": (r[f], r[f + 1], r[f + 2]),
            "buttons": int(r[b]),
        }
        for r in rows[:, : b + 1].tolist()
    ]
