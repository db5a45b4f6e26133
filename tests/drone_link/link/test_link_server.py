"""Drone-side transport with the stub vehicle on loopback: only valid commands reach the
vehicle, bad input is counted and never stalls telemetry, and the watchdog holds then lands."""

from __future__ import annotations

import math
import time

import msgpack
import numpy as np
import pytest
import zmq
from link_test_helpers import running_server, wait_until
from link_vehicle_stub import StubVehicle

from drone_link.link.control import DroneHeartbeat, StationHeartbeat
from drone_link.link.protocol import DRONE_TO_STATION, PROTOCOL_VERSION, decode
from drone_link.link.server import LinkServer, ServerConfig
from drone_link.link.watchdog import WatchdogAction, WatchdogConfig
from drone_link.messages import Command, DroneStatus, FlightMode, ModeRequest

pytestmark = pytest.mark.integration


def flying_vehicle() -> StubVehicle:
    vehicle = StubVehicle()
    vehicle.mode = FlightMode.FLYING
    return vehicle


def test_only_valid_commands_reach_the_vehicle(raw_sender_factory) -> None:
    vehicle = flying_vehicle()
    with running_server(vehicle) as server:
        tx = raw_sender_factory(server.endpoints)
        good = Command(t=1.0, v_des=(0.5, 0.0, 0.0), yaw_rate=0.1)
        tx.message(good, seq=10)
        assert wait_until(lambda: len(vehicle.commands) == 1)
        tx.message(Command(t=1.0, v_des=(math.nan, 0.0, 0.0)), seq=11)
        tx.message(Command(t=1.0, v_des=(0.0, math.inf, 0.0)), seq=12)
        tx.message(Command(t=1.0, v_des=(5.0, 0.0, 0.0)), seq=13)
        tx.message(Command(t=1.0, yaw_rate=9.0), seq=14)
        tx.message(Command(t=1.0, v_des=(0.2, 0.0, 0.0)), seq=10)  # stale
        tx.message(Command(t=1.0, v_des=(0.2, 0.0, 0.0)), seq=3)  # stale
        wrong_version = msgpack.packb(
            {**good.to_dict(), "proto": PROTOCOL_VERSION + 1, "seq": 20, "stamp": 0.0, "sender": 77}
        )
        tx.frames([Command.TOPIC.encode(), wrong_version])
        last = Command(t=2.0, v_des=(0.0, -0.3, 0.0))
        tx.message(last, seq=21)
        assert wait_until(lambda: server.counters.accepted == 2)
        c = server.counters
        assert (c.rejected_invalid, c.rejected_stale, c.dropped_version) == (4, 2, 1)
    assert vehicle.commands == [good, last]


@pytest.mark.parametrize("v_des", [["0.5", "0", "0"], [True, False, False]], ids=repr)
def test_non_numeric_velocities_never_reach_the_vehicle(raw_sender_factory, v_des) -> None:
    """Regression: strings flew at 0.63 m/s and booleans into a collision."""
    vehicle = flying_vehicle()
    with running_server(vehicle) as server:
        tx = raw_sender_factory(server.endpoints)
        header = {"proto": PROTOCOL_VERSION, "seq": 1, "stamp": time.time(), "sender": 77}
        tx.frames([Command.TOPIC.encode(), msgpack.packb({**header, "t": 0.0, "v_des": v_des})])
        tx.message(Command(t=1.0), seq=2)
        assert wait_until(lambda: server.counters.accepted == 1)
        assert server.counters.dropped_malformed == 1
    assert vehicle.commands == [Command(t=1.0)]


def test_garbage_is_counted_and_telemetry_keeps_flowing(raw_sender_factory) -> None:
    rng = np.random.default_rng(5)
    vehicle = flying_vehicle()
    with running_server(vehicle) as server:
        context = zmq.Context()
        sub = context.socket(zmq.SUB)
        sub.linger = 0
        sub.setsockopt(zmq.SUBSCRIBE, b"/drone/estimate")
        sub.connect(server.endpoints.telemetry_url)
        tx = raw_sender_factory(server.endpoints)
        try:
            assert sub.poll(2000), "no telemetry before the garbage"
            sub.recv_multipart()
            for i in range(300):
                tx.frames([bytes(rng.integers(0, 256, rng.integers(0, 40), dtype=np.uint8))])
                tx.frames([Command.TOPIC.encode(), rng.bytes(30)])
                tx.frames([b"/station/launch_missiles", msgpack.packb({"x": i})])
                tx.frames([Command.TOPIC.encode(), b"\x80", b"extra", b"frames"])
            tx.frames([Command.TOPIC.encode(), bytes(100_000)])  # > 16 KiB payload limit
            received = 0
            deadline = time.monotonic() + 0.5
            while time.monotonic() < deadline:
                if sub.poll(100):
                    decode(sub.recv_multipart(), DRONE_TO_STATION)
                    received += 1
            c = server.counters
            assert wait_until(lambda: c.dropped >= 1201)
            assert c.dropped_unknown_topic == 300
            assert c.dropped_oversized == 1
            assert c.dropped_malformed == 900
            assert received >= 20  # 100 Hz estimate for 0.5 s: flowing, not stalled
        finally:
            context.destroy(linger=0)
    assert vehicle.commands == []


def test_a_peer_above_maxmsgsize_is_cut_off_without_harm(raw_sender_factory) -> None:
    vehicle = flying_vehicle()
    config = ServerConfig(max_message_bytes=64 * 1024)
    with running_server(vehicle, config) as server:
        hostile = raw_sender_factory(server.endpoints, sender=5)
        hostile.frames([Command.TOPIC.encode(), bytes(1 << 20)])
        tx = raw_sender_factory(server.endpoints, sender=6)
        tx.message(Command(t=0.0, v_des=(0.1, 0.0, 0.0)))
        assert wait_until(lambda: len(vehicle.commands) == 1)
        assert server.counters.dropped == 0


def test_watchdog_holds_then_lands_and_mode_requests_pass(raw_sender_factory) -> None:
    vehicle = StubVehicle()
    with running_server(vehicle) as server:
        tx = raw_sender_factory(server.endpoints)
        tx.message(ModeRequest(t=0.0, request="arm"))
        tx.message(ModeRequest(t=0.0, request="take_off"))
        assert wait_until(lambda: vehicle.mode is FlightMode.FLYING)
        for _ in range(20):
            tx.message(Command(t=0.0, v_des=(0.4, 0.0, 0.0)))
            time.sleep(0.01)
        t_last_command = time.monotonic()
        assert server.watchdog_action is WatchdogAction.FLY
        assert wait_until(lambda: "hold_hover" in vehicle.calls, 2.0)
        t_hold = time.monotonic()
        for _ in range(10):  # heartbeats only: hover, no landing
            t_last_message = time.monotonic()
            tx.message(StationHeartbeat(t=0.0))
            time.sleep(0.1)
        assert "land" not in vehicle.calls
        assert wait_until(lambda: "land" in vehicle.calls, 4.0)
        t_land = time.monotonic()
        assert wait_until(lambda: vehicle.mode is FlightMode.LANDED)
    assert vehicle.calls[:2] == ["arm", "take_off"]
    assert vehicle.calls[2:] == ["hold_hover", "land"]
    assert t_hold - t_last_command >= 0.2 - 0.02  # never early (the 5 ms poll is the slack)
    assert t_land - t_last_message >= 2.0 - 0.02


def test_a_stall_of_the_server_is_not_silence_of_the_station(raw_sender_factory) -> None:
    """The server's clock jumps 2.5 s between two checks, as when its thread got no CPU;
    the station commands throughout: no hold, no landing."""
    stalled_s = [0.0]
    vehicle = flying_vehicle()
    with running_server(vehicle, clock=lambda: time.monotonic() + stalled_s[0]) as server:
        tx = raw_sender_factory(server.endpoints)
        for i in range(80):
            if i == 30:
                assert server.watchdog_action is WatchdogAction.FLY
                stalled_s[0] = 2.5
                time.sleep(0.03)  # the server checks (every 4 ms) before the next command
            tx.message(Command(t=0.0, v_des=(0.4, 0.0, 0.0)))
            time.sleep(0.01)
        assert wait_until(lambda: server.counters.accepted == 80)
        assert server.watchdog_action is WatchdogAction.FLY
    assert vehicle.calls == []


def test_watchdog_reasons_reach_the_vehicle_status(raw_sender_factory) -> None:
    vehicle = flying_vehicle()
    config = ServerConfig(watchdog=WatchdogConfig(command_timeout_s=0.1, link_timeout_s=0.3))
    with running_server(vehicle, config) as server:
        context = zmq.Context()
        sub = context.socket(zmq.SUB)
        sub.linger = 0
        sub.setsockopt(zmq.SUBSCRIBE, DroneStatus.TOPIC.encode())
        sub.connect(server.endpoints.telemetry_url)
        tx = raw_sender_factory(server.endpoints)
        try:
            tx.message(Command(t=0.0, v_des=(0.4, 0.0, 0.0)))
            assert wait_until(lambda: "land" in vehicle.calls)
            status = None
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline and (status is None or status.mode.value != "landed"):
                if sub.poll(200):
                    status = decode(sub.recv_multipart(), DRONE_TO_STATION).message
        finally:
            context.destroy(linger=0)
    assert vehicle.calls == ["hold_hover", "land"]
    assert status is not None and status.autonomous_changes == 2
    assert status.reason.startswith("link lost: no valid message from the station for 0.3")


def test_heartbeat_reports_counters_and_latency(raw_sender_factory) -> None:
    vehicle = flying_vehicle()
    with running_server(vehicle) as server:
        context = zmq.Context()
        sub = context.socket(zmq.SUB)
        sub.linger = 0
        sub.setsockopt(zmq.SUBSCRIBE, DroneHeartbeat.TOPIC.encode())
        sub.connect(server.endpoints.telemetry_url)
        tx = raw_sender_factory(server.endpoints)
        try:
            for _ in range(30):
                tx.message(Command(t=0.0))
                time.sleep(0.005)
            tx.frames([b"junk"])
            assert wait_until(lambda: server.counters.dropped == 1)
            beat = None
            deadline = time.monotonic() + 2.0
            # A heartbeat sent before the junk was read may still be queued: wait for one after.
            while time.monotonic() < deadline and (beat is None or beat.dropped_malformed < 1):
                if sub.poll(200):
                    beat = decode(sub.recv_multipart(), DRONE_TO_STATION).message
        finally:
            context.destroy(linger=0)
    assert beat is not None
    assert beat.accepted == 30 and beat.dropped_malformed == 1
    assert beat.latency_samples == 30
    assert 0.0 < beat.command_latency_p50 <= beat.command_latency_p99 < 1.0
    assert beat.watchdog in {a.value for a in WatchdogAction}


def test_binding_a_busy_port_is_a_plain_os_error() -> None:
    with running_server(StubVehicle()) as server, pytest.raises(OSError, match="cannot bind"):
        LinkServer(StubVehicle(), server.endpoints)
