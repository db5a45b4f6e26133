"""The playback clock of a replay: log time advanced by wall time × speed, with seek.

Pure (no hidden clock): :meth:`PlaybackClock.advance` takes the wall time elapsed. Speeds are
±0.1×…±10× (negative = reverse). Also the typed-time parser of the timeline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from station.errors import StationError

MAX_SPEED = 10.0
MIN_SPEED = 0.1
SPEEDS = (-10.0, -5.0, -2.0, -1.0, -0.5, -0.1, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0)
"""The speeds the timeline offers (negative = reverse)."""


class ReplayError(StationError):
    """The file cannot be replayed (missing, not MCAP, empty), or a bad playback request."""


def parse_time(text: str) -> float:
    """Seconds of a typed time: ``12.5``, ``1:02.5`` (min:s) or ``1:00:02.5`` (h:min:s)."""
    parts = text.strip().split(":")
    try:
        if len(parts) > 3 or any(not p.strip() for p in parts):
            raise ValueError
        values = [float(p) for p in parts]
    except ValueError:
        raise ReplayError(f"not a time: {text!r} (use seconds, m:ss or h:mm:ss)") from None
    if any(v < 0 or not math.isfinite(v) for v in values):
        raise ReplayError(f"not a time: {text!r} (negative or not finite)")
    seconds = 0.0
    for v in values:
        seconds = 60.0 * seconds + v
    return seconds


def format_time(t_s: float) -> str:
    """``m:ss.sss`` of a time [s] (what :func:`parse_time` reads back)."""
    minutes, seconds = divmod(max(0.0, t_s), 60.0)
    return f"{int(minutes)}:{seconds:06.3f}"


@dataclass
class PlaybackClock:
    """Log time [s] of a replay, advanced by wall time × ``speed`` while ``playing``.

    Playback stops at either end of ``[start_s, end_s]``; :meth:`play` at the end it runs
    towards restarts from the other end.
    """

    start_s: float
    end_s: float
    position_s: float = math.nan
    speed: float = 1.0
    playing: bool = False

    def __post_init__(self) -> None:
        if not self.end_s >= self.start_s:
            raise ReplayError(f"empty time span [{self.start_s}, {self.end_s}] s")
        self.seek(self.start_s if math.isnan(self.position_s) else self.position_s)
        self.set_speed(self.speed)

    def seek(self, t_s: float) -> float:
        """Jump to log time ``t_s`` (clamped to the span); returns the new position [s]."""
        if not math.isfinite(t_s):
            raise ReplayError(f"time must be a finite number of seconds, got {t_s!r}")
        self.position_s = min(self.end_s, max(self.start_s, float(t_s)))
        return self.position_s

    def set_speed(self, speed: float) -> None:
        """Playback speed: ``MIN_SPEED ≤ |speed| ≤ MAX_SPEED``, negative plays backwards."""
        if not MIN_SPEED - 1e-12 <= abs(speed) <= MAX_SPEED + 1e-12:
            raise ReplayError(f"speed must be ±{MIN_SPEED:g}…{MAX_SPEED:g}×, got {speed!r}")
        self.speed = float(speed)

    def play(self) -> None:
        """Start playing (from the other end when at the end it plays towards)."""
        if self.speed > 0 and self.position_s >= self.end_s:
            self.position_s = self.start_s
        elif self.speed < 0 and self.position_s <= self.start_s:
            self.position_s = self.end_s
        self.playing = True

    def pause(self) -> None:
        """Stop playing (the position is kept)."""
        self.playing = False

    def toggle(self) -> None:
        """Play when paused, pause when playing."""
        if self.playing:
            self.pause()
        else:
            self.play()

    def advance(self, wall_dt_s: float) -> bool:
        """Move by ``speed · wall_dt_s`` when playing; True when the position changed."""
        if not self.playing or wall_dt_s <= 0:
            return False
        before = self.position_s
        self.seek(before + self.speed * wall_dt_s)
        if self.position_s in (self.start_s, self.end_s):
            self.playing = False
        return self.position_s != before
