"""Wire codec: exact round trips of every message and frame, the flat PlotJuggler-readable
payload, and the drop reasons for bad input; the decoder is fuzzed with hypothesis."""

from __future__ import annotations

import dataclasses

import lz4.block
import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drone_link.link.control import DroneHeartbeat
from drone_link.link.errors import DropReason, ProtocolError
from drone_link.link.protocol import (
    DRONE_TO_STATION,
    HEADER_KEYS,
    IMAGE_KEYS,
    PROTOCOL_VERSION,
    STATION_TO_DRONE,
    Envelope,
    Header,
    Sequencer,
    decode,
    encode_image,
    encode_message,
)
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    FlightMode,
    Health,
    Message,
    ModeRequest,
    ModeRequestKind,
)

HEADER = Header(seq=7, stamp=1.7e9, sender=42)
ALL_SMALL = {**STATION_TO_DRONE.small, **DRONE_TO_STATION.small}

floats = st.floats(allow_nan=False, allow_infinity=False, width=64)
vec3 = st.tuples(floats, floats, floats)
FIELD_STRATEGIES = {
    "float": floats,
    "int": st.integers(min_value=-(2**63), max_value=2**63 - 1),
    "str": st.text(max_size=20),
    "Vec3": vec3,
    "tuple[Vec3, ...]": st.lists(vec3, max_size=5).map(tuple),
    "tuple[float, ...]": st.lists(floats, max_size=12).map(tuple),
    "FlightMode": st.sampled_from(FlightMode),
    "Health": st.sampled_from(Health),
}


def message_strategy(cls: type[Message]) -> st.SearchStrategy[Message]:
    kwargs = {}
    for f in dataclasses.fields(cls):
        if cls is ModeRequest and f.name == "request":
            kwargs[f.name] = st.sampled_from([k.value for k in ModeRequestKind])
        else:
            kwargs[f.name] = FIELD_STRATEGIES[str(f.type)]
    return st.builds(cls, **kwargs)


any_message = st.sampled_from(sorted(ALL_SMALL.values(), key=lambda c: c.TOPIC)).flatmap(
    message_strategy
)


def table_for(message: Message):
    return STATION_TO_DRONE if message.TOPIC in STATION_TO_DRONE.small else DRONE_TO_STATION


@settings(max_examples=300, deadline=None)
@given(any_message, st.integers(0, 2**63 - 1), floats, st.integers(0, 2**32 - 1))
def test_every_small_message_round_trips_exactly(message, seq, stamp, sender) -> None:
    header = Header(seq=seq, stamp=stamp, sender=sender)
    frames = encode_message(message, header)
    assert frames[0] == message.TOPIC.encode()
    out = decode(frames, table_for(message))
    assert out == Envelope(message.TOPIC, header, message)


def test_payload_is_one_flat_msgpack_map_with_header_and_fields() -> None:
    command = Command(t=3.5, v_des=(0.5, -0.25, 0.1), yaw_rate=0.2)
    topic, payload = encode_message(command, HEADER)
    plain = msgpack.unpackb(payload)
    assert topic == b"/station/command"
    assert plain == {
        "proto": PROTOCOL_VERSION,
        "seq": 7,
        "stamp": 1.7e9,
        "sender": 42,
        "t": 3.5,
        "v_des": [0.5, -0.25, 0.1],
        "yaw_rate": 0.2,
    }


def test_no_message_field_collides_with_the_reserved_keys() -> None:
    for cls in ALL_SMALL.values():
        names = {f.name for f in dataclasses.fields(cls)}
        assert not names & set(HEADER_KEYS), cls
    assert not set(IMAGE_KEYS) & set(HEADER_KEYS)


def test_sequencer_counts_up_from_zero_per_sender() -> None:
    seq = Sequencer(sender=9)
    headers = [seq.next(float(i)) for i in range(3)]
    assert [h.seq for h in headers] == [0, 1, 2]
    assert {h.sender for h in headers} == {9}
    with pytest.raises(ValueError):
        Sequencer(sender=2**32)


@pytest.mark.parametrize("compress", [False, True])
def test_depth_and_colour_round_trip_bit_exact(compress: bool) -> None:
    rng = np.random.default_rng(3)
    depth = rng.integers(0, 65535, size=(48, 64), dtype=np.uint16)
    depth[:10] = 1234  # compressible part
    rgb = rng.integers(0, 255, size=(48, 64, 3), dtype=np.uint8)
    for image in (DepthImage(t=0.5, depth_mm=depth), ColorImage(t=0.5, rgb=rgb)):
        frames = encode_image(image, HEADER, compress=compress)
        assert len(frames) == 3
        out = decode([bytes(f) for f in frames], DRONE_TO_STATION)
        array = out.message.depth_mm if isinstance(image, DepthImage) else out.message.rgb
        expected = depth if isinstance(image, DepthImage) else rgb
        assert out.topic == image.TOPIC
        assert out.message.t == 0.5
        assert array.dtype == expected.dtype
        np.testing.assert_array_equal(array, expected)


def test_depth_payload_is_readable_without_our_decoder() -> None:
    """A third party needs only msgpack, lz4's block format and the documented keys."""
    depth = np.arange(480 * 640, dtype=np.uint16).reshape(480, 640) % 3000
    _, payload, data = encode_image(DepthImage(t=1.0, depth_mm=depth), HEADER, compress=True)
    meta = msgpack.unpackb(payload)
    assert meta["dtype"] == "uint16" and meta["shape"] == [480, 640] and meta["encoding"] == "lz4"
    size = meta["shape"][0] * meta["shape"][1] * 2
    pixels = np.frombuffer(lz4.block.decompress(data, uncompressed_size=size), "<u2")
    np.testing.assert_array_equal(pixels.reshape(meta["shape"]), depth)
    assert len(data) < depth.nbytes / 2


def _reason(frames, table=DRONE_TO_STATION) -> DropReason:
    with pytest.raises(ProtocolError) as info:
        decode(frames, table)
    return info.value.reason


def _payload(**override) -> bytes:
    data = {"proto": PROTOCOL_VERSION, "seq": 1, "stamp": 2.0, "sender": 3, "t": 0.0}
    data.update(override)
    return msgpack.packb({k: v for k, v in data.items() if v is not None})


def test_bad_envelopes_are_dropped_with_the_right_reason() -> None:
    topic = b"/drone/estimate"
    assert _reason([topic]) is DropReason.MALFORMED
    assert _reason([topic, _payload(), b"extra"]) is DropReason.MALFORMED
    assert _reason([b"/drone/nope", _payload()]) is DropReason.UNKNOWN_TOPIC
    assert _reason([b"\xff\xfe", _payload()]) is DropReason.MALFORMED
    assert _reason([b"x" * 200, _payload()]) is DropReason.OVERSIZED
    assert _reason([topic, b"\xc1garbage"]) is DropReason.MALFORMED
    assert _reason([topic, msgpack.packb([1, 2, 3])]) is DropReason.MALFORMED
    assert _reason([topic, _payload(proto=2)]) is DropReason.VERSION
    assert _reason([topic, _payload(proto=None)]) is DropReason.MALFORMED
    assert _reason([topic, _payload(proto=True)]) is DropReason.MALFORMED
    assert _reason([topic, _payload(seq=-1)]) is DropReason.MALFORMED
    assert _reason([topic, _payload(seq=1.0)]) is DropReason.MALFORMED
    assert _reason([topic, _payload(stamp=float("nan"))]) is DropReason.MALFORMED
    assert _reason([topic, _payload(sender="me")]) is DropReason.MALFORMED
    assert _reason([topic, _payload(v=[1.0, 2.0])]) is DropReason.MALFORMED
    assert _reason([topic, _payload(t=None)]) is DropReason.MALFORMED
    big = _payload(padding="x" * 300_000)
    assert _reason([topic, big]) is DropReason.OVERSIZED


def test_station_table_accepts_no_telemetry_and_no_images() -> None:
    frames = encode_message(DroneHeartbeat(t=1.0), HEADER)
    assert _reason(frames, STATION_TO_DRONE) is DropReason.UNKNOWN_TOPIC
    image = encode_image(DepthImage(t=0.0, depth_mm=np.zeros((2, 2), np.uint16)), HEADER)
    assert _reason(image, STATION_TO_DRONE) is DropReason.UNKNOWN_TOPIC
    bad_mode = _payload(request="self_destruct")
    assert _reason([b"/station/mode", bad_mode], STATION_TO_DRONE) is DropReason.MALFORMED


def test_costly_command_shapes_are_dropped_before_or_while_unpacking(monkeypatch) -> None:
    """Regression: ``v_des`` = 16,000 empty lists were slow to unpack and reject."""
    unpacked = []
    real_unpackb = msgpack.unpackb
    monkeypatch.setattr(
        msgpack, "unpackb", lambda *a, **k: unpacked.append(1) or real_unpackb(*a, **k)
    )
    topic = Command.TOPIC.encode()
    costly = [topic, _payload(v_des=[[]] * 16_000)]
    assert _reason(costly, STATION_TO_DRONE) is DropReason.OVERSIZED
    assert unpacked == []  # rejected on its size alone
    for shape in (
        {"v_des": [[]] * 100},
        {"v_des": [0.0, 0.0, 0.0, 0.0]},
        {"padding": {str(i): 0 for i in range(20)}},
        {"padding": "x" * 100},
        {"padding": b"x"},
    ):
        assert _reason([topic, _payload(**shape)], STATION_TO_DRONE) is DropReason.MALFORMED


@pytest.mark.parametrize(
    "fields",
    [
        {"v_des": ["0.5", "0", "0"]},
        {"v_des": [True, False, False]},
        {"v_des": [0.5, 0.0]},
        {"v_des": "0.5"},
        {"v_des": [0.5, 0.0, None]},
        {"yaw_rate": "0.1"},
        {"yaw_rate": True},
        {"t": False},
    ],
    ids=repr,
)
def test_commands_with_non_numeric_fields_are_malformed(fields) -> None:
    """Regression: ``["0.5","0","0"]`` flew at 0.63 m/s, ``[true,false,false]`` into a wall."""
    frames = [Command.TOPIC.encode(), _payload(**{"v_des": [0.5, 0.0, 0.0], **fields})]
    assert _reason(frames, STATION_TO_DRONE) is DropReason.MALFORMED


def test_bad_image_metadata_and_decompression_bombs_are_dropped() -> None:
    depth = DepthImage(t=0.0, depth_mm=np.ones((4, 4), np.uint16))
    topic, payload, data = encode_image(depth, HEADER)
    meta = msgpack.unpackb(payload)

    def with_meta(**override) -> list[bytes]:
        return [topic, msgpack.packb({**meta, **override}), bytes(data)]

    assert _reason(with_meta(shape=[4, 5])) is DropReason.MALFORMED
    assert _reason(with_meta(shape=[4, 4, 3])) is DropReason.MALFORMED
    assert _reason(with_meta(shape=[4, -4])) is DropReason.MALFORMED
    assert _reason(with_meta(dtype="float64")) is DropReason.MALFORMED
    assert _reason(with_meta(encoding="png")) is DropReason.MALFORMED
    assert _reason(with_meta(t="now")) is DropReason.MALFORMED
    assert _reason(with_meta(shape=[60000, 60000])) is DropReason.OVERSIZED
    bomb = lz4.block.compress(bytes(4096 * 4096 * 2), store_size=False)
    claims_small = [topic, msgpack.packb({**meta, "encoding": "lz4"}), bomb]
    assert _reason(claims_small) is DropReason.MALFORMED


def test_encode_image_rejects_wrong_shapes() -> None:
    with pytest.raises(ValueError):
        encode_image(ColorImage(t=0.0, rgb=np.zeros((4, 4), np.uint8)), HEADER)


msgpack_values = st.recursive(
    st.none()
    | st.booleans()
    | floats
    | st.integers(-(2**64), 2**64)
    | st.text(max_size=8)
    | st.binary(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=8,
)


def _packable(value) -> bytes:
    try:
        return msgpack.packb(value)
    except (OverflowError, ValueError):
        return b"\xc1"


def _decode_or_reason(frames, table) -> Envelope | DropReason:
    try:
        return decode(frames, table)
    except ProtocolError as exc:
        return exc.reason


@settings(max_examples=500, deadline=None)
@given(st.lists(st.binary(max_size=64), max_size=5))
def test_fuzz_random_frames_never_escape_as_other_errors(frames) -> None:
    for table in (DRONE_TO_STATION, STATION_TO_DRONE):
        out = _decode_or_reason(frames, table)
        assert isinstance(out, DropReason) or table.knows(out.topic)


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(sorted({*ALL_SMALL, DepthImage.TOPIC, ColorImage.TOPIC})),
    st.dictionaries(
        st.sampled_from(
            [*HEADER_KEYS, *IMAGE_KEYS, "v", "v_des", "request", "mode", "yaw_rate", "points"]
        ),
        msgpack_values,
    ),
    st.booleans(),
    st.binary(max_size=64),
)
def test_fuzz_hostile_payloads_on_known_topics(topic, fields, with_header, buffer) -> None:
    """Plausible-looking maps (right keys, wrong values) on every known topic."""
    data = {"proto": PROTOCOL_VERSION, "seq": 1, "stamp": 0.0, "sender": 1} if with_header else {}
    data.update(fields)
    frames = [topic.encode(), _packable(data)]
    if topic in DRONE_TO_STATION.images:
        frames.append(buffer)
    for table in (DRONE_TO_STATION, STATION_TO_DRONE):
        out = _decode_or_reason(frames, table)
        assert isinstance(out, DropReason) or (out.topic == topic and table.knows(topic))


@settings(max_examples=300, deadline=None)
@given(any_message)
def test_small_message_bytes_are_those_of_to_dict(message) -> None:
    """The fast path (the instance's fields packed as they are) gives the bytes of the
    message's ``to_dict()`` layout with the header, packed by msgpack itself."""
    header = dataclasses.asdict(HEADER)
    reference = {**message.to_dict(), **{k: header[k] for k in HEADER_KEYS}}
    topic, payload = encode_message(message, HEADER)
    assert topic == message.TOPIC.encode()
    assert payload == msgpack.packb(reference, use_bin_type=True)
    assert vars(message).keys() == {f.name for f in dataclasses.fields(message)}  # untouched
