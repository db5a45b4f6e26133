"""RGB-D sequences rendered in a simulator arena along a given camera trajectory.

A recorded camera motion (a TUM ground truth: real hand-held motion) is re-anchored at a start
pose in an arena and every frame is rendered there by the simulator's camera
(:class:`~drone_link.sim.camera.RgbdCamera`, Xtion noise model), so the sequence has exact
ground truth, real motion and images that no tracker has an advantage on (each frame is
rendered from the scene, not warped from another frame as in :mod:`.rerender`).

Frames: camera C is the optical frame (x right, y down, z forward); world W is the arena's
(NWU, origin on the floor at the room centre). Poses are 4×4 camera-to-world ``T_CW``
(:mod:`drone_link.se3` naming), times in seconds.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from drone_link.errors import DroneLinkError
from drone_link.frames import rot_z
from drone_link.se3 import invert_T, make_T, poses_at
from drone_link.sim.arena import Arena
from drone_link.sim.camera import RgbdCamera, measure_depth_mm

R_WC_LEVEL_NORTH = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
"""``R_CW`` (C to W) of a level camera looking north (+x_W): z_C = x_W, x_C = −y_W (east, to
the right), y_C = −z_W (down)."""


class ArenaSequenceError(DroneLinkError, ValueError):
    """The trajectory does not fit the arena, or bad sampling parameters."""


@dataclass(frozen=True)
class StartPose:
    """Where the first camera of the sequence is: optical centre ``position_m`` in W [m],
    heading ``yaw_rad`` of the optical axis (0 = north, positive towards west, about +z_W)
    and ``pitch_down_rad`` of the optical axis below the horizon [rad]."""

    position_m: tuple[float, float, float] = (-1.7, 0.3, 1.3)
    yaw_rad: float = np.deg2rad(-10.0)
    pitch_down_rad: float = np.deg2rad(20.0)

    def T_CW(self) -> np.ndarray:
        """The start camera's pose (4×4, C to W)."""
        c, s = np.cos(self.pitch_down_rad), np.sin(self.pitch_down_rad)
        pitch_C = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
        R = rot_z(self.yaw_rad) @ R_WC_LEVEL_NORTH @ pitch_C
        return make_T(R, np.asarray(self.position_m, dtype=float))


def anchored_trajectory(
    t_src: np.ndarray,
    T_src: np.ndarray,
    start: np.ndarray,
    rate_hz: float = 30.0,
    duration_s: float = 0.0,
    offset_s: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """``(t, T_CW)`` the source camera trajectory ``(t_src, T_src)`` (any world) sampled at
    ``rate_hz`` from ``offset_s`` after its start for ``duration_s`` (0 = to its end),
    interpolated (:func:`~drone_link.se3.poses_at`), and moved rigidly
    so that its first sample is ``start`` (4×4, C to W). ``t`` starts at 0."""
    if rate_hz <= 0.0:
        raise ArenaSequenceError(f"rate must be positive, got {rate_hz} Hz")
    if offset_s < 0.0 or duration_s < 0.0:
        raise ArenaSequenceError("offset and duration must be >= 0")
    t0 = float(t_src[0]) + offset_s
    t_end = float(t_src[-1]) if duration_s == 0.0 else min(float(t_src[-1]), t0 + duration_s)
    if t_end <= t0:
        raise ArenaSequenceError(
            f"the trajectory lasts {float(t_src[-1] - t_src[0]):.2f} s: nothing after "
            f"an offset of {offset_s:.2f} s"
        )
    t = t0 + np.arange(int(np.floor((t_end - t0) * rate_hz + 1e-9)) + 1) / rate_hz
    T = poses_at(t_src, T_src, t)
    anchor = start @ invert_T(T[0])
    return t - t0, np.einsum("ij,njk->nik", anchor, T)


def check_fits(arena: Arena, T_CW: np.ndarray, margin_m: float = 0.1) -> None:
    """Raise :class:`ArenaSequenceError` when a camera centre of ``T_CW`` (N, 4, 4) comes
    closer than ``margin_m`` [m] to a wall, the floor, the ceiling or a box."""
    clearance = arena.clearance(T_CW[:, :3, 3])
    k = int(np.argmin(clearance))
    if clearance[k] < margin_m:
        p = T_CW[k, :3, 3]
        raise ArenaSequenceError(
            f"frame {k}: the camera at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m is "
            f"{clearance[k]:.2f} m from a surface of arena {arena.name!r} (needs "
            f"{margin_m:.2f} m): choose another start or a shorter piece"
        )


@dataclass(frozen=True, eq=False)
class RenderedFrame:
    """One rendered frame: colour (H×W×3 uint8 RGB), measured depth (H×W uint16 mm, 0 = no
    reading) and the exact camera pose ``T_CW`` at time ``t`` [s]."""

    t: float
    rgb: np.ndarray
    depth_mm: np.ndarray
    T_CW: np.ndarray


def render_frames(
    camera: RgbdCamera, t: np.ndarray, T_CW: np.ndarray, rng: np.random.Generator
) -> Iterator[RenderedFrame]:
    """The frames seen by ``camera`` (its intrinsics and noise model; mount unused) at the
    poses ``T_CW`` (N, 4, 4), lazily; depth noise drawn from ``rng``."""
    for tk, T in zip(t, T_CW, strict=True):
        depth_m, rgb = camera.render_view(T[:3, :3], T[:3, 3])
        depth_mm = measure_depth_mm(depth_m, camera.config.noise, rng)
        yield RenderedFrame(float(tk), rgb, depth_mm, T)
