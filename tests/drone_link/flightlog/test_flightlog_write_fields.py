"""``FlightLogWriter.write_fields``: a small message given as its fields (as the link received
them) is logged as the typed message would be; what cannot be logged is refused."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from mcap.reader import make_reader

from drone_link.flightlog import FlightLogReader, FlightLogWriter, RecordingError
from drone_link.link.control import DroneHeartbeat
from drone_link.messages import CameraInfo, Estimate, YawRate


def test_fields_are_logged_as_the_typed_message(tmp_path: Path) -> None:
    estimate = Estimate(t=2.5, v=(0.1, -0.2, 0.0), roll=0.01, confidence=0.5)
    with FlightLogWriter(tmp_path / "typed.mcap") as log:
        log.write(estimate)
        log.write(YawRate(t=2.6, commanded=0.1), publish_t=1.8e9)
    with FlightLogWriter(tmp_path / "fields.mcap") as log:
        log.write_fields(Estimate, estimate.to_dict())
        log.write_fields(YawRate, YawRate(t=2.6, commanded=0.1).to_dict(), publish_t=1.8e9)
    records = {}
    for name in ("typed", "fields"):
        with open(tmp_path / f"{name}.mcap", "rb") as f:  # the official reader
            reader = make_reader(f)
            records[name] = [
                (s.name, ch.topic, m.log_time, m.publish_time, m.data)
                for s, ch, m in reader.iter_messages()
            ]
    assert records["fields"] == records["typed"]
    with FlightLogReader(tmp_path / "fields.mcap") as log:
        assert [e.message for e in log.iter_messages(topics=[Estimate.TOPIC])] == [estimate]


@pytest.mark.parametrize(
    ("cls", "fields", "error"),
    [
        (CameraInfo, CameraInfo(t=1.0).to_dict(), "write()"),
        (DroneHeartbeat, DroneHeartbeat(t=1.0).to_dict(), "not a flight-log message"),
        (Estimate, {"v": [0.0, 0.0, 0.0]}, "must be a number"),
        (Estimate, {"t": "1.0"}, "must be a number"),
        (Estimate, {"t": -1.0}, "≥ 0"),
        (Estimate, {"t": 1.0, "v": object()}, "not a JSON message"),
    ],
)
def test_what_cannot_be_logged_is_refused(tmp_path: Path, cls, fields, error) -> None:
    with FlightLogWriter(tmp_path / "log.mcap") as log:
        with pytest.raises(RecordingError, match=re.escape(error)):
            log.write_fields(cls, fields)
        assert log.messages_written == 0
