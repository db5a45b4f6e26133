"""``TIMESYNC`` between the bridge and fc-sim, and a camera on the companion's clock: fc-sim
answers requests with board time; the bridge answers a board's requests with its own, fits
the board's clock from fc-sim's answers, and maps a real source's frame stamps (a TUM
sequence, stamped on the companion's monotonic clock) onto it. fc-sim paced at half the wall
clock (``--speed 0.5``) is a board clock far from the companion's, checked by the board's
own IMU stamps."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from fc_sim_helpers import connect, free_udp_port, mavutil, running_fc_sim, wait_for

from drone_link.camera.spec import SequenceOptions, open_camera_source
from drone_link.mavlink.bridge import MavlinkBackend
from drone_link.mavlink.bridge_config import BridgeConfig
from drone_link.mavlink.connection import COMPONENT_ONBOARD_COMPUTER, open_connection
from drone_link.messages import ColorImage
from drone_link.vehicle.description import load_vehicle

pytestmark = pytest.mark.integration
VEHICLE = load_vehicle("mk_quadro")


def test_fc_sim_answers_timesync_with_its_board_time() -> None:
    with running_fc_sim() as sim:
        client = connect(sim.port)
        imu = wait_for(client, "HIGHRES_IMU")
        client.mav.timesync_send(0, 123_456_789)
        reply = wait_for(client, "TIMESYNC", lambda m: m.ts1 == 123_456_789)
        after = wait_for(client, "HIGHRES_IMU")
        assert imu.time_usec * 1e3 <= reply.tc1 <= after.time_usec * 1e3 + 4e6  # ns
        client.close()


def test_the_bridge_answers_a_boards_timesync_request_with_its_clock() -> None:
    port = free_udp_port()
    board = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}",
        source_system=1,
        source_component=mavutil.mavlink.MAV_COMP_ID_AUTOPILOT1,
        dialect="common",
    )
    connection = open_connection(
        f"udpout:127.0.0.1:{port}", system=1, component=COMPONENT_ONBOARD_COMPUTER
    )
    backend = MavlinkBackend(connection, VEHICLE, None, BridgeConfig())
    backend.start()
    try:
        wait_for(board, "HEARTBEAT", timeout_s=60.0)  # the bridge's: now the board can answer
        request = wait_for(board, "TIMESYNC", lambda m: m.tc1 == 0)  # the bridge asks, too
        assert abs(request.ts1 * 1e-9 - time.monotonic()) < 5.0
        before = time.monotonic()
        board.mav.timesync_send(0, 987_654_321)
        reply = wait_for(board, "TIMESYNC", lambda m: m.ts1 == 987_654_321, timeout_s=60.0)
        assert before <= reply.tc1 * 1e-9 <= time.monotonic()  # the companion's clock [ns]
    finally:
        backend.stop()
        connection.close()
        board.close()
        assert backend.error is None, backend.error


def test_the_bridge_maps_a_companion_camera_onto_a_board_clock_of_known_skew(
    shared_data: Path,
) -> None:
    with running_fc_sim("--speed", "0.5", "--start=-2.0,0.0,0") as sim:
        connection = open_connection(
            f"udpout:127.0.0.1:{sim.port}", system=1, component=COMPONENT_ONBOARD_COMPUTER
        )
        camera = open_camera_source(
            f"sequence:{shared_data / 'tum_fr1_xyz_first10'}",
            nominal=VEHICLE.camera,
            sequence=SequenceOptions(intrinsics="fr1", loop=True),
        )
        backend = MavlinkBackend(
            connection, VEHICLE, camera, BridgeConfig(), camera_on_board_clock=False
        )
        backend.start()
        try:
            deadline = time.monotonic() + 120.0
            while (m := backend.clock_sync.map) is None or m.samples < 24:  # 2.4 s at 10 Hz
                assert time.monotonic() < deadline, backend.clock_sync.map
                time.sleep(0.1)
            backend.poll_frames()  # mapped before the estimate settled
            frames: list[ColorImage] = []
            lags: list[float] = []  # mapped arrival − board stamp of the newest IMU sample
            while len(frames) < 5 or len(lags) < 50:
                assert time.monotonic() < deadline, "no frames reached the estimator"
                frames += [f for f in backend.poll_frames() if isinstance(f, ColorImage)]
                backend.poll_telemetry()
                with backend._lock:
                    t_sample, arrival = backend._t, backend._t_wall_of_t
                    clock = backend.clock_sync.map
                assert clock is not None
                lags.append(clock.to_board(arrival) - t_sample)
                if frames:
                    # on the board's clock: behind the board's newest sample by the odometry's
                    # time (seconds on a loaded host), never ahead; the companion's stamps
                    # are the machine's uptime, thousands of seconds away
                    assert -10.0 < frames[-1].t - t_sample < 0.2, (frames[-1].t, t_sample)
                time.sleep(0.05)
        finally:
            backend.stop()
            connection.close()
            assert backend.error is None, backend.error
    # fc-sim keeps 0.5 board s per wall s on average; on a loaded host it falls behind and
    # catches up (0.3–0.63 seen over the 2.4 s window), so its known skew is checked by
    # test_timesync.py and the mapping here by the board's own stamps
    assert 0.1 < clock.rate < 1.5, clock
    # The board's own stamps check the mapping: a sample arrives after it was taken, so the
    # lag is the delivery delay (a few of fc-sim's 4 ms steps) plus the mapping's error. On a
    # loaded host fc-sim's pace varies between exchanges, which the mapping follows with a
    # delay: its error then reaches ≈ 0.1 s, within the bridge's frame-age bound (0.25 s).
    lags.sort()
    worst, median = lags[0], lags[len(lags) // 2]
    print(f"mapped IMU arrival − stamp: median {1e3 * median:.1f} ms, worst {1e3 * worst:.1f} ms")
    assert abs(median) < 0.05 and worst > -0.25, (median, worst)
