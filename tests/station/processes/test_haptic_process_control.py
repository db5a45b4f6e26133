"""Malformed control messages over the real ipc socket to a real haptic process:
each is rejected with a reason and counted; the process stays alive, keeps looping and never
acts on a non-finite value."""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import msgpack
import pytest
import zmq

from haptics.force_shaping import ForceLimits
from haptics.mock import MockParams
from station.processes.haptic_server import (
    IPC_VERSION,
    TOPIC_CONTROL,
    HapticClient,
    HapticProcess,
    HapticProcessConfig,
    HapticUpdate,
    pack,
)
from station.teleop.haptic_loop import HapticLoopConfig

pytestmark = pytest.mark.integration

GOOD_CONFIG = dataclasses.asdict(HapticLoopConfig())
BAD_BODIES = [
    {"kind": "hand", "p_D": [0.01]},
    {"kind": "hand", "p_D": {}},
    {"kind": "hand", "p_D": [math.nan, 0.0, 0.0]},
    {"kind": "hand", "p_D": [0.0, math.inf, 0.0]},
    {"kind": "hand", "p_D": [1e308, 1e308, 0.0]},
    {"kind": "hand", "p_D": ["0.02", 0.0, 0.0]},
    {"kind": "hand", "p_D": [True, False, False]},
    {"kind": "hand"},
    {"kind": "config"},
    {"kind": "config", "config": None},
    {"kind": "config", "config": {**GOOD_CONFIG, "deadman_button": 1.5}},
    {"kind": "config", "config": {**GOOD_CONFIG, "rate_hz": math.nan}},
    {"kind": "config", "config": {**GOOD_CONFIG, "mapping": {"k_v": 1.0}}},
    {"kind": "deadman", "pressed": "yes"},
    {"kind": "forces"},
    {"kind": "mode", "request": "fly away"},
    {"kind": "warp"},
    {},
]
BAD_FRAMES = [
    [TOPIC_CONTROL, b"\xc1 not msgpack"],
    [TOPIC_CONTROL, msgpack.packb([IPC_VERSION, "hand"])],
    [TOPIC_CONTROL],
    [b"batch", msgpack.packb({"v": IPC_VERSION, "kind": "stop"})],
]


def _collect(client: HapticClient, seconds: float) -> HapticUpdate:
    total = HapticUpdate()
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        time.sleep(0.05)
        u = client.poll()
        total.states += u.states
        total.errors += u.errors
        total.status = u.status or total.status
    return total


def _wait_status(client: HapticClient, done, timeout_s: float = 10.0) -> HapticUpdate:
    """Poll until ``done(update)`` holds for the updates collected so far (or time out)."""
    total = HapticUpdate()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        time.sleep(0.05)
        u = client.poll()
        total.states += u.states
        total.errors += u.errors
        total.status = u.status or total.status
        if total.status is not None and done(total):
            break
    return total


@pytest.fixture
def haptic(tmp_path: Path):
    config = HapticProcessConfig(
        control_url=f"ipc://{tmp_path}/c",
        state_url=f"ipc://{tmp_path}/s",
        mock=MockParams(limits=ForceLimits(ramp_time_s=0.0)),
        loop=HapticLoopConfig(alpha_rad=0.0),  # no drone here to describe its camera
    )
    proc = HapticProcess(config).start()
    client = HapticClient(config.control_url, config.state_url)
    context = zmq.Context()
    raw = context.socket(zmq.PUSH)
    raw.linger = 500
    raw.connect(config.control_url)
    yield proc, client, raw
    context.destroy(linger=0)
    client.close()
    proc.stop()


def test_malformed_control_messages_are_rejected_counted_and_the_loop_goes_on(haptic) -> None:
    proc, client, raw = haptic
    _wait_status(client, lambda u: True)  # subscribed, and the loop reports
    client.set_hand_target((0.03, 0.0, 0.0))
    held = _wait_status(client, lambda u: u.states and u.states[-1].position[0] > 0.02)
    assert held.states[-1].position[0] > 0.02
    for body in BAD_BODIES:
        raw.send_multipart(pack(TOPIC_CONTROL, body))
    for frames in BAD_FRAMES:
        raw.send_multipart(frames)
    n_bad = len(BAD_BODIES) + len(BAD_FRAMES)
    got = _wait_status(client, lambda u: u.status.rejected >= n_bad)
    assert proc.is_alive()
    assert got.status.rejected == n_bad
    rejections = [e for e in got.errors if "control message rejected" in e]
    assert len(rejections) == n_bad
    for reason in ("p_D must be 3 numbers", "p_D must be finite", "missing 'config'"):
        assert any(reason in e for e in rejections), reason

    cycles = got.status.cycles
    after = _collect(client, 1.0)
    assert proc.is_alive()
    assert after.status.cycles > cycles + 300  # still looping at about 1 kHz
    assert after.status.deadman  # the NaN and bad targets did not replace the held one
    for s in after.states:
        assert all(math.isfinite(c) for c in (*s.position, *s.velocity, *s.force))
    assert after.states[-1].position[0] == pytest.approx(6.0 / 220.0, rel=2e-3)

    client.set_hand_target((0.0, 0.0, 0.0))  # good messages still act
    moved = _wait_status(client, lambda u: u.states and abs(u.states[-1].position[0]) < 1e-3)
    assert abs(moved.states[-1].position[0]) < 1e-3
    assert moved.status.rejected == n_bad
    assert proc.stop() == 0


def test_a_flood_of_bad_messages_is_counted_and_the_loop_goes_on(haptic) -> None:
    proc, client, raw = haptic
    _wait_status(client, lambda u: True)
    bad = pack(TOPIC_CONTROL, {"kind": "hand", "p_D": [math.nan]})
    for _ in range(2000):
        raw.send_multipart(bad)
    got = _wait_status(client, lambda u: u.status.rejected >= 2000, timeout_s=20.0)
    assert proc.is_alive()
    assert got.status.rejected == 2000
    assert _collect(client, 0.5).status.cycles > got.status.cycles
