"""Opening a MAVLink 2 connection with pymavlink, and the errors of this package.

URLs are pymavlink's: ``udpin:HOST:PORT`` (listen; answers the last peer heard),
``udpout:HOST:PORT`` (send first), ``tcp:HOST:PORT``, ``tcpin:HOST:PORT`` or a serial device
``/dev/ttyACM0,921600``. MAVLink 2 is chosen before pymavlink is imported (its ``MAVLINK20``
switch), with the ``common`` dialect.
"""

from __future__ import annotations

import os
from typing import Any

from drone_link.errors import DroneLinkError

os.environ["MAVLINK20"] = "1"  # read by pymavlink when it loads a dialect: set first

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

__all__ = ["MavlinkError", "mavlink", "open_connection"]

COMPONENT_AUTOPILOT = mavlink.MAV_COMP_ID_AUTOPILOT1
COMPONENT_ONBOARD_COMPUTER = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
FORCE_DISARM = 21196.0
"""param2 of ``MAV_CMD_COMPONENT_ARM_DISARM`` that disarms in the air (MAVLink common)."""
_SCHEMES = ("udpin:", "udpout:", "udp:", "tcp:", "tcpin:", "/dev/", "COM")


class MavlinkError(DroneLinkError):
    """A MAVLink connection cannot be opened or is unusable; the message is one line."""


def open_connection(url: str, *, system: int, component: int) -> Any:
    """A pymavlink connection (``mavutil.mavfile``) to ``url`` speaking MAVLink 2 as
    ``system``/``component``; :class:`MavlinkError` when it cannot be opened."""
    if not url.startswith(_SCHEMES):
        raise MavlinkError(
            f"MAVLink URL {url!r} must start with one of udpin:, udpout:, tcp:, tcpin: or be a "
            "serial device such as /dev/ttyACM0,921600"
        )
    try:
        connection = mavutil.mavlink_connection(
            url,
            source_system=system,
            source_component=component,
            dialect="common",
            autoreconnect=True,
        )
    except Exception as exc:  # sockets, pyserial and URL parsing each raise their own types:
        # every failure to open is the user's URL or device
        raise MavlinkError(f"cannot open MAVLink {url}: {exc}") from exc
    if connection.WIRE_PROTOCOL_VERSION != "2.0":
        connection.close()
        raise MavlinkError("pymavlink did not select MAVLink 2 (MAVLINK20 set too late)")
    return connection
