"""JSON encoding and JSON Schemas of the small messages."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drone_link.flightlog import RecordingError
from drone_link.flightlog.schemas import (
    CLASS_BY_SCHEMA,
    decode_message,
    encode_message,
    json_schema,
    schema_bytes,
    schema_name,
)
from drone_link.messages import (
    MESSAGE_BY_TOPIC,
    SMALL_MESSAGES,
    Estimate,
    GroundTruth,
    HapticState,
    Imu,
    Message,
)

ISSUE_FIELDS = {
    "/station/command": {"t", "v_des", "yaw_rate"},
    "/drone/estimate": {"t", "v", "roll", "pitch", "omega"},
    "/drone/ground_truth": {"t", "v", "position", "roll", "pitch", "yaw"},
    "/drone/obstacle": {"t", "v_obs", "points"},
    "/drone/imu": {"t", "gyro", "accel"},
    "/drone/yaw_rate": {"t", "commanded", "measured"},
    "/haptic/state": {"t", "position", "velocity", "force", "buttons"},
}
"""Topics and fields every flight log carries (docs/recording.md)."""


def _conforms(value: object, schema: dict) -> bool:
    """A small JSON-Schema subset check (type, items, min/maxItems, enum, properties)."""
    types = schema.get("type")
    types = [types] if isinstance(types, str) else types
    kind = {
        "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
        "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
        "string": lambda v: isinstance(v, str),
        "null": lambda v: v is None,
        "array": lambda v: isinstance(v, list),
        "object": lambda v: isinstance(v, dict),
    }
    if types and not any(kind[t](value) for t in types):
        return False
    if "enum" in schema and value not in schema["enum"]:
        return False
    if isinstance(value, list):
        if not schema.get("minItems", 0) <= len(value) <= schema.get("maxItems", 10**9):
            return False
        return all(_conforms(v, schema.get("items", {})) for v in value)
    if isinstance(value, dict):
        if any(k not in value for k in schema.get("required", ())):
            return False
        props = schema.get("properties", {})
        return all(_conforms(v, props[k]) for k, v in value.items() if k in props)
    return True


def _random(cls: type[Message], rng: np.random.Generator) -> Message:
    """An instance of ``cls`` with every numeric field random (enums and strings default)."""
    kwargs: dict[str, object] = {}
    for f in dataclasses.fields(cls):
        kind = str(f.type)
        if kind == "float":
            kwargs[f.name] = float(rng.normal())
        elif kind == "int":
            kwargs[f.name] = int(rng.integers(0, 1000))
        elif kind == "Vec3":
            kwargs[f.name] = tuple(rng.normal(size=3).tolist())
        elif kind == "tuple[Vec3, ...]":
            kwargs[f.name] = tuple(tuple(p) for p in rng.normal(size=(4, 3)).tolist())
        elif kind == "tuple[float, ...]":
            kwargs[f.name] = tuple(rng.normal(size=9).tolist())
    return cls(**kwargs)


def test_issue_topics_and_fields_are_recorded() -> None:
    for topic, fields in ISSUE_FIELDS.items():
        cls = MESSAGE_BY_TOPIC[topic]
        props = set(json_schema(cls)["properties"])
        assert fields <= props, (topic, fields - props)


@pytest.mark.parametrize("cls", SMALL_MESSAGES, ids=lambda c: c.__name__)
def test_encoding_is_to_dict_as_strict_json_and_fits_the_schema(cls, rng) -> None:
    for _ in range(20):
        msg = _random(cls, rng)
        data = encode_message(msg)
        parsed = json.loads(data, parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
        assert parsed == json.loads(json.dumps(msg.to_dict()))
        schema = json.loads(schema_bytes(cls))
        assert _conforms(parsed, schema)
        assert set(parsed) == set(schema["properties"]) == set(schema["required"])
        back, raw = decode_message(cls, data)
        assert back == msg
        assert raw == parsed


def test_schema_self_check_rejects_bad_values() -> None:
    schema = json_schema(Imu)
    good = Imu(t=1.0).to_dict()
    assert _conforms(good, schema)
    assert not _conforms({**good, "gyro": [1.0, 2.0]}, schema)
    assert not _conforms({**good, "t": "1.0"}, schema)
    assert not _conforms({k: v for k, v in good.items() if k != "accel"}, schema)
    assert not _conforms({**HapticState(t=0.0).to_dict(), "buttons": 1.5}, json_schema(HapticState))


def test_schema_names_and_enum_values() -> None:
    assert schema_name(Imu) == "hapteleop.Imu"
    assert CLASS_BY_SCHEMA["hapteleop.GroundTruth"] is GroundTruth
    health = json_schema(Estimate)["properties"]["health"]
    assert health["enum"] == ["ok", "degraded", "failed"]


def test_non_finite_numbers_are_null_and_read_back_as_nan() -> None:
    msg = Estimate(t=2.5, v=(math.nan, 1.0, math.inf), roll=-math.inf)
    data = encode_message(msg)
    parsed = json.loads(data, parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
    assert parsed["v"] == [None, 1.0, None] and parsed["roll"] is None
    assert _conforms(parsed, json_schema(Estimate))
    back, _ = decode_message(Estimate, data)
    assert math.isnan(back.v[0]) and back.v[1] == 1.0 and math.isnan(back.v[2])
    assert math.isnan(back.roll) and back.t == 2.5 and not back.is_finite()


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(
    t=st.floats(min_value=0.0, max_value=1e9),
    v=st.tuples(finite, finite, finite),
    buttons=st.integers(min_value=0, max_value=2**31),
)
def test_any_finite_values_round_trip_bit_for_bit(t, v, buttons) -> None:
    msg = HapticState(t=t, position=v, velocity=v[::-1], force=(0.0, -0.0, v[0]), buttons=buttons)
    back, _ = decode_message(HapticState, encode_message(msg))
    assert back == msg
    assert [math.copysign(1.0, x) for x in back.force] == [math.copysign(1.0, x) for x in msg.force]


def test_float_times_survive_exactly() -> None:
    t = 1234.567890123456789
    back, _ = decode_message(Imu, encode_message(Imu(t=t, gyro=(1e-300, -0.0, 3.0))))
    assert back.t == t and back.gyro == (1e-300, -0.0, 3.0)


def test_numpy_numbers_in_a_message_built_by_hand_are_written_as_numbers() -> None:
    msg = Imu(t=np.float64(2.5), gyro=(np.float64(0.1), np.float32(0.5), 0.0))
    parsed = json.loads(encode_message(msg))
    assert parsed["t"] == 2.5 and parsed["gyro"] == [0.1, 0.5, 0.0]


def test_the_json_reads_back_with_the_standard_library_to_the_same_floats() -> None:
    values = (1e-05, 1e16, 5e-324, 1.7976931348623157e308, 0.1 + 0.2, -0.0)
    msg = Imu(t=1.5, gyro=values[:3], accel=values[3:])
    parsed = json.loads(encode_message(msg))
    assert [*parsed["gyro"], *parsed["accel"]] == list(values)
    assert math.copysign(1.0, parsed["accel"][2]) == -1.0


@pytest.mark.parametrize(
    "data", [b"not json", b"[1, 2]", b'{"t": 1.0, "gyro": [1, 2]}', b'{"gyro": [1, 2, 3]}']
)
def test_bad_bytes_raise_recording_error(data: bytes) -> None:
    with pytest.raises(RecordingError):
        decode_message(Imu, data)
