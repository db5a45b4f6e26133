"""A clock whose ``sleep`` advances it: pacing tests run in no wall time, deterministically."""

from __future__ import annotations


class FakeClock:
    """``now()`` [s] starts at ``t0``; ``sleep(dt)`` advances it by ``dt`` and records it."""

    def __init__(self, t0: float = 100.0) -> None:
        self.t = t0
        self.sleeps: list[float] = []

    def now(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        assert dt >= 0.0
        self.sleeps.append(dt)
        self.t += dt
