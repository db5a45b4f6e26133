"""A session that cannot start says why and leaves nothing running."""

from __future__ import annotations

import pytest

from station.processes.session import SessionConfig, SessionError, StationSession

pytestmark = pytest.mark.integration


def test_flying_without_drone_endpoints_is_refused() -> None:
    session = StationSession(SessionConfig(training=False))
    with pytest.raises(SessionError, match="drone's endpoints"):
        session.start()
    assert session.pids == {}


def test_a_simulated_drone_that_exits_is_reported_with_its_error() -> None:
    session = StationSession(SessionConfig(drone_args=("--arena", "no-such-arena")))
    with pytest.raises(SessionError, match="simulated drone exited") as info:
        session.start()
    assert "no-such-arena" in str(info.value)
    assert session.drone_returncode not in (None, 0)
    assert session.haptic is None and session.recorder is None
    assert session.pids == {}
