"""Fixtures of the process tests: a real haptic process (mock device, forces without ramp,
camera heading 45°: no drone here to describe it) and a client of its IPC."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import pytest

from haptics.force_shaping import ForceLimits
from haptics.mock import MockParams
from station.processes.haptic_client import HapticClient, HapticProcess
from station.processes.haptic_server import HapticOptions, HapticProcessConfig
from station.teleop.haptic_loop import HapticLoopConfig


@pytest.fixture
def haptic(tmp_path: Path) -> Iterator[tuple[HapticProcess, HapticClient]]:
    """A started haptic process and a client of it; both stopped after the test."""
    config = HapticProcessConfig(
        control_url=f"ipc://{tmp_path}/c",
        state_url=f"ipc://{tmp_path}/s",
        options=HapticOptions(
            mock=MockParams(limits=ForceLimits(ramp_time_s=0.0)),
            loop=HapticLoopConfig(alpha_rad=math.radians(45.0)),
        ),
    )
    proc = HapticProcess(config).start()
    client = HapticClient(config.control_url, config.state_url)
    yield proc, client
    client.close()
    proc.stop()
