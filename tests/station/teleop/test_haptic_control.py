"""The haptic process's boundary check of control messages (pure, no process)."""

from __future__ import annotations

import dataclasses
import math

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drone_link.messages import ModeRequestKind
from station.processes.haptic_ipc import HapticProcessError, unpack
from station.teleop.force_cue import ForceCueParams
from station.teleop.haptic_control import Control, ControlError, ControlKind, parse_control
from station.teleop.haptic_loop import HapticLoopConfig

CONFIG = HapticLoopConfig(cue=ForceCueParams(k_p_N_per_m=-40.0), deadman_button=2)


def test_the_messages_the_client_sends_parse_to_what_it_meant() -> None:
    assert parse_control({"kind": "hand", "p_D": [0.01, -0.02, 1]}) == Control(
        ControlKind.HAND, p_D=(0.01, -0.02, 1.0)
    )
    assert parse_control({"kind": "hand", "p_D": None}) == Control(ControlKind.HAND)
    assert parse_control({"kind": "deadman", "pressed": False}).pressed is False
    assert parse_control({"kind": "deadman", "pressed": None}).pressed is None
    assert parse_control({"kind": "forces", "on": True}).on
    config = parse_control({"kind": "config", "config": dataclasses.asdict(CONFIG)}).config
    assert config == CONFIG
    assert parse_control({"kind": "mode", "request": "arm"}).request is ModeRequestKind.ARM
    assert parse_control({"kind": "stop"}) == Control(ControlKind.STOP)


@pytest.mark.parametrize(
    ("body", "reason"),
    [
        ({"kind": "hand", "p_D": [0.01]}, "p_D must be 3 numbers"),
        ({"kind": "hand", "p_D": {}}, "p_D must be 3 numbers"),
        ({"kind": "hand", "p_D": [math.nan, 0.0, 0.0]}, "p_D must be finite"),
        ({"kind": "hand", "p_D": [0.0, 0.0, -math.inf]}, "p_D must be finite"),
        ({"kind": "hand", "p_D": [1e308, 1e308, 0.0]}, "within 1.0 m"),
        ({"kind": "hand", "p_D": ["0.5", 0, 0]}, "must be a number"),
        ({"kind": "hand", "p_D": [True, False, False]}, "must be a number"),
        ({"kind": "hand"}, "missing 'p_D'"),
        ({"kind": "config"}, "missing 'config'"),
        ({"kind": "config", "config": []}, "expected a map"),
        ({"kind": "config", "config": {"mapping": {}}}, "missing"),
        ({"kind": "deadman", "pressed": 1}, "true or false"),
        ({"kind": "forces", "on": "off"}, "true or false"),
        ({"kind": "mode", "request": ["arm"]}, "unknown request"),
        ({"kind": ["hand"]}, "unknown control kind"),
        ({"kind": "teleport"}, "unknown control kind"),
        ([], "expected a map"),
    ],
)
def test_malformed_messages_are_rejected_with_the_reason(body, reason: str) -> None:
    with pytest.raises(ControlError, match=reason):
        parse_control(body)


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({"deadman_button": 1.5}, "deadman_button must be an integer"),
        ({"deadman_button": True}, "deadman_button must be an integer"),
        ({"rate_hz": math.nan}, "rate_hz"),
        ({"alpha_rad": math.inf}, "alpha_rad must be finite"),
        ({"spin_s": "0"}, "spin_s must be a number"),
        ({"extra": 1.0}, "unknown \\['extra'\\]"),
    ],
)
def test_bad_loop_configurations_are_rejected(change: dict, reason: str) -> None:
    config = {**dataclasses.asdict(CONFIG), **change}
    with pytest.raises(ControlError, match=reason):
        parse_control({"kind": "config", "config": config})


def test_bad_gains_inside_the_configuration_are_rejected() -> None:
    config = dataclasses.asdict(CONFIG)
    config["mapping"]["k_v"] = math.nan
    with pytest.raises(ControlError, match="k_v must be finite"):
        parse_control({"kind": "config", "config": config})
    config = dataclasses.asdict(CONFIG)
    config["cue"]["k_p_N_per_m"] = 5.0
    with pytest.raises(ControlError, match="K_p and K_d must be <= 0"):
        parse_control({"kind": "config", "config": config})


leaves = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8)
values = st.recursive(
    leaves,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner),
    max_leaves=6,
)
kinds = st.sampled_from([k.value for k in ControlKind]) | st.text(max_size=8)
names = ["p_D", "pressed", "on", "config", "request", "kind"]
fields = st.sampled_from(names) | st.text(max_size=8)


@settings(max_examples=100, deadline=None)
@given(kind=kinds, body=st.dictionaries(fields, values, max_size=4))
def test_any_decoded_message_is_either_a_checked_control_or_rejected(kind, body) -> None:
    try:
        control = parse_control({**body, "kind": kind})
    except ControlError:
        return
    assert control.kind.value == kind
    if control.p_D is not None:
        assert all(math.isfinite(c) and abs(c) <= 1.0 for c in control.p_D)


@settings(max_examples=150, deadline=None)
@given(payload=st.binary(max_size=64))
def test_any_payload_bytes_decode_or_raise_one_error(payload: bytes) -> None:
    try:
        _, body = unpack([b"control", payload])
    except HapticProcessError:
        return
    assert isinstance(body, dict)


def test_a_config_message_survives_the_wire() -> None:
    frames = [
        b"control",
        msgpack.packb({"v": 1, "kind": "config", "config": dataclasses.asdict(CONFIG)}),
    ]
    _, body = unpack(frames)
    assert parse_control(body).config == CONFIG
