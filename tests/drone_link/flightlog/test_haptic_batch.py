"""``/haptic/state`` as ``hapteleop.HapticStateBatch`` messages: written, read back, checked."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from mcap.reader import make_reader

from drone_link.flightlog import FlightLogReader, FlightLogWriter, RecordingError, schemas
from drone_link.messages import HapticState


def _states(t0: float, n: int) -> list[HapticState]:
    return [
        HapticState(
            t=t0 + 1e-3 * k, position=(0.01 * k, 0.0, -0.02), force=(1.0, math.nan, 0.0), buttons=k
        )
        for k in range(n)
    ]


def test_batches_read_back_as_the_states_at_their_log_times(tmp_path: Path) -> None:
    path = tmp_path / "log.mcap"
    states = _states(1.8e9, 10)
    log_t = [5.0 + 5e-4 * k for k in range(10)]  # the drone's clock, at half the rate
    with FlightLogWriter(path) as log:
        log.write_haptic_batch([s.to_dict() for s in states], log_t)
    with FlightLogReader(path) as log:
        [entry] = list(log.iter_messages())
    back = schemas.decode_haptic_batch(entry.raw)
    assert entry.topic == HapticState.TOPIC and entry.log_time_ns == round(5.0 * 1e9)
    assert [s.t for s in back] == log_t
    assert entry.raw["t_station"] == [s.t for s in states]
    assert [(s.position, s.buttons) for s in back] == [(s.position, s.buttons) for s in states]
    assert all(math.isnan(s.force[1]) for s in back)  # NaN written as null, read as NaN
    with open(path, "rb") as f:
        [(schema, _, message)] = list(make_reader(f).iter_messages())
    assert schema.name == schemas.HAPTIC_BATCH
    assert message.publish_time == round(states[0].t * 1e9)


def test_one_topic_keeps_one_layout(tmp_path: Path) -> None:
    with FlightLogWriter(tmp_path / "log.mcap") as log:
        log.write_haptic_batch([HapticState(t=1.0).to_dict()], [1.0])
        with pytest.raises(RecordingError, match=r"recorded as hapteleop\.HapticStateBatch"):
            log.write(HapticState(t=2.0))
        with pytest.raises(RecordingError, match="one log time per state"):
            log.write_haptic_batch([HapticState(t=2.0).to_dict()], [])
        with pytest.raises(RecordingError, match="bad haptic state"):
            log.write_haptic_batch([{"t": 3.0, "position": b"x"}], [3.0])


def test_a_damaged_batch_is_a_recording_error() -> None:
    with pytest.raises(RecordingError, match="unequal lengths"):
        schemas.decode_haptic_batch(
            {"t": [1.0, 2.0], "position": [[0, 0, 0]], "velocity": [], "force": [], "buttons": []}
        )
