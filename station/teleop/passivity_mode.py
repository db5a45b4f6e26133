"""Which layer keeps the force cue passive (``--passivity``), in a module of its own so that
the command line can offer the choice without importing the compiled layer."""

from __future__ import annotations

from enum import StrEnum


class PassivityMode(StrEnum):
    """Which layer keeps the cue passive (``--passivity``)."""

    OFF = "off"
    OBSERVER = "observer"
    TANK = "tank"
    AUTO = "auto"
    """The tank once the measured round trip exceeds ``PassivityParams.auto_rtt_s``, else off."""
