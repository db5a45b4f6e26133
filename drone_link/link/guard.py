"""Which decoded station → drone messages the drone may act on, pure logic.

A message is acted on only when it comes from the *current session* (the ``sender`` id of one
station process), has a sequence number above the last accepted one, and — for a
:class:`~drone_link.messages.Command` — holds finite values within :class:`CommandLimits`.
A new session takes over only after the current one has been silent for
``GuardConfig.takeover_s``, so a second station cannot wrest the vehicle from a live one and
a restarted station (whose sequence restarts at 0) is accepted again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from drone_link.link.protocol import Envelope
from drone_link.messages import Command, Message


class Verdict(StrEnum):
    """Outcome of :meth:`CommandGuard.check`."""

    ACCEPT = "accept"
    STALE = "stale"
    """Sequence number not above the last accepted one of the session (replay, reorder)."""
    FOREIGN = "foreign"
    """From another sender while the current session is live."""
    INVALID = "invalid"
    """NaN/inf or out-of-range values."""


@dataclass(frozen=True)
class CommandLimits:
    """Largest command the drone accepts (commands beyond are rejected, not clamped)."""

    max_speed_xy_m_s: float = 2.0
    """Largest horizontal norm of v*_des in H [m/s]."""
    max_speed_z_m_s: float = 1.0
    """Largest |v*_des,z| in H [m/s] (positive down)."""
    max_yaw_rate_rad_s: float = 2.0
    """Largest |yaw rate| [rad/s] (eq. 10)."""

    def allows(self, command: Command) -> bool:
        """True when every value is finite and within the limits."""
        vx, vy, vz = command.v_des
        if not command.is_finite():
            return False
        return (
            math.hypot(vx, vy) <= self.max_speed_xy_m_s
            and abs(vz) <= self.max_speed_z_m_s
            and abs(command.yaw_rate) <= self.max_yaw_rate_rad_s
        )


@dataclass(frozen=True)
class GuardConfig:
    """Session and range policy of :class:`CommandGuard`."""

    limits: CommandLimits = field(default_factory=CommandLimits)
    takeover_s: float = 0.5
    """Silence [s] of the current session after which another sender may take over."""


class CommandGuard:
    """Stateful acceptance check of station → drone envelopes; times are the drone's clock [s]."""

    def __init__(self, config: GuardConfig) -> None:
        self.config = config
        self.session: int | None = None
        self._last_seq = -1
        self._last_accept_t = -math.inf

    def check(self, envelope: Envelope, now: float) -> Verdict:
        """Verdict for ``envelope`` received at ``now``; updates the session on ACCEPT."""
        header = envelope.header
        if header.sender != self.session:
            if now - self._last_accept_t < self.config.takeover_s:
                return Verdict.FOREIGN
        elif header.seq <= self._last_seq:
            return Verdict.STALE
        message = envelope.message
        if isinstance(message, Command) and not self.config.limits.allows(message):
            return Verdict.INVALID
        # images travel drone → station only: one here is invalid too
        if not isinstance(message, Message) or not message.is_finite():
            return Verdict.INVALID
        self.session = header.sender
        self._last_seq = header.seq
        self._last_accept_t = now
        return Verdict.ACCEPT
