"""RGB-D camera of the platform (Asus Xtion, paper §2) rendered by vectorised ray casting.

The camera C (optical frame: x right, y down, z forward) is mounted rigidly on the body Q with
``R_CQ`` and optical centre ``p_QC_Q`` (:class:`~drone_link.vehicle.camera_model.CameraMount`
of the vehicle's description; the paper's ≈ 45° right, ≈ 30° down by default). Its
intrinsics are the vehicle's, or follow from the field of view (58° × 45° at 640×480 gives
f ≈ 577 px). Each frame:

1. camera pose from the vehicle pose: ``R_CW = R_QW R_CQ``, ``p_WC_W = p_WQ_W + R_QW p_QC_Q``;
2. the per-pixel rays ``(x/z, y/z, 1)`` in C (precomputed) rotated into W, cast into the arena
   (:func:`drone_link.sim.arena.cast_ray`) and turned into texture coordinates, in one compiled
   pass (:func:`render_maps`); because the rays have ``z_C = 1`` the ray parameter *is* the
   depth ``z_C`` [m];
3. colour from the arena's texture atlas at the hit points (``cv2.remap``, bilinear), so colour
   is registered to depth pixel for pixel;
4. depth noise (:func:`measure_depth_mm`): axial σ_z(z) = a + b (z − z0)² (Nguyen, Izadi, Lovell
   2012; docs/references.md [R-DEPTH-NOISE]), Kinect-like disparity quantisation (or 1 mm),
   dropouts, 0 outside 0.8–3.5 m; normal draws only where a reading can fall in that range,
   dropouts drawn as geometric gaps (the same model, fewer draws).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum

import cv2
import numba
import numpy as np

from drone_link.intrinsics import PinholeIntrinsics
from drone_link.messages import ColorImage, DepthImage
from drone_link.sim.arena import NO_HIT_M, Arena, RayCaster, cast_ray
from drone_link.sim.arena_texture import build_atlas
from drone_link.sim.ziggurat import standard_normal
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


NOISE_REACH_SIGMAS = 8.0
"""Noise draws are made only for pixels whose true depth lies within this many σ_z (plus one
disparity step) of the valid range: a reading further out stays out of range but with
probability below 1.3e-15 per pixel (two-sided normal tail at 8 σ)."""


def reach_m(noise: DepthNoise) -> tuple[float, float]:
    """``(low, high)`` [m]: true depths outside can only read 0 (but with probability below
    that of a :data:`NOISE_REACH_SIGMAS`-σ normal draw), so they take no draw. The range
    ``[z_min, z_max]`` widened by that many σ_z at its ends (σ_z grows with depth beyond
    ``sigma_z0_m``; the upper margin is the fixed point of ``z = z_max + margin(z)``) and
    one disparity step ``z² / (f b subpixel)`` with disparity quantisation."""
    fb = noise.disparity_focal_px * noise.baseline_m * noise.disparity_subpixel
    quantised = noise.quantisation is Quantisation.DISPARITY

    def margin(z: float) -> float:
        step = z * z / fb if quantised else 0.0
        return 1.01 * (NOISE_REACH_SIGMAS * float(noise.sigma_m(z)) + step)

    high = noise.z_max_m
    for _ in range(20):
        high = noise.z_max_m + margin(high)
    low = noise.z_min_m - margin(max(noise.z_min_m, noise.sigma_z0_m))
    return low, high


@numba.njit(cache=True, error_model="numpy")
def _count_in_reach(depth_m: np.ndarray, low: np.float32, high: np.float32) -> int:
    """Pixels of ``depth_m`` (true depth [m], 0 = no surface) with a surface in ``[low,
    high]`` (:func:`reach_m`)."""
    n = 0
    for z in depth_m:
        n += z > 0.0 and z >= low and z <= high
    return n


@numba.njit(cache=True, error_model="numpy")
def _measure_into(
    depth_m: np.ndarray,
    normal: np.ndarray,
    dropped: np.ndarray,
    c: np.ndarray,
    disparity: bool,
    low: np.float32,
    high: np.float32,
    out: np.ndarray,
) -> None:
    """:func:`measure_depth_mm` in float32: ``out`` (zeroed) gets the readings of the pixels
    with a true depth in ``[low, high]`` (:func:`reach_m`), the k-th of them noisy by
    ``normal[k]`` (empty: noiseless); then the ``dropped`` pixels (indices) are set to 0. ``c``:
    σ a, b, z0, disparity factor f·b·subpixel, z min, z max."""
    a, b, z0, fb, z_min, z_max = c[0], c[1], c[2], c[3], c[4], c[5]
    thousand = np.float32(1000.0)
    noisy = normal.shape[0] > 0
    k = 0
    for i in range(depth_m.shape[0]):
        z = depth_m[i]
        if not (z > 0.0 and z >= low and z <= high):
            continue
        if noisy:
            dz = z - z0
            z = z + (a + b * (dz * dz)) * normal[k]
            k += 1
        if disparity:
            z = fb / np.rint(fb / z)
        if z >= z_min and z <= z_max:
            out[i] = np.uint16(np.rint(z * thousand))
    for i in dropped:
        out[i] = 0


def dropout_pixels(n: int, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Ascending indices in ``[0, n)`` of the pixels that drop out, each independently with
    probability ``rate``: the gaps between dropouts are geometric (one draw per dropout
    instead of one per pixel)."""
    if rate <= 0.0 or n == 0:
        return np.empty(0, np.int64)
    if rate >= 1.0:
        return np.arange(n, dtype=np.int64)
    expected = n * rate
    positions = np.cumsum(rng.geometric(rate, int(expected + 6.0 * np.sqrt(expected) + 16))) - 1
    while positions[-1] < n:
        more = rng.geometric(rate, int(expected + 16))
        positions = np.concatenate([positions, positions[-1] + np.cumsum(more)])
    return positions[: np.searchsorted(positions, n)]


def measure_depth_mm(
    depth_m: np.ndarray, noise: DepthNoise, rng: np.random.Generator
) -> np.ndarray:
    """Sensor reading (uint16 mm, same shape) of the true depth ``depth_m`` [m] (0 = no
    surface) under ``noise``; all randomness from ``rng``: one standard normal per pixel whose
    reading can reach the valid range (:data:`NOISE_REACH_SIGMAS`), in pixel order
    (:func:`~drone_link.sim.ziggurat.standard_normal`), then the dropouts
    (:func:`dropout_pixels`)."""
    z = np.ascontiguousarray(depth_m, dtype=np.float32).reshape(-1)
    fb = noise.disparity_focal_px * noise.baseline_m * noise.disparity_subpixel
    disparity = noise.quantisation is Quantisation.DISPARITY
    c = np.array(
        [
            noise.sigma_a_m,
            noise.sigma_b_per_m,
            noise.sigma_z0_m,
            fb,
            noise.z_min_m,
            noise.z_max_m,
        ],
        dtype=np.float32,
    )
    noisy = noise.sigma_a_m > 0.0 or noise.sigma_b_per_m > 0.0
    low, high = (np.float32(x) for x in reach_m(noise))
    normal = standard_normal(_count_in_reach(z, low, high) if noisy else 0, rng)
    dropped = dropout_pixels(z.size, noise.dropout, rng)
    out = np.zeros(z.shape, np.uint16)
    _measure_into(z, normal, dropped, c, disparity, low, high, out)
    return out.reshape(np.shape(depth_m))


@numba.njit(cache=True, error_model="numpy")
def render_maps(
    rays_C: np.ndarray,
    R_CW: np.ndarray,
    p_WC_W: np.ndarray,
    caster: tuple,
    texture: tuple,
    depth_out: np.ndarray,
    map_x: np.ndarray,
    map_y: np.ndarray,
) -> None:
    """Per pixel: the ray ``rays_C[:, i]`` (z_C = 1) rotated into W by ``R_CW``, cast from
    ``p_WC_W`` into the arena (``caster``: room min, max, boxes of
    :class:`~drone_link.sim.arena.RayCaster`), its depth [m] (0 where no surface) and the
    atlas coordinates of its hit point (``texture``: face axis, u and v offsets per face, with
    a far-off last entry for no hit, and 1/texel [1/m])."""
    room_lo, room_hi, boxes = caster
    face_axis, u_off, v_off, inv = texture
    ox, oy, oz = p_WC_W[0], p_WC_W[1], p_WC_W[2]
    for i in range(rays_C.shape[1]):
        rx, ry = rays_C[0, i], rays_C[1, i]
        dx = R_CW[0, 0] * rx + R_CW[0, 1] * ry + R_CW[0, 2]
        dy = R_CW[1, 0] * rx + R_CW[1, 1] * ry + R_CW[1, 2]
        dz = R_CW[2, 0] * rx + R_CW[2, 1] * ry + R_CW[2, 2]
        t, face = cast_ray(room_lo, room_hi, boxes, ox, oy, oz, dx, dy, dz)
        hx, hy, hz = ox + t * dx, oy + t * dy, oz + t * dz
        axis = face_axis[face]
        map_x[i] = (hy if axis == 0 else hx) * inv + u_off[face]
        map_y[i] = (hy if axis == 2 else hz) * inv + v_off[face]
        depth_out[i] = t if t < NO_HIT_M else 0.0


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
        self._caster = RayCaster(arena, n)
        atlas = build_atlas(arena)
        self._atlas = atlas.image
        n_faces = len(atlas.u_offset)
        # Index −1 (no hit) reads the last entry: a far-off texel, rendered black.
        self._texture = (
            np.append(np.tile(np.repeat(np.arange(3, dtype=np.int8), 2), n_faces // 6), 0),
            np.append(atlas.u_offset, np.float32(-1.0e9)).astype(float),
            np.append(atlas.v_offset, np.float32(-1.0e9)).astype(float),
            float(atlas.inv_texel),
        )
        self._map_x = np.empty((k.height, k.width), np.float32)
        self._map_y = np.empty((k.height, k.width), np.float32)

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
        c = self._caster
        depth = np.empty((k.height, k.width), np.float32)
        render_maps(
            self._rays_C,
            np.asarray(R_CW, dtype=float),
            np.asarray(p_WC_W, dtype=float),
            (c.room_lo, c.room_hi, c.boxes),
            self._texture,
            depth.reshape(-1),
            self._map_x.reshape(-1),
            self._map_y.reshape(-1),
        )
        rgb = cv2.remap(
            self._atlas, self._map_x, self._map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
        )
        return depth, rgb

    def capture(
        self, t: float, R_QW: np.ndarray, p_WQ_W: np.ndarray, rng: np.random.Generator
    ) -> RgbdFrame:
        """One sensor frame at time ``t`` [s]: rendered, then measured with the noise model."""
        R_CW, p_WC_W = self.camera_pose_W(R_QW, p_WQ_W)
        depth_m, rgb = self.render_view(R_CW, p_WC_W)
        return RgbdFrame(
            depth=DepthImage(t=t, depth_mm=measure_depth_mm(depth_m, self.config.noise, rng)),
            color=ColorImage(t=t, rgb=rgb),
            depth_true_m=depth_m,
            R_CW=R_CW,
            p_WC_W=p_WC_W,
        )
