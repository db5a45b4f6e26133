"""Replay of a flight log into the station's telemetry model (``hapteleop replay``).

:class:`ReplayModel` plays an indexed flight log (docs/recording.md) on a
:class:`PlaybackClock` (play/pause, speeds ±0.1×…±10×, seek) and keeps a
:class:`station.window.telemetry_model.TelemetryModel` in the state the live station would have at
the current log time ``t``: the plotted series over ``[t − window_s, t]``, the newest estimate,
obstacle, status, haptic state and camera frames at ``t``. The live window's panels observe
that model unchanged; "now" for them is the log time (so a gap in the recording shows as
LINK LOST and a STALE frame, as it did in flight).

Reading goes through the MCAP chunk index, never the whole file: opening reads the summary
only; the chunks around ``t`` are decoded on demand (:mod:`station.replay.replay_chunks`) and those
farther than ``keep_margin_s`` outside the window are dropped. A seek decodes the chunk at
``t`` (and older ones until the newest frame and haptic state are found), then fills the
plotted window backwards from ``t`` for at most ``load_budget_s`` of CPU per call; each later
:meth:`ReplayModel.tick` continues until the window is complete (:attr:`window_complete`).
The series then always start at the oldest contiguously loaded chunk.

Feeding the model: moving forward by less than a window, the messages of ``(t_prev, t]`` are
ingested in log order, as the link would deliver them; after a jump, a reverse step or newly
loaded older data the model is reset and the window re-ingested (docs/replay.md, *Performance*).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.writer import MCAP0_MAGIC

from drone_link.flightlog import DamagedChunk, DamagedChunkError, FlightLogReader, RecordingError
from drone_link.messages import (
    CameraInfo,
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    GroundTruth,
    HapticState,
    Obstacle,
    YawRate,
)
from drone_link.messages import Message as SmallMessage
from drone_link.vehicle.description import VehicleFileError, default_vehicle, load_vehicle
from drone_link.vehicle.info import camera_info
from station.replay import series_cache
from station.replay.flight_series import SERIES_LAYOUTS, FlightSeries, read_flight_series
from station.replay.playback_clock import PlaybackClock, ReplayError
from station.replay.replay_chunks import (
    ChunkData,
    FrameCache,
    chunk_table,
    chunk_topics,
    decode_frame,
    first_reaching,
    newest_at,
    newest_before,
    read_chunk,
    to_ns,
)
from station.window.telemetry_model import Level, ModelConfig, TelemetryModel

SHOWN_MESSAGES = (
    Estimate,
    GroundTruth,
    Command,
    Obstacle,
    YawRate,
    DroneStatus,
    HapticState,
    DepthImage,
    ColorImage,
)
"""What the panels show; the log's opening line names those the log does not have."""
_MODEL_FRAME = {DepthImage.TOPIC: "depth", ColorImage.TOPIC: "color"}
LEAD_S = 0.1
"""A refill ingests from ``t − window_s − LEAD_S``: each command is then placed at the drone
time before it, as live (:meth:`TelemetryModel._on_command`), even at the window's edge."""
MAX_SERIES_RATE_HZ = 400.0
"""Highest rate of a plotted series the ring buffers are sized for (the window at this rate)."""


def fallback_camera_info(metadata: dict[str, dict[str, str]], t: float) -> CameraInfo | None:
    """A camera description at log time ``t`` [s] for a log recorded before the drone described
    its camera: the camera of the ``vehicle`` the ``session`` metadata names (the MK-Quadro's
    when it names none: the only vehicle then) at the image size of the metadata (``camera``
    ``WxH``) with its extrinsics (``extrinsics_R_CQ``, ``extrinsics_p_QC_Q``); None when the log
    does not say or names a vehicle not shipped here (the minima are then only counted)."""
    session = metadata.get("session", {})
    try:
        width, height = (int(v) for v in session["camera"].split("x"))
        R_CQ = np.asarray(json.loads(session["extrinsics_R_CQ"]), dtype=float).reshape(3, 3)
        p_QC_Q = np.asarray(json.loads(session["extrinsics_p_QC_Q"]), dtype=float).reshape(3)
        vehicle = load_vehicle(session["vehicle"]) if "vehicle" in session else default_vehicle()
        info = camera_info(t, vehicle.camera.resized(width, height), vehicle.mount)
    except (KeyError, ValueError, TypeError, VehicleFileError):
        return None
    x, y, z = (float(v) for v in p_QC_Q)
    return dataclasses.replace(info, R_CQ=tuple(float(v) for v in R_CQ.ravel()), p_QC_Q=(x, y, z))


@dataclass(frozen=True)
class ReplayConfig:
    """Windowing of :class:`ReplayModel`.

    window_s      : plotted series kept behind the current time [s] (the plots' window).
    load_budget_s : CPU time a seek or tick may spend filling the window [s]; the chunk at the
                    current time and the newest frame are always read.
    keep_margin_s : decoded chunks this far outside the window are kept (for scrubbing) [s].
    frame_chunks  : chunks whose raw frame records are kept (frames are ≈ 0.8 MB each).
    cache_dir     : where the whole flight's series are cached after the first open
                    (:mod:`station.replay.series_cache`); None: no cache.
    """

    window_s: float = 20.0
    load_budget_s: float = 0.015
    keep_margin_s: float = 5.0
    frame_chunks: int = 4
    cache_dir: Path | None = None

    def __post_init__(self) -> None:
        if not (self.window_s > 0 and self.load_budget_s >= 0 and self.keep_margin_s >= 0):
            raise ReplayError(f"invalid replay configuration {self}")
        if self.frame_chunks < 1:
            raise ReplayError("frame_chunks must be >= 1")


def _check_file(path: Path) -> None:
    if not path.exists():
        raise ReplayError(f"{path}: no such file")
    if not path.is_file():
        raise ReplayError(f"{path}: not a file")
    with open(path, "rb") as f:
        magic = f.read(len(MCAP0_MAGIC))
    if magic != MCAP0_MAGIC:
        raise ReplayError(f"{path}: not an MCAP flight log (no MCAP magic at its start)")


class ReplayModel:
    """A flight log on a playback clock, feeding :attr:`telemetry` (see the module docstring).

    Parameters
    ----------
    path : the flight log (complete or recovered; a truncated one raises
        :class:`~drone_link.flightlog.TruncatedLogError` naming ``hapteleop recover``).
    config : windowing.
    clock : CPU-time clock [s] the load budget is measured on.
    warn : called with the text of each warning of the log panel (a damaged chunk skipped:
        which one, its time range, the messages not shown), once per chunk; the CLI prints
        them on stderr.
    """

    def __init__(
        self,
        path: str | Path,
        config: ReplayConfig | None = None,
        *,
        clock: Callable[[], float] = time.perf_counter,
        warn: Callable[[str], None] | None = None,
    ) -> None:
        self.path = Path(path)
        self.config = config or ReplayConfig()
        self._clock = clock
        self._warn = warn
        self.skipped: dict[int, DamagedChunk] = {}
        """The damaged chunks met so far (not shown), by their position in time order."""
        _check_file(self.path)
        self._reader = FlightLogReader(self.path)
        try:
            summary = self._reader.summary()
            if summary is None or not summary.chunk_indexes:
                raise ReplayError(f"{self.path}: the log holds no messages")
            self._summary = summary
            self.metadata = self._reader.metadata()
            self._file = open(self.path, "rb")  # noqa: SIM115 (closed by close())
        except BaseException:
            self._reader.close()
            raise
        self._index = chunk_table(summary)
        self._starts = [c.message_start_time for c in self._index]
        self._reach = list(itertools.accumulate((c.message_end_time for c in self._index), max))
        self._topics = [chunk_topics(summary, c) for c in self._index]
        stats = summary.statistics
        start = min(self._starts) * 1e-9
        end = max(c.message_end_time for c in self._index) * 1e-9
        if stats is not None and stats.message_count:
            start, end = stats.message_start_time * 1e-9, stats.message_end_time * 1e-9
        self.playback = PlaybackClock(start, end)
        self.topics = sorted(ch.topic for ch in summary.channels.values())
        capacity = max(8192, round(self.config.window_s * MAX_SERIES_RATE_HZ))
        self.telemetry = TelemetryModel(ModelConfig(capacity=capacity))
        self.chunks: dict[int, ChunkData] = {}
        self._frames = FrameCache(self.config.frame_chunks)
        self._shown: dict[str, tuple[tuple[int, int], DepthImage | ColorImage]] = {}
        self._fed_ns: int | None = None
        self._fed_from_ns = 0
        self._hi = self._hi_fed = -1
        missing = [t.TOPIC for t in SHOWN_MESSAGES if t.TOPIC not in self.topics]
        self.telemetry.report(
            Level.INFO,
            f"{self.path.name}: {end - start:.1f} s, {len(self._index)} chunks"
            + (f"; not in the log: {', '.join(missing)}" if missing else ""),
            start,
        )
        self._flight: FlightSeries | None = None
        self.fallback_camera: CameraInfo | None = None
        """The camera the minima are drawn with when the log has no ``/drone/camera_info``."""
        if CameraInfo.TOPIC not in self.topics:
            self._fall_back_on_metadata(start)
        self._update(forward=False)

    def _fall_back_on_metadata(self, start: float) -> None:
        self.fallback_camera = fallback_camera_info(self.metadata, start)
        if self.fallback_camera is None:
            text = "no /drone/camera_info and no camera in the session metadata: minima not drawn"
        else:
            text = (
                "no /drone/camera_info (recorded before the drone described its camera): "
                "minima drawn with the MK-Quadro's camera at the recorded size"
            )
        self.telemetry.report(Level.WARNING, f"{self.path.name}: {text}", start)
        if self._warn is not None:
            self._warn(text)

    # --- time span and state ---------------------------------------------------------------
    @property
    def start_s(self) -> float:
        """Log time of the first message [s]."""
        return self.playback.start_s

    @property
    def end_s(self) -> float:
        """Log time of the last message [s]."""
        return self.playback.end_s

    @property
    def position_s(self) -> float:
        """The current log time [s]."""
        return self.playback.position_s

    @property
    def chunk_count(self) -> int:
        """Chunks in the log."""
        return len(self._index)

    @property
    def window_from_s(self) -> float:
        """Oldest log time the fed series cover [s] (``position − window_s − LEAD_S`` when
        complete)."""
        return self._fed_from_ns * 1e-9

    @property
    def window_complete(self) -> bool:
        """True when the series cover the whole window (or everything back to the start)."""
        t = self.position_s
        return self._fed_from_ns <= max(to_ns(t) - self._span_ns, self._starts[0])

    # --- control ---------------------------------------------------------------------------
    def seek(self, t_s: float) -> None:
        """Jump to log time ``t_s`` [s] (clamped) and show the state there."""
        self.playback.seek(t_s)
        self._update(forward=False)

    def tick(self, wall_dt_s: float) -> bool:
        """Advance by ``wall_dt_s`` of wall time at the playback speed and continue filling the
        window; True when the telemetry model changed."""
        revision = self.telemetry.revision
        before = self.position_s
        self.playback.advance(wall_dt_s)
        if self.position_s != before or not self.window_complete:
            self._update(forward=self.position_s >= before)
        return self.telemetry.revision != revision

    def complete_window(self, progress: Callable[[float], None] | None = None) -> None:
        """Load the whole plotted window now (for exports and pictures): every chunk it needs
        in one step, without the load budget, so the model is fed once (step by step, each
        newly loaded older chunk re-feeds the whole window); ``progress`` gets the fraction of
        the window covered after each step."""
        span = max(self.position_s - max(self.position_s - self.config.window_s, self.start_s), 0)
        step = 0
        while not self.window_complete:
            if step == 0:
                self._update(forward=False, budget_s=math.inf)
            else:
                self.tick(0.0)
            step += 1
            if progress is not None and span > 0:
                progress(min(1.0, (self.position_s - self.window_from_s) / span))

    def flight(self) -> FlightSeries:
        """The whole flight's plotted series and events (:mod:`station.replay.flight_series`),
        read on the first call. Damaged chunks are left out, with one warning."""
        if self._flight is None:
            self._flight = self._cached_flight()
            if self._flight.skipped_chunks:
                text = (
                    f"{self.path.name}: whole-flight plots: {self._flight.skipped_chunks} "
                    "damaged chunk(s) left out"
                )
                self.telemetry.report(Level.WARNING, text, self.position_s)
                if self._warn is not None:
                    self._warn(text)
        return self._flight

    def _cached_flight(self) -> FlightSeries:
        """The flight from the cache, else from the log (then cached: a cache that cannot be
        written is said once in the log panel, and replay goes on without it)."""
        if self.config.cache_dir is None:
            return read_flight_series(self._file, self._summary)
        entry = series_cache.cache_file(self.config.cache_dir, self.path)
        flight = series_cache.load(entry, tuple(SERIES_LAYOUTS))
        if flight is None:
            flight = read_flight_series(self._file, self._summary)
            try:
                series_cache.save(entry, flight)
            except OSError as exc:
                text = f"whole-flight series not cached: {exc}"
                self.telemetry.report(Level.INFO, text, self.position_s)
        return flight

    def close(self) -> None:
        """Close the file."""
        self._file.close()
        self._reader.close()

    def __enter__(self) -> ReplayModel:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- loading ---------------------------------------------------------------------------
    def _chunk(self, i: int) -> ChunkData:
        data = self.chunks.get(i)
        if data is None:
            data = self.chunks[i] = self._read(i)
        return data

    def _read(self, i: int) -> ChunkData:
        index = self._index[i]
        try:
            data, frames = read_chunk(self._file, self._summary, index, i)
        except RecordingError as exc:
            self._report_unreadable(i, exc)
            start, end = index.message_start_time, index.message_end_time
            empty = np.zeros(0, np.int64)
            return ChunkData(i, start, end, empty, [], empty, [], empty, empty, {})
        if i >= self._hi - self.config.frame_chunks:  # backfilled chunks keep no frames
            self._frames.put(i, frames)
        return data

    def _report_unreadable(self, i: int, exc: RecordingError) -> None:
        if not isinstance(exc, DamagedChunkError):
            self.telemetry.report(Level.ERROR, f"{self.path.name}: {exc}", self.position_s)
            return
        if i in self.skipped:
            return
        self.skipped[i] = exc.damage
        text = f"{self.path.name}: skipped damaged {exc.damage.describe()}; not shown"
        self.telemetry.report(Level.WARNING, text, self.position_s)
        if self._warn is not None:
            self._warn(text)

    @property
    def _span_ns(self) -> int:
        return to_ns(self.config.window_s + LEAD_S)

    def _update(self, forward: bool, budget_s: float | None = None) -> None:
        t = to_ns(self.position_s)
        hi = self._hi = newest_before(self._starts, t)
        lo_target = min(first_reaching(self._reach, t - self._span_ns), hi)
        first = max(lo_target, self._hi_fed + 1) if forward and self._hi_fed >= 0 else hi
        for i in range(first, hi + 1):  # the present and what playback passed over
            self._chunk(i)
        window_from = t - self._span_ns
        deadline = self._clock() + (self.config.load_budget_s if budget_s is None else budget_s)
        for i in range(hi - 1, lo_target - 1, -1):  # at least one chunk per call
            if i not in self.chunks and self._index[i].message_end_time >= window_from:
                self._chunk(i)
                if self._clock() >= deadline:
                    break
        self._hi_fed = hi
        self._evict(t)
        lo = hi  # chunks ending before the window (overlapping logs) hold nothing to feed
        while lo > lo_target and (
            lo - 1 in self.chunks or self._index[lo - 1].message_end_time < window_from
        ):
            lo -= 1
        self._feed(t, lo, hi, lo_target)

    def _evict(self, t: int) -> None:
        keep_from = t - to_ns(self.config.window_s + self.config.keep_margin_s)
        keep_to = t + to_ns(self.config.keep_margin_s)
        drop = [i for i, c in self.chunks.items() if c.end_ns < keep_from or c.start_ns > keep_to]
        for i in drop:
            del self.chunks[i]

    # --- feeding the telemetry model -------------------------------------------------------
    def messages_between(self, t_after: float, t_upto: float) -> list[SmallMessage]:
        """The loaded ordered messages (estimate, ground truth, command, obstacle, yaw rate,
        status) with ``t_after < t ≤ t_upto`` [s] (on the log's ns clock), in log order."""
        return self._between(to_ns(t_after), to_ns(t_upto))

    def _between(self, after: int, upto: int) -> list[SmallMessage]:
        """The loaded ordered messages with ``after < log time ≤ upto`` [ns], merged in log
        order (ties in file order) from every chunk that can hold one: chunks may overlap in
        log time."""
        candidates = range(
            first_reaching(self._reach, after + 1), newest_before(self._starts, upto) + 1
        )
        in_file_order = sorted(
            (i for i in candidates if i in self.chunks),
            key=lambda i: self._index[i].chunk_start_offset,
        )
        parts = [self.chunks[i].between(after, upto) for i in in_file_order]
        if len(parts) <= 1:
            return list(parts[0][1]) if parts else []
        messages = [m for _, chunk_messages in parts for m in chunk_messages]
        order = np.argsort(np.concatenate([t_ns for t_ns, _ in parts]), kind="stable")
        return [messages[k] for k in order]

    def _loaded_from(self, lo: int) -> int:
        """Log time [ns] from which every message up to now is in the loaded chunks
        ``lo…hi``: after the latest end of the chunks before ``lo``."""
        return self._starts[0] if lo == 0 else self._reach[lo - 1] + 1

    def _feed(self, t: int, lo: int, hi: int, lo_target: int) -> None:
        model, w = self.telemetry, self._span_ns
        loaded_from = self._loaded_from(lo)
        covered_from = max(t - w, loaded_from)
        fed = self._fed_ns
        incremental = (
            fed is not None
            and fed <= t <= fed + w
            and fed + 1 >= loaded_from
            and covered_from >= self._fed_from_ns
        )
        after = fed if incremental and fed is not None else t - w - 1
        if not incremental:
            model.reset()
            if self.fallback_camera is not None:
                model.ingest(self.fallback_camera, self.fallback_camera.t)
        for message in self._between(after, t):
            model.ingest(message, message.t)
        self._feed_haptic(t, hi, lo_target)
        self._feed_frames(t, hi, lo_target, after)
        self._fed_ns = t
        self._fed_from_ns = covered_from

    def _feed_haptic(self, t: int, hi: int, lo: int) -> None:
        key = self._newest(HapticState.TOPIC, t, hi, lo)
        if key is not None:
            state = self.chunks[key[0]].haptic(key[1])
            if self.telemetry.haptic is not state:
                self.telemetry.ingest(state, state.t)

    def _feed_frames(self, t: int, hi: int, lo: int, after: int) -> None:
        model = self.telemetry
        for topic in (ColorImage.TOPIC, DepthImage.TOPIC):  # Batch.apply's order
            key = self._newest(topic, t, hi, lo)
            if key is None:
                continue
            shown = self._shown.get(topic)
            if shown is not None and shown[0] == key:
                frame = shown[1]
                if getattr(model, _MODEL_FRAME[topic]) is frame:
                    continue  # still shown
            else:
                frame = self._decode(topic, key)
            if isinstance(frame, DepthImage):
                model.count_depth_frames(self._frame_times(topic, after, t, lo, hi)[:-1])
            model.ingest_frame(frame, frame.t)
            self._shown[topic] = (key, frame)

    def _newest(self, topic: str, t: int, hi: int, lo: int) -> tuple[int, int] | None:
        """(chunk, index) of the newest haptic state or frame of ``topic`` at ``t`` [ns]: reads
        chunks from ``hi`` down to ``lo`` until none of the older ones ends late enough to
        hold a newer one (chunks may overlap in log time)."""
        best, best_ns = None, -1
        for i in range(hi, lo - 1, -1):
            if self._reach[i] <= best_ns:
                break
            if topic not in self._topics[i] or self._index[i].message_end_time <= best_ns:
                continue  # nothing newer in it
            times = self._chunk(i).times(topic)
            k = newest_at(times, t)
            if times is not None and k >= 0 and times[k] > best_ns:
                best, best_ns = (i, k), int(times[k])
        return best

    def _frame_times(self, topic: str, after: int, t: int, lo: int, hi: int) -> list[float]:
        """Times [s] of the frames of ``topic`` with ``after < log time ≤ t`` [ns], in order."""
        out: list[float] = []
        for i in range(lo, hi + 1):
            data = self.chunks.get(i)
            times = data.frame_ns.get(topic) if data is not None else None
            if times is not None:
                out.extend((times[(times > after) & (times <= t)] * 1e-9).tolist())
        return sorted(out)

    def _decode(self, topic: str, key: tuple[int, int]) -> DepthImage | ColorImage:
        i, k = key
        frames = self._frames.get(i)
        if frames is None:
            _, frames = read_chunk(self._file, self._summary, self._index[i], i)
            self._frames.put(i, frames)
        return decode_frame(self._summary, frames[topic][k])
