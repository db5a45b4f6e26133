"""Helpers of the haptic-process tests: gather what a client receives, over a time or until a
condition holds."""

from __future__ import annotations

import time
from collections.abc import Callable

from station.processes.haptic_client import HapticClient, HapticUpdate


def _add(total: HapticUpdate, update: HapticUpdate) -> None:
    total.states += update.states
    total.commands += update.commands
    total.modes += update.modes
    total.cues += update.cues
    total.errors += update.errors
    total.status = update.status or total.status


def collect(client: HapticClient, seconds: float) -> HapticUpdate:
    """Everything ``client`` receives in the next ``seconds`` [s, wall time]."""
    total = HapticUpdate()
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        time.sleep(0.05)
        _add(total, client.poll())
    return total


def wait_status(
    client: HapticClient, done: Callable[[HapticUpdate], object], timeout_s: float = 10.0
) -> HapticUpdate:
    """Poll until a status has arrived and ``done(update)`` holds for the updates collected so
    far (or ``timeout_s`` [s] has passed: the caller's assertions then say what is missing)."""
    total = HapticUpdate()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        time.sleep(0.05)
        _add(total, client.poll())
        if total.status is not None and done(total):
            break
    return total
