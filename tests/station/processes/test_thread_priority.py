"""The window's GUI thread yields to the station's children: its nice value is raised, the
children forked on the launcher thread keep theirs (Linux: the nice value is per thread and
inherited by what a thread starts)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import pytest

from station.processes.child_process import launch
from station.processes.realtime import lower_thread_priority

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux nice")
NICE_OF_CHILD = [sys.executable, "-c", "import os; print(os.getpriority(os.PRIO_PROCESS, 0))"]


def _child_nice(start: subprocess.Popen) -> int:
    out, _ = start.communicate(timeout=60)
    return int(out)


def test_a_lowered_thread_forks_its_children_lowered_the_launcher_does_not() -> None:
    launch(lambda: None)  # the launcher thread exists before any thread lowers itself
    base = os.getpriority(os.PRIO_PROCESS, 0)
    seen: dict[str, int] = {}

    def gui_thread() -> None:
        assert lower_thread_priority(5)
        seen["thread"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
        direct = subprocess.Popen(NICE_OF_CHILD, stdout=subprocess.PIPE, text=True)
        seen["forked here"] = _child_nice(direct)
        launched = launch(
            lambda: subprocess.Popen(NICE_OF_CHILD, stdout=subprocess.PIPE, text=True)
        )
        seen["launched"] = _child_nice(launched)

    worker = threading.Thread(target=gui_thread)
    worker.start()
    worker.join(120)
    assert seen == {"thread": base + 5, "forked here": base + 5, "launched": base}
    assert os.getpriority(os.PRIO_PROCESS, 0) == base  # the other threads are untouched


def test_nothing_is_lowered_by_zero() -> None:
    assert not lower_thread_priority(0)
