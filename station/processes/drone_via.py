"""How a training session runs its drone (``--via`` of ``train`` and ``experiment``)."""

from __future__ import annotations

from enum import StrEnum


class DroneVia(StrEnum):
    """The simulator behind the link (``hapteleop drone --sim``), or the simulated flight
    controller behind MAVLink with the bridge on the companion's side (``hapteleop fc-sim``
    and ``hapteleop drone --fc``: the real vehicle's path, docs/real_vehicle.md)."""

    SIM = "sim"
    MAVLINK = "mavlink"
