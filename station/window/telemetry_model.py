"""The station's telemetry model: what the window shows, without Qt (views observe it).

It keeps ring buffers of the time series of the paper's Fig. 6–8, on the drone's timestamps:

* ``v_est`` estimated velocity v̂ in H (Estimate.v, eq. 5), ``v_gt`` ground truth in H
  (simulation only), ``v_cmd`` the operator's command v*_des in H (Command.v_des, eq. 6–8);
* ``v_obs`` the obstacle-avoidance velocity in H (Obstacle.v_obs, §3.1);
* ``yaw_rate`` columns (commanded ψ̇ of eq. 10, gyro-measured) [rad/s] (YawRate);

the arena map's pose, path and avoidance
(:class:`station.window.arena_map.ArenaMap`, ``arena_map``);
and the newest of everything else: estimate (roll/pitch for the obstacle projection), obstacle
points, drone status, haptic state, depth and colour frames, link statistics, and a log of
operator-visible messages (errors never become tracebacks). Every autonomous change of the
drone (a watchdog hold or landing, a collision stop: ``DroneStatus.autonomous_changes``
increased) is logged as a warning with its ``DroneStatus.reason``.

Time: the drone's clock ``t`` orders and places the samples; the station's monotonic clock
``now_s`` (passed in explicitly) only decides staleness (no telemetry or no frame for a while).
Commands are the station's own messages, stamped on the station's clock: they are placed at
the newest drone time seen so far (so they line up with the response, late by at most one
telemetry period plus the link latency).

Thread safety: none. The model lives on the GUI thread; other threads hand data over through
:class:`station.window.telemetry_inbox.TelemetryInbox`.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Protocol

from drone_link.link.control import DroneHeartbeat
from drone_link.link.link_delay import LinkDelay
from drone_link.messages import (
    CameraInfo,
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    GroundTruth,
    HapticState,
    Imu,
    Message,
    MessageError,
    ModeRequest,
    Obstacle,
    VehicleInfo,
    YawRate,
)
from drone_link.vehicle.info import CameraGeometry
from station.window.arena_map import ArenaMap
from station.window.ring_series import RingSeries


class LinkHealth(Protocol):
    """What the model reads of a link snapshot (:class:`station.link_client.LinkStats`)."""

    @property
    def link_lost(self) -> bool: ...
    @property
    def age_s(self) -> float: ...
    @property
    def latency_p50_s(self) -> float: ...
    @property
    def latency_p99_s(self) -> float: ...
    @property
    def rates_hz(self) -> Mapping[str, float]: ...
    @property
    def delay(self) -> LinkDelay: ...
    @property
    def uplink_loss(self) -> float: ...
    @property
    def downlink_loss(self) -> float: ...
    @property
    def drone(self) -> DroneHeartbeat | None: ...


class LoopHealth(Protocol):
    """What the model reads of the haptic loop's status (:class:`station.processes.haptic_ipc.
    LoopStatus`): rate [Hz], p99.9 and maximum period [s] over the last 10 s, periods > 5 ms
    since start, SCHED_FIFO or not, the CPU the loop is pinned to (None: not pinned); the
    passivity layer in use, its energy left and the energy it took out [J]."""

    @property
    def rate_hz(self) -> float: ...
    @property
    def p999_s(self) -> float: ...
    @property
    def max_s(self) -> float: ...
    @property
    def gaps(self) -> int: ...
    @property
    def realtime(self) -> bool: ...
    @property
    def cpu(self) -> int | None: ...
    @property
    def passivity(self) -> str: ...
    @property
    def energy_J(self) -> float: ...
    @property
    def dissipated_J(self) -> float: ...


class LinkState(StrEnum):
    """The link as the operator sees it."""

    WAITING = "waiting"
    """Nothing received yet."""
    CONNECTED = "connected"
    LOST = "lost"


class Level(StrEnum):
    """Severity of a log entry."""

    INFO = "info"
    WARNING = "warning"
    ERROR = "error"


@dataclass(frozen=True)
class LogEntry:
    """One operator-visible message; ``t_s`` on the station's monotonic clock (of its latest
    repetition), ``count`` how many times it was reported in a row."""

    t_s: float
    level: Level
    text: str
    count: int = 1


@dataclass(frozen=True)
class ModelConfig:
    """Capacities and timeouts of :class:`TelemetryModel`.

    capacity      : samples per series (8192 ≈ 80 s at 100 Hz).
    lost_after_s  : no telemetry for this long on the station clock → link lost [s].
    stale_after_s : no depth frame for this long → the camera view is stale [s].
    rate_window_s : window of the per-series message rates [s] (drone clock).
    log_size      : log entries kept.
    """

    capacity: int = 8192
    lost_after_s: float = 0.5
    stale_after_s: float = 0.5
    rate_window_s: float = 2.0
    log_size: int = 200


def _not_shown(message: Message) -> None:
    """Accepted (it proves the link alive) but not displayed: Imu, whose gyro z YawRate carries."""


def _same_camera(a: CameraInfo | None, b: CameraInfo) -> bool:
    """True when ``a`` describes the camera ``b`` does (whatever their times)."""
    return a is not None and dataclasses.replace(a, t=b.t) == b


class TelemetryModel:
    """Ring buffers and newest values of the station (see the module docstring)."""

    def __init__(self, config: ModelConfig | None = None) -> None:
        self.config = cfg = config or ModelConfig()
        self.v_est = RingSeries(cfg.capacity, 3)
        self.v_gt = RingSeries(cfg.capacity, 3)
        self.v_cmd = RingSeries(cfg.capacity, 3)
        self.v_obs = RingSeries(cfg.capacity, 3)
        self.yaw_rate = RingSeries(cfg.capacity, 2)
        self.depth_times = RingSeries(256, 1)
        """Drone timestamps of the depth frames received (for their rate)."""
        self.log: collections.deque[LogEntry] = collections.deque(maxlen=cfg.log_size)
        self.arena_map = ArenaMap()
        """The top-down map (pose, path, avoidance); its arena outlives :meth:`reset`."""
        self._handlers: dict[type[Message], Callable[[Any], None]] = {
            Estimate: self._on_estimate,
            GroundTruth: self._on_ground_truth,
            Command: self._on_command,
            Obstacle: self._on_obstacle,
            YawRate: self._on_yaw_rate,
            DroneStatus: self._on_status,
            HapticState: self._on_haptic,
            ModeRequest: self._on_mode_request,
            CameraInfo: self._on_camera_info,
            VehicleInfo: self._on_vehicle_info,
            Imu: _not_shown,
        }
        self.listeners: list[Callable[[Message], None]] = []
        """Called with every small message ingested, after the model took it (observers such
        as the training score, :class:`station.training.score.ScoreTracker`)."""
        self._newest_request_t = -math.inf
        self._shown_camera_info: CameraInfo | None = None
        """The camera description last reported in the log (kept by :meth:`reset`)."""
        self.reset()

    def reset(self) -> None:
        """Forget everything (new session or training reset); the log is kept."""
        for series in (
            self.v_est,
            self.v_gt,
            self.v_cmd,
            self.v_obs,
            self.yaw_rate,
            self.depth_times,
        ):
            series.clear()
        self.arena_map.reset()
        self.estimate: Estimate | None = None
        self.obstacle: Obstacle | None = None
        self.status: DroneStatus | None = None
        self._autonomous_seen = 0
        self.camera_info: CameraInfo | None = None
        """The drone's newest valid camera description (None before the first)."""
        self.geometry: CameraGeometry | None = None
        """The camera as the drone described it (None before its first camera_info)."""
        self._refused_camera_info: CameraInfo | None = None
        self.vehicle_info: VehicleInfo | None = None
        self.haptic: HapticState | None = None
        self.depth: DepthImage | None = None
        self.color: ColorImage | None = None
        self.link: LinkHealth | None = None
        self.force_enabled = False
        self.loop: LoopHealth | None = None
        self.drone_time = -math.inf
        """Newest drone timestamp seen [s] (−inf before the first message)."""
        self.last_rx_s = -math.inf
        """Station time of the newest drone message [s]."""
        self.depth_rx_s = -math.inf
        """Station time of the newest depth frame [s]."""
        self.revision = 0
        """Increases whenever anything changes (views skip redraws when it did not)."""
        self.frame_revision = 0
        """Increases with every new depth or colour frame."""

    # --- input (GUI thread) ----------------------------------------------------------------
    def ingest(self, message: Message, now_s: float) -> None:
        """One small message; ``now_s`` is the station's monotonic time of its arrival [s]."""
        handler = self._handlers.get(type(message))
        if handler is None:
            self.report(Level.WARNING, f"ignored message of type {type(message).__name__}", now_s)
            return
        if not isinstance(message, Command | HapticState | ModeRequest):
            if message.t > self.drone_time:
                self.drone_time = message.t
            self.last_rx_s = now_s
        handler(message)
        self.arena_map.ingest(message)
        for listener in self.listeners:
            listener(message)
        self.revision += 1

    def ingest_frame(self, frame: DepthImage | ColorImage, now_s: float) -> None:
        """The newest depth or colour frame (older frames are simply replaced)."""
        if isinstance(frame, DepthImage):
            self.depth = frame
            self.depth_rx_s = now_s
            self.depth_times.append(frame.t, (0.0,))
        else:
            self.color = frame
        if frame.t > self.drone_time:
            self.drone_time = frame.t
        self.last_rx_s = now_s
        self.frame_revision += 1
        self.revision += 1

    def count_depth_frames(self, times: list[float]) -> None:
        """Count depth frames (drone timestamps [s]) that arrived but were never shown, so the
        frame rate is the camera's, not the display's."""
        for t in times:
            self.depth_times.append(t, (0.0,))

    def set_loop(self, status: LoopHealth) -> None:
        """The newest status of the haptic loop."""
        self.loop = status
        self.revision += 1

    def set_link(self, stats: LinkHealth) -> None:
        """The newest link statistics (rates, latency, lost flag)."""
        self.link = stats
        self.revision += 1

    def set_force_enabled(self, on: bool) -> None:
        """Whether the haptic loop renders forces (the device's force enable)."""
        self.force_enabled = bool(on)
        self.revision += 1

    def report(self, level: Level, text: str, now_s: float) -> None:
        """Add an operator-visible message to the log (a repeat of the last one is counted)."""
        level = Level(level)
        last = self.log[-1] if self.log else None
        if last is not None and last.level is level and last.text == text:
            self.log[-1] = LogEntry(now_s, level, text, last.count + 1)
        else:
            self.log.append(LogEntry(now_s, level, text))
        self.revision += 1

    # --- derived state ---------------------------------------------------------------------
    def link_state(self, now_s: float) -> LinkState:
        """Lost when the link says so or nothing arrived for ``lost_after_s``."""
        if self.last_rx_s == -math.inf and self.link is None:
            return LinkState.WAITING
        silent = now_s - self.last_rx_s > self.config.lost_after_s
        if silent or (self.link is not None and self.link.link_lost):
            return LinkState.LOST
        return LinkState.CONNECTED

    def frame_stale(self, now_s: float) -> bool:
        """True when no depth frame arrived for ``stale_after_s`` (or none yet)."""
        return now_s - self.depth_rx_s > self.config.stale_after_s

    def frame_age_s(self) -> float:
        """Age of the newest depth frame on the drone's clock [s]: newest drone time − frame
        time (NaN without a frame)."""
        if self.depth is None:
            return math.nan
        return self.drone_time - self.depth.t

    def rates_hz(self) -> dict[str, float]:
        """Rates [Hz] of the depth frames and the plotted messages over ``rate_window_s`` of
        drone time."""
        w = self.config.rate_window_s
        return {
            DepthImage.TOPIC: self.depth_times.rate_hz(w),
            Estimate.TOPIC: self.v_est.rate_hz(w),
            GroundTruth.TOPIC: self.v_gt.rate_hz(w),
            Obstacle.TOPIC: self.v_obs.rate_hz(w),
            YawRate.TOPIC: self.yaw_rate.rate_hz(w),
            Command.TOPIC: self.v_cmd.rate_hz(w),
        }

    # --- handlers --------------------------------------------------------------------------
    def _on_estimate(self, m: Estimate) -> None:
        self.estimate = m
        self.v_est.append(m.t, m.v)

    def _on_ground_truth(self, m: GroundTruth) -> None:
        self.v_gt.append(m.t, m.v)

    def _on_command(self, m: Command) -> None:
        t = self.drone_time if self.drone_time > -math.inf else m.t
        self.v_cmd.append(t, m.v_des)

    def _on_obstacle(self, m: Obstacle) -> None:
        self.obstacle = m
        self.v_obs.append(m.t, m.v_obs)

    def _on_yaw_rate(self, m: YawRate) -> None:
        self.yaw_rate.append(m.t, (m.commanded, m.measured))

    def _on_status(self, m: DroneStatus) -> None:
        # The count is repeated in every status: a change is logged even when the status
        # that followed it directly was never seen (a restarted drone counts from 0 again).
        if m.autonomous_changes > self._autonomous_seen and m.reason:
            self.report(Level.WARNING, f"drone ({m.mode.value}): {m.reason}", self.last_rx_s)
        self._autonomous_seen = m.autonomous_changes
        self.status = m

    def _on_camera_info(self, m: CameraInfo) -> None:
        if _same_camera(self.camera_info, m):
            self.camera_info = m  # the 1 Hz repetition
            return
        try:
            geometry = CameraGeometry.from_camera_info(m)
        except MessageError as exc:
            if not _same_camera(self._refused_camera_info, m):
                self.report(Level.ERROR, f"camera description refused: {exc}", m.t)
            self._refused_camera_info = m
            return
        self.camera_info, self.geometry = m, geometry
        shown, self._shown_camera_info = self._shown_camera_info, m
        if _same_camera(shown, m):
            return  # the same camera after a reset (replay re-feeds its window after a seek)
        alpha = math.degrees(geometry.heading_rad)
        what = "camera described" if shown is None else "camera description CHANGED"
        level = Level.INFO if shown is None else Level.WARNING
        text = f"{what}: {m.model} {m.width}×{m.height}, heading α = {alpha:+.1f}°"
        self.report(level, text, m.t)

    def _on_vehicle_info(self, m: VehicleInfo) -> None:
        if self.vehicle_info is None or self.vehicle_info.sha256 != m.sha256:
            self.report(Level.INFO, f"vehicle: {m.name} ({m.backend}, {m.estimator})", m.t)
        self.vehicle_info = m

    def _on_haptic(self, m: HapticState) -> None:
        self.haptic = m

    def _on_mode_request(self, m: ModeRequest) -> None:
        # From a flight log (the live window logs its own requests): each one once, at its
        # time, however often replay re-feeds the window around it.
        if m.t > self._newest_request_t:
            self._newest_request_t = m.t
            self.report(Level.INFO, f"operator: {m.request.replace('_', ' ')} requested", m.t)
