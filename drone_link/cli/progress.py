"""Progress bar on stderr for the commands that work through many frames."""

from __future__ import annotations

import sys
import time


def progress_bar(done: int, total: int, start: float) -> None:
    """Draw ``done``/``total`` with the rate since ``start`` (``time.perf_counter``)."""
    width = 30
    filled = width * done // total
    rate = done / max(time.perf_counter() - start, 1e-9)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {rate:5.1f} fps")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()
