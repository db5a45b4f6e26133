"""What :class:`~drone_link.mavlink.bridge.MavlinkBackend` is configured with: the set-points
the board receives (:class:`FcMode`) and the bridge's rates, timeouts and ids
(:class:`BridgeConfig`; docs/real_vehicle.md)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from drone_link.estimation.estimator_config import EstimatorConfig
from drone_link.mavlink.connection import mavlink


class FcMode(StrEnum):
    """What the board receives: attitude set-points (the paper's split) or velocity."""

    ATTITUDE = "attitude"
    VELOCITY = "velocity"


@dataclass(frozen=True)
class BridgeConfig:
    """Rates, timeouts and ids of :class:`~drone_link.mavlink.bridge.MavlinkBackend`."""

    fc_mode: FcMode = FcMode.ATTITUDE
    imu_rate_hz: float = 250.0
    """``HIGHRES_IMU`` rate asked of the board [Hz]."""
    attitude_rate_hz: float = 50.0
    """``ATTITUDE`` rate asked (the board's heading, for the set-point quaternion) [Hz]."""
    control_rate_hz: float = 100.0
    """Flight modes, tracker and set-points [Hz of board time]."""
    board_timeout_s: float = 0.5
    """MAVLink silence [s] that counts as the board link lost."""
    camera_timeout_s: float = 1.0
    """Camera silence [s] reported in the status."""
    max_frame_age_s: float = 0.25
    """A frame older than this [s of board time] when it is read is skipped: the avoidance
    would place its points with today's height, the odometry would difference it with
    today's attitude."""
    offboard_after_s: float = 0.2
    """Set-points streamed [s] before ``OFFBOARD`` is asked (PX4 wants them first)."""
    retry_s: float = 0.5
    """Period [s] of repeated requests (intervals, ``OFFBOARD``) until the board complies."""
    status_rate_hz: float = 10.0
    timesync_rate_hz: float = 10.0
    """``TIMESYNC`` requests to the board [Hz] (PX4 sends its own at 10 Hz)."""
    ground_truth_from_board: bool = False
    """Republish ``LOCAL_POSITION_NED`` as ``/drone/ground_truth`` and count fc-sim's
    ``Collision N`` status texts in ``DroneStatus.collisions`` (the bridge's module
    docstring)."""
    system: int = 1
    component: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
