"""The status panel shows its rows whole: the link row's width fits the note shown while the
drone has not described its camera (it was cut to "waiting for the"), and the twelve rows fit
the window's bottom strip (they were clipped at their lower edges)."""

from __future__ import annotations

import pytest
from PySide6.QtWidgets import QLabel

from ui.status_panel import WAITING_FOR_CAMERA_INFO, StatusPanel, badge

pytestmark = pytest.mark.gui
BOTTOM_STRIP_PX = 290
"""Height of the station window's bottom strip (ui/main_window.py)."""


def test_the_link_row_fits_the_camera_description_note(qtbot) -> None:
    panel = StatusPanel()
    qtbot.addWidget(panel)
    probe = QLabel("<b>CONNECTED</b> " + badge(WAITING_FOR_CAMERA_INFO, "#b8860b"))
    probe.setFont(panel.link_label.font())
    assert panel.link_label.width() >= probe.sizeHint().width()


def test_every_row_fits_the_bottom_strip(qtbot) -> None:
    panel = StatusPanel()
    qtbot.addWidget(panel)
    assert panel.minimumSizeHint().height() <= BOTTOM_STRIP_PX
