"""Analysis of an experiment's flight log: ``summary.json`` and figures 6–8.

Everything is read back from the recorded ``flight.mcap`` (drone clock), the flight's own
description included (:func:`logged_flight`): the scenario and the arena of its ``session``
metadata, the body radius of its ``/drone/vehicle_info``, the camera of its
``/drone/camera_info`` (α of eq. 9 for the scenario's segments, the estimator's camera):

* velocity and yaw-rate RMSE in ``FLYING`` mode with :class:`~drone_link.evaluation.flight_score.
  FlightScore` (estimate vs ground truth in H, per axis; commanded vs measured yaw rate);
* ``min_obstacle_distance_m``: body-surface clearance of the recorded ground-truth positions
  in the log's arena (:func:`~drone_link.evaluation.recorded_flight.body_clearance_m`);
* ``collisions``: the last :class:`~drone_link.messages.DroneStatus` count;
* ``telemetry_gaps``: holes in the recorded 100 Hz estimates (lost by the link or the recorder
  when the machine is overloaded; such a run is disturbed);
* the pushes: peak ‖v_obs‖ of the obstacle avoidance in every push of the log's scenario
  (command ≥ 0.3 m/s) and in the forward drive before them;
* ``estimator_fps``: not in the telemetry, so measured after the flight by running the same
  onboard estimator (:class:`~drone_link.estimation.onboard.OnboardEstimator`, visual odometry
  and eq. 2–5) on the recorded depth + colour frames of the flight (at the rate they were
  recorded, JPEG colour decoded before timing): frames / time spent in ``on_rgbd`` on this
  machine.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drone_link.evaluation.flight_score import FlightScore
from drone_link.evaluation.recorded_flight import body_clearance_m, scenario_segments
from drone_link.flightlog import FlightLogReader
from drone_link.messages import (
    CameraInfo,
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    MessageError,
    Obstacle,
    VehicleInfo,
    YawRate,
)
from drone_link.vehicle.camera_model import CameraModel, CameraModelError
from drone_link.vehicle.info import CameraGeometry
from station.errors import StationError

PUSH_SPEED_MPS = 0.3
"""Command segments at least this fast are the pushes against the box."""
PUSH_SETTLE_S = 1.0
"""A push's v_obs peak is looked for up to this long after its command ends [s]."""
GAP_S = 0.1
"""Holes in the recorded estimates (drone time) longer than this [s] count as telemetry gaps:
the recorder or the link lost messages, typically when the machine was overloaded."""
_SMALL = (Estimate, GroundTruth, DroneStatus, YawRate, Obstacle, Command)


class AnalysisError(StationError):
    """The flight log does not say enough about its flight to be analysed."""


@dataclass(frozen=True, eq=False)
class LoggedFlight:
    """A flight log's description of its own flight.

    scenario      : name of the scripted scenario flown (``session`` metadata ``scenario``).
    arena         : arena name or file (``session`` metadata ``arena``).
    body_radius_m : the vehicle's body radius [m] (the first ``/drone/vehicle_info``).
    camera        : the first ``/drone/camera_info``.
    geometry      : the camera it describes (intrinsics, R_CQ, p_QC_Q, α of eq. 9).
    """

    scenario: str
    arena: str
    body_radius_m: float
    camera: CameraInfo
    geometry: CameraGeometry


def logged_flight(log: Path) -> LoggedFlight:
    """The description a flight log holds of its flight; :class:`AnalysisError` (one line,
    naming what is missing) when it lacks one of them."""
    with FlightLogReader(log) as reader:
        session = reader.metadata().get("session", {})
        found: dict[str, object] = {}
        for entry in reader.iter_messages([VehicleInfo.TOPIC, CameraInfo.TOPIC]):
            if entry.message is not None:
                found.setdefault(entry.topic, entry.message)
            if len(found) == 2:
                break
    missing = [f"session metadata {k!r}" for k in ("scenario", "arena") if k not in session]
    missing += [topic for topic in (VehicleInfo.TOPIC, CameraInfo.TOPIC) if topic not in found]
    if missing:
        raise AnalysisError(f"{log}: cannot analyse a log without {', '.join(missing)}")
    vehicle, camera = found[VehicleInfo.TOPIC], found[CameraInfo.TOPIC]
    assert isinstance(vehicle, VehicleInfo) and isinstance(camera, CameraInfo)
    try:
        geometry = CameraGeometry.from_camera_info(camera)
    except MessageError as exc:
        raise AnalysisError(f"{log}: {exc}") from None
    return LoggedFlight(
        session["scenario"], session["arena"], vehicle.body_radius_m, camera, geometry
    )


@dataclass(frozen=True)
class EstimatorSpeed:
    """The onboard estimator re-run on recorded frames: ``fps`` frames per second of
    ``on_rgbd`` over ``frames`` frames recorded at ``recorded_rate_hz``."""

    fps: float
    frames: int
    recorded_rate_hz: float


@dataclass(frozen=True)
class FlightSeries:
    """The recorded time series of the figures (times [s], drone clock; velocities in H)."""

    t_est: np.ndarray
    v_est_H: np.ndarray
    t_gt: np.ndarray
    v_gt_H: np.ndarray
    t_cmd: np.ndarray
    v_cmd_H: np.ndarray
    t_obs: np.ndarray
    v_obs_H: np.ndarray
    t_yaw: np.ndarray
    yaw_rate_cmd: np.ndarray
    yaw_rate_meas: np.ndarray
    pushes: tuple[tuple[float, float], ...]


def _stack(rows: list, width: int) -> np.ndarray:
    return np.asarray(rows, dtype=float).reshape(-1, width)


def estimator_fps(
    log: Path, t_start: float, t_end: float, flight: LoggedFlight, max_frames: int = 150
) -> EstimatorSpeed | None:
    """The speed of :meth:`OnboardEstimator.on_rgbd` on the recorded RGB-D frames with
    ``t_start ≤ t < t_end`` (at most ``max_frames``; None without two frames), with the
    flight's logged camera (its intrinsics scaled to the recorded image size)."""
    from drone_link.estimation.estimator_config import EstimatorConfig
    from drone_link.estimation.onboard import OnboardEstimator

    depth: dict[float, DepthImage] = {}
    pairs: list[tuple[DepthImage, ColorImage]] = []
    with FlightLogReader(log) as reader:
        topics = (DepthImage.TOPIC, ColorImage.TOPIC)
        for entry in reader.iter_messages(topics, start_time=t_start, end_time=t_end):
            m = entry.message
            if isinstance(m, DepthImage):
                depth[m.t] = m
            elif isinstance(m, ColorImage) and m.t in depth:
                pairs.append((depth.pop(m.t), m))
            if len(pairs) >= max_frames:
                break
    if len(pairs) < 2:
        return None
    h, w = pairs[0][0].depth_mm.shape
    info = flight.camera
    try:
        model = CameraModel(
            model=info.model,
            width=info.width,
            height=info.height,
            fx=info.K[0],
            fy=info.K[4],
            cx=info.K[2],
            cy=info.K[5],
            distortion_model=info.distortion_model,
            distortion=info.D,
            depth_scale_m=info.depth_scale_m,
            depth_min_m=info.depth_min_m,
            depth_max_m=info.depth_max_m,
            rate_hz=info.rate_hz,
        )
    except CameraModelError as exc:
        raise AnalysisError(f"{log}: the logged camera_info: {exc}") from None
    camera = model.resized(w, h)
    estimator = OnboardEstimator(
        EstimatorConfig(depth_scale_m=camera.depth_scale_m),
        camera.intrinsics,
        flight.geometry.R_CQ,
        flight.geometry.p_QC_Q,
    )
    estimator.on_rgbd(*pairs[0])  # the first frame only initialises the odometry
    t0 = time.perf_counter()
    for d, c in pairs[1:]:
        estimator.on_rgbd(d, c)
    busy = time.perf_counter() - t0
    span = pairs[-1][0].t - pairs[0][0].t
    rate = (len(pairs) - 1) / span if span > 0.0 else 0.0
    return EstimatorSpeed((len(pairs) - 1) / busy, len(pairs), rate)


def analyse_log(log: Path, t_end_s: float | None = None) -> tuple[dict[str, object], FlightSeries]:
    """Summary figures and time series of the experiment's flight log ``log``, in the log's
    own scenario, arena, vehicle and camera (:func:`logged_flight`), up to the drone time
    ``t_end_s`` [s] (the end of the experiment's timeline; None: the whole log). The drone
    keeps flying while the station's processes stop after the timeline, for as long as that
    takes on the host: those messages are not part of the experiment."""
    flight = logged_flight(log)
    score = FlightScore()
    est, gt, pos, cmd, obs, yaw = [], [], [], [], [], []
    flying: list[float] = []
    collisions = 0
    t_last = 0.0
    with FlightLogReader(log) as reader:
        for entry in reader.iter_messages([m.TOPIC for m in _SMALL]):
            m = entry.message
            if m is None or (t_end_s is not None and m.t > t_end_s):
                continue
            score.observe(m)
            if isinstance(m, Estimate):
                est.append((m.t, *m.v))
            elif isinstance(m, GroundTruth):
                gt.append((m.t, *m.v))
                pos.append(m.position)
            elif isinstance(m, Command):
                cmd.append((m.t, *m.v_des))
            elif isinstance(m, Obstacle):
                obs.append((m.t, *m.v_obs))
            elif isinstance(m, YawRate):
                yaw.append((m.t, m.commanded, m.measured))
            elif isinstance(m, DroneStatus):
                collisions = m.collisions
                if m.mode is FlightMode.FLYING:
                    flying.append(m.t)
            if not isinstance(m, Command):
                t_last = max(t_last, m.t)
    clearance_m = body_clearance_m(flight.arena, np.asarray(pos), flight.body_radius_m)
    segments = scenario_segments(flight.scenario, flight.geometry.heading_rad)
    pushes = tuple(
        (s.t_start, s.t_end) for s in segments if np.linalg.norm(s.v_des_H) >= PUSH_SPEED_MPS
    )
    e, g, c, o, y = _stack(est, 4), _stack(gt, 4), _stack(cmd, 4), _stack(obs, 4), _stack(yaw, 3)
    series = FlightSeries(
        e[:, 0], e[:, 1:], g[:, 0], g[:, 1:], c[:, 0], c[:, 1:], o[:, 0], o[:, 1:],
        y[:, 0], y[:, 1], y[:, 2], pushes,
    )  # fmt: skip
    speed_obs = np.linalg.norm(series.v_obs_H, axis=1)

    def peak(t0: float, t1: float) -> float:
        inside = (series.t_obs >= t0) & (series.t_obs < t1)
        return float(speed_obs[inside].max()) if inside.any() else 0.0

    def closest(t0: float, t1: float) -> float | None:
        inside = (series.t_gt >= t0) & (series.t_gt < t1)
        return float(clearance_m[inside].min()) if inside.any() else None

    forward = next((s for s in segments if 0.0 < np.linalg.norm(s.v_des_H) < PUSH_SPEED_MPS), None)
    speed = estimator_fps(log, flying[0], flying[-1], flight) if flying else None
    gaps = np.diff(series.t_est)
    lost = gaps[gaps > GAP_S]
    summary: dict[str, object] = {
        "scenario": flight.scenario,
        "duration_s": round(t_last, 3),
        "velocity_rmse_mps": score.velocity_rmse(),
        "yaw_rate_rmse_dps": score.yaw_rate_rmse_dps(),
        "min_obstacle_distance_m": float(clearance_m.min()) if clearance_m.size else None,
        "collisions": collisions,
        "max_v_obs_mps": float(speed_obs.max()) if speed_obs.size else 0.0,
        "pushes": [
            {
                "t_start": a,
                "t_end": b,
                "peak_v_obs_mps": peak(a, b + PUSH_SETTLE_S),
                "min_clearance_m": closest(a, b + PUSH_SETTLE_S),
            }
            for a, b in pushes
        ],
        "forward_v_obs_peak_mps": None if forward is None else peak(forward.t_start, forward.t_end),
        "flying_s": [flying[0], flying[-1]] if flying else None,
        "telemetry_gaps": {
            "count": int(lost.size),
            "max_s": float(gaps.max()) if gaps.size else None,
            "lost_s": float(lost.sum()),
        },
        "estimator_fps": None if speed is None else speed.fps,
        "estimator_fps_source": (
            "no recorded depth+colour frames in the FLYING part"
            if speed is None
            else f"after the flight: OnboardEstimator.on_rgbd on {speed.frames} recorded "
            f"depth+colour frames ({speed.recorded_rate_hz:.1f} Hz) of the FLYING part, "
            "on this machine"
        ),
        "samples": {"velocity": score.n_v, "yaw_rate": score.n_yaw_rate, "obstacle": len(obs)},
    }
    return summary, series


def _shade(ax, pushes: tuple[tuple[float, float], ...]) -> None:
    for i, (a, b) in enumerate(pushes):
        ax.axvspan(a, b, color="0.9", zorder=0, label="push command" if i == 0 else None)


def write_figures(series: FlightSeries, out_dir: Path) -> list[Path]:
    """Figures 6–8 of the paper as PNG in ``out_dir`` (matplotlib, no display needed)."""
    from matplotlib.figure import Figure

    paths = []
    fig = Figure(figsize=(9, 6), layout="constrained")
    for ax, axis, name in zip(fig.subplots(2, 1, sharex=True), (0, 2), ("x", "z"), strict=True):
        ax.plot(series.t_cmd, series.v_cmd_H[:, axis], color="0.5", lw=1.0, label="commanded")
        ax.plot(series.t_gt, series.v_gt_H[:, axis], color="k", lw=1.0, label="ground truth")
        ax.plot(series.t_est, series.v_est_H[:, axis], color="C3", lw=0.8, label="estimated")
        ax.set_ylabel(f"$v_{name}$ in H [m/s]")
        ax.grid(alpha=0.3)
    ax.set_xlabel("time [s]")
    fig.axes[0].legend(loc="upper left")
    fig.suptitle("Fig. 6: velocity in H (NED, z down)")
    paths.append(out_dir / "fig6_velocity.png")
    fig.savefig(paths[-1], dpi=110)

    fig = Figure(figsize=(9, 6), layout="constrained")
    for ax, axis, name in zip(fig.subplots(3, 1, sharex=True), range(3), "xyz", strict=True):
        _shade(ax, series.pushes)
        ax.plot(series.t_obs, series.v_obs_H[:, axis], color="C0", lw=1.0)
        ax.set_ylabel(f"$v_{{obs,{name}}}$ [m/s]")
        ax.grid(alpha=0.3)
    ax.set_xlabel("time [s]")
    fig.axes[0].legend(loc="upper left")
    fig.suptitle("Fig. 7: obstacle-avoidance velocity $v_{obs}$ in H")
    paths.append(out_dir / "fig7_obstacle.png")
    fig.savefig(paths[-1], dpi=110)

    fig = Figure(figsize=(9, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(series.t_yaw, np.degrees(series.yaw_rate_meas), color="C3", lw=0.6, label="measured")
    ax.plot(series.t_yaw, np.degrees(series.yaw_rate_cmd), color="k", lw=1.2, label="commanded")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("yaw rate [°/s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    fig.suptitle("Fig. 8: yaw rate, commanded vs measured (gyro z)")
    paths.append(out_dir / "fig8_yaw_rate.png")
    fig.savefig(paths[-1], dpi=110)
    return paths


def _numeric_leaves(value: object, prefix: str = "") -> dict[str, float]:
    if isinstance(value, dict):
        out: dict[str, float] = {}
        for k, v in value.items():
            out.update(_numeric_leaves(v, f"{prefix}{k}."))
        return out
    if isinstance(value, list):
        out = {}
        for i, v in enumerate(value):
            out.update(_numeric_leaves(v, f"{prefix}{i}."))
        return out
    if isinstance(value, int | float) and not isinstance(value, bool):
        return {prefix.rstrip("."): float(value)}
    return {}


def compare_summaries(a: dict[str, object], b: dict[str, object]) -> dict[str, float]:
    """|a − b| of every numeric figure two summaries share (keys flattened with dots, e.g.
    ``velocity_rmse_mps.x``, ``pushes.0.peak_v_obs_mps``): how far two runs differ."""
    fa, fb = _numeric_leaves(a), _numeric_leaves(b)
    return {k: abs(fa[k] - fb[k]) for k in fa if k in fb}
