"""The link as the window shows it: waiting (amber, with where and for how long) until the
drone's first message, then connected or lost.

The link statistics report "lost" from the start when nothing answers, so the model calls a
link that was never up LOST; for the operator it is still waiting. After
:data:`NO_ANSWER_AFTER_S` of waiting the banner gives a reason instead of a bare state.
"""

from __future__ import annotations

import math

from station.window.telemetry_model import LinkState, TelemetryModel

NO_ANSWER_AFTER_S = 10.0
"""Waiting this long [s] for the first message turns the banner into a reason."""


def shown_link_state(model: TelemetryModel, now_s: float) -> LinkState:
    """The model's link state, but WAITING (not LOST) until the drone's first message."""
    if model.last_rx_s == -math.inf:
        return LinkState.WAITING
    return model.link_state(now_s)


def waiting_text(drone_url: str | None, waited_s: float, training: bool) -> str:
    """The banner while waiting: where, then after :data:`NO_ANSWER_AFTER_S` why it may be."""
    if drone_url is None:
        return "WAITING FOR THE DRONE"
    if waited_s < NO_ANSWER_AFTER_S:
        return f"WAITING FOR THE DRONE at {drone_url}"
    waited = f"for {waited_s:.0f} s"
    if training:
        return f"no answer from the simulated drone at {drone_url} {waited}: it may have exited"
    return f"no answer from {drone_url} {waited}: is `hapteleop drone` running there?"
