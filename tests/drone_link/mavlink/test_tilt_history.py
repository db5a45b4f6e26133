"""The tilt a late camera frame was taken at (``TiltHistory``)."""

from __future__ import annotations

from drone_link.mavlink.tilt_history import STEPS_KEPT, TiltHistory


def test_a_frame_gets_the_tilt_of_the_last_control_step_at_or_before_its_time() -> None:
    tilts = TiltHistory()
    assert tilts.at(1.0, 0.1, 0.2) == (0.1, 0.2)  # no history: the current estimate
    for k in range(STEPS_KEPT + 10):
        tilts.add(0.01 * k, 0.001 * k, -0.001 * k)
    assert tilts.at(0.505, 9.0, 9.0) == (0.05, -0.05)
    assert tilts.at(0.05, 9.0, 9.0) == (9.0, 9.0)  # older than the steps kept
    assert tilts.at(5.0, 9.0, 9.0) == (0.109, -0.109)
