"""What a vehicle backend has produced for the link server and not yet handed over."""

from __future__ import annotations

import threading
from collections import deque
from typing import TypeVar

T = TypeVar("T")


def drain(lock: threading.Lock, queue: deque[T]) -> list[T]:
    """Everything in ``queue``, oldest first, emptied under ``lock`` (the backend's thread
    fills it under the same lock; the link server's thread drains it)."""
    with lock:
        out = list(queue)
        queue.clear()
    return out
