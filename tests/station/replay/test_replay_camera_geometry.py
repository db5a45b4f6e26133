"""A log without ``/drone/camera_info``: replay's fallback description comes from the log's own
session metadata, the recorded image size and extrinsics and the intrinsics of the vehicle
that flew (not the simulator's camera)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drone_link.vehicle.info import CameraGeometry
from station.replay.replay_model import fallback_camera_info

R_CQ = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]


def _metadata(**session: str) -> dict[str, dict[str, str]]:
    base = {
        "camera": "320x240",
        "extrinsics_R_CQ": json.dumps(R_CQ),
        "extrinsics_p_QC_Q": json.dumps([0.1, 0.0, 0.05]),
    }
    return {"session": base | session}


def test_the_intrinsics_are_those_of_the_logged_vehicle_at_the_logged_size() -> None:
    info = fallback_camera_info(_metadata(vehicle="quad250_d435"), 1.0)
    assert info is not None
    geometry = CameraGeometry.from_camera_info(info)
    # assets/vehicles/quad250_d435.json: 640x480, fx = fy = 383, cx = 319.5, cy = 239.5;
    # half the size: the focal lengths halve, pixel centres stay at integers
    k = geometry.intrinsics
    assert (k.width, k.height) == (320, 240)
    assert (k.fx, k.fy, k.cx, k.cy) == pytest.approx((191.5, 191.5, 159.5, 119.5))
    np.testing.assert_array_equal(geometry.R_CQ, R_CQ)
    np.testing.assert_array_equal(geometry.p_QC_Q, [0.1, 0.0, 0.05])


def test_no_description_when_the_log_names_an_unknown_vehicle_or_no_camera() -> None:
    assert fallback_camera_info(_metadata(vehicle="no_such_vehicle"), 1.0) is None
    assert fallback_camera_info({"session": {"vehicle": "mk_quadro"}}, 1.0) is None
