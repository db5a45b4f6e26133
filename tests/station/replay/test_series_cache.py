"""The whole-flight series cache: built at the first open, used at the next, renewed when the
log changes, ignored when it cannot be read or written."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from drone_link.messages import FlightMode, ModeRequestKind
from station.cli import main
from station.replay import replay_model, series_cache
from station.replay.flight_series import FlightSeries
from station.replay.replay_model import ReplayConfig, ReplayModel
from station.testdata.synthetic_log import FlightEvents, synthetic_flight, write_synthetic_log

EVENTS = FlightEvents(modes=((1.0, FlightMode.LANDING),), requests=((0.9, ModeRequestKind.LAND),))


def _write(path: Path, seed: int) -> Path:
    write_synthetic_log(path, synthetic_flight(2.0, np.random.default_rng(seed), [], events=EVENTS))
    return path


def _same(a: FlightSeries, b: FlightSeries) -> bool:
    return (
        a.series.keys() == b.series.keys()
        and all(
            np.array_equal(a.series[k].t_s, b.series[k].t_s)
            and np.array_equal(a.series[k].y, b.series[k].y)
            for k in a.series
        )
        and np.array_equal(a.status.t_s, b.status.t_s)
        and a.status.modes == b.status.modes
        and np.array_equal(a.status.collisions, b.status.collisions)
        and a.requests == b.requests
        and a.skipped_chunks == b.skipped_chunks
    )


def _flight(path: Path, cache_dir: Path | None) -> FlightSeries:
    with ReplayModel(path, ReplayConfig(cache_dir=cache_dir)) as replay:
        return replay.flight()


def test_the_second_open_reads_the_cache(tmp_path: Path, monkeypatch) -> None:
    log = _write(tmp_path / "flight.mcap", seed=1)
    cache = tmp_path / "cache"
    direct = _flight(log, None)
    assert not cache.exists()
    assert _same(_flight(log, cache), direct)
    assert len(list(cache.glob("*.npz"))) == 1

    def no_reading(*args):
        raise AssertionError("read from the log, not the cache")

    monkeypatch.setattr(replay_model, "read_flight_series", no_reading)
    cached = _flight(log, cache)
    assert _same(cached, direct) and cached.requests == ((0.9, "land"),)


def test_a_changed_log_gets_a_new_entry(tmp_path: Path) -> None:
    log = _write(tmp_path / "flight.mcap", seed=1)
    cache = tmp_path / "cache"
    first = _flight(log, cache)
    stat = log.stat()
    _write(log, seed=2)  # another flight at the same path
    os.utime(log, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    second = _flight(log, cache)
    assert not _same(first, second) and _same(second, _flight(log, None))
    assert len(list(cache.glob("*.npz"))) == 2


def test_an_unreadable_entry_is_read_again_from_the_log(tmp_path: Path) -> None:
    log = _write(tmp_path / "flight.mcap", seed=1)
    cache = tmp_path / "cache"
    entry = series_cache.cache_file(cache, log)
    cache.mkdir()
    entry.write_bytes(b"not an npz")
    assert _same(_flight(log, cache), _flight(log, None))
    assert series_cache.load(entry, ("v_est",)) is not None  # rewritten


def test_a_cache_that_cannot_be_written_is_said_in_the_log(tmp_path: Path) -> None:
    log = _write(tmp_path / "flight.mcap", seed=1)
    blocked = tmp_path / "file"
    blocked.write_text("a file where the cache directory would be")
    with ReplayModel(log, ReplayConfig(cache_dir=blocked / "replay")) as replay:
        assert _same(replay.flight(), _flight(log, None))
        assert "whole-flight series not cached" in replay.telemetry.log[-1].text


def test_default_cache_dir_follows_xdg(tmp_path: Path) -> None:
    assert series_cache.default_cache_dir({"XDG_CACHE_HOME": str(tmp_path)}) == (
        tmp_path / "hapteleop" / "replay"
    )
    relative = series_cache.default_cache_dir({"XDG_CACHE_HOME": "rel"})
    assert relative == Path.home() / ".cache" / "hapteleop" / "replay"


@pytest.mark.parametrize("no_cache", [False, True])
def test_the_cli_caches_unless_told_not_to(tmp_path: Path, monkeypatch, no_cache: bool) -> None:
    log = _write(tmp_path / "flight.mcap", seed=1)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    args = ["replay", str(log), "--screenshot", str(tmp_path / "shot.png"), "--quiet"]
    assert main(args + (["--no-cache"] if no_cache else [])) == 0
    entries = list((tmp_path / "xdg" / "hapteleop" / "replay").glob("*.npz"))
    assert len(entries) == (0 if no_cache else 1)
