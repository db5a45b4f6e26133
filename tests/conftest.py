"""Shared test configuration: headless Qt, caches in the run's tmp, the numba kernels compiled
before the first multi-process test, the location of the shared RGB-D test data, and flight
logs laid out as a starved recorder wrote them (overlapping chunks)."""

from __future__ import annotations

import importlib.util
import io
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from drone_link.flightlog import FlightLogWriter, ImagePolicy, WriterOptions
from drone_link.messages import ColorImage, DepthImage

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"


@pytest.fixture(autouse=True)
def _cache_in_tmp(tmp_path_factory, monkeypatch) -> None:
    """Caches (replay's whole-flight series) go to the test run's tmp, never ``~/.cache``."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.getbasetemp() / "xdg_cache"))


_kernels_compiled = False


def pytest_runtest_setup(item: pytest.Item) -> None:
    """Before the first ``integration`` test, the same warm-up as ``setup.sh``: 3 s of
    simulated hover and the haptic cycle's kernels, so that the simulator's, the odometry's
    and the haptic loop's numba kernels are in their on-disk cache (≈ 3 s of CPU when they
    already are). Without it, in a checkout that ``setup.sh`` did not warm, the first drone
    child compiles them mid-flight: its clock stood still for over a minute at load 15 (the
    session tests failed), and a child ended before its compile finished left the cache cold
    for the next."""
    global _kernels_compiled
    if _kernels_compiled or item.get_closest_marker("integration") is None:
        return
    _kernels_compiled = True
    with tempfile.TemporaryDirectory() as out:
        cli = [sys.executable, "-m", "station.cli", "simulate", "--scenario", "hover"]
        subprocess.run(
            [*cli, "--duration", "3", "--out", out, "--quiet"],
            cwd=REPO_ROOT,
            check=True,
            stdout=subprocess.DEVNULL,
        )
    warm_haptic = "from station.teleop.haptic_loop import warm_up; warm_up()"
    subprocess.run([sys.executable, "-c", warm_haptic], cwd=REPO_ROOT, check=True)


@pytest.fixture(scope="session")
def link_vehicle_stub():
    """The link tests' stand-in vehicle module (``tests/drone_link/link/link_vehicle_stub.py``)
    for tests outside that folder."""
    if "link_vehicle_stub" not in sys.modules:
        path = REPO_ROOT / "tests" / "drone_link" / "link" / "link_vehicle_stub.py"
        spec = importlib.util.spec_from_file_location("link_vehicle_stub", path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules["link_vehicle_stub"] = module
        spec.loader.exec_module(module)
    return sys.modules["link_vehicle_stub"]


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data`` beside the repository; skips the test when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared test data not found at {SHARED_DATA} (see ../shared/data/README.md)")
    return SHARED_DATA


def _write_overlapping_log(
    path: Path,
    items: list,
    *,
    late_topics: frozenset[str],
    lag_s: float,
    chunk_bytes: int,
) -> list:
    """Write ``items`` (time-ordered messages and frames) as a recorder starved of CPU once
    wrote logs: those of ``late_topics`` reached it ``lag_s`` late, it wrote them
    in arrival order and closed chunks by size only, so chunks overlap in log time and hold
    interleaved times. Written with ``mcap``'s own writer (whatever the flight-log writer's
    chunking becomes); returns the items in log-time order (ties in file order)."""
    arrival = sorted(items, key=lambda m: m.t + (lag_s if m.TOPIC in late_topics else 0.0))
    one_chunk = WriterOptions(
        chunk_size_bytes=1 << 40,
        max_chunk_duration_s=1e9,
        images=ImagePolicy.lossless(),
        separate_frame_chunks=False,
    )
    encoded = io.BytesIO()
    with FlightLogWriter(encoded, options=one_chunk, clock=lambda: 0.0) as log:
        for item in arrival:
            if isinstance(item, DepthImage):
                assert log.write_depth(item)
            elif isinstance(item, ColorImage):
                assert log.write_color(item)
            else:
                log.write(item)
    encoded.seek(0)
    source = make_reader(encoded)
    header = source.get_header()
    with open(path, "xb") as f:
        out = McapWriter(f, chunk_size=chunk_bytes, compression=CompressionType.ZSTD)
        out.start(profile=header.profile, library=header.library)
        ids: dict[int, int] = {}
        for schema, channel, m in source.iter_messages(log_time_order=False):
            if channel.id not in ids:
                assert schema is not None
                sid = out.register_schema(schema.name, schema.encoding, schema.data)
                ids[channel.id] = out.register_channel(
                    channel.topic, channel.message_encoding, sid, dict(channel.metadata)
                )
            out.add_message(ids[channel.id], m.log_time, m.data, m.publish_time, m.sequence)
        for record in source.iter_metadata():
            out.add_metadata(record.name, dict(record.metadata))
        out.finish()
    return sorted(arrival, key=lambda m: round(m.t * 1e9))


@pytest.fixture(scope="session")
def write_overlapping_log():
    """:func:`_write_overlapping_log`."""
    return _write_overlapping_log
