"""CSV export of the plotted series of the station window (``hapteleop replay``).

One row per sample, all series in one file, in the order of :data:`PLOTTED_SERIES`::

    series,t_s,x,y,z,commanded,measured
    v_est,10.01,0.29,0.01,0.0,,
    yaw_rate,10.01,,,,0.1,0.098

``series`` is the :class:`~station.window.telemetry_model.TelemetryModel` ring buffer (``v_est``
estimate v̂, ``v_gt`` ground truth, ``v_cmd`` command v*_des, ``v_obs`` obstacle velocity:
all in H [m/s]; ``yaw_rate`` commanded and gyro-measured ψ̇ [rad/s]), ``t_s`` the drone's
timestamp [s]; cells a series does not have are empty. Numbers are written with ``repr`` so
reading them back gives the same floats bit for bit (NaN as ``nan``).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from station.window.telemetry_model import TelemetryModel

PLOTTED_SERIES: dict[str, tuple[str, ...]] = {
    "v_est": ("x", "y", "z"),
    "v_gt": ("x", "y", "z"),
    "v_cmd": ("x", "y", "z"),
    "v_obs": ("x", "y", "z"),
    "yaw_rate": ("commanded", "measured"),
}
"""Ring buffers of the model the window plots, with the names of their columns."""
COLUMNS = ("series", "t_s", "x", "y", "z", "commanded", "measured")


def series_rows(model: TelemetryModel, t_from: float, t_to: float) -> Iterator[list[str]]:
    """CSV rows (header first) of the samples with ``t_from ≤ t ≤ t_to`` [s] of every
    plotted series."""
    yield list(COLUMNS)
    for name, components in PLOTTED_SERIES.items():
        t, y = getattr(model, name).since(t_from)
        keep = t <= t_to
        where = [COLUMNS.index(c) for c in components]
        for t_s, values in zip(t[keep], y[keep], strict=True):
            row = [""] * len(COLUMNS)
            row[0], row[1] = name, repr(float(t_s))
            for column, value in zip(where, values, strict=True):
                row[column] = repr(float(value))
            yield row


def write_series_csv(
    path: str | os.PathLike[str], model: TelemetryModel, t_from: float, t_to: float
) -> int:
    """Write the plotted series over ``[t_from, t_to]`` [s] to ``path``; returns the number of
    samples written. Raises OSError when the file cannot be written."""
    count = -1
    with open(Path(path), "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        for row in series_rows(model, t_from, t_to):
            writer.writerow(row)
            count += 1
    return count


def read_series_csv(path: str | os.PathLike[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The series of a file written by :func:`write_series_csv`: name → ``(t (n,), y (n, k))``
    with the columns of :data:`PLOTTED_SERIES`."""
    rows: dict[str, tuple[list[float], list[list[float]]]] = {}
    with open(Path(path), newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        for row in reader:
            name = row["series"]
            t, y = rows.setdefault(name, ([], []))
            t.append(float(row["t_s"]))
            y.append([float(row[c]) for c in PLOTTED_SERIES[name]])
    return {
        name: (np.asarray(t), np.asarray(y).reshape(len(t), len(PLOTTED_SERIES[name])))
        for name, (t, y) in rows.items()
    }
