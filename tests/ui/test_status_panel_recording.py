"""The status panel's recording row: red NOT RECORDING while the recorder is down."""

from __future__ import annotations

from pathlib import Path

import pytest

from station.processes.recorder_supervisor import RecordingState, RecordingStatus
from ui.status_panel import StatusPanel

pytestmark = pytest.mark.gui


def test_the_recording_row_turns_red_while_the_recorder_is_down(qtbot) -> None:
    panel = StatusPanel()
    qtbot.addWidget(panel)
    first = Path("/logs/flight.mcap")
    second = Path("/logs/flight-seg2.mcap")
    assert panel.recording_label.text() == "off"

    panel.show_recording(RecordingStatus(RecordingState.RECORDING, (first,)))
    assert panel.recording_label.text() == "flight.mcap"

    down = RecordingStatus(RecordingState.NOT_RECORDING, (first,), 1, "the recorder exited")
    panel.show_recording(down)
    text = panel.recording_label.text()
    assert "NOT RECORDING" in text and "color:#c62828" in text

    panel.show_recording(RecordingStatus(RecordingState.RECORDING, (first, second), 1))
    assert panel.recording_label.text() == "flight-seg2.mcap (segment 2)"
    panel.show_recording(None)
    assert panel.recording_label.text() == "off"
