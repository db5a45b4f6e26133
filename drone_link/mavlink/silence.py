"""A source the bridge needs to keep talking (the board, the camera): lost after more than a
timeout of silence once heard, back when it talks again. Pure: times in [s, the companion's
clock], changes out; the caller words the reason."""

from __future__ import annotations

from enum import Enum


class Silence(Enum):
    """A change of a watched source."""

    LOST = "lost"
    BACK = "back"


class SilenceWatch:
    """Silence of one source: ``timeout_s`` [s]; ``t_last_s`` [s]: when it was last heard
    (None: never, and nothing is reported until it is)."""

    def __init__(self, timeout_s: float, t_last_s: float | None = None) -> None:
        self.timeout_s = timeout_s
        self.t_last_s = t_last_s
        self.lost = False

    def heard_at(self, t_s: float) -> None:
        """The source talked at ``t_s`` [s]."""
        self.t_last_s = t_s

    def silent_s(self, t_s: float) -> float:
        """Silence [s] at ``t_s`` [s] (0 before the source was first heard)."""
        return 0.0 if self.t_last_s is None else t_s - self.t_last_s

    def change(self, t_s: float, watching: bool = True) -> Silence | None:
        """:attr:`Silence.LOST` when the source has been silent for more than ``timeout_s``
        at ``t_s`` [s] (only while ``watching``), :attr:`Silence.BACK` when it talks again
        after that; None otherwise."""
        if self.t_last_s is None:
            return None
        silent_s = t_s - self.t_last_s
        if watching and not self.lost and silent_s > self.timeout_s:
            self.lost = True
            return Silence.LOST
        if self.lost and silent_s <= self.timeout_s:
            self.lost = False
            return Silence.BACK
        return None
