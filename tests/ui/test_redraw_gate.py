"""The map views' redraw gate (a new revision, at most max_rate_hz) and the rate grid of the
live plots and the window's text."""

import pytest

from ui.redraw_gate import RateGrid, RedrawGate


def test_a_redraw_needs_a_new_revision_and_the_interval() -> None:
    now = [0.0]
    gate = RedrawGate(lambda: now[0], max_rate_hz=20.0)
    assert gate.due(1)
    assert not gate.due(1)  # same revision, however late
    now[0] = 0.049
    assert not gate.due(2)  # new revision, too soon
    now[0] = 0.050
    assert gate.due(2)
    now[0] = 10.0
    assert not gate.due(2)
    assert gate.redraws == 2


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan")])
def test_a_rate_that_is_not_positive_is_refused(rate: float) -> None:
    with pytest.raises(ValueError, match="max_rate_hz"):
        RedrawGate(lambda: 0.0, rate)


def due_ticks(grid: RateGrid, times_s: list[float], max_hz: float) -> list[float]:
    """The times among ``times_s`` at which ``grid`` is due."""
    return [t for t in times_s if grid.due(t, max_hz)]


def test_the_grid_is_due_every_third_tick_at_10_hz_of_30_hz_ticks() -> None:
    ticks = [k / 30.0 for k in range(31)]
    due = due_ticks(RateGrid(), ticks, 10.0)
    assert due == pytest.approx(ticks[::3])


def test_after_a_pause_the_grid_is_due_once_then_keeps_its_rate() -> None:
    """A pause (no call for longer than a period) gives one due tick at once, then every third
    tick again; it used to give about three consecutive ones."""
    grid = RateGrid()
    before = [k / 30.0 for k in range(10)]
    assert due_ticks(grid, before, 10.0) == pytest.approx(before[::3])
    resumed = [5.0 + k / 30.0 for k in range(10)]
    assert due_ticks(grid, resumed, 10.0) == pytest.approx(resumed[::3])


def test_a_jittered_tick_does_not_shift_the_grid() -> None:
    """A tick late by less than a period is due, and the next due time stays on the grid."""
    grid = RateGrid()
    assert grid.due(0.0, 10.0)
    assert grid.due(0.16, 10.0)  # due since 0.1, late by 0.06 s
    assert not grid.due(0.19, 10.0)
    assert grid.due(0.2, 10.0)


def test_reset_makes_the_next_call_due() -> None:
    grid = RateGrid()
    assert grid.due(0.0, 10.0)
    assert not grid.due(0.05, 10.0)
    grid.reset()
    assert grid.due(0.05, 10.0)
