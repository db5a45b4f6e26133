"""RGB-D camera of the platform (Asus Xtion, paper §2) rendered by vectorised ray casting.

The camera C (optical frame: x right, y down, z forward) is mounted rigidly on the body Q with
``R_CQ`` and optical centre ``p_QC_Q`` (:class:`~drone_link.vehicle.camera_model.CameraMount`
of the vehicle's description; the paper's ≈ 45° right, ≈ 30° down by default). Its
intrinsics are the vehicle's, or follow from the field of view (58° × 45° at 640×480 gives
f ≈ 577 px). Each frame:

1. camera pose from the vehicle pose: ``R_CW = R_QW R_CQ``, ``p_WC_W = p_WQ_W + R_QW p_QC_Q``;
2. the per-pixel rays ``(x/z, y/z, 1)`` in C (precomputed) rotated into W with one matmul, cast
   into the arena (:class:`drone_link.sim.arena.RayCaster`); because the rays have ``z_C = 1``
   the ray parameter *is* the depth ``z_C`` [m];
3. colour from the arena's texture atlas at the hit points (``cv2.remap``, bilinear), so colour
   is registered to depth pixel for pixel;
4. depth noise (:func:`measure_depth_mm`): axial σ_z(z) = a + b (z − z0)² (Nguyen, Izadi, Lovell
   2012; docs/references.md [R-DEPTH-NOISE]), Kinect-like disparity quantisation (or 1 mm),
   dropouts, 0 outside 0.8–3.5 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum

import cv2
import numpy as np

from drone_link.intrinsics import PinholeIntrinsics
from drone_link.messages import ColorImage, DepthImage
from drone_link.sim.arena import NO_HIT_M, Arena, RayCaster
from drone_link.sim.arena_texture import build_atlas
from drone_link.vehicle.camera_model import CameraModel, CameraMount
from drone_link.vehicle.description import default_vehicle
from drone_link.vehicle.info import CameraGeometry

XTION_FOV_X_RAD = math.radians(58.0)
"""Horizontal field of view of the Asus Xtion depth camera [rad] (docs/references.md [R-XTION])."""
XTION_FOV_Y_RAD = math.radians(45.0)
"""Vertical field of view [rad]."""


def intrinsics_from_fov(
    width: int, height: int, fov_x_rad: float, fov_y_rad: float
) -> PinholeIntrinsics:
    """Pinhole intrinsics of a ``width`` × ``height`` image whose full fields of view are
    ``fov_x_rad`` × ``fov_y_rad``: ``fx = (width / 2) / tan(fov_x / 2)``, principal point at the
    image centre ``((width − 1) / 2, (height − 1) / 2)`` (pixel centres at integers)."""
    return PinholeIntrinsics(
        fx=0.5 * width / math.tan(0.5 * fov_x_rad),
        fy=0.5 * height / math.tan(0.5 * fov_y_rad),
        cx=0.5 * (width - 1),
        cy=0.5 * (height - 1),
        width=width,
        height=height,
    )


class Quantisation(StrEnum):
    """Depth quantisation: ``DISPARITY`` (structured light: disparity steps of
    1/``disparity_subpixel`` px, then millimetres) or ``MILLIMETRE`` only."""

    DISPARITY = "disparity"
    MILLIMETRE = "millimetre"


@dataclass(frozen=True)
class DepthNoise:
    """Depth measurement model. σ_z(z) = ``sigma_a_m`` + ``sigma_b_per_m`` (z − ``sigma_z0_m``)²
    [m] (Nguyen et al. 2012: 1.9 mm at 1 m, 6.1 mm at 2 m); a fraction ``dropout`` of pixels
    reads 0; readings outside [``z_min_m``, ``z_max_m``] read 0. Disparity quantisation uses
    ``disparity_focal_px`` and ``baseline_m`` of the projector–sensor pair."""

    sigma_a_m: float = 0.0012
    sigma_b_per_m: float = 0.0019
    sigma_z0_m: float = 0.4
    dropout: float = 0.015
    quantisation: Quantisation = Quantisation.DISPARITY
    disparity_focal_px: float = 580.0
    baseline_m: float = 0.075
    disparity_subpixel: int = 8
    z_min_m: float = 0.8
    z_max_m: float = 3.5

    def sigma_m(self, z_m: np.ndarray | float) -> np.ndarray | float:
        """Axial standard deviation [m] at depth ``z_m`` [m]."""
        return self.sigma_a_m + self.sigma_b_per_m * (z_m - self.sigma_z0_m) ** 2


NOISELESS = DepthNoise(
    sigma_a_m=0.0, sigma_b_per_m=0.0, dropout=0.0, quantisation=Quantisation.MILLIMETRE
)
"""Range limits and millimetre rounding only."""


@dataclass(frozen=True)
class CameraConfig:
    """The simulated RGB-D camera: image size [px], fields of view [rad] or explicit pinhole
    intrinsics (``pinhole``, which wins), frame rate [Hz], mount, noise. 640×480 at 30 Hz is
    the Xtion's VGA mode; 320×240 its QVGA mode. :meth:`of_model` builds it from a vehicle's
    camera description; the mount defaults to the default vehicle's."""

    width: int = 640
    height: int = 480
    fov_x_rad: float = XTION_FOV_X_RAD
    fov_y_rad: float = XTION_FOV_Y_RAD
    rate_hz: float = 30.0
    mount: CameraMount = field(default_factory=lambda: default_vehicle().mount)
    noise: DepthNoise = field(default_factory=DepthNoise)
    pinhole: PinholeIntrinsics | None = None

    @classmethod
    def of_model(
        cls, model: CameraModel, mount: CameraMount, noise: DepthNoise | None = None
    ) -> CameraConfig:
        """The camera a vehicle describes, simulated with ``noise`` (default
        :class:`DepthNoise`) limited to the model's depth range."""
        noise = DepthNoise() if noise is None else noise
        return cls(
            width=model.width,
            height=model.height,
            fov_x_rad=model.fov_rad[0],
            fov_y_rad=model.fov_rad[1],
            rate_hz=model.rate_hz,
            mount=mount,
            noise=replace(noise, z_min_m=model.depth_min_m, z_max_m=model.depth_max_m),
            pinhole=model.intrinsics,
        )

    @property
    def geometry(self) -> CameraGeometry:
        """The camera as a station would know it from its ``/drone/camera_info``."""
        return CameraGeometry(
            self.intrinsics, np.asarray(self.mount.R_CQ), np.asarray(self.mount.p_QC_Q, float)
        )

    @property
    def intrinsics(self) -> PinholeIntrinsics:
        if self.pinhole is not None:
            return self.pinhole
        return intrinsics_from_fov(self.width, self.height, self.fov_x_rad, self.fov_y_rad)


@dataclass(frozen=True, eq=False)
class RgbdFrame:
    """One capture: the sensor outputs (``depth`` uint16 mm, ``color`` uint8 RGB), the noiseless
    metric depth ``depth_true_m`` (H×W float32, 0 where no surface) and the camera pose used
    (``R_CW``, ``p_WC_W``)."""

    depth: DepthImage
    color: ColorImage
    depth_true_m: np.ndarray
    R_CW: np.ndarray
    p_WC_W: np.ndarray


def measure_depth_mm(
    depth_m: np.ndarray, noise: DepthNoise, rng: np.random.Generator
) -> np.ndarray:
    """Sensor reading (uint16 mm, same shape) of the true depth ``depth_m`` [m] (0 = no
    surface) under ``noise``; all randomness from ``rng``."""
    z = depth_m.astype(np.float32, copy=True)
    valid = z > 0.0
    if noise.sigma_a_m > 0.0 or noise.sigma_b_per_m > 0.0:
        sigma = noise.sigma_m(z)
        sigma *= rng.standard_normal(z.shape, dtype=np.float32)
        z += sigma
    if noise.quantisation is Quantisation.DISPARITY:
        fb = np.float32(noise.disparity_focal_px * noise.baseline_m * noise.disparity_subpixel)
        with np.errstate(divide="ignore"):
            disparity = np.rint(fb / z)
            z = fb / disparity
    valid &= (z >= noise.z_min_m) & (z <= noise.z_max_m)
    if noise.dropout > 0.0:
        valid &= rng.random(z.shape, dtype=np.float32) >= noise.dropout
    z *= 1000.0
    np.rint(z, out=z)
    out = z.astype(np.uint16)
    out[~valid] = 0
    return out


class RgbdCamera:
    """Renders the arena as seen by the camera of :class:`CameraConfig` on a vehicle pose."""

    def __init__(self, config: CameraConfig, arena: Arena) -> None:
        self.config = config
        self.arena = arena
        self.intrinsics = config.intrinsics
        self.R_CQ = config.mount.R_CQ
        self.p_QC_Q = np.asarray(config.mount.p_QC_Q, dtype=float)
        k = self.intrinsics
        n = k.width * k.height
        v, u = np.mgrid[0 : k.height, 0 : k.width].astype(np.float32)
        self._rays_C = np.stack(
            [((u - k.cx) / k.fx).ravel(), ((v - k.cy) / k.fy).ravel(), np.ones(n, np.float32)]
        )
        self._dirs_W = np.empty((3, n), np.float32)
        self._hit = np.empty((3, n), np.float32)
        self._caster = RayCaster(arena, n)
        atlas = build_atlas(arena)
        self._atlas = atlas.image
        self._inv_texel = np.float32(atlas.inv_texel)
        n_faces = len(atlas.u_offset)
        # Index −1 (no hit) reads the last entry: a far-off texel, rendered black.
        self._face_axis = np.append(
            np.tile(np.repeat(np.arange(3, dtype=np.int8), 2), n_faces // 6), 0
        )
        self._u_off = np.append(atlas.u_offset, np.float32(-1.0e9))
        self._v_off = np.append(atlas.v_offset, np.float32(-1.0e9))

    def _rotate_rays(self, R_CW: np.ndarray) -> None:
        """``dirs_W = R_CW @ rays_C`` as nine multiply-adds: a BLAS matmul of this shape is
        no faster on one core and spins threads on a loaded machine."""
        rays, dirs, tmp = self._rays_C, self._dirs_W, self._hit[0]
        for i in range(3):
            np.multiply(rays[0], R_CW[i, 0], out=dirs[i])
            np.multiply(rays[1], R_CW[i, 1], out=tmp)
            dirs[i] += tmp
            dirs[i] += R_CW[i, 2]  # rays_C[2] is 1

    def camera_pose_W(self, R_QW: np.ndarray, p_WQ_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(R_CW, p_WC_W)`` of the camera for the vehicle attitude ``R_QW`` and position
        ``p_WQ_W`` of O_Q in W [m]."""
        R_QW = np.asarray(R_QW, dtype=float)
        return R_QW @ self.R_CQ, np.asarray(p_WQ_W, dtype=float) + R_QW @ self.p_QC_Q

    def render(self, R_QW: np.ndarray, p_WQ_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Noiseless metric depth (H×W float32 [m], 0 where no surface) and registered colour
        (H×W×3 uint8) at the vehicle pose."""
        return self.render_view(*self.camera_pose_W(R_QW, p_WQ_W))

    def render_view(self, R_CW: np.ndarray, p_WC_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`render` for a camera pose given directly: ``R_CW`` takes C coordinates to W,
        ``p_WC_W`` [m] is the optical centre in W (no vehicle, no mount)."""
        k = self.intrinsics
        R_CW = np.asarray(R_CW, dtype=float)
        p_WC_W = np.asarray(p_WC_W, dtype=float)
        self._rotate_rays(R_CW.astype(np.float32))
        t, face = self._caster.cast(p_WC_W, self._dirs_W)
        hit = self._hit
        np.multiply(self._dirs_W, t, out=hit)
        hit += p_WC_W.astype(np.float32)[:, None]
        axis = self._face_axis[face]
        inv = self._inv_texel
        map_x = np.where(axis == 0, hit[1], hit[0])
        map_x *= inv
        map_x += self._u_off[face]
        map_y = np.where(axis == 2, hit[1], hit[2])
        map_y *= inv
        map_y += self._v_off[face]
        rgb = cv2.remap(
            self._atlas,
            map_x.reshape(k.height, k.width),
            map_y.reshape(k.height, k.width),
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
        )
        depth = t.reshape(k.height, k.width).copy()
        depth[depth >= NO_HIT_M] = 0.0
        return depth, rgb

    def capture(
        self, t: float, R_QW: np.ndarray, p_WQ_W: np.ndarray, rng: np.random.Generator
    ) -> RgbdFrame:
        """One sensor frame at time ``t`` [s]: rendered, then measured with the noise model."""
        depth_m, rgb = self.render(R_QW, p_WQ_W)
        R_CW, p_WC_W = self.camera_pose_W(R_QW, p_WQ_W)
        return RgbdFrame(
            depth=DepthImage(t=t, depth_mm=measure_depth_mm(depth_m, self.config.noise, rng)),
            color=ColorImage(t=t, rgb=rgb),
            depth_true_m=depth_m,
            R_CW=R_CW,
            p_WC_W=p_WC_W,
        )
