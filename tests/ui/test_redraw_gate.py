"""The map views' redraw gate: a new revision, at most max_rate_hz."""

import pytest

from ui.redraw_gate import RedrawGate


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
