"""The bridge's connection to the board: sending, the board's ids, its silence and the
message streams asked of it (docs/real_vehicle.md, What goes over MAVLink).

The board is heard first by its ``HEARTBEAT`` (a component whose autopilot is not
``MAV_AUTOPILOT_INVALID``), whose source ids become the target of every command and
set-point; from then on only that component's messages count, and ``COMMAND_ACK`` from
anyone (a router such as MAVProxy forwards acks of every client; the bridge's status reports
decide which are its own). Streams (``HIGHRES_IMU``, ``ATTITUDE``, ``LOCAL_POSITION_NED``) are
asked with ``MAV_CMD_SET_MESSAGE_INTERVAL`` until the caller sees them arrive. No MAVLink
message for ``timeout_s`` [s] counts as the link lost, until the board talks again.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from drone_link.control.board_mode import BoardMode
from drone_link.mavlink import px4
from drone_link.mavlink.connection import mavlink
from drone_link.mavlink.silence import Silence, SilenceWatch


class BoardLink:
    """The pymavlink ``connection`` (:func:`.open_connection`) to the board, shared by the
    bridge's threads: every send under one lock. ``t_wall_s`` [s]: the companion's clock
    now (the silence is counted from it until the first message); ``timeout_s`` [s]: the
    silence that counts as the link lost; ``streams_hz``: message id → rate [Hz] to ask."""

    def __init__(
        self, connection: Any, t_wall_s: float, timeout_s: float, streams_hz: Mapping[int, float]
    ) -> None:
        self.connection = connection
        self.target = (1, mavlink.MAV_COMP_ID_AUTOPILOT1)
        """The board's ``(system, component)`` (from its first heartbeat)."""
        self.heard = False
        """Whether the board's heartbeat has been heard."""
        self.intervals_pending = dict(streams_hz)
        """Message id → rate [Hz] asked of the board and not yet seen arriving."""
        self._send_lock = threading.Lock()
        self._silence = SilenceWatch(timeout_s, t_wall_s)

    # --- receiving -----------------------------------------------------------------------
    def from_board(self, msg: Any) -> bool:
        """Whether ``msg`` counts as the board's: from its component, or a ``COMMAND_ACK``
        (module docstring)."""
        return msg.get_srcComponent() == self.target[1] or msg.get_type() == "COMMAND_ACK"

    def heard_at(self, t_wall_s: float) -> None:
        """A message of the board's arrived at companion time ``t_wall_s`` [s]."""
        self._silence.heard_at(t_wall_s)

    def silence_change(self, t_wall_s: float) -> str | None:
        """The reason when the board, once heard, fell silent for longer than ``timeout_s``
        [s] or talks again, at companion time ``t_wall_s`` [s]; None when nothing changed."""
        change = self._silence.change(t_wall_s, watching=self.heard)
        if change is Silence.LOST:
            return (
                f"board link lost: no MAVLink message for {self._silence.silent_s(t_wall_s):.2f} s "
                f"(the board's failsafe acts)"
            )
        return "board link back" if change is Silence.BACK else None

    def on_heartbeat(self, msg: Any) -> tuple[bool, BoardMode | None] | None:
        """The board's armed flag and PX4 mode of ``HEARTBEAT`` ``msg``; None for the
        heartbeat of a component that is no autopilot (another companion, a router)."""
        if msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
            return None
        if not self.heard:
            self.heard = True
            self.target = (msg.get_srcSystem(), msg.get_srcComponent())
        armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        return armed, px4.mode_of_custom(msg.custom_mode)

    # --- streams -------------------------------------------------------------------------
    def request_streams(self) -> None:
        """Ask again for every stream not yet seen arriving (:attr:`intervals_pending`)."""
        for msg_id, hz in self.intervals_pending.items():
            self.send_command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), 1e6 / hz)

    def stream_arrived(self, msg_id: int) -> None:
        """Stop asking for message ``msg_id``: it arrives at the rate asked."""
        self.intervals_pending.pop(msg_id, None)

    # --- sending -------------------------------------------------------------------------
    @contextmanager
    def sending(self) -> Iterator[Any]:
        """The pymavlink encoder (``connection.mav``), held by this thread alone."""
        with self._send_lock:
            yield self.connection.mav

    def send_command(self, command: int, *params: float) -> None:
        """``COMMAND_LONG`` ``command`` to the board with up to seven params (the rest 0)."""
        p = [*params, *([0.0] * (7 - len(params)))]
        with self.sending() as mav:
            mav.command_long_send(*self.target, command, 0, *p)

    def send_set_mode(self, mode: BoardMode) -> None:
        """``MAV_CMD_DO_SET_MODE`` to PX4's ``mode``."""
        main, sub = px4.main_sub(mode)
        self.send_command(
            mavlink.MAV_CMD_DO_SET_MODE,
            float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
            float(main),
            float(sub),
        )

    def send_heartbeat(self) -> None:
        """The companion's ``HEARTBEAT`` (an onboard controller, no autopilot)."""
        with self.sending() as mav:
            mav.heartbeat_send(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
            )

    def send_timesync(self, tc1_ns: int, ts1_ns: int) -> None:
        """``TIMESYNC`` (a request when ``tc1_ns`` is 0, an answer otherwise)."""
        with self.sending() as mav:
            mav.timesync_send(tc1_ns, ts1_ns)
