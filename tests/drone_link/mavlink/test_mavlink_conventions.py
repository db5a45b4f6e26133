"""The MAVLink conventions of :mod:`drone_link.mavlink` against independent references:
PX4's mode encoding as pymavlink's ``mavutil`` reads it, and the attitude quaternion against
scipy's ZYX Euler angles."""

from __future__ import annotations

import numpy as np
import pytest
from fc_sim_helpers import mavutil
from scipy.spatial.transform import Rotation

from drone_link.control.board_mode import BoardMode
from drone_link.mavlink import px4
from drone_link.mavlink.attitude import euler_of_quaternion, quaternion_of_euler
from drone_link.mavlink.connection import MavlinkError, open_connection

MAVUTIL_NAMES = {
    BoardMode.MANUAL: "MANUAL",
    BoardMode.OFFBOARD: "OFFBOARD",
    BoardMode.TAKEOFF: "TAKEOFF",
    BoardMode.HOLD: "LOITER",
    BoardMode.LAND: "LAND",
}


@pytest.mark.parametrize("mode", list(BoardMode))
def test_px4_custom_modes_read_as_mavutil_names_them(mode):
    custom = px4.custom_mode(mode)
    base = mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert mavutil.interpret_px4_mode(base, custom) == MAVUTIL_NAMES[mode]
    assert px4.mode_of_custom(custom) is mode
    _, main, sub = mavutil.px4_map[MAVUTIL_NAMES[mode]]
    assert px4.mode_of(main, sub) is mode


def test_the_attitude_quaternion_is_scipys_zyx_euler():
    rng = np.random.default_rng(3)
    for roll, pitch, yaw in rng.uniform([-1.0, -1.2, -3.0], [1.0, 1.2, 3.0], (50, 3)):
        x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
        q = quaternion_of_euler(roll, pitch, yaw)
        assert np.allclose(q, [w, x, y, z]) or np.allclose(q, [-w, -x, -y, -z])
        assert np.allclose(euler_of_quaternion([w, x, y, z]), (roll, pitch, yaw))


@pytest.mark.parametrize("url", ["bogus", "udp:nohost", "/dev/ttyNOPE,921600"])
def test_a_bad_mavlink_url_is_a_one_line_error(url):
    with pytest.raises(MavlinkError) as info:
        open_connection(url, system=1, component=191)
    assert "\n" not in str(info.value)
