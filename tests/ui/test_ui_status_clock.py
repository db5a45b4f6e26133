"""The status panel's clock badge: a simulated drone slower than real time says so."""

from __future__ import annotations

import pytest

from drone_link.messages import DroneStatus
from station.window.telemetry_model import TelemetryModel
from ui.status_panel import StatusPanel

pytestmark = pytest.mark.gui


@pytest.mark.parametrize(("factor", "shown"), [(1.0, ""), (0.97, ""), (0.6, "0.6× real time")])
def test_the_clock_badge_appears_only_when_the_drone_clock_is_slow(qtbot, factor, shown) -> None:
    panel = StatusPanel()
    qtbot.addWidget(panel)
    model = TelemetryModel()
    model.ingest(DroneStatus(t=1.0, realtime_factor=factor), now_s=100.0)
    panel.refresh(model, now_s=100.0)
    text = panel.clock_label.text()
    if shown:
        assert f"simulation at {shown}" in text
    else:
        assert text == ""
