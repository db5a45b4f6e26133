"""A cache of the whole flight's series (:class:`~station.replay.flight_series.FlightSeries`),
built at the first open of a log, so that opening it again reads one small file.

One uncompressed ``.npz`` per log under :func:`default_cache_dir`, named by a hash of the
log's absolute path, size and modification time and of :data:`CACHE_VERSION`: a log that
changes (``hapteleop recover`` rewrote it, another flight was written to the same path) gets
a new entry, and an entry that cannot be read is ignored (read again from the log). Entries
are ≈ 40 bytes per plotted sample (≈ 10 MB for a 10-minute flight).
"""

from __future__ import annotations

import hashlib
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from station.replay.flight_series import FlightSeries, Series, StatusTrack

CACHE_VERSION = 1
"""Bumped when :class:`FlightSeries` or its reading changes: older entries are not used."""


def default_cache_dir(env: Mapping[str, str] | None = None) -> Path:
    """``$XDG_CACHE_HOME/hapteleop/replay``, or ``~/.cache/hapteleop/replay`` when
    ``XDG_CACHE_HOME`` is unset, empty or relative (XDG Base Directory rules)."""
    base = (os.environ if env is None else env).get("XDG_CACHE_HOME", "")
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".cache"
    return root / "hapteleop" / "replay"


def cache_file(cache_dir: Path, log: Path) -> Path:
    """The entry of ``log`` in ``cache_dir``."""
    stat = log.stat()
    key = f"{CACHE_VERSION}\0{log.resolve()}\0{stat.st_size}\0{stat.st_mtime_ns}"
    return cache_dir / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}.npz"


def save(path: Path, flight: FlightSeries) -> None:
    """Write ``flight`` to ``path`` (atomically: a reader never sees half a file). Raises
    OSError."""
    arrays: dict[str, np.ndarray] = {}
    for name, series in flight.series.items():
        arrays[f"{name}.t"], arrays[f"{name}.y"] = series.t_s, series.y
    arrays["status.t"] = flight.status.t_s
    arrays["status.modes"] = np.array(flight.status.modes, dtype=str)
    arrays["status.collisions"] = flight.status.collisions
    arrays["requests.t"] = np.array([t for t, _ in flight.requests], dtype=float)
    arrays["requests.kind"] = np.array([r for _, r in flight.requests], dtype=str)
    arrays["skipped"] = np.array(flight.skipped_chunks)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f"{path.stem}.{os.getpid()}.partial.npz")
    np.savez(partial, **arrays)  # type: ignore[arg-type]
    os.replace(partial, path)


def load(path: Path, names: tuple[str, ...]) -> FlightSeries | None:
    """The flight in ``path`` with the series ``names``; None when there is no entry or it
    cannot be read."""
    try:
        with np.load(path, allow_pickle=False) as data:
            series = {name: Series(data[f"{name}.t"], data[f"{name}.y"]) for name in names}
            status = StatusTrack(
                data["status.t"], tuple(data["status.modes"].tolist()), data["status.collisions"]
            )
            requests = tuple(
                zip(data["requests.t"].tolist(), data["requests.kind"].tolist(), strict=True)
            )
            skipped = int(data["skipped"])
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return FlightSeries(series, status, requests, skipped)
