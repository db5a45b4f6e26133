"""Delay, jitter and loss put on a link on purpose, pure logic (training and tests).

``--link-delay MS[,JITTER_MS[,LOSS_PCT]]`` describes one direction; each direction of the
link gets its own :class:`ImpairedQueue`. A message is lost with probability ``loss``, else
released ``delay + jitter·N(0,1)`` (never negative) after it arrived, but never before the
message ahead of it: the link stays in order, as a TCP stream does (Linux netem reorders
instead, unless given a rate).
"""

from __future__ import annotations

import collections
import math
import random
from dataclasses import dataclass, field
from typing import Generic, TypeVar

from drone_link.link.errors import LinkError

T = TypeVar("T")


class ImpairmentError(LinkError, ValueError):
    """A ``--link-delay`` value that cannot be used; the message is one line."""


@dataclass(frozen=True)
class LinkImpairment:
    """One direction's one-way delay [s], its jitter (standard deviation) [s] and loss (0–1)."""

    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.delay_s, self.jitter_s, self.loss)):
            raise ImpairmentError("link delay, jitter and loss must be finite numbers")
        if not 0.0 <= self.delay_s <= 10.0:
            raise ImpairmentError(f"link delay must be 0–10000 ms, got {self.delay_s * 1e3:g}")
        if not 0.0 <= self.jitter_s <= 10.0:
            raise ImpairmentError(f"link jitter must be 0–10000 ms, got {self.jitter_s * 1e3:g}")
        if not 0.0 <= self.loss < 1.0:
            raise ImpairmentError(f"link loss must be 0–100 % (exclusive), got {self.loss:%}")

    @property
    def is_none(self) -> bool:
        """True when the link is left as it is."""
        return self.delay_s == 0.0 and self.jitter_s == 0.0 and self.loss == 0.0

    @classmethod
    def parse(cls, text: str) -> LinkImpairment:
        """From ``MS[,JITTER_MS[,LOSS_PCT]]``, e.g. ``"300,60,2"``."""
        parts = [p.strip() for p in text.split(",")]
        if not 1 <= len(parts) <= 3 or not all(parts):
            raise ImpairmentError(f"expected MS[,JITTER_MS[,LOSS_PCT]], got {text!r}")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise ImpairmentError(
                f"expected numbers in MS[,JITTER_MS[,LOSS_PCT]], got {text!r}"
            ) from None
        delay_ms, jitter_ms, loss_pct = [*values, 0.0, 0.0][:3]
        return cls(delay_ms * 1e-3, jitter_ms * 1e-3, loss_pct * 1e-2)

    def to_arg(self) -> str:
        """The ``MS,JITTER_MS,LOSS_PCT`` text that :meth:`parse` reads back."""
        return f"{self.delay_s * 1e3:g},{self.jitter_s * 1e3:g},{self.loss * 100:g}"

    def __str__(self) -> str:
        return f"{self.delay_s * 1e3:g} ms ± {self.jitter_s * 1e3:g} ms, {self.loss * 100:g} % loss"


@dataclass(frozen=True)
class RelayConfig:
    """The impairment of each direction and the seed of their random draws."""

    uplink: LinkImpairment = field(default_factory=LinkImpairment)
    """Station → drone."""
    downlink: LinkImpairment = field(default_factory=LinkImpairment)
    """Drone → station."""
    seed: int | None = None


class ImpairedQueue(Generic[T]):
    """FIFO that releases each item at its due time, or drops it; times in seconds."""

    def __init__(self, impairment: LinkImpairment, seed: int | None = None) -> None:
        self.impairment = impairment
        self._rng = random.Random(seed)
        self._queue: collections.deque[tuple[float, T]] = collections.deque()
        self._last_due = -math.inf
        self.lost = 0
        self.passed = 0

    def push(self, item: T, now: float) -> None:
        """An item that arrived at ``now``."""
        imp = self.impairment
        if imp.loss and self._rng.random() < imp.loss:
            self.lost += 1
            return
        delay = imp.delay_s + (imp.jitter_s * self._rng.gauss() if imp.jitter_s else 0.0)
        due = max(now + max(delay, 0.0), self._last_due)
        self._last_due = due
        self._queue.append((due, item))

    def pop_due(self, now: float) -> list[T]:
        """The items due by ``now``, in arrival order."""
        out: list[T] = []
        while self._queue and self._queue[0][0] <= now:
            out.append(self._queue.popleft()[1])
        self.passed += len(out)
        return out

    def next_due(self) -> float:
        """When the next item is due [s]; inf when empty."""
        return self._queue[0][0] if self._queue else math.inf

    def __len__(self) -> int:
        return len(self._queue)
