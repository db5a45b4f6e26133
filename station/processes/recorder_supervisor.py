"""Keeps the recorder process running: a recorder that dies is noticed at once and restarted on
a new segment file.

:class:`RecorderSupervisor` owns one thread that starts the
:class:`~station.processes.recorder_process.RecorderProcess` and then waits on its process sentinel,
which the OS signals the instant the process ends (a crash, SIGKILL, the OOM killer). The
status turns :attr:`RecordingState.NOT_RECORDING` right then, and the thread starts a new
recorder on the next segment, ``flight.mcap`` → ``flight-seg2.mcap``, ``flight-seg3.mcap``,
…, retrying every ``retry_s`` while that fails. The dead segment keeps what its complete
chunks hold (``hapteleop recover`` re-indexes it); every later segment is a complete flight
log of its own, with ``segment`` and ``previous_segment`` in its ``session`` metadata.

The thread lives as long as the supervisor, so the children it starts (whose parent-death
signal fires when the thread that spawned them exits) live as long too, whatever thread
called :meth:`RecorderSupervisor.start`.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass
from enum import StrEnum
from multiprocessing.connection import wait
from pathlib import Path

from station.processes.recorder_process import RecorderConfig, RecorderError, RecorderProcess


class RecordingState(StrEnum):
    """Whether a recorder process is writing the flight log right now."""

    RECORDING = "recording"
    NOT_RECORDING = "not recording"


@dataclass(frozen=True)
class RecordingStatus:
    """What the station shows and reports about its recording.

    state    : recording now, or not (the recorder died and is being restarted).
    segments : every segment file started so far, in order (the last one is current).
    losses   : how many times a recorder died while recording.
    detail   : one line on the last loss (empty while nothing was lost).
    """

    state: RecordingState
    segments: tuple[Path, ...]
    losses: int = 0
    detail: str = ""

    @property
    def lost(self) -> bool:
        """True when recording stopped at least once (the flight has a gap)."""
        return self.losses > 0

    def summary(self) -> str:
        """One line for the operator: the losses and the segment files."""
        if not self.lost:
            return f"recorded to {self.segments[-1]}"
        files = ", ".join(str(p) for p in self.segments)
        return (
            f"recording was lost {self.losses} time(s) ({self.detail}); the flight log is in "
            f"{len(self.segments)} segments: {files} (run 'hapteleop recover' on a cut one)"
        )


def segment_path(first: Path, n: int) -> Path:
    """Segment ``n`` (from 1) of the log that starts at ``first``: ``first`` itself, then
    ``<stem>-seg<n><suffix>`` beside it."""
    if n < 1:
        raise ValueError(f"segments count from 1, got {n}")
    return first if n == 1 else first.with_name(f"{first.stem}-seg{n}{first.suffix}")


class RecorderSupervisor:
    """Runs and restarts the recorder (see the module docstring); :meth:`start` returns once
    the first recorder runs (raising :class:`RecorderError` as it would), :meth:`stop` closes
    the current one cleanly."""

    def __init__(
        self, config: RecorderConfig, *, retry_s: float = 1.0, start_timeout_s: float = 60.0
    ) -> None:
        self.config = config
        self.retry_s = retry_s
        self.start_timeout_s = start_timeout_s
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._started = threading.Event()
        self._start_error: RecorderError | None = None
        self._process: RecorderProcess | None = None
        self._segments: list[Path] = []
        self._state = RecordingState.NOT_RECORDING
        self._losses = 0
        self._detail = ""
        self._thread: threading.Thread | None = None
        self._stop_timeout_s = 15.0

    # --- lifecycle -------------------------------------------------------------------------
    def start(self) -> RecorderSupervisor:
        """Start the supervising thread and wait for the first recorder to run."""
        if self._thread is not None:
            raise RecorderError("the recorder supervisor was already started")
        self._thread = threading.Thread(target=self._run, name="recorder-supervisor", daemon=True)
        self._thread.start()
        self._started.wait()
        if self._start_error is not None:
            self._thread.join()
            raise self._start_error
        return self

    def stop(self, timeout_s: float = 15.0) -> None:
        """Stop supervising and close the current recorder (last data, index); idempotent.
        The supervising thread stops it: the recorder's parent-death signal would fire when
        that thread ends."""
        self._stop_timeout_s = timeout_s
        self._stop.set()
        if self._thread is not None:
            self._thread.join()

    # --- for the session and the window ----------------------------------------------------
    def status(self) -> RecordingStatus:
        """The recording status now (any thread)."""
        with self._lock:
            return RecordingStatus(self._state, tuple(self._segments), self._losses, self._detail)

    @property
    def pid(self) -> int | None:
        """Process id of the current recorder (None between a death and its restart)."""
        with self._lock:
            process = self._process
        return process.pid if process is not None and process.is_alive() else None

    # --- the supervising thread ------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._launch()
        except (RecorderError, OSError) as exc:
            self._start_error = exc if isinstance(exc, RecorderError) else RecorderError(str(exc))
            return
        finally:
            self._started.set()
        try:
            self._supervise()
        finally:
            with self._lock:
                process, self._process = self._process, None
            if process is not None:
                process.stop(timeout_s=self._stop_timeout_s)

    def _supervise(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                process = self._process
            assert process is not None
            sentinel = process.sentinel
            if sentinel is not None and not wait([sentinel], timeout=0.2):
                continue
            if self._stop.is_set():
                return
            loss = self._lost(process)
            while not self._stop.is_set():
                try:
                    self._launch()
                    break
                except (RecorderError, OSError) as exc:
                    with self._lock:
                        self._detail = f"{loss}; restart failed: {exc}"
                    self._stop.wait(self.retry_s)

    def _launch(self) -> None:
        n = len(self._segments) + 1
        path = segment_path(self.config.path, n)
        config = self.config
        if n > 1:
            metadata = {
                **config.metadata,
                "segment": str(n),
                "previous_segment": self._segments[-1].name,
            }
            config = dataclasses.replace(config, path=path, metadata=metadata)
        process = RecorderProcess(config).start(timeout_s=self.start_timeout_s)
        with self._lock:
            self._process = process
            self._segments.append(path)
            self._state = RecordingState.RECORDING

    def _lost(self, process: RecorderProcess) -> str:
        code = process.stop(timeout_s=1.0)
        detail = f"the recorder exited with code {code} at {time.strftime('%H:%M:%S')}"
        with self._lock:
            self._process = None
            self._state = RecordingState.NOT_RECORDING
            self._losses += 1
            self._detail = detail
        return detail
