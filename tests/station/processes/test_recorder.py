"""The recorder's clock mapping and topic handling, written to and read back from MCAP files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from drone_link.flightlog import FlightLogReader, FlightLogWriter, schemas
from drone_link.link.control import DroneHeartbeat
from drone_link.link.protocol import RawFields
from drone_link.messages import (
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    HapticState,
    Imu,
    Obstacle,
)
from station.link_client import Received
from station.processes.recorder import RAW_TOPICS, DroneClock, Recorder

WALL0 = 1.8e9  # station wall clock [s]


def _rx(message, t_recv: float, topic: str | None = None) -> Received:
    topic = topic or type(message).TOPIC
    return Received(topic, message, seq=0, stamp=t_recv, t_recv=t_recv)


def test_the_drone_clock_interpolates_the_drone_time_heard() -> None:
    clock = DroneClock(window_s=2.0)
    assert clock.heard_until is None and clock.latest is None
    # a drone at half the wall clock's rate, then a stall, heard 2 ms after each stamp
    for w, t in ((WALL0, 5.0), (WALL0 + 0.02, 5.01), (WALL0 + 0.04, 5.01), (WALL0 + 0.06, 5.02)):
        clock.observe(t, w + 0.002)
    assert clock.to_drone(WALL0 + 0.012) == pytest.approx(5.005)
    assert clock.to_drone(WALL0 + 0.032) == pytest.approx(5.01)  # the stall: no time passes
    assert clock.to_drone(WALL0 + 0.062) == pytest.approx(5.02)
    assert clock.to_drone(WALL0 + 0.162) == 5.02  # after: the newest drone time heard
    assert clock.to_drone(WALL0 - 0.998) == pytest.approx(4.0)  # before: the same
    clock.observe(4.0, WALL0 + 0.07)  # an older drone time: the clock never goes back
    assert clock.latest == 5.02


def test_station_messages_are_put_on_the_drone_clock(tmp_path: Path) -> None:
    path = tmp_path / "log.mcap"
    recorder = Recorder(FlightLogWriter(path, metadata={"run": "1"}), reorder_s=0.0)
    # a haptic state arrives before any drone message: it waits for the time base
    recorder.add_haptic(
        [HapticState(t=WALL0 + 0.011, position=(0.01, 0.0, 0.0), buttons=1).to_dict()]
    )
    recorder.write_ready(WALL0 + 0.011)
    recorder.add_received([_rx(Estimate(t=5.0, v=(0.1, 0.0, 0.0)), WALL0 + 0.010)])
    recorder.add_received(
        [
            _rx(DroneHeartbeat(t=WALL0), WALL0 + 0.013),  # no flight-log schema: skipped
            _rx(DepthImage(t=5.01, depth_mm=np.full((4, 6), 1500, np.uint16)), WALL0 + 0.019),
            _rx(Estimate(t=5.02), WALL0 + 0.020),
        ]
    )
    recorder.add_station([Command(t=WALL0 + 0.015, v_des=(0.2, 0.2, 0.0))])
    recorder.write_ready(WALL0 + 0.021)
    record = recorder.close()
    assert record["time_base"] == "drone"
    assert "/drone/heartbeat=1" in record["skipped"]
    with FlightLogReader(path) as log:
        entries = {e.topic: e for e in log.iter_messages()}  # the last of each topic
        meta = log.metadata()
    # the drone clock's samples, the newest of each write: (wall + 10 ms, 5.0), (wall + 20 ms, 5.02)
    haptic = schemas.decode_haptic_batch(entries["/haptic/state"].raw)
    assert haptic[0].t == pytest.approx(5.0 + 0.02 * 0.1, abs=1e-6)  # D(wall + 0.011)
    assert haptic[0].position == (0.01, 0.0, 0.0)
    assert entries["/station/command"].message.t == pytest.approx(5.0 + 0.02 * 0.5, abs=1e-6)
    assert entries["/drone/estimate"].message.t == 5.02  # drone messages keep their time
    assert entries["/camera/depth"].message.depth_mm[0, 0] == 1500
    assert meta["session"] == {"run": "1"}
    assert meta["recorder"]["written"].count("=") == 4
    # the station's own stamps are the MCAP publish times
    with open(path, "rb") as f:
        publish = {ch.topic: m.publish_time for _, ch, m in make_reader(f).iter_messages()}
    assert publish["/station/command"] == round((WALL0 + 0.015) * 1e9)
    assert publish["/haptic/state"] == round((WALL0 + 0.011) * 1e9)


@pytest.mark.parametrize("drone", [True, False])
def test_without_drone_messages_the_log_uses_the_station_clock(tmp_path: Path, drone) -> None:
    path = tmp_path / "log.mcap"
    recorder = Recorder(FlightLogWriter(path), drone=drone)
    recorder.add_haptic([HapticState(t=WALL0 + k * 1e-3).to_dict() for k in range(5)])
    recorder.write_ready(WALL0 + 0.01)
    assert recorder.close()["time_base"].startswith("station wall clock")
    with FlightLogReader(path) as log:
        [entry] = list(log.iter_messages())
    times = [s.t for s in schemas.decode_haptic_batch(entry.raw)]
    assert times == [WALL0 + k * 1e-3 for k in range(5)]


def test_the_waiting_buffer_is_bounded_before_the_first_drone_message(tmp_path: Path) -> None:
    recorder = Recorder(FlightLogWriter(tmp_path / "log.mcap"), pending_limit=10)
    for k in range(25):
        recorder.add_station([Command(t=WALL0 + k * 1e-3)])
    assert recorder.dropped == 15
    recorder.close()


def test_a_backlog_larger_than_the_waiting_bound_is_written_in_full(tmp_path: Path) -> None:
    """A recorder starved for 30 s takes the 30 000 haptic states that queued up meanwhile
    (more than ``pending_limit``) in one delivery: once the drone's time is known none is
    dropped, and they are written in order on the drone clock; states the haptic process
    reported missing are counted."""
    path = tmp_path / "log.mcap"
    recorder = Recorder(FlightLogWriter(path), pending_limit=20_000)
    recorder.add_received([_rx(Estimate(t=5.0), WALL0)])
    recorder.write_ready(WALL0)
    backlog = [
        HapticState(t=WALL0 + 1e-3 * k, position=(float(k), 0.0, 0.0)).to_dict()
        for k in range(30_000)
    ]
    recorder.add_haptic(backlog, lost=7)
    recorder.add_received([_rx(Estimate(t=35.0), WALL0 + 30.0)])
    recorder.write_ready(WALL0 + 30.0)
    record = recorder.close()
    assert record["dropped_before_drone_time"] == "0" and record["haptic_lost"] == "7"
    with FlightLogReader(path) as log:
        states = [
            s
            for e in log.iter_messages([HapticState.TOPIC])
            for s in schemas.decode_haptic_batch(e.raw)
        ]
    assert [s.position[0] for s in states] == [float(k) for k in range(30_000)]
    # D(w) between the two samples: 5 s + (w − WALL0), the drone at the wall clock's rate
    assert states[12_345].t == pytest.approx(5.0 + 12.345, abs=1e-6)


def test_during_drone_silence_station_messages_sit_at_the_drone_time_heard(tmp_path: Path) -> None:
    path = tmp_path / "log.mcap"
    recorder = Recorder(FlightLogWriter(path))
    recorder.add_received([_rx(Estimate(t=5.0), WALL0)])
    recorder.write_ready(WALL0)
    for k in range(1, 10):  # the drone is silent for 0.9 s while commands go on
        recorder.add_station([Command(t=WALL0 + 0.1 * k)])
        recorder.write_ready(WALL0 + 0.1 * k + 0.001)
    recorder.add_received([_rx(Estimate(t=5.3), WALL0 + 1.0)])  # it speaks again
    recorder.write_ready(WALL0 + 1.0)
    record = recorder.close()
    assert record["late"] == "" and record["reordered"] == "0"
    with FlightLogReader(path) as log:
        entries = list(log.iter_messages())
    assert [e.message.t for e in entries if e.topic == "/station/command"] == [5.0] * 9
    assert [e.message.t for e in entries if e.topic == "/drone/estimate"] == [5.0, 5.3]


def test_a_close_out_of_time_leaves_the_rest_out_counted_in_a_complete_file(
    tmp_path: Path,
) -> None:
    """A recorder far behind when it is stopped: once its time is up it writes no more, and
    the file is still complete (index, summary) with the messages left out counted."""
    path = tmp_path / "log.mcap"
    recorder = Recorder(FlightLogWriter(path), reorder_s=0.0)
    recorder.add_received([_rx(Estimate(t=5.0 + 0.01 * k), WALL0 + 0.01 * k) for k in range(500)])
    recorder.add_haptic([HapticState(t=WALL0 + 2.0 + 1e-3 * k).to_dict() for k in range(50)])
    record = recorder.close(out_of_time=lambda: True)
    left_out = dict(kv.split("=") for kv in record["unwritten_at_close"].split(","))
    with FlightLogReader(path) as log:  # complete: the seeking reader opens it
        entries = list(log.iter_messages())
    estimates = sum(e.topic == Estimate.TOPIC for e in entries)
    states = sum(
        len(schemas.decode_haptic_batch(e.raw)) for e in entries if e.topic == HapticState.TOPIC
    )
    assert 0 < estimates < 500
    assert estimates + int(left_out[Estimate.TOPIC]) == 500
    assert states + int(left_out.get(HapticState.TOPIC, 0)) == 50


def _raw(message) -> RawFields:
    return RawFields(type(message), message.t, message.to_dict())


def test_messages_as_received_are_logged_as_the_typed_ones(tmp_path: Path) -> None:
    """The recorder's link gives the drone's small messages as ``RawFields``; the log must be
    the one typed messages give: same bytes, log and publish times, also for a message older
    than its topic's last (moved up, its own stamp as publish time)."""
    flight = [
        (Estimate(t=5.0, v=(0.1, 0.0, 0.0)), WALL0 + 0.010),
        (Imu(t=5.001, gyro=(0.0, 0.01, 0.0), accel=(0.0, 0.0, -9.81)), WALL0 + 0.011),
        (Obstacle(t=5.002, v_obs=(-0.1, 0.0, 0.0), points=((1.2, 0.1, 0.0),)), WALL0 + 0.012),
        (Estimate(t=4.99, v=(0.2, 0.0, 0.0)), WALL0 + 0.013),  # older than the last one
        (DroneStatus(t=5.003, reason="watchdog hold", realtime_factor=0.5), WALL0 + 0.014),
        (DroneHeartbeat(t=WALL0), WALL0 + 0.015),  # no flight-log schema, typed on the link
        (Estimate(t=5.02), WALL0 + 0.020),
    ]
    logs = {}
    for kind in ("typed", "raw"):
        path = logs[kind] = tmp_path / f"{kind}.mcap"
        recorder = Recorder(FlightLogWriter(path), reorder_s=0.0)
        for message, t_recv in flight:
            wire = _raw(message) if kind == "raw" and message.TOPIC in RAW_TOPICS else message
            recorder.add_received([_rx(wire, t_recv, message.TOPIC)])
        recorder.add_station([Command(t=WALL0 + 0.015, v_des=(0.2, 0.2, 0.0))])
        recorder.write_ready(WALL0 + 0.021)
        record = recorder.close()
        assert record["reordered"] == "1" and "/drone/heartbeat=1" in record["skipped"]
    written = {}
    for kind, path in logs.items():
        with open(path, "rb") as f:
            written[kind] = [
                (ch.topic, m.log_time, m.publish_time, m.sequence, m.data)
                for _, ch, m in make_reader(f).iter_messages(log_time_order=False)
            ]
    assert written["raw"] == written["typed"]
    older = [w for w in written["raw"] if w[0] == Estimate.TOPIC][1]
    assert older[1] == round(5.0 * 1e9) and older[2] == round(4.99 * 1e9)
    with FlightLogReader(logs["raw"]) as log:
        status = [e.message for e in log.iter_messages(topics=[DroneStatus.TOPIC])]
    assert status == [DroneStatus(t=5.003, reason="watchdog hold", realtime_factor=0.5)]
