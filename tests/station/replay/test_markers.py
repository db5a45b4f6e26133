"""Timeline markers found in synthetic logs whose events are scripted."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from drone_link.messages import FlightMode, ModeRequestKind
from station.replay.flight_series import read_flight_series
from station.replay.markers import MarkerConfig, MarkerKind, find_markers
from station.replay.playback_clock import ReplayError
from station.testdata.synthetic_log import FlightEvents, synthetic_flight, write_synthetic_log

EVENTS = FlightEvents(
    modes=(
        (0.3, FlightMode.ARMED),
        (0.8, FlightMode.TAKING_OFF),
        (1.6, FlightMode.FLYING),
        (7.2, FlightMode.LANDING),
        (8.4, FlightMode.LANDED),
    ),
    collisions=(3.05, 6.4),
    pushes=((2.0, 0.5), (4.5, 0.8), (5.1, 0.3)),  # the last two less than 1 s apart: one push
    requests=(
        (0.25, ModeRequestKind.ARM),
        (0.7, ModeRequestKind.TAKE_OFF),
        (7.1, ModeRequestKind.LAND),
    ),
)
STATUS_PERIOD_S = 0.1
OBSTACLE_PERIOD_S = 1 / 30


def _markers(path: Path, config: MarkerConfig | None = None):
    with open(path, "rb") as f:
        return find_markers(read_flight_series(f, make_reader(f).get_summary()), config)


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("markers") / "flight.mcap"
    write_synthetic_log(path, synthetic_flight(9.0, np.random.default_rng(5), [], events=EVENTS))
    return path


def test_markers_are_the_scripted_events(log: Path) -> None:
    markers = _markers(log)
    assert [m.t_s for m in markers] == sorted(m.t_s for m in markers)
    by_kind = {kind: [m for m in markers if m.kind is kind] for kind in MarkerKind}
    # modes: at the first status (10 Hz) in the new mode
    modes = by_kind[MarkerKind.MODE]
    assert [m.label for m in modes] == [
        "flying → armed",
        "armed → taking_off",
        "taking_off → flying",
        "flying → landing",
        "landing → landed",
    ]
    for marker, (t, _) in zip(modes, EVENTS.modes, strict=True):
        assert t <= marker.t_s < t + STATUS_PERIOD_S + 1e-9
    collisions = by_kind[MarkerKind.COLLISION]
    assert [m.label for m in collisions] == ["collision 1", "collision 2"]
    for marker, t in zip(collisions, EVENTS.collisions, strict=True):
        assert t <= marker.t_s < t + STATUS_PERIOD_S + 1e-9
    pushes = by_kind[MarkerKind.PUSH]
    assert len(pushes) == 2  # 4.5 s and 5.1 s are one push, at the larger peak
    for marker, (t, peak) in zip(pushes, [EVENTS.pushes[0], EVENTS.pushes[1]], strict=True):
        assert abs(marker.t_s - t) <= 2 * OBSTACLE_PERIOD_S
        shown = float(marker.label.split()[2])
        assert abs(shown - peak) < 0.06, marker.label  # the base v_obs and noise add ≤ 0.05
    requests = by_kind[MarkerKind.REQUEST]
    assert [(m.t_s, m.label) for m in requests] == [
        (0.25, "operator: arm"),
        (0.7, "operator: take off"),
        (7.1, "operator: land"),
    ]


def test_the_push_threshold_and_merging_are_settings(log: Path) -> None:
    pushes = [m for m in _markers(log, MarkerConfig(push_merge_s=0.0)) if m.kind is MarkerKind.PUSH]
    assert len(pushes) == 3
    high = MarkerConfig(push_threshold_mps=0.7)
    pushes = [m for m in _markers(log, high) if m.kind is MarkerKind.PUSH]
    assert len(pushes) == 1 and abs(pushes[0].t_s - 4.5) <= 2 * OBSTACLE_PERIOD_S
    with pytest.raises(ReplayError):
        MarkerConfig(push_threshold_mps=0.0)


def test_a_quiet_flight_has_no_markers(tmp_path: Path) -> None:
    path = tmp_path / "quiet.mcap"
    write_synthetic_log(path, synthetic_flight(3.0, np.random.default_rng(5), []))
    assert _markers(path) == []
