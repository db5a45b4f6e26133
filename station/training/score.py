"""The score of a training flight: one implementation for the live task panel and score card
and for ``hapteleop score FLIGHT.mcap`` (pure logic; the log is read by :func:`score_log`).

A :class:`ScoreTracker` is fed the flight's messages in time order (:meth:`ScoreTracker.feed`,
live from the window's model, or from a log) and keeps:

* **time**: drone time from the start of the run, the first status out of ``landed`` (the
  trainee armed; nothing before it counts), to its end: the task done, the scenario's time
  limit reached, or the messages ending (a log cut short);
* **collisions**: the drone's own count (``DroneStatus.collisions``, contacts of the body
  sphere with a wall, the ceiling or a box) over the run;
* **near misses**: passes with the body surface closer than :attr:`ScoreParams.near_miss_m`
  to a wall, the ceiling or a box without touching it (one per pass: it ends when the clearance
  is back above ``near_miss_m + release_m``);
* **minimum clearance**: of the body surface (a sphere of ``VehicleInfo.body_radius_m``) along
  the true path (``/drone/ground_truth``), the floor excluded, as the simulator checks contacts;
* **command smoothness**: RMS rate of change of the operator's command v*_des [m/s²],
  sampled on a fixed :attr:`ScoreParams.command_step_s` grid of the command's own clock (so
  that jittered stamps do not turn into spikes);
* **force felt**: time-weighted mean and peak of ‖f‖ [N] of the haptic device's force
  (``/haptic/state``);
* the task's own items and progress (:mod:`station.training.tasks`);
* **points** (0–100): 50 × task progress + 20 × the share of the time limit left (completed
  runs only) + 30 × max(0, 1 − 0.25 per collision − 0.05 per near miss).

Live, the window sees the haptic state at its 30 Hz refresh instead of 1 kHz, so the force
figures of the live card may differ slightly from the log's (docs/training.md).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from drone_link.messages import (
    CameraInfo,
    Command,
    DroneStatus,
    FlightMode,
    GroundTruth,
    HapticState,
    Message,
    MessageError,
    VehicleInfo,
)
from drone_link.vehicle.info import CameraGeometry
from station.errors import StationError
from station.training.scenario import TrainingScenario, load_training_scenario
from station.training.tasks import Pose, TaskItem, task_tracker
from station.training_sim import Arena, lateral_clearance, load_arena

SCENARIO_METADATA_KEY = "training_scenario"
"""Key of the ``session`` metadata of a flight log that names its training scenario."""

SCORE_TOPICS: tuple[str, ...] = (
    GroundTruth.TOPIC,
    DroneStatus.TOPIC,
    Command.TOPIC,
    HapticState.TOPIC,
    VehicleInfo.TOPIC,
    CameraInfo.TOPIC,
)
"""The log topics a score reads."""


MAX_STEP_S = 0.1
"""Longest interval between two haptic states integrated over [s] (1 kHz in a log, 30 Hz live;
longer gaps are states lost, not force felt)."""
GRID_EPS_S = 1e-6
"""A command stamped this close to a grid time counts as in force at it [s]."""


class ScoreError(StationError):
    """A flight log cannot be scored (unreadable, no ground truth, no scenario named)."""


@dataclass(frozen=True)
class ScoreParams:
    """Thresholds of the score [m, s]; see the module docstring."""

    near_miss_m: float = 0.15
    release_m: float = 0.05
    command_step_s: float = 0.1

    def __post_init__(self) -> None:
        if not (self.near_miss_m > 0.0 and self.release_m >= 0.0 and self.command_step_s > 0.0):
            raise ValueError(f"ScoreParams: thresholds must be positive, got {self}")


@dataclass(frozen=True)
class Progress:
    """The run so far, for the live task panel: ``fraction`` of the task (0–1), its ``text``,
    drone time since the start and left of the limit [s], ``finished`` (done or out of
    time) and ``completed`` (the task achieved)."""

    fraction: float
    text: str
    elapsed_s: float
    time_left_s: float
    finished: bool
    completed: bool


@dataclass(frozen=True)
class Score:
    """The score card of one run (see the module docstring; clearance NaN without ground
    truth, smoothness and force NaN without commands or haptic states)."""

    scenario: str
    completed: bool
    progress: float
    time_s: float
    time_limit_s: float
    collisions: int
    near_misses: int
    min_clearance_m: float
    command_rate_rms_mps2: float
    force_mean_N: float
    force_peak_N: float
    points: float
    items: tuple[TaskItem, ...] = field(default_factory=tuple)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (NaN as None; the items as a mapping key → value)."""
        out = {k: v for k, v in asdict(self).items() if k != "items"}
        out["items"] = {item.key: item.value for item in self.items}
        return _no_nan(out)


def _no_nan(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _no_nan(v) for k, v in value.items()}
    return value


def points(
    progress: float,
    completed: bool,
    time_s: float,
    time_limit_s: float,
    collisions: int,
    near_misses: int,
) -> float:
    """The 0–100 points of a run (module docstring), to 0.1."""
    task = 50.0 * progress
    speed = 20.0 * max(0.0, 1.0 - time_s / time_limit_s) if completed else 0.0
    safety = 30.0 * max(0.0, 1.0 - 0.25 * collisions - 0.05 * near_misses)
    return round(task + speed + safety, 1)


class ScoreTracker:
    """Accumulates the score of one run of ``scenario`` in ``arena`` (see the module
    docstring). Feed it every message in time order; after :attr:`finished` it ignores
    more."""

    def __init__(
        self, scenario: TrainingScenario, arena: Arena, params: ScoreParams | None = None
    ) -> None:
        self.scenario = scenario
        self.arena = arena
        self._clearance = lateral_clearance(arena)
        self.params = params or ScoreParams()
        self.task = task_tracker(scenario.task)
        self.t0: float | None = None
        self.t_last = math.nan
        self.mode = FlightMode.LANDED
        self.alpha = 0.0
        self.body_radius_m = 0.0
        self.finished = False
        self._collisions_first: int | None = None
        self.collisions = 0
        self.near_misses = 0
        self._close = False
        self._close_touched = False
        self._centre_clearance_min = math.inf
        self._command_held: tuple[float, float, float] | None = None
        self._command_sampled: tuple[float, float, float] | None = None
        self._grid_t0 = math.nan
        self._grid_n = 0
        self._command_sq = 0.0
        self._command_n = 0
        self._force_t: float | None = None
        self._force_N = 0.0
        self._force_integral = 0.0
        self._force_time = 0.0
        self.force_peak_N = math.nan

    # --- input -----------------------------------------------------------------------------
    def feed(self, message: Message) -> None:
        """One message of the flight (others than :data:`SCORE_TOPICS`' are ignored); the run
        starts with the first status out of ``landed`` (the trainee armed)."""
        if self.finished:
            return
        if isinstance(message, VehicleInfo):
            self.body_radius_m = message.body_radius_m
        elif isinstance(message, CameraInfo):
            # α stays on a refused camera description (the window reports it)
            with contextlib.suppress(MessageError):
                self.alpha = CameraGeometry.from_camera_info(message).heading_rad
        elif isinstance(message, DroneStatus):
            self._on_status(message)
        elif self.t0 is None:
            return  # not started yet
        elif isinstance(message, GroundTruth):
            self._on_ground_truth(message)
        elif isinstance(message, Command):
            self._on_command(message)
        elif isinstance(message, HapticState):
            self._on_haptic(message)

    def feed_all(self, messages: Iterable[Message]) -> ScoreTracker:
        """:meth:`feed` each of ``messages``; returns self."""
        for message in messages:
            self.feed(message)
        return self

    def _drone_time(self, t: float) -> None:
        self.t_last = t
        if self.t0 is not None and t - self.t0 >= self.scenario.time_limit_s:
            self.finished = True

    def _on_ground_truth(self, m: GroundTruth) -> None:
        self._drone_time(m.t)
        assert self.t0 is not None  # started
        self.task.update(Pose(m.t - self.t0, m.position, m.yaw, self.mode, self.alpha))
        centre = self._clearance(m.position)
        self._centre_clearance_min = min(self._centre_clearance_min, centre)
        body = centre - self.body_radius_m
        near = self.params.near_miss_m
        if not self._close and body < near:
            self._close, self._close_touched = True, False
        if self._close:
            self._close_touched |= body <= 0.0
            if body > near + self.params.release_m:
                self._close = False
                self.near_misses += not self._close_touched
        if self.task.done:
            self.finished = True

    def _on_status(self, m: DroneStatus) -> None:
        self.mode = m.mode
        if self.t0 is None:
            if m.mode is FlightMode.LANDED:
                return
            self.t0 = m.t
        self._drone_time(m.t)
        if self._collisions_first is None:
            self._collisions_first = m.collisions
        self.collisions = max(self.collisions, m.collisions - self._collisions_first)

    def _on_command(self, m: Command) -> None:
        """Sample the command in force at every grid time ``t0 + n·step`` before ``m.t`` (the
        last one received before it: a zero-order hold) and sum the squared rates."""
        step = self.params.command_step_s
        if self._command_held is None:
            self._grid_t0, self._grid_n = m.t, 0
        else:
            while self._grid_t0 + self._grid_n * step < m.t - GRID_EPS_S:
                held, sampled = self._command_held, self._command_sampled
                if sampled is not None:
                    d = [(a - b) / step for a, b in zip(held, sampled, strict=True)]
                    self._command_sq += d[0] ** 2 + d[1] ** 2 + d[2] ** 2
                    self._command_n += 1
                self._command_sampled = held
                self._grid_n += 1
        self._command_held = m.v_des

    def _on_haptic(self, m: HapticState) -> None:
        f = math.sqrt(m.force[0] ** 2 + m.force[1] ** 2 + m.force[2] ** 2)
        if self._force_t is not None and m.t > self._force_t:
            dt = min(m.t - self._force_t, MAX_STEP_S)
            self._force_integral += self._force_N * dt
            self._force_time += dt
        if self._force_t is None or m.t >= self._force_t:
            self._force_t, self._force_N = m.t, f
        self.force_peak_N = f if math.isnan(self.force_peak_N) else max(self.force_peak_N, f)

    # --- output ----------------------------------------------------------------------------
    @property
    def elapsed_s(self) -> float:
        return 0.0 if self.t0 is None else self.t_last - self.t0

    def progress(self) -> Progress:
        """The run so far (the live task panel)."""
        fraction, text = self.task.progress()
        elapsed = min(self.elapsed_s, self.scenario.time_limit_s)
        return Progress(
            fraction=fraction,
            text=text,
            elapsed_s=elapsed,
            time_left_s=self.scenario.time_limit_s - elapsed,
            finished=self.finished,
            completed=self.task.completed,
        )

    def near_miss_count(self) -> int:
        """Near misses so far, a pass still under way included."""
        return self.near_misses + (self._close and not self._close_touched)

    def score(self) -> Score:
        """The score card of the run so far (final once :attr:`finished`)."""
        fraction, _ = self.task.progress()
        time_s = min(self.elapsed_s, self.scenario.time_limit_s)
        near = self.near_miss_count()
        clearance = self._centre_clearance_min - self.body_radius_m
        rms = math.sqrt(self._command_sq / self._command_n) if self._command_n else math.nan
        mean_force = self._force_integral / self._force_time if self._force_time else math.nan
        return Score(
            scenario=self.scenario.name,
            completed=self.task.completed,
            progress=fraction,
            time_s=time_s,
            time_limit_s=self.scenario.time_limit_s,
            collisions=self.collisions,
            near_misses=near,
            min_clearance_m=clearance if math.isfinite(clearance) else math.nan,
            command_rate_rms_mps2=rms,
            force_mean_N=mean_force,
            force_peak_N=self.force_peak_N,
            points=points(
                fraction,
                self.task.completed,
                time_s,
                self.scenario.time_limit_s,
                self.collisions,
                near,
            ),
            items=self.task.items(),
        )


def figure(value: float, unit: str, digits: int = 2) -> str:
    """``value`` with its unit, "–" for NaN."""
    if isinstance(value, float) and math.isnan(value):
        return "–"
    text = f"{value:.{digits}f}" if unit else f"{value:g}"
    return f"{text} {unit}".strip()


def score_lines(score: Score) -> list[tuple[str, str]]:
    """(label, value) of every figure of the card, in order."""
    task = "completed" if score.completed else f"not completed ({100 * score.progress:.0f} %)"
    lines = [
        ("task", task),
        ("time", f"{score.time_s:.1f} s of {score.time_limit_s:g} s"),
        ("collisions", str(score.collisions)),
        ("near misses", str(score.near_misses)),
        ("minimum clearance", figure(score.min_clearance_m, "m")),
        ("command smoothness (RMS rate)", figure(score.command_rate_rms_mps2, "m/s²")),
        ("force felt, mean", figure(score.force_mean_N, "N")),
        ("force felt, peak", figure(score.force_peak_N, "N")),
    ]
    lines += [(item.label, figure(item.value, item.unit)) for item in score.items]
    return lines


def tracker_for(scenario: TrainingScenario, params: ScoreParams | None = None) -> ScoreTracker:
    """A :class:`ScoreTracker` of ``scenario`` in its own arena."""
    return ScoreTracker(scenario, load_arena(scenario.arena), params)


def scenario_metadata(scenario_name: str, trainee: str) -> dict[str, str]:
    """The ``session`` metadata of a flight log of a training run (``train --scenario``)."""
    return {SCENARIO_METADATA_KEY: scenario_name, "trainee": trainee}


def log_scenario_name(metadata: dict[str, dict[str, str]]) -> str | None:
    """The training scenario a log's ``session`` metadata names (None: none)."""
    return metadata.get("session", {}).get(SCENARIO_METADATA_KEY) or None


def score_log(path: Path, scenario_name: str | None = None) -> Score:
    """Score the flight log ``path`` against ``scenario_name`` (None: the scenario its
    metadata names). Raises :class:`ScoreError` (one line) when the log cannot be read or
    scored, :class:`~station.training.scenario.ScenarioFileError` for an unknown scenario."""
    from drone_link.errors import DroneLinkError
    from drone_link.flightlog import FlightLogReader
    from drone_link.flightlog.schemas import decode_haptic_batch

    if not path.is_file():
        raise ScoreError(f"{path}: no such flight log")
    try:
        with FlightLogReader(path) as reader:
            name = scenario_name or log_scenario_name(reader.metadata())
            if name is None:
                raise ScoreError(
                    f"{path} names no training scenario (not flown with train --scenario): "
                    "pass --scenario NAME"
                )
            tracker = tracker_for(load_training_scenario(name))
            truth = 0
            for entry in reader.iter_messages(SCORE_TOPICS):
                if entry.topic == HapticState.TOPIC and entry.message is None:
                    tracker.feed_all(decode_haptic_batch(entry.raw))
                elif isinstance(entry.message, Message):
                    truth += isinstance(entry.message, GroundTruth)
                    tracker.feed(entry.message)
                if tracker.finished:
                    break
    except DroneLinkError as exc:  # not MCAP, truncated, damaged, bad messages
        raise ScoreError(str(exc)) from None
    if truth == 0:
        raise ScoreError(f"{path} has no /drone/ground_truth (a real flight): nothing to score")
    return tracker.score()
