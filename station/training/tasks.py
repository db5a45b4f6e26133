"""The progress of each kind of training task, sample by sample (pure logic).

A :class:`TaskTracker` is fed the vehicle's true pose (``/drone/ground_truth``: position of O_Q
in W [m], yaw ψ [rad], NED) with the drone's flight mode and the camera's heading α right of
the nose [rad] (eq. 9), and says how far the task is (:meth:`TaskTracker.progress`), whether
it is over (:attr:`TaskTracker.done`) and its own score items (:meth:`TaskTracker.items`).
:func:`task_tracker` builds the one for a task. Used live and on logs alike through
:class:`station.training.score.ScoreTracker`.

Bearings: a heading ψ points along ``(cos ψ, −sin ψ)`` in W (docs/architecture.md, Frames),
so the bearing of a W displacement ``(dx, dy)`` is ``atan2(−dy, dx)``; the camera looks along
ψ + α.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from drone_link.messages import FlightMode
from station.training.scenario import (
    XY,
    ApproachTask,
    CorridorTask,
    LandingTask,
    SlalomTask,
    Task,
)


@dataclass(frozen=True)
class TaskItem:
    """One task-specific figure of a score: ``key`` (JSON, CSV), ``label`` (the score card),
    ``value`` in ``unit`` (``""`` for a count)."""

    key: str
    label: str
    value: float
    unit: str


@dataclass(frozen=True)
class Pose:
    """One ground-truth sample: time since the run started [s] (drone clock), O_Q in W [m],
    yaw ψ [rad], the drone's mode, the camera heading α right of the nose [rad]."""

    t: float
    p_W: tuple[float, float, float]
    yaw: float
    mode: FlightMode
    alpha: float


def wrap(angle: float) -> float:
    """``angle`` [rad] wrapped to [−π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def bearing(from_xy: XY, to_xy: XY) -> float:
    """Heading ψ [rad] (NED) of the W displacement ``from_xy → to_xy``."""
    return math.atan2(-(to_xy[1] - from_xy[1]), to_xy[0] - from_xy[0])


def _crosses(p0: XY, p1: XY, a: XY, b: XY) -> bool:
    """True when the step p0 → p1 crosses the segment a–b: p0 strictly on one side of its
    line, p1 on it or beyond, within its ends (so a step that ends on the line counts once)."""

    def side(o: XY, u: XY, v: XY) -> float:
        return (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0])

    d1, d2 = side(a, b, p0), side(a, b, p1)
    d3, d4 = side(p0, p1, a), side(p0, p1, b)
    return d1 != 0.0 and d1 * d2 <= 0.0 and d3 * d4 <= 0.0


class TaskTracker(Protocol):
    """What :class:`~station.training.score.ScoreTracker` needs of a task."""

    done: bool
    completed: bool

    def update(self, pose: Pose) -> None: ...

    def progress(self) -> tuple[float, str]: ...

    def items(self) -> tuple[TaskItem, ...]: ...


class ApproachTracker:
    """Hold in the zone, the camera on the obstacle: the hold restarts when a sample fails
    either. The hold is the drone time since the first sample of the current streak, so
    samples a receiver missed (a loaded station drops telemetry) do not shorten it."""

    def __init__(self, task: ApproachTask) -> None:
        self.task = task
        self.done = self.completed = False
        self.hold_s = self.best_hold_s = 0.0
        self.first_in_zone_t: float | None = None
        self._since: float | None = None

    def update(self, pose: Pose) -> None:
        task = self.task
        xy = (pose.p_W[0], pose.p_W[1])
        aim = wrap(pose.yaw + pose.alpha - bearing(xy, task.face_xy_m))
        inside = (
            pose.mode is FlightMode.FLYING
            and task.zone.contains(pose.p_W)
            and abs(aim) <= math.radians(task.max_heading_error_deg)
        )
        if inside:
            if self.first_in_zone_t is None:
                self.first_in_zone_t = pose.t
            if self._since is None:
                self._since = pose.t
            self.hold_s = pose.t - self._since
            self.best_hold_s = max(self.best_hold_s, self.hold_s)
        else:
            self._since, self.hold_s = None, 0.0
        if self.hold_s >= task.hold_s:
            self.done = self.completed = True

    def progress(self) -> tuple[float, str]:
        hold = min(self.best_hold_s if self.done else self.hold_s, self.task.hold_s)
        text = f"holding {hold:.1f} / {self.task.hold_s:g} s in front of the obstacle"
        if self.first_in_zone_t is None:
            text = "fly to the zone in front of the obstacle, the camera on it"
        return min(1.0, self.best_hold_s / self.task.hold_s), text

    def items(self) -> tuple[TaskItem, ...]:
        first = math.nan if self.first_in_zone_t is None else self.first_in_zone_t
        return (
            TaskItem("best_hold_s", "longest hold in the zone", self.best_hold_s, "s"),
            TaskItem("first_in_zone_s", "first in the zone after", first, "s"),
        )


class SlalomTracker:
    """The gates in order: the path's step between two samples crosses the next gate."""

    def __init__(self, task: SlalomTask) -> None:
        self.task = task
        self.done = self.completed = False
        self.passed = 0
        self.out_of_order = 0
        self._last_xy: XY | None = None

    def update(self, pose: Pose) -> None:
        xy = (pose.p_W[0], pose.p_W[1])
        gates = self.task.gates
        if self._last_xy is not None and pose.mode is FlightMode.FLYING and not self.done:
            for i, gate in enumerate(gates):
                if i != self.passed and _crosses(self._last_xy, xy, gate.a_xy_m, gate.b_xy_m):
                    self.out_of_order += i > self.passed
            gate = gates[self.passed]
            if _crosses(self._last_xy, xy, gate.a_xy_m, gate.b_xy_m):
                self.passed += 1
        self._last_xy = xy
        if self.passed == len(gates):
            self.done = self.completed = True

    def progress(self) -> tuple[float, str]:
        n = len(self.task.gates)
        text = f"gates passed {self.passed} of {n}"
        if not self.done:
            text += f", next: gate {self.passed + 1}"
        return self.passed / n, text

    def items(self) -> tuple[TaskItem, ...]:
        return (
            TaskItem("gates_passed", "gates passed in order", float(self.passed), ""),
            TaskItem("gates_skipped_ahead", "gates crossed out of order", self.out_of_order, ""),
        )


class LandingTracker:
    """Done at touchdown after a flight: on the pad when within its radius."""

    def __init__(self, task: LandingTask) -> None:
        self.task = task
        self.done = self.completed = False
        self.flew = False
        self.distance_m = math.nan
        self.error_m = math.nan

    def update(self, pose: Pose) -> None:
        self.distance_m = math.dist((pose.p_W[0], pose.p_W[1]), self.task.pad_xy_m)
        if pose.mode is FlightMode.FLYING:
            self.flew = True
        elif self.flew and pose.mode is FlightMode.LANDED and not self.done:
            self.error_m = self.distance_m
            self.done = True
            self.completed = self.error_m <= self.task.pad_radius_m

    def progress(self) -> tuple[float, str]:
        radius = self.task.pad_radius_m
        if self.done:
            where = "on the pad" if self.completed else "off the pad"
            text = f"landed {self.error_m:.2f} m from the centre ({where})"
            return min(1.0, radius / self.error_m), text
        return 0.0, f"pad {self.distance_m:.1f} m away: land on it"

    def items(self) -> tuple[TaskItem, ...]:
        return (
            TaskItem("landing_error_m", "landing distance from the pad centre", self.error_m, "m"),
            TaskItem("on_pad", "landed on the pad", float(self.completed), ""),
        )


class CorridorTracker:
    """Along the centre line from start to end; the offset from it while in between."""

    def __init__(self, task: CorridorTask) -> None:
        self.task = task
        self.done = self.completed = False
        self.along_max = 0.0
        self.offset_max_m = 0.0
        self._sq_sum = 0.0
        self._n = 0
        length = task.length_m
        (x0, y0), (x1, y1) = task.from_xy_m, task.to_xy_m
        self._u = ((x1 - x0) / length, (y1 - y0) / length)

    def update(self, pose: Pose) -> None:
        task = self.task
        dx, dy = pose.p_W[0] - task.from_xy_m[0], pose.p_W[1] - task.from_xy_m[1]
        along = (dx * self._u[0] + dy * self._u[1]) / task.length_m
        offset = abs(dx * self._u[1] - dy * self._u[0])
        if pose.mode is not FlightMode.FLYING or offset > task.half_width_m:
            return
        if 0.0 <= along <= 1.0:
            self._sq_sum += offset * offset
            self._n += 1
            self.offset_max_m = max(self.offset_max_m, offset)
        self.along_max = max(self.along_max, min(along, 1.0))
        if along >= 1.0:
            self.done = self.completed = True

    @property
    def offset_rms_m(self) -> float:
        return math.sqrt(self._sq_sum / self._n) if self._n else math.nan

    def progress(self) -> tuple[float, str]:
        text = f"{100.0 * self.along_max:.0f} % of the corridor"
        if self._n:
            text += f", {self.offset_rms_m:.2f} m off the centre line (RMS)"
        return self.along_max, text

    def items(self) -> tuple[TaskItem, ...]:
        return (
            TaskItem("centre_offset_rms_m", "off the centre line, RMS", self.offset_rms_m, "m"),
            TaskItem("centre_offset_max_m", "off the centre line, largest", self.offset_max_m, "m"),
        )


def task_tracker(task: Task) -> TaskTracker:
    """A fresh tracker of ``task``."""
    if isinstance(task, ApproachTask):
        return ApproachTracker(task)
    if isinstance(task, SlalomTask):
        return SlalomTracker(task)
    if isinstance(task, LandingTask):
        return LandingTracker(task)
    return CorridorTracker(task)
