"""Analysis of an experiment's flight log: ``summary.json`` and figures 6–8.

Everything is read back from the recorded ``flight.mcap`` (drone clock):

* velocity and yaw-rate RMSE in ``FLYING`` mode with :class:`~drone_link.evaluation.flight_score.
  FlightScore` (estimate vs ground truth in H, per axis; commanded vs measured yaw rate);
* ``min_obstacle_distance_m``: body-surface clearance of the recorded ground-truth positions,
  :func:`~drone_link.sim.simulated_drone.lateral_clearance` − body radius (evaluation only);
* ``collisions``: the last :class:`~drone_link.messages.DroneStatus` count;
* ``telemetry_gaps``: holes in the recorded 100 Hz estimates (lost by the link or the recorder
  when the machine is overloaded; such a run is disturbed);
* the pushes: peak ‖v_obs‖ of the obstacle avoidance in every push of the paper scenario
  (command ≥ 0.3 m/s) and in the forward drive before them;
* ``estimator_fps``: not in the telemetry, so measured after the flight by running the same
  onboard estimator (:class:`~drone_link.estimation.onboard.OnboardEstimator`, visual odometry
  and eq. 2–5) on the recorded depth + colour frames of the flight (15 Hz, JPEG colour decoded
  before timing): frames / time spent in ``on_rgbd`` on this machine.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drone_link.evaluation.flight_score import FlightScore
from drone_link.flightlog import FlightLogReader
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    Obstacle,
    YawRate,
)
from drone_link.sim.arena import load_arena
from drone_link.sim.scenarios import get_scenario
from drone_link.sim.simulated_drone import lateral_clearance
from drone_link.vehicle.description import VehicleDescription, default_vehicle

PUSH_SPEED_MPS = 0.3
"""Command segments at least this fast are the pushes against the box."""
PUSH_SETTLE_S = 1.0
"""A push's v_obs peak is looked for up to this long after its command ends [s]."""
GAP_S = 0.1
"""Holes in the recorded estimates (drone time) longer than this [s] count as telemetry gaps:
the recorder or the link lost messages, typically when the machine was overloaded."""
_SMALL = (Estimate, GroundTruth, DroneStatus, YawRate, Obstacle, Command)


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
    log: Path, t_start: float, t_end: float, vehicle: VehicleDescription, max_frames: int = 150
) -> float | None:
    """Frames per second of :meth:`OnboardEstimator.on_rgbd` on the recorded RGB-D frames
    with ``t_start ≤ t < t_end`` (at most ``max_frames``; None without two frames), with the
    camera of ``vehicle`` at the recorded image size."""
    from drone_link.estimation.onboard import EstimatorConfig, OnboardEstimator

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
    camera = vehicle.camera.resized(w, h)
    estimator = OnboardEstimator(
        EstimatorConfig(depth_scale_m=camera.depth_scale_m),
        camera.intrinsics,
        vehicle.mount.R_CQ,
        np.asarray(vehicle.mount.p_QC_Q),
    )
    estimator.on_rgbd(*pairs[0])  # the first frame only initialises the odometry
    t0 = time.perf_counter()
    for d, c in pairs[1:]:
        estimator.on_rgbd(d, c)
    return (len(pairs) - 1) / (time.perf_counter() - t0)


def analyse_log(
    log: Path,
    arena_name: str,
    t_end_s: float | None = None,
    vehicle: VehicleDescription | None = None,
) -> tuple[dict[str, object], FlightSeries]:
    """Summary figures and time series of the experiment's flight log ``log`` flown by
    ``vehicle`` (its body radius for the clearance, its camera for the estimator's speed; None:
    the default vehicle), up to the drone time ``t_end_s`` [s] (the end of the experiment's
    timeline; None: the whole log). The drone
    keeps flying while the station's processes stop after the timeline, for as long as that
    takes on the host: those messages are not part of the experiment."""
    vehicle = default_vehicle() if vehicle is None else vehicle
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
    arena = load_arena(arena_name)
    clearance = [lateral_clearance(arena, np.asarray(p)) for p in pos]
    scenario = get_scenario("paper", vehicle.mount.heading_rad)
    pushes = tuple(
        (s.t_start, s.t_end)
        for s in scenario.segments
        if np.linalg.norm(s.v_des_H) >= PUSH_SPEED_MPS
    )
    e, g, c, o, y = _stack(est, 4), _stack(gt, 4), _stack(cmd, 4), _stack(obs, 4), _stack(yaw, 3)
    series = FlightSeries(
        e[:, 0], e[:, 1:], g[:, 0], g[:, 1:], c[:, 0], c[:, 1:], o[:, 0], o[:, 1:],
        y[:, 0], y[:, 1], y[:, 2], pushes,
    )  # fmt: skip
    speed_obs = np.linalg.norm(series.v_obs_H, axis=1)

    clearance_m = np.asarray(clearance) - vehicle.airframe.body_radius_m

    def peak(t0: float, t1: float) -> float:
        inside = (series.t_obs >= t0) & (series.t_obs < t1)
        return float(speed_obs[inside].max()) if inside.any() else 0.0

    def closest(t0: float, t1: float) -> float | None:
        inside = (series.t_gt >= t0) & (series.t_gt < t1)
        return float(clearance_m[inside].min()) if inside.any() else None

    forward = next(s for s in scenario.segments if 0.0 < np.linalg.norm(s.v_des_H) < PUSH_SPEED_MPS)
    fps = estimator_fps(log, flying[0], flying[-1], vehicle) if flying else None
    gaps = np.diff(series.t_est)
    lost = gaps[gaps > GAP_S]
    summary: dict[str, object] = {
        "scenario": scenario.name,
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
        "forward_v_obs_peak_mps": peak(forward.t_start, forward.t_end),
        "flying_s": [flying[0], flying[-1]] if flying else None,
        "telemetry_gaps": {
            "count": int(lost.size),
            "max_s": float(gaps.max()) if gaps.size else None,
            "lost_s": float(lost.sum()),
        },
        "estimator_fps": fps,
        "estimator_fps_source": (
            "after the flight: OnboardEstimator.on_rgbd on the recorded 15 Hz depth+colour "
            "frames of the FLYING part (at most 150), on this machine"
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
