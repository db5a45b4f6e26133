"""Message dataclasses: JSON round trip, validation at the boundary, finiteness check."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drone_link.messages import (
    MESSAGE_BY_TOPIC,
    SMALL_MESSAGES,
    Command,
    DroneStatus,
    Estimate,
    FlightMode,
    Health,
    MessageError,
    Obstacle,
)


def test_every_small_message_round_trips_through_json() -> None:
    for cls in SMALL_MESSAGES:
        msg = cls(t=1.25)
        data = json.loads(json.dumps(msg.to_dict()))
        assert data["t"] == 1.25
        assert cls.from_dict(data) == msg
    assert set(MESSAGE_BY_TOPIC) == {cls.TOPIC for cls in SMALL_MESSAGES}
    assert len(MESSAGE_BY_TOPIC) == len(SMALL_MESSAGES)


def test_field_layout_matches_the_documented_topics() -> None:
    msg = Obstacle(t=2.0, v_obs=(0.1, -0.2, 0.0), points=((1.0, 2.0, 3.0), (4.0, 5.0, 6.0)))
    assert msg.to_dict() == {
        "t": 2.0,
        "v_obs": [0.1, -0.2, 0.0],
        "points": [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
    }
    assert Command.TOPIC == "/station/command"
    assert set(Command(t=0.0).to_dict()) == {"t", "v_des", "yaw_rate"}
    status = DroneStatus(t=0.0, mode=FlightMode.FLYING, health=Health.DEGRADED).to_dict()
    assert status["mode"] == "flying" and status["health"] == "degraded"


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"v_des": [0, 0, 0], "yaw_rate": 0.0}, "missing field 't'"),
        ({"t": 0.0, "v_des": [0, 0], "yaw_rate": 0.0}, "3-vector"),
        ({"t": 0.0, "v_des": "000", "yaw_rate": 0.0}, "3-vector"),
        ({"t": "now", "v_des": [0, 0, 0]}, "expected a number"),
        ({"t": True}, "expected a number"),
        ([1, 2, 3], "expected a mapping"),
    ],
)
def test_bad_command_dicts_are_rejected_with_a_clear_message(data, fragment) -> None:
    with pytest.raises(MessageError, match=fragment):
        Command.from_dict(data)


def test_unknown_enum_values_are_rejected() -> None:
    with pytest.raises(MessageError, match="unknown flight mode"):
        DroneStatus.from_dict({"t": 0.0, "mode": "barrel_roll"})
    for unhashable in (["flying"], {"mode": "flying"}):
        with pytest.raises(MessageError, match="unknown flight mode"):
            DroneStatus.from_dict({"t": 0.0, "mode": unhashable})
        with pytest.raises(MessageError, match="unknown health"):
            DroneStatus.from_dict({"t": 0.0, "health": unhashable})


@pytest.mark.parametrize(
    "v",
    [
        [0.5, 0.0, 0.25],
        (0.5, 0, 0.25),
        [np.float32(0.5), np.int64(0), 0.25],
        np.array([0.5, 0, 0.25]),
    ],
)
def test_numbers_of_any_numeric_type_are_read_as_floats(v) -> None:
    message = Estimate.from_dict({"t": 1, "v": v, "roll": np.float64(0.125), "health": "ok"})
    assert message.v == (0.5, 0.0, 0.25) and message.t == 1.0 and message.roll == 0.125
    assert all(type(x) is float for x in (*message.v, message.t, message.roll))
    assert message.health is Health.OK


@pytest.mark.parametrize("bad", [[True, 0.0, 0.0], [0.5, "0", 0.0], [0.0, 0.0, None]])
def test_a_vector_with_a_non_number_is_rejected_wherever_it_is(bad) -> None:
    with pytest.raises(MessageError, match=r"Estimate\.v: expected a number"):
        Estimate.from_dict({"t": 0.0, "v": bad})


def test_is_finite_flags_nan_and_inf_anywhere() -> None:
    assert Command(t=0.0, v_des=(0.1, 0.2, 0.3), yaw_rate=0.1).is_finite()
    assert not Command(t=0.0, v_des=(0.1, math.nan, 0.3)).is_finite()
    assert not Command(t=0.0, yaw_rate=math.inf).is_finite()
    assert not Estimate(t=math.nan).is_finite()
    assert not Obstacle(t=0.0, points=((0.0, 0.0, math.inf),)).is_finite()
