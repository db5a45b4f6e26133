"""A deterministic synthetic drone stream for the window's screenshot, benchmark and tests.

The vehicle hovers 1 m above the floor of the paper's arena, 1.2–2.2 m south of the box,
with its yaw (−α) chosen so the camera (the default vehicle's mount: α = 45° right of the
nose) looks north at the box, and moves
back and forth along the camera heading α, the only horizontal direction eq. 6–7 command:
position ``s(t) = A (1 − cos 2πt/T) / 2`` along α, speed ``ṡ``.

* 100 Hz: ``GroundTruth`` (v_H = ṡ (cos α, sin α, 0)), ``Estimate`` (truth + white noise), the
  operator's ``Command`` (the truth 0.3 s ahead), ``YawRate`` (an independent test signal:
  commanded 0.3 sin(2πt/5) rad/s, measured = commanded 0.1 s late + noise), the handle
  ``HapticState`` (deflection ṽ/k_v along x_D and −ψ̇/k_ψ along y_D, the centring force
  K_p·p: the station's gains, :class:`HandleGains`, passed in), and at 10 Hz the
  ``DroneStatus`` (FLYING).
* 30 Hz: depth and colour frames and the ``Obstacle`` of that frame. ``n_poses`` frames are
  rendered once by the simulator's camera (:class:`drone_link.sim.camera.RgbdCamera`) at poses
  spaced along the path and reused for the nearest pose; their obstacle minima and v_obs come
  from the onboard avoidance (:class:`drone_link.control.obstacle_avoidance.ObstacleAvoidance`),
  so the minima drawn on the image belong to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drone_link.control.obstacle_avoidance import ObstacleAvoidance
from drone_link.frames import R_QW_from_euler
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    HapticState,
    Message,
    Obstacle,
    YawRate,
)
from drone_link.sim.arena import load_arena
from drone_link.sim.camera import CameraConfig, RgbdCamera
from drone_link.vehicle.description import default_vehicle

Item = Message | DepthImage | ColorImage


@dataclass(frozen=True)
class HandleGains:
    """The station's mapping gains k_v [1/s], k_ψ [rad/(s·m)] (eq. 6–10) and its centring
    spring K_p [N/m] (≤ 0), which place the synthetic handle: the station's own defaults,
    passed in (``MappingParams``, ``ForceCueParams``), never copied here."""

    k_v: float
    k_psi: float
    k_p_N_per_m: float


@dataclass(frozen=True)
class SyntheticConfig:
    """The station's handle gains; rates [Hz], image size [px], path amplitude [m] and period
    [s], poses rendered."""

    handle: HandleGains
    telemetry_hz: float = 100.0
    camera_hz: float = 30.0
    width: int = 640
    height: int = 480
    amplitude_m: float = 1.0
    period_s: float = 8.0
    n_poses: int = 12
    velocity_noise_m_s: float = 0.03

    @property
    def camera(self) -> CameraConfig:
        """The simulator camera of this stream (default mount: 45° right, 30° down)."""
        return CameraConfig(width=self.width, height=self.height, mount=default_vehicle().mount)


START_W = np.array([-2.2, 0.0, 1.0])
"""Start of the path in W (NWU) [m]."""


class SyntheticStream:
    """Call :meth:`until` with increasing times; it returns the items due, in time order."""

    def __init__(self, config: SyntheticConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        cam_cfg = config.camera
        self.camera = RgbdCamera(cam_cfg, load_arena("paper"))
        self.alpha = float(cam_cfg.mount.yaw_right_rad)
        self.yaw_rad = -self.alpha
        """Vehicle yaw [rad, NED]: the camera, α right of the nose, then looks north."""
        self._frames = self._render(rng)
        self._n_tel = 0
        self._n_cam = 0

    def _render(self, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, Obstacle]]:
        c = self.config
        R_QW = R_QW_from_euler(0.0, 0.0, self.yaw_rad)
        heading_W = np.array([1.0, 0.0, 0.0])
        avoid = ObstacleAvoidance(self.camera.intrinsics, self.camera.R_CQ, self.camera.p_QC_Q)
        frames = []
        for k in range(c.n_poses):
            s = c.amplitude_m * k / max(1, c.n_poses - 1)
            frame = self.camera.capture(0.0, R_QW, START_W + s * heading_W, rng)
            avoid.reset()
            obstacle = avoid.update(0.0, frame.depth.depth_mm, 0.0, 0.0)
            frames.append((frame.depth.depth_mm, frame.color.rgb, obstacle))
        return frames

    def speed(self, t: float) -> float:
        """Speed along the camera heading at time ``t`` [m/s]."""
        c = self.config
        w = 2.0 * math.pi / c.period_s
        return 0.5 * c.amplitude_m * w * math.sin(w * t)

    def position(self, t: float) -> float:
        """Distance travelled along the heading from the start at time ``t`` [m]."""
        c = self.config
        return 0.5 * c.amplitude_m * (1.0 - math.cos(2.0 * math.pi * t / c.period_s))

    def until(self, t_end: float) -> list[Item]:
        """Every item with a timestamp in (previous ``t_end``, ``t_end``], oldest first."""
        c = self.config
        out: list[tuple[float, int, Item]] = []
        while (self._n_tel + 1) / c.telemetry_hz <= t_end:
            self._n_tel += 1
            t = self._n_tel / c.telemetry_hz
            out.extend((t, i, m) for i, m in enumerate(self._telemetry(t, self._n_tel)))
        while (self._n_cam + 1) / c.camera_hz <= t_end:
            self._n_cam += 1
            t = self._n_cam / c.camera_hz
            out.extend((t, 10 + i, m) for i, m in enumerate(self._camera(t)))
        out.sort(key=lambda item: (item[0], item[1]))
        return [m for _, _, m in out]

    def _telemetry(self, t: float, n: int) -> list[Item]:
        c, rng = self.config, self.rng
        ca, sa = math.cos(self.alpha), math.sin(self.alpha)
        v = self.speed(t)
        v_cmd = self.speed(t + 0.3)
        noise = c.velocity_noise_m_s * rng.standard_normal(3)
        w_yaw = 2.0 * math.pi / 5.0
        yaw_cmd = 0.3 * math.sin(w_yaw * t)
        yaw_meas = 0.3 * math.sin(w_yaw * (t - 0.1)) + 0.02 * float(rng.standard_normal())
        gains = c.handle
        p_x = v_cmd / gains.k_v
        items: list[Item] = [
            GroundTruth(
                t=t,
                v=(v * ca, v * sa, 0.0),
                position=(-2.2 + self.position(t), 0.0, 1.0),
                yaw=self.yaw_rad,
            ),
            Estimate(t=t, v=(v * ca + noise[0], v * sa + noise[1], noise[2])),
            Command(t=t, v_des=(v_cmd * ca, v_cmd * sa, 0.0)),
            YawRate(t=t, commanded=yaw_cmd, measured=yaw_meas),
            HapticState(
                t=t,
                position=(p_x, -yaw_cmd / gains.k_psi, 0.0),
                force=(gains.k_p_N_per_m * p_x, 0.0, 0.0),
                buttons=1,
            ),
        ]
        if n % max(1, round(c.telemetry_hz / 10.0)) == 0:
            items.append(DroneStatus(t=t, mode=FlightMode.FLYING, detail="synthetic stream"))
        return items

    def _camera(self, t: float) -> list[Item]:
        c = self.config
        k = round(self.position(t) / c.amplitude_m * (len(self._frames) - 1))
        depth, rgb, obstacle = self._frames[k]
        return [
            DepthImage(t=t, depth_mm=depth),
            ColorImage(t=t, rgb=rgb),
            Obstacle(t=t, v_obs=obstacle.v_obs, points=obstacle.points),
        ]
