"""Scheduling of the calling thread, where the OS allows it (Linux; nothing elsewhere):
SCHED_FIFO priority, CPU pinning and timer slack, for the haptic servo loop's thread; a lower
priority (a higher nice value) for the station window's GUI thread, so that on a shared host
the simulated vehicle, the recorder and the links go first."""

from __future__ import annotations

import contextlib
import os
import sys
import threading

LAST_CPU = -1
"""``loop_cpu`` of :func:`pin_to_cpu`: the highest-numbered CPU allowed (no pinning on one)."""


def pin_to_cpu(cpu: int | None) -> int | None:
    """Pin the calling thread to ``cpu`` (:data:`LAST_CPU`: the highest allowed, only when
    more than one is allowed); the CPU pinned to, or None (not pinned, or not permitted)."""
    if cpu is None or not hasattr(os, "sched_setaffinity"):
        return None
    allowed = os.sched_getaffinity(0)
    if cpu == LAST_CPU:
        if len(allowed) < 2:
            return None
        cpu = max(allowed)
    try:
        os.sched_setaffinity(0, {cpu})
    except (OSError, ValueError):
        return None
    return cpu


def reduce_timer_slack() -> None:
    """Let the calling thread's sleeps end within 1 µs of their deadline instead of Linux's
    default 50 µs timer slack (SCHED_FIFO has none); nothing elsewhere."""
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(29, 1000, 0, 0, 0)  # PR_SET_TIMERSLACK, ns


def try_realtime(priority: int | None, thread_id: int = 0) -> bool:
    """Put the thread ``thread_id`` (Linux TID; 0: the calling thread) under SCHED_FIFO at
    ``priority``; False where not permitted."""
    if priority is None or not hasattr(os, "sched_setscheduler"):
        return False
    try:
        os.sched_setscheduler(thread_id, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError):
        return False
    return True


def lower_thread_priority(nice: int) -> bool:
    """Raise the calling thread's nice value by ``nice`` (> 0); False where not done (not
    Linux, or refused). On Linux the nice value is per thread, and a thread or process started
    from this thread later inherits it: the station forks its children on one launcher thread
    (:func:`station.processes.child_process.launch`), which must exist before this call."""
    if nice <= 0 or not sys.platform.startswith("linux"):
        return False
    tid = threading.get_native_id()
    try:
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + nice)
    except OSError:
        return False
    return True
