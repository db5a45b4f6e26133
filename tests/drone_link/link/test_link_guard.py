"""Command acceptance: session, sequence, finiteness and range rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.link.control import StationHeartbeat
from drone_link.link.guard import CommandGuard, CommandLimits, GuardConfig, Verdict
from drone_link.link.protocol import Envelope, Header
from drone_link.messages import Command, DepthImage, ModeRequest

LIMITS = CommandLimits(max_speed_xy_m_s=2.0, max_speed_z_m_s=1.0, max_yaw_rate_rad_s=1.5)


def env(message, seq: int, sender: int = 1) -> Envelope:
    return Envelope(message.TOPIC, Header(seq=seq, stamp=0.0, sender=sender), message)


def cmd(vx=0.0, vy=0.0, vz=0.0, yaw_rate=0.0, t=0.0) -> Command:
    return Command(t=t, v_des=(vx, vy, vz), yaw_rate=yaw_rate)


@pytest.fixture
def guard() -> CommandGuard:
    return CommandGuard(GuardConfig(limits=LIMITS, takeover_s=0.5))


def test_increasing_sequence_is_accepted_and_stale_or_replayed_is_not(guard) -> None:
    assert guard.check(env(cmd(0.1), 0), 0.0) is Verdict.ACCEPT
    assert guard.check(env(cmd(0.2), 5), 0.01) is Verdict.ACCEPT
    assert guard.check(env(cmd(0.3), 5), 0.02) is Verdict.STALE
    assert guard.check(env(cmd(0.3), 3), 0.03) is Verdict.STALE
    assert guard.check(env(StationHeartbeat(t=0.0), 4), 0.03) is Verdict.STALE
    assert guard.check(env(cmd(0.3), 6), 0.04) is Verdict.ACCEPT


@pytest.mark.parametrize(
    "command",
    [
        cmd(math.nan),
        cmd(vy=math.inf),
        cmd(vz=-math.inf),
        cmd(yaw_rate=math.nan),
        cmd(t=math.nan),
        cmd(1.5, 1.5),  # |v_xy| = 2.12 > 2
        cmd(vz=1.01),
        cmd(yaw_rate=-1.6),
    ],
)
def test_non_finite_or_out_of_range_commands_are_invalid(guard, command) -> None:
    assert guard.check(env(command, 0), 0.0) is Verdict.INVALID


def test_limits_are_inclusive() -> None:
    assert LIMITS.allows(cmd(1.2, 1.6, -1.0, 1.5))  # |v_xy| = 2.0 exactly
    assert not LIMITS.allows(cmd(1.2, 1.6000001))


def test_invalid_message_does_not_advance_the_sequence(guard) -> None:
    assert guard.check(env(cmd(math.nan), 10), 0.0) is Verdict.INVALID
    assert guard.check(env(cmd(0.1), 1), 0.0) is Verdict.ACCEPT


def test_mode_request_with_nan_time_is_invalid(guard) -> None:
    assert guard.check(env(ModeRequest(t=math.nan, request="land"), 0), 0.0) is Verdict.INVALID


def test_an_image_is_invalid_and_does_not_advance_the_sequence(guard) -> None:
    """Images travel drone → station only: one in a command envelope is refused, not a crash."""
    frame = DepthImage(t=0.0, depth_mm=np.zeros((2, 2), np.uint16))
    assert guard.check(env(frame, 0), 0.0) is Verdict.INVALID
    assert guard.check(env(cmd(0.1), 0), 0.01) is Verdict.ACCEPT


def test_second_station_is_foreign_until_the_first_falls_silent(guard) -> None:
    assert guard.check(env(cmd(), 100, sender=1), 0.0) is Verdict.ACCEPT
    assert guard.check(env(cmd(), 0, sender=2), 0.2) is Verdict.FOREIGN
    assert guard.check(env(cmd(), 101, sender=1), 0.3) is Verdict.ACCEPT
    assert guard.check(env(cmd(), 1, sender=2), 0.79) is Verdict.FOREIGN
    # 0.5 s of silence from sender 1: a new session (restarted station, seq from 0) takes over.
    assert guard.check(env(cmd(), 0, sender=2), 0.81) is Verdict.ACCEPT
    assert guard.session == 2
    assert guard.check(env(cmd(), 102, sender=1), 0.82) is Verdict.FOREIGN
