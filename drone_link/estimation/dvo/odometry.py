"""Dense RGB-D odometry: the tracker of Kerl, Sturm, Cremers, "Robust Odometry Estimation for
RGB-D Cameras" (ICRA 2013), inverse-compositional.

Per frame K and reference frame R (the last keyframe) it minimises over the rigid motion
``T_RK`` (takes R coordinates to K coordinates) the robust error

    E = Σ_i w_i r_i² / σ² + λ_Z Σ_i w_Z,i r_Z,i² / σ_Z² + ε^T Λ ε,
    r_i = I_K(π(T_RK P_i)) − (1 + a) I_R(x_i) − b,

with Student-t weights ``w_i`` (ν = 5, σ re-estimated every iteration), an affine
brightness model ``(a, b)`` against exposure changes, the geometric (depth) residuals
``r_Z`` of :mod:`~drone_link.estimation.dvo.geometric` with their own Student-t weights and
scale σ_Z and the relative weight λ_Z = ``depth_weight`` (Kerl, Sturm, Cremers, IROS 2013),
and the constant-velocity motion prior of the paper, ``ε = log(T_pred⁻¹ T_RK)`` with the
diagonal precision ``Λ = diag(σ⁻²)``, ``σ = ½ a_max dt²`` per axis (``prior_accel_*``: how
far a camera accelerating at ``a_max`` departs from constant velocity within one frame
interval ``dt``). The prediction ``T_pred`` also seeds the solver.
Gauss–Newton runs coarse to fine over an image pyramid with the photometric Jacobians
precomputed on the reference side, so one iteration costs one warp, one bilinear lookup of
intensity and one of depth and its gradient, and one 8×8 solve. Frames are tracked against
a keyframe, replaced when the camera has moved far enough or the overlap drops; a frame
whose tracking fails (too few pixels, divergence, large residual) is reported with
``ok = False``, the last good pose, and becomes the new keyframe.

Keyframe refinement (``refine_keyframes``): a frame K that becomes the new keyframe was
tracked against the current keyframe R only, and the error of that estimate would stay in
every later pose. It is therefore also aligned against the keyframe P before R, with the
chained estimate ``T_PK = T_RK T_PR`` and its information (the two Gauss–Newton Hessians
compounded, :mod:`~drone_link.estimation.dvo.pose_fusion`) as the prior term: the maximum a
posteriori pose of K given both image pairs, a two-edge version of the keyframe pose graph
of Kerl, Sturm, Cremers (IROS 2013). It costs one alignment per new keyframe, against
pyramid levels of P that are already built. A refinement whose residual scale is far
above the tracking's is discarded. The correction moves the keyframe pose, so the next
output poses jump by it (sub-millimetre typically); the velocity of the motion prior is
taken from the unrefined frame step.

Output poses, in :mod:`drone_link.frames` naming: ``T_CkC0`` (4×4) takes C_k coordinates to
C_0, i.e. ``R_CkC0`` = the paper's :math:`R_{C_k}^{C_0}` and ``p_C0Ck_C0`` = position of C_k in
C_0; the first frame is C_0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import cv2
import numpy as np

from drone_link.errors import DroneLinkError
from drone_link.estimation.dvo.depth_timing import depth_in_image_camera, pixel_rays
from drone_link.estimation.dvo.gauss_newton import (
    LevelBuffers,
    LevelSettings,
    LevelStatus,
    gauss_newton_level,
)
from drone_link.estimation.dvo.geometric import depth_gradients
from drone_link.estimation.dvo.pose_fusion import chained_information, pose_information
from drone_link.estimation.dvo.pyramid import build_pyramid
from drone_link.estimation.dvo.reference import ReferenceLevel, SelectionParams, prepare_level
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import invert_T, orthonormalised, rotation_angle, se3_exp, se3_log


class DvoInputError(DroneLinkError, ValueError):
    """A frame handed to :meth:`DenseRgbdOdometry.track` has the wrong size."""


class TrackingFailure(Enum):
    """Why :meth:`DenseRgbdOdometry.track` refused a frame (``NONE`` when it succeeded)."""

    NONE = "ok"
    FIRST_FRAME = "first frame"
    TOO_FEW_PIXELS = "too few valid pixels"
    DIVERGED = "diverged"
    LARGE_RESIDUAL = "large residual"


@dataclass(frozen=True)
class DvoParams:
    """Parameters of :class:`DenseRgbdOdometry` (defaults: 640×480 TUM-like data, 30 Hz).

    ``n_levels``/``finest_level``: pyramid levels used, coarsest first down to
    ``finest_level`` (1 = half resolution, Kerl's real-time setting). ``max_iterations`` per
    level, stopping when the update is below ``min_update`` (norm of the twist, m and rad).
    ``nu``: Student-t degrees of freedom. ``depth_weight``: weight of the geometric term
    (:mod:`~drone_link.estimation.dvo.geometric`, own Student-t scale) relative to the
    photometric one; 0 disables it. ``prior_accel_m_s2`` [m/s²] / ``prior_accel_rad_s2``
    [rad/s²]: acceleration bounds of the motion prior, whose standard deviation per axis is
    ``½ a dt²`` (2 m/s² at 30 Hz: 1.1 mm per frame); 0 disables it.
    ``keyframe_max_translation_m`` / ``keyframe_max_rotation_rad`` / ``keyframe_min_overlap``:
    a frame becomes the new reference when it moved this far from the current one or when this
    fraction of the reference pixels no longer lands in the image (``keyframe_max_translation_m
    = 0``: frame-to-frame tracking). ``refine_keyframes``: align a new keyframe also against
    the keyframe before the current one and fuse (module docstring); the refinement is
    discarded when its robust residual scale exceeds ``refine_max_residual_ratio`` times the
    tracking's (it explains the frame much worse: wrong basin, occlusion). Failure thresholds:
    ``min_pixels`` valid pixels at the finest level, ``max_residual`` robust scale σ (intensity
    0..1), ``max_gain_change`` bound on the brightness gain ``|a|``, ``max_translation_m`` /
    ``max_rotation_rad`` per frame.
    """

    n_levels: int = 4
    finest_level: int = 1
    max_iterations: int = 10
    min_update: float = 1e-4
    nu: float = 5.0
    estimate_brightness: bool = True
    depth_weight: float = 0.3
    prior_accel_m_s2: float = 2.0
    prior_accel_rad_s2: float = 2.0
    keyframe_max_translation_m: float = 0.03
    keyframe_max_rotation_rad: float = 0.05
    keyframe_min_overlap: float = 0.7
    refine_keyframes: bool = True
    refine_max_residual_ratio: float = 2.0
    min_pixels: int = 200
    max_residual: float = 0.15
    max_gain_change: float = 0.5
    max_translation_m: float = 0.3
    max_rotation_rad: float = 0.5
    selection: SelectionParams = field(default_factory=SelectionParams)

    @classmethod
    def for_width(cls, width: int) -> DvoParams:
        """Kerl's real-time setting for images ``width`` px wide: wider than 320 px, the
        defaults (four levels down to half resolution, 320 × 240 at VGA); 320 px or less,
        three levels down to full resolution (the Xtion's QVGA mode tracked at 320 × 240)."""
        if width > 320:
            return cls()
        return cls(n_levels=3, finest_level=0)


@dataclass(frozen=True)
class OdometryResult:
    """Outcome of one :meth:`DenseRgbdOdometry.track` call.

    ``T_CkC0``: pose of this frame C_k in the first camera frame C_0 (4×4, x_C0 = T x_Ck); when
    ``ok`` is False it is the last good pose (the caller should coast). ``residual``: robust
    scale σ of the final photometric residual (intensity 0..1); ``valid_pixels``: pixels that
    landed in the image at the finest level; ``iterations``: Gauss–Newton iterations, all levels.
    """

    t: float
    ok: bool
    reason: TrackingFailure
    T_CkC0: np.ndarray
    residual: float
    valid_pixels: int
    iterations: int
    keyframe: bool

    @property
    def R_CkC0(self) -> np.ndarray:
        """Rotation taking C_k coordinates to C_0 (paper :math:`R_{C_k}^{C_0}`)."""
        return self.T_CkC0[:3, :3]

    @property
    def p_C0Ck_C0(self) -> np.ndarray:
        """Position [m] of the origin of C_k in C_0 coordinates."""
        return self.T_CkC0[:3, 3]


@dataclass
class _Frame:
    t: float
    grays: list[np.ndarray]
    depths: list[np.ndarray]
    zgrads: dict[int, np.ndarray] = field(default_factory=dict)

    def zgrad(self, level: int) -> np.ndarray:
        if level not in self.zgrads:
            self.zgrads[level] = depth_gradients(self.depths[level])
        return self.zgrads[level]


@dataclass
class _Keyframe:
    """A reference frame: its pose ``T_KC0`` in C_0, its lazily built reference levels and,
    when it follows a keyframe P (not after a failure), ``T_PK`` (takes P's coordinates to
    its own) with the information ``info_PK`` (6×6, twist in P coordinates) of its tracking."""

    frame: _Frame
    T_KC0: np.ndarray
    levels: list[ReferenceLevel | None]
    T_PK: np.ndarray | None = None
    info_PK: np.ndarray | None = None


@dataclass(frozen=True)
class _Alignment:
    """Outcome of :meth:`DenseRgbdOdometry._align`: ``T_RK``, robust scale σ, valid pixels,
    iterations, failure, overlap fraction and the information (6×6) of ``T_RK`` from the
    images alone (prior term excluded, brightness marginalised)."""

    T_RK: np.ndarray
    sigma: float
    n_valid: int
    iterations: int
    failure: TrackingFailure
    overlap: float
    info: np.ndarray


class DenseRgbdOdometry:
    """Frame-to-keyframe dense RGB-D tracker; feed frames in time order with :meth:`track`."""

    def __init__(self, intrinsics: PinholeIntrinsics, params: DvoParams | None = None) -> None:
        self.intrinsics = intrinsics
        self.params = params if params is not None else DvoParams.for_width(intrinsics.width)
        self._levels = [intrinsics.scaled(level) for level in range(self.params.n_levels)]
        self._rays: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        p = self.params
        self._settings = LevelSettings(
            n_params=8 if p.estimate_brightness else 6,
            nu=p.nu,
            depth_weight=p.depth_weight,
            max_iterations=p.max_iterations,
            min_update=p.min_update,
        )
        self._buffers = LevelBuffers(p.selection.max_pixels)
        self.reset()

    def reset(self) -> None:
        """Forget all frames: the next frame becomes C_0 again."""
        self._key: _Keyframe | None = None
        self._prev_key: _Keyframe | None = None
        self._T_RK_last = np.eye(4)
        self._xi_velocity = np.zeros(6)
        self._t_last = 0.0
        self._T_KC0_last = np.eye(4)

    @staticmethod
    def _to_gray(image: np.ndarray) -> np.ndarray:
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        if image.dtype == np.uint8:
            return image.astype(np.float32) * np.float32(1.0 / 255.0)
        return np.ascontiguousarray(image, dtype=np.float32)

    def _make_frame(
        self, t: float, image: np.ndarray, depth_m: np.ndarray, t_depth: float | None
    ) -> _Frame:
        """Pyramids of a frame; depth taken at ``t_depth`` ≠ ``t`` is moved to the image's
        camera by the constant-velocity motion over ``t − t_depth`` (:mod:`.depth_timing`),
        on the levels the tracker uses."""
        depth = np.asarray(depth_m, dtype=np.float32)
        depth = np.where(depth < np.float32(np.inf), depth, np.float32(0.0))
        grays, depths = build_pyramid(self._to_gray(image), depth, self.params.n_levels)
        if t_depth is not None and t_depth != t and self._xi_velocity.any():
            T_SD = se3_exp(self._xi_velocity * (t - t_depth))
            for level in range(self.params.finest_level, self.params.n_levels):
                if level not in self._rays:
                    self._rays[level] = pixel_rays(self._levels[level])
                depths[level] = depth_in_image_camera(
                    depths[level], self._levels[level], self._rays[level], T_SD
                )
        return _Frame(t=t, grays=grays, depths=depths)

    def _set_reference(
        self,
        frame: _Frame,
        T_KC0: np.ndarray,
        T_PK: np.ndarray | None = None,
        info_PK: np.ndarray | None = None,
    ) -> None:
        """Make ``frame`` the keyframe; the current one becomes the previous keyframe when
        ``T_PK`` (its relation to the new one) is given, else there is none."""
        self._prev_key = self._key if T_PK is not None else None
        self._key = _Keyframe(frame, T_KC0, [None] * self.params.n_levels, T_PK, info_PK)

    def _reference_level(self, key: _Keyframe, level: int) -> ReferenceLevel:
        cached = key.levels[level]
        if cached is None:
            cached = prepare_level(
                key.frame.grays[level],
                key.frame.depths[level],
                self._levels[level],
                self.params.selection,
            )
            key.levels[level] = cached
        return cached

    def track(
        self, t: float, image: np.ndarray, depth_m: np.ndarray, t_depth: float | None = None
    ) -> OdometryResult:
        """Track the frame whose image was taken at time ``t`` [s].

        ``image``: grey (H, W) or RGB (H, W, 3), uint8 or float in [0, 1]; ``depth_m``: depth
        [m] (H, W) registered to the image, 0 or NaN where there is no reading; ``t_depth``:
        when the depth was taken [s], if not at ``t`` (unsynchronised RGB-D cameras): the
        depth is then moved by the current velocity estimate over ``t − t_depth``
        (:mod:`~drone_link.estimation.dvo.depth_timing`).
        """
        size = (self.intrinsics.height, self.intrinsics.width)
        if image.shape[:2] != size or depth_m.shape != size:
            raise DvoInputError(
                f"image {image.shape} and depth {depth_m.shape} must both be {size} "
                "(the size of the intrinsics)"
            )
        frame = self._make_frame(t, image, depth_m, t_depth)
        key = self._key
        if key is None:
            self._set_reference(frame, np.eye(4))
            self._t_last = t
            return self._result(t, False, TrackingFailure.FIRST_FRAME, np.eye(4), 0.0, 0, 0, True)
        dt = t - self._t_last
        T_pred = se3_exp(self._xi_velocity * max(dt, 0.0)) @ self._T_RK_last
        prior = np.diag(self._prior_precision(dt))
        fit = self._align(key, frame, T_pred, prior, self._T_RK_last)
        iters = fit.iterations
        if fit.failure is not TrackingFailure.NONE:
            self._set_reference(frame, self._T_KC0_last)
            self._T_RK_last = np.eye(4)
            self._xi_velocity = np.zeros(6)
            self._t_last = t
            return self._result(
                t, False, fit.failure, self._T_KC0_last, fit.sigma, fit.n_valid, iters, True
            )
        T_KC0 = key.T_KC0 @ invert_T(fit.T_RK)
        step = invert_T(self._T_KC0_last) @ T_KC0
        new_key = self._needs_keyframe(fit.T_RK, fit.overlap)
        if new_key and self.params.refine_keyframes:
            T_KC0, extra = self._refine_keyframe(key, frame, fit, T_KC0)
            iters += extra
        T_KC0 = orthonormalised(T_KC0)
        self._xi_velocity = se3_log(invert_T(step)) / dt if dt > 0.0 else np.zeros(6)
        self._T_KC0_last = T_KC0
        self._t_last = t
        if new_key:
            self._set_reference(frame, T_KC0, invert_T(T_KC0) @ key.T_KC0, fit.info)
            self._T_RK_last = np.eye(4)
        else:
            self._T_RK_last = fit.T_RK
        return self._result(
            t, True, TrackingFailure.NONE, T_KC0, fit.sigma, fit.n_valid, iters, new_key
        )

    def _refine_keyframe(
        self, key: _Keyframe, frame: _Frame, fit: _Alignment, T_KC0: np.ndarray
    ) -> tuple[np.ndarray, int]:
        """``(T_KC0, iterations)`` of a frame about to become the keyframe (unrefined pose
        ``T_KC0``), refined by aligning it against the previous keyframe P with the chained
        estimate as prior (module docstring); ``T_KC0`` unchanged when there is no P or that
        alignment fails or fits much worse than the tracking (``refine_max_residual_ratio``)."""
        prev = self._prev_key
        if prev is None or key.T_PK is None or key.info_PK is None:
            return T_KC0, 0
        T_PK = fit.T_RK @ key.T_PK
        try:
            info_PK = chained_information(key.T_PK, key.info_PK, fit.info)
        except np.linalg.LinAlgError:
            return T_KC0, 0
        refined = self._align(prev, frame, T_PK, info_PK, T_PK)
        worse = refined.sigma > self.params.refine_max_residual_ratio * fit.sigma
        if refined.failure is not TrackingFailure.NONE or worse:
            return T_KC0, refined.iterations
        return prev.T_KC0 @ invert_T(refined.T_RK), refined.iterations

    def _prior_precision(self, dt: float) -> np.ndarray:
        """Diagonal precision (6,) of the motion prior over a frame interval ``dt`` [s]:
        σ = ½ a dt² per axis, ``a`` the acceleration bound; 0 where the prior is off."""
        p = self.params
        precision = np.zeros(6)
        half_dt2 = 0.5 * max(dt, 1e-3) ** 2
        if p.prior_accel_m_s2 > 0.0:
            precision[:3] = (p.prior_accel_m_s2 * half_dt2) ** -2
        if p.prior_accel_rad_s2 > 0.0:
            precision[3:] = (p.prior_accel_rad_s2 * half_dt2) ** -2
        return precision

    def _needs_keyframe(self, T_RK: np.ndarray, overlap: float) -> bool:
        p = self.params
        if p.keyframe_max_translation_m <= 0.0:
            return True
        return (
            float(np.linalg.norm(T_RK[:3, 3])) > p.keyframe_max_translation_m
            or rotation_angle(T_RK[:3, :3]) > p.keyframe_max_rotation_rad
            or overlap < p.keyframe_min_overlap
        )

    @staticmethod
    def _result(
        t: float,
        ok: bool,
        reason: TrackingFailure,
        T: np.ndarray,
        sigma: float,
        n_valid: int,
        iters: int,
        keyframe: bool,
    ) -> OdometryResult:
        return OdometryResult(
            t=t,
            ok=ok,
            reason=reason,
            T_CkC0=T.copy(),
            residual=float(sigma),
            valid_pixels=int(n_valid),
            iterations=int(iters),
            keyframe=keyframe,
        )

    def _align(
        self,
        key: _Keyframe,
        frame: _Frame,
        T_pred: np.ndarray,
        prior: np.ndarray,
        T_before: np.ndarray,
    ) -> _Alignment:
        """Coarse-to-fine IRLS Gauss–Newton of ``frame`` against ``key`` from ``T_pred``,
        with the prior term ``ε^T prior ε``, ``ε = log(T_pred⁻¹ T_RK)`` (``prior`` 6×6
        precision, zero = none); ``T_before`` is the estimate that the per-frame motion
        bounds of the divergence test are measured from."""
        p = self.params
        T = T_pred.copy()
        ab = np.zeros(2)
        sigma = 0.0
        n_valid = 0
        overlap = 1.0
        iters = 0
        H = np.zeros((self._settings.n_params, self._settings.n_params))
        T_pred_inv = invert_T(T_pred)

        def failed(count: int, failure: TrackingFailure) -> _Alignment:
            return _Alignment(T, sigma, count, iters, failure, 0.0, np.zeros((6, 6)))

        for level in range(p.n_levels - 1, p.finest_level - 1, -1):
            ref = self._reference_level(key, level)
            min_pixels = p.min_pixels // 4 ** (level - p.finest_level)
            if ref.count < min_pixels:
                if level == p.finest_level:
                    return failed(ref.count, TrackingFailure.TOO_FEW_PIXELS)
                continue
            out = gauss_newton_level(
                ref.P_R,
                ref.I_R,
                ref.J,
                ref.intrinsics,
                frame.grays[level],
                frame.zgrad(level),
                T,
                ab,
                T_pred_inv,
                prior,
                sigma,
                min_pixels,
                self._settings,
                self._buffers,
                H,
            )
            n_valid, sigma = out.n_valid, out.sigma
            iters += out.iterations
            if out.status is LevelStatus.TOO_FEW_PIXELS:
                return failed(n_valid, TrackingFailure.TOO_FEW_PIXELS)
            if out.status is LevelStatus.SINGULAR:
                return failed(n_valid, TrackingFailure.DIVERGED)
            overlap = n_valid / max(ref.count, 1)
        failure = self._check(T, T_before, sigma, float(ab[0]))
        try:
            info = pose_information(H)
        except np.linalg.LinAlgError:
            return failed(n_valid, TrackingFailure.DIVERGED)
        return _Alignment(T, sigma, n_valid, iters, failure, overlap, info)

    def _check(
        self, T_RK: np.ndarray, T_before: np.ndarray, sigma: float, gain_change: float
    ) -> TrackingFailure:
        p = self.params
        if not np.isfinite(T_RK).all() or abs(gain_change) > p.max_gain_change:
            return TrackingFailure.DIVERGED
        step = invert_T(T_before) @ T_RK
        if (
            float(np.linalg.norm(step[:3, 3])) > p.max_translation_m
            or rotation_angle(step[:3, :3]) > p.max_rotation_rad
        ):
            return TrackingFailure.DIVERGED
        if sigma > p.max_residual:
            return TrackingFailure.LARGE_RESIDUAL
        return TrackingFailure.NONE
