"""The station's recorder as a process of its own: every topic into one MCAP log.

Writing the log from a thread of the GUI process slows the GUI thread (docs/recording.md), so
:class:`RecorderProcess` spawns a process that

* listens to the drone with a listen-only :class:`~station.link_client.LinkClient`
  (``ClientConfig(send_commands=False, frame_history=RECORDER_FRAMES, rcvhwm=RECORDER_RCVHWM)``:
  10 s of frames at 30 Hz and ≈ 15 s of the drone's messages buffered for a starved recorder;
  the small drone messages as received, ``raw_topics``, written without typed messages);
* listens to the haptic process's state stream
  (:class:`~station.processes.haptic_client.HapticClient`
  with ``send_control=False, typed_states=False``): every haptic state (1 kHz, as the
  dictionaries the IPC carries), every command sent and the operator's mode requests;
* every ``poll_s`` (50 ms) hands what arrived to :class:`station.processes.recorder.Recorder`, which
  puts it on the drone's time axis and writes it in log-time order (the haptic states of
  each poll as one batch message) into a :class:`~drone_link.flightlog.FlightLogWriter` with
  the session metadata.

The writer closes a chunk at least every second and the recorder holds messages for
``reorder_s`` (0.1 s) of drone time, so a crash loses at most about a second
(``hapteleop recover`` re-indexes such a file). SIGTERM (or the parent's death) closes the
log cleanly: a last drain, what it holds written for at most ``close_budget_s`` (a recorder
far behind leaves the rest out and counts it), the ``recorder`` metadata record, the index.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from drone_link.flightlog import FlightLogWriter, WriterOptions
from drone_link.link.endpoints import Endpoints
from drone_link.link.security import ClientSecurity
from station.errors import StationError
from station.processes.child_process import ChildProcess, ParentWatch, install_child_signals

RECORDER_FRAMES = 300
"""Frames the recorder's link client holds between two writes (10 s at 30 Hz)."""
RECORDER_RCVHWM = 10_000
"""The recorder's receive high-water mark [messages]: ZeroMQ's own I/O thread keeps reading
while the recorder's Python is starved (≈ 15 s of the drone's messages; at most ≈ 75 MB, the
frames' share)."""


class RecorderError(StationError):
    """The recorder process could not start (file exists, directory missing, ...)."""


@dataclass(frozen=True)
class RecorderConfig:
    """What to record where (picklable: it crosses the spawn).

    path            : the MCAP file to create (refused if it exists unless ``overwrite``).
    link, security  : the drone's telemetry (None: station messages only).
    haptic_state_url: the haptic process's state stream (None: drone only).
    metadata        : the ``session`` record (strings; JSON-encode structured values).
    options         : chunking, compression, image policy of the flight log.
    poll_s          : write period [s].
    close_budget_s  : after SIGTERM, the longest the recorder spends writing what it still
                      holds [s of wall time]; then it closes the file (index, ``recorder``
                      record counting what was left out in ``unwritten_at_close``), well
                      before whoever stops it kills it (``RecorderProcess.stop``: 5 s).
    """

    path: Path
    link: Endpoints | None = None
    security: ClientSecurity | None = None
    haptic_state_url: str | None = None
    metadata: Mapping[str, str] = field(default_factory=dict)
    options: WriterOptions = field(default_factory=WriterOptions)
    overwrite: bool = False
    poll_s: float = 0.05
    close_budget_s: float = 3.0

    def __post_init__(self) -> None:
        if not 0.0 < self.poll_s <= 1.0 or not 0.0 <= self.close_budget_s < math.inf:
            raise RecorderError(
                f"poll_s must be in (0, 1] s and close_budget_s finite and ≥ 0, got "
                f"{self.poll_s!r}, {self.close_budget_s!r}"
            )


def _record(config: RecorderConfig, ready, stop: threading.Event, watch: ParentWatch) -> None:
    from station.link_client import ClientConfig, LinkClient
    from station.processes.haptic_client import HapticClient
    from station.processes.recorder import RAW_TOPICS, Recorder

    writer = FlightLogWriter(
        config.path,
        options=config.options,
        metadata=dict(config.metadata),
        overwrite=config.overwrite,
    )
    recorder = Recorder(writer, drone=config.link is not None)
    link = haptic = None
    close_by = math.inf  # set at the stop (an error closes with no limit)
    try:
        if config.link is not None:
            client_config = ClientConfig(
                send_commands=False,
                frame_history=RECORDER_FRAMES,
                rcvhwm=RECORDER_RCVHWM,
                raw_topics=RAW_TOPICS,
            )
            link = LinkClient(config.link, config=client_config, security=config.security)
            link.start()
        if config.haptic_state_url is not None:
            haptic = HapticClient(
                "", config.haptic_state_url, send_control=False, typed_states=False
            )
        ready.send(("ok", os.getpid()))
        next_timing = time.monotonic() + 1.0
        while True:
            done = stop.wait(config.poll_s) or watch.gone(time.monotonic())
            if done:
                close_by = time.monotonic() + config.close_budget_s
            if link is not None:
                recorder.add_received(link.drain())
                recorder.add_received(link.drain_frames())
                if time.monotonic() >= next_timing:
                    next_timing += 1.0
                    timing = link.stats(rates=False).timing(time.time())
                    if timing is not None:
                        recorder.add_station([timing])
            if haptic is not None:
                update = haptic.poll()
                recorder.add_haptic(update.raw_states, update.lost_states)
                recorder.add_station(update.commands)
                recorder.add_station(update.modes)
            if done:  # what is left is written by close, within the budget
                break
            recorder.write_ready(time.time())
    finally:
        counts = None
        if link is not None:
            stats = link.stats(rates=False)
            counts = {"lost": stats.lost, "overflowed": stats.overflowed}
            link.stop()
        if haptic is not None:
            haptic.close()
        recorder.close(counts, out_of_time=lambda: time.monotonic() > close_by)


def _child_main(config: RecorderConfig, ready, parent_pid: int) -> None:
    stop = threading.Event()
    install_child_signals(stop)
    try:
        _record(config, ready, stop, ParentWatch(parent_pid))
    except Exception as exc:  # reported to the parent, which raises it as a user error
        with contextlib.suppress(OSError):
            ready.send(("error", f"{type(exc).__name__}: {exc}"))
        raise


class RecorderProcess(ChildProcess):
    """The recorder process: ``start`` returns once the log is open and the sockets connected;
    ``stop`` (SIGTERM) writes the last data and the index, then the process exits 0."""

    error = RecorderError
    what = "recorder process"

    def __init__(self, config: RecorderConfig) -> None:
        super().__init__(_child_main, config, "hapteleop-recorder")
