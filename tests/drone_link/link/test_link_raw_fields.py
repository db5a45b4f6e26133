"""Small telemetry left as received (``decode(..., raw_topics)`` → ``RawFields``): the same
fields as the typed message, the header checked, anything unusual decoded the typed way."""

from __future__ import annotations

import math

import msgpack
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_link_protocol import message_strategy, msgpack_values

from drone_link.flightlog import schemas
from drone_link.link.control import DroneHeartbeat
from drone_link.link.errors import DropReason, ProtocolError
from drone_link.link.protocol import (
    DRONE_TO_STATION,
    PROTOCOL_VERSION,
    Header,
    RawFields,
    decode,
    encode_message,
)
from drone_link.messages import MESSAGE_BY_TOPIC, DroneStatus, Estimate

HEADER = Header(seq=7, stamp=1.7e9, sender=42)
LOGGED = sorted(
    (c for t, c in DRONE_TO_STATION.small.items() if MESSAGE_BY_TOPIC.get(t) is c),
    key=lambda c: c.TOPIC,
)
ALL_RAW = frozenset(DRONE_TO_STATION.small)


def _frames(topic: str, payload: dict) -> list[bytes]:
    head = {"proto": PROTOCOL_VERSION, "seq": 1, "stamp": 2.0, "sender": 3}
    return [topic.encode(), msgpack.packb({**head, **payload}, use_bin_type=True)]


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(LOGGED).flatmap(message_strategy))
def test_raw_fields_are_the_typed_messages_fields_and_json(message) -> None:
    envelope = decode(encode_message(message, HEADER), DRONE_TO_STATION, ALL_RAW)
    raw = envelope.message
    assert isinstance(raw, RawFields)
    assert envelope.header == HEADER
    assert raw.cls is type(message) and raw.t == message.t
    assert raw.fields == message.to_dict()
    # what the recorder writes is byte for byte what the typed message would have given
    assert schemas.encode_fields(raw.fields) == schemas.encode_message(message)


def test_topics_not_asked_for_and_unusual_payloads_are_decoded_typed() -> None:
    beat = encode_message(DroneHeartbeat(t=1.0), HEADER)
    assert isinstance(decode(beat, DRONE_TO_STATION, frozenset({Estimate.TOPIC})).message,
                      DroneHeartbeat)  # fmt: skip
    fields = Estimate(t=1.0, v=(0.1, 0.0, 0.0)).to_dict()
    raw_topics = frozenset({Estimate.TOPIC})
    missing = {k: v for k, v in fields.items() if k != "confidence"}  # has a default
    extra = {**fields, "future_field": 1}  # a newer drone: ignored by the typed decode
    for payload in (missing, extra):
        message = decode(_frames(Estimate.TOPIC, payload), DRONE_TO_STATION, raw_topics).message
        assert isinstance(message, Estimate) and message.v == (0.1, 0.0, 0.0)
    for t in ("1.0", None, True):  # a t that is not a number: malformed, as without raw
        with pytest.raises(ProtocolError) as info:
            decode(_frames(Estimate.TOPIC, {**fields, "t": t}), DRONE_TO_STATION, raw_topics)
        assert info.value.reason == DropReason.MALFORMED
    for t in (math.nan, math.inf):  # not finite: the typed message (the recorder skips it)
        message = decode(_frames(Estimate.TOPIC, {**fields, "t": t}), DRONE_TO_STATION,
                         raw_topics).message  # fmt: skip
        assert isinstance(message, Estimate) and not math.isfinite(message.t)
    status = decode(encode_message(DroneStatus(t=2.0), HEADER), DRONE_TO_STATION, raw_topics)
    assert isinstance(status.message, DroneStatus)  # not among raw_topics


@settings(max_examples=300, deadline=None)
@given(
    st.sampled_from([c.TOPIC for c in LOGGED]),
    st.dictionaries(st.sampled_from(["t", "v", "mode", "points", "gyro", "x"]), msgpack_values),
)
def test_fuzz_raw_decoding_raises_only_protocol_errors(topic, fields) -> None:
    try:
        frames = _frames(topic, fields)
    except (OverflowError, ValueError):  # not packable (an integer beyond 64 bits)
        assume(False)
    try:
        out = decode(frames, DRONE_TO_STATION, ALL_RAW)
    except ProtocolError:
        return
    if isinstance(out.message, RawFields):
        assert out.message.fields.keys() == out.message.cls.from_dict(fields).to_dict().keys()
        assert math.isfinite(out.message.t)
