"""JSON encoding and JSON-Schema schemas of the small flight-log messages.

Every message class of :data:`drone_link.messages.SMALL_MESSAGES` is one MCAP channel with
message encoding ``json`` and a ``jsonschema`` schema named ``hapteleop.<ClassName>``,
generated here from the dataclass fields, so Foxglove and PlotJuggler read the file as it is.
A message is ``msg.to_dict()`` as compact JSON: ``t`` [s] plus the fields, 3-vectors as
``[x, y, z]``, enums as their string values.

Strict JSON has no NaN or infinity: non-finite numbers are written as ``null`` and read back
as NaN (the sign of an infinity is lost; ``Message.is_finite`` tells such messages apart).

Encoding is orjson's [R-ORJSON], for the recorder's 1 kHz haptic states (its speed against the
standard library's: docs/recording.md, *CPU*), numbers in their shortest form that reads back
to the same float (``1e-05`` is written ``0.00001``), non-finite ones as ``null``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import orjson

from drone_link.flightlog.errors import RecordingError
from drone_link.messages import (
    SMALL_MESSAGES,
    FlightMode,
    HapticState,
    Health,
    Message,
    MessageError,
    vec3,
)

SCHEMA_PREFIX = "hapteleop."
"""Schema names are ``hapteleop.<ClassName>``, e.g. ``hapteleop.Imu``."""

_NUMBER = {"type": ["number", "null"]}
_VEC3 = {"type": "array", "items": _NUMBER, "minItems": 3, "maxItems": 3}
_FIELD_SCHEMAS: dict[str, dict[str, Any]] = {
    "float": _NUMBER,
    "int": {"type": "integer"},
    "str": {"type": "string"},
    "Vec3": _VEC3,
    "tuple[Vec3, ...]": {"type": "array", "items": _VEC3},
    "tuple[float, ...]": {"type": "array", "items": _NUMBER},
    "FlightMode": {"type": "string", "enum": [m.value for m in FlightMode]},
    "Health": {"type": "string", "enum": [h.value for h in Health]},
}
_ORJSON_OPTIONS = orjson.OPT_SERIALIZE_NUMPY
"""numpy scalars (a float64 field of a message built by hand) are numbers as well."""


def schema_name(cls: type[Message]) -> str:
    """MCAP schema name of a message class, e.g. ``hapteleop.Command``."""
    return SCHEMA_PREFIX + cls.__name__


def json_schema(cls: type[Message]) -> dict[str, Any]:
    """JSON Schema (draft 2020-12) of one message class, built from its dataclass fields."""
    properties = {}
    for f in dataclasses.fields(cls):
        try:
            properties[f.name] = dict(_FIELD_SCHEMAS[str(f.type)])
        except KeyError as exc:
            raise RecordingError(f"{cls.__name__}.{f.name}: no JSON schema for {f.type}") from exc
    properties["t"] = dict(_NUMBER, description="source timestamp [s]")
    doc = (cls.__doc__ or cls.__name__).strip().splitlines()[0]
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": schema_name(cls),
        "description": f"{doc} Topic {cls.TOPIC}.",
        "type": "object",
        "properties": properties,
        "required": [f.name for f in dataclasses.fields(cls)],
    }


def schema_bytes(cls: type[Message]) -> bytes:
    """The schema of :func:`json_schema` as UTF-8 JSON text (the MCAP schema record's data)."""
    return json.dumps(json_schema(cls), indent=1).encode()


def encode_fields(fields: Mapping[str, Any]) -> bytes:
    """Compact JSON of a message's fields (:meth:`Message.to_dict` layout, or the same values
    as tuples and str-valued enums), non-finite numbers as null; raises
    :class:`RecordingError` for a value that JSON cannot hold."""
    try:
        return orjson.dumps(fields, option=_ORJSON_OPTIONS)
    except TypeError as exc:  # orjson.JSONEncodeError is a TypeError
        raise RecordingError(f"not a JSON message: {exc}") from exc


def encode_message(msg: Message) -> bytes:
    """Compact JSON of ``msg`` (the fields of ``msg.to_dict()``), non-finite numbers as null.

    Fast path for the 1 kHz topics: the instance ``__dict__`` goes straight to orjson (tuples
    become arrays, str-valued enums their values), equal to ``to_dict`` by test.
    """
    return encode_fields(vars(msg))


def _nan_for_null(value: Any) -> Any:
    if value is None:
        return math.nan
    if isinstance(value, list):
        return [_nan_for_null(v) for v in value]
    return value


def decode_message(cls: type[Message], data: bytes) -> tuple[Message, dict[str, Any]]:
    """Parse one JSON message: the typed message (nulls read as NaN) and the raw dict.

    Raises :class:`RecordingError` when the bytes are not JSON or do not fit ``cls``.
    """
    try:
        raw = json.loads(data)
        msg = cls.from_dict({k: _nan_for_null(v) for k, v in raw.items()})
    except (ValueError, AttributeError, MessageError) as exc:
        raise RecordingError(f"bad {cls.__name__} message: {exc}") from exc
    return msg, raw


CLASS_BY_SCHEMA: dict[str, type[Message]] = {schema_name(c): c for c in SMALL_MESSAGES}
"""Message class of every ``hapteleop.*`` schema name."""


HAPTIC_BATCH = SCHEMA_PREFIX + "HapticStateBatch"
"""Schema of ``/haptic/state`` as written by the recorder: consecutive states in one message."""
_HAPTIC_FIELDS = ("position", "velocity", "force")


def haptic_batch_schema() -> dict[str, Any]:
    """JSON Schema of :data:`HAPTIC_BATCH`: parallel arrays, one entry per 1 kHz state."""
    vectors = {"type": "array", "items": _VEC3}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": HAPTIC_BATCH,
        "description": (
            "Consecutive haptic states (HapticState) of the station's 1 kHz loop, in time order. "
            f"Topic {HapticState.TOPIC}."
        ),
        "type": "object",
        "properties": {
            "t": {"type": "array", "items": _NUMBER, "description": "log time [s]"},
            "t_station": {
                "type": "array",
                "items": _NUMBER,
                "description": "source stamp, the station's wall clock [s, Unix]",
            },
            **{name: dict(vectors) for name in _HAPTIC_FIELDS},
            "buttons": {"type": "array", "items": {"type": "integer"}},
        },
        "required": ["t", "t_station", *_HAPTIC_FIELDS, "buttons"],
    }


def encode_haptic_batch(states: Sequence[Mapping[str, Any]], t_s: list[float]) -> bytes:
    """Compact JSON of :data:`HAPTIC_BATCH`: ``states`` in the :meth:`HapticState.to_dict`
    layout, stamped on the station's clock, at log times ``t_s`` [s] (one per state);
    non-finite numbers as null. The fields are not checked beyond being JSON numbers, lists
    and integers (the fast path of the recorder); raises :class:`RecordingError` otherwise."""
    try:
        fields = {
            "t": t_s,
            "t_station": [s["t"] for s in states],
            **{name: [s[name] for s in states] for name in (*_HAPTIC_FIELDS, "buttons")},
        }
        return orjson.dumps(fields, option=_ORJSON_OPTIONS)
    except (KeyError, TypeError) as exc:  # orjson.JSONEncodeError is a TypeError
        raise RecordingError(f"bad haptic state: {exc}") from exc


def decode_haptic_batch(raw: dict[str, Any]) -> list[HapticState]:
    """The states of one decoded :data:`HAPTIC_BATCH` message, with ``t`` their log times [s].

    Raises :class:`RecordingError` when the arrays are missing or of unequal lengths.
    """
    try:
        columns = [raw["t"], *(raw[name] for name in _HAPTIC_FIELDS), raw["buttons"]]
        if len({len(c) for c in columns}) != 1:
            raise RecordingError("haptic state batch: arrays of unequal lengths")
        n = _nan_for_null
        return [
            HapticState(float(n(t)), vec3(n(p)), vec3(n(v)), vec3(n(f)), int(b))
            for t, p, v, f, b in zip(*columns, strict=True)
        ]
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordingError(f"bad haptic state batch: {exc}") from exc
