"""The display-rate policy as a pure function: step down after 1 s slow, up after 5 s
recovered, hold in between, a failed recovery waits longer (no oscillation)."""

from __future__ import annotations

import pytest

from station.window.display_rate import (
    DISPLAY_RATES,
    DisplayLevel,
    DisplayRatePolicy,
    DisplayRates,
    DisplayRateState,
    next_display_state,
)

TICK_S = 1.0 / 30.0


def run(
    state: DisplayRateState, t0_s: float, t1_s: float, factor: float | None
) -> tuple[DisplayRateState, list[tuple[float, DisplayLevel]]]:
    """Observe ``factor`` on 30 Hz ticks over [t0, t1); the state and its level changes."""
    changes = []
    for k in range(round((t1_s - t0_s) / TICK_S)):
        now = t0_s + k * TICK_S
        before = state.level
        state = next_display_state(state, now, factor)
        if state.level is not before:
            changes.append((now, state.level))
    return state, changes


def test_real_time_and_the_band_between_the_thresholds_keep_the_full_rate() -> None:
    state, changes = run(DisplayRateState(), 0.0, 60.0, 1.0)
    assert changes == []
    state, changes = run(state, 60.0, 120.0, 0.98)  # between 0.97 and 0.995: hold
    assert changes == [] and state.level is DisplayLevel.FULL


def test_a_slow_drone_steps_the_display_down_one_level_a_second_to_minimal() -> None:
    state, changes = run(DisplayRateState(), 0.0, 10.0, 0.8)
    assert [level for _, level in changes] == [DisplayLevel.REDUCED, DisplayLevel.MINIMAL]
    assert [t for t, _ in changes] == pytest.approx([1.0, 2.0], abs=TICK_S + 1e-9)
    assert state.level is DisplayLevel.MINIMAL


def test_a_dip_shorter_than_a_second_or_interrupted_does_not_step_down() -> None:
    state, changes = run(DisplayRateState(), 0.0, 0.9, 0.9)
    state, more = run(state, 0.9, 1.0, 0.98)  # back in the band: the second starts again
    state, later = run(state, 1.0, 1.9, 0.9)
    assert changes == more == later == [] and state.level is DisplayLevel.FULL


def test_recovery_steps_up_after_five_seconds_per_level_and_restarts_on_a_dip() -> None:
    state, _ = run(DisplayRateState(), 0.0, 3.0, 0.8)
    assert state.level is DisplayLevel.MINIMAL
    state, changes = run(state, 3.0, 7.0, 1.0)  # 4 s recovered: not yet
    assert changes == []
    state, changes = run(state, 7.0, 7.5, 0.96)  # a dip below 0.97 restarts the 5 s
    assert changes == []
    state, changes = run(state, 7.5, 30.0, 1.0)
    assert changes == [
        (pytest.approx(12.5, abs=TICK_S), DisplayLevel.REDUCED),
        (pytest.approx(17.5, abs=TICK_S), DisplayLevel.FULL),
    ]


def test_recovery_judges_the_mean_so_a_quantised_real_time_recovers() -> None:
    state, _ = run(DisplayRateState(), 0.0, 1.5, 0.8)  # REDUCED
    changes = []
    for k in range(200):  # the simulator's factor at real time: 0.99 and 1.01 by turns
        now = 1.5 + k * TICK_S
        before = state.level
        state = next_display_state(state, now, (0.99, 1.01)[k % 2])
        if state.level is not before:
            changes.append((now, state.level))
    assert changes == [(pytest.approx(6.5, abs=TICK_S), DisplayLevel.FULL)]
    state, _ = run(DisplayRateState(), 0.0, 1.5, 0.8)
    state, changes = run(state, 1.5, 60.0, 0.985)  # a mean below 0.995: no step either way
    assert changes == [] and state.level is DisplayLevel.REDUCED


def test_a_failed_recovery_doubles_the_wait_so_the_levels_do_not_oscillate() -> None:
    state, _ = run(DisplayRateState(), 0.0, 1.5, 0.8)  # REDUCED at 1 s
    state, up = run(state, 1.5, 7.0, 1.0)  # FULL at 6.5 s
    assert [level for _, level in up] == [DisplayLevel.FULL]
    state, down = run(state, 7.0, 8.5, 0.8)  # slow again 1 s after the step up: REDUCED
    assert [level for _, level in down] == [DisplayLevel.REDUCED]
    assert state.step_up_after_s == 10.0
    state, changes = run(state, 8.5, 18.0, 1.0)  # 9.5 s recovered: still REDUCED
    assert changes == []
    state, changes = run(state, 18.0, 19.0, 1.0)
    assert [level for _, level in changes] == [DisplayLevel.FULL]
    t = 19.0
    for _ in range(6):  # each relapse doubles the wait, up to the policy's 60 s
        state, _ = run(state, t, t + 1.1, 0.8)
        state = next_display_state(state, t + 1.1, 1.0)
        t += 1.1 + state.step_up_after_s
        state = next_display_state(state, t, 1.0)
        assert state.level is DisplayLevel.FULL
    assert state.step_up_after_s == DisplayRatePolicy().max_step_up_after_s


def test_a_slow_spell_long_after_a_recovery_keeps_the_wait() -> None:
    state, _ = run(DisplayRateState(), 0.0, 1.5, 0.8)
    state, _ = run(state, 1.5, 7.0, 1.0)  # FULL at 6.5 s
    state, _ = run(state, 7.0, 30.0, 1.0)
    state, down = run(state, 30.0, 31.5, 0.8)  # 23 s after the step up: not a relapse
    assert [level for _, level in down] == [DisplayLevel.REDUCED]
    assert state.step_up_after_s == 5.0


def test_no_evidence_holds_the_level_and_restarts_both_durations() -> None:
    state, _ = run(DisplayRateState(), 0.0, 1.5, 0.8)
    state, changes = run(state, 1.5, 30.0, None)  # no status / link not up
    assert changes == [] and state.level is DisplayLevel.REDUCED
    assert state.slow_since_s is None and state.recovered_since_s is None


def test_the_levels_rates_fall_from_full_to_minimal() -> None:
    full, reduced, minimal = (DISPLAY_RATES[level] for level in reversed(DisplayLevel))
    for name in ("camera_hz", "maps_hz", "plots_hz", "text_hz"):
        assert getattr(full, name) > getattr(reduced, name) > getattr(minimal, name)


@pytest.mark.parametrize(
    "bad",
    [
        lambda: DisplayRates(camera_hz=0.0, maps_hz=1.0, plots_hz=1.0, text_hz=1.0),
        lambda: DisplayRates(camera_hz=1.0, maps_hz=float("nan"), plots_hz=1.0, text_hz=1.0),
        lambda: DisplayRatePolicy(slow_below=0.99, recovered_at=0.98),
        lambda: DisplayRatePolicy(step_down_after_s=0.0),
        lambda: DisplayRatePolicy(max_step_up_after_s=1.0),
    ],
)
def test_invalid_rates_and_policies_are_refused(bad) -> None:
    with pytest.raises(ValueError):
        bad()
