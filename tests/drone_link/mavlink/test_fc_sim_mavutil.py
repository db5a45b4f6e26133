"""``hapteleop fc-sim`` checked by pymavlink's ``mavutil`` client (not written here), as a real
process over real UDP: heartbeat and PX4 mode, MAVLink 2, message intervals, arming, the
offboard rules and the forced disarm. Durations are bounded in board time (``time_usec``)."""

from __future__ import annotations

import math

import pytest
from fc_sim_helpers import connect, mavutil, running_fc_sim, wait_for

from drone_link.vehicle.description import load_vehicle

pytestmark = pytest.mark.integration

M = mavutil.mavlink
FORCE = 21196


def _ack(client, command: int) -> int:
    return wait_for(client, "COMMAND_ACK", lambda m: m.command == command).result


def _board_time(client) -> float:
    return wait_for(client, "HIGHRES_IMU").time_usec * 1e-6


def _hover_fraction() -> float:
    airframe = load_vehicle("mk_quadro").airframe
    return airframe.weight_N / airframe.thrust_max_N


def _send_attitude(client, thrust: float, t_ms: int = 0) -> None:
    client.mav.set_attitude_target_send(
        t_ms, 1, 1, M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
        | M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE,
        [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, thrust,
    )  # fmt: skip


def _stream_until(client, thrust: float, until) -> object:
    """Stream attitude set-points at ≈ 50 Hz of board time until ``until(msg)`` on a message."""
    next_t = -math.inf
    while True:
        msg = wait_for(client, ["HIGHRES_IMU", "HEARTBEAT", "STATUSTEXT", "COMMAND_ACK"])
        if msg.get_type() == "HIGHRES_IMU" and msg.time_usec * 1e-6 >= next_t:
            next_t = msg.time_usec * 1e-6 + 0.02
            _send_attitude(client, thrust, msg.time_usec // 1000)  # stamped as the bridge does
        if until(msg):
            return msg


def test_mavutil_sees_a_px4_board_that_arms_flies_offboard_and_leaves_it_without_setpoints():
    with running_fc_sim() as sim:
        client = connect(sim.port)
        beat = wait_for(client, "HEARTBEAT")
        assert beat.autopilot == M.MAV_AUTOPILOT_PX4 and beat.type == M.MAV_TYPE_QUADROTOR
        assert beat.get_msgbuf()[0] == 0xFD  # MAVLink 2 magic byte
        assert client.flightmode == "MANUAL" and not client.motors_armed()

        client.mav.command_long_send(
            1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
            M.MAVLINK_MSG_ID_HIGHRES_IMU, 5000, 0, 0, 0, 0, 0,
        )  # fmt: skip
        assert _ack(client, M.MAV_CMD_SET_MESSAGE_INTERVAL) == M.MAV_RESULT_ACCEPTED
        for _ in range(30):  # samples sent at the old interval may still be queued
            wait_for(client, "HIGHRES_IMU")
        stamps = [wait_for(client, "HIGHRES_IMU").time_usec * 1e-6 for _ in range(400)]
        rate_hz = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        assert 190.0 <= rate_hz <= 210.0, rate_hz

        client.set_mode("OFFBOARD")  # no set-points yet: PX4 refuses
        assert _ack(client, M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_DENIED
        assert "no set-points" in wait_for(client, "STATUSTEXT").text

        client.arducopter_arm()
        assert _ack(client, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
        wait_for(client, "HEARTBEAT", lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)

        climb = 1.3 * _hover_fraction()
        _stream_until(client, climb, lambda m: m.get_type() == "HIGHRES_IMU")
        client.set_mode("OFFBOARD")
        _stream_until(client, climb, lambda m: m.get_type() == "COMMAND_ACK" and m.result == 0)
        _stream_until(
            client, climb, lambda m: m.get_type() == "HEARTBEAT" and client.flightmode == "OFFBOARD"
        )
        _stream_until(client, _hover_fraction(), lambda m: getattr(m, "pressure_alt", 0) > 0.5)

        client.arducopter_disarm()  # not forced, in the air: refused
        assert _ack(client, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_DENIED

        t_last = _board_time(client)  # set-points stop here
        lost = wait_for(client, "STATUSTEXT", lambda m: "Offboard signal lost" in m.text)
        assert lost.severity == M.MAV_SEVERITY_CRITICAL
        t_lost = _board_time(client)
        assert 0.45 <= t_lost - t_last <= 0.6, t_lost - t_last
        wait_for(client, "HEARTBEAT", lambda m: client.flightmode == "LAND")

        client.mav.command_long_send(
            1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, FORCE, 0, 0, 0, 0, 0
        )  # fmt: skip
        assert _ack(client, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
        wait_for(client, "HEARTBEAT", lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    # the baseline of docs/real_vehicle.md (run with -s): a client answering the IMU at once
    print("\nmavutil client: " + sim.log.strip().rsplit("; ", 1)[-1])


def test_mavutil_takes_off_and_lands_with_the_boards_own_modes():
    with running_fc_sim() as sim:
        client = connect(sim.port)
        client.arducopter_arm()
        assert _ack(client, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
        client.mav.command_long_send(1, 1, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 1.0)
        assert _ack(client, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_ACCEPTED
        wait_for(client, "HEARTBEAT", lambda m: client.flightmode == "LOITER", timeout_s=30)
        height = -wait_for(client, "LOCAL_POSITION_NED").z
        assert 0.8 <= height <= 1.2, height
        client.mav.command_long_send(1, 1, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
        assert _ack(client, M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
        wait_for(client, "STATUSTEXT", lambda m: "disarmed" in m.text, timeout_s=30)
        assert -wait_for(client, "LOCAL_POSITION_NED").z < 0.2
