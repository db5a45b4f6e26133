"""The onboard estimator of paper §3.2 (Fig. 4): sensor messages in, state estimate out.

IMU samples feed the complementary filter (roll, pitch) and the gyro low-pass (ω̂);
camera frames feed the dense RGB-D odometry, whose poses of C_k in C_0 go through the 1€
filters and eq. 2–5 to the velocity ``v̂`` of Q in H. By default that visual velocity corrects
an accelerometer-propagated velocity (:mod:`drone_link.estimation.velocity_fusion`, an extension
beyond the paper that removes the filters' lag from the control loop and rejects odometry
outliers); :meth:`EstimatorConfig.paper` gives the paper's pipeline exactly (lab 1€ settings,
no fusion). The API takes sensor messages only
(:class:`~drone_link.messages.Imu`, :class:`~drone_link.messages.DepthImage`,
:class:`~drone_link.messages.ColorImage`): ground truth cannot reach it.

Health: ``OK`` while the odometry tracks. When it reports a failure the estimate turns
``DEGRADED``: the velocity handed to the tracker (:meth:`velocity_for_control`) decays from the
last good value toward zero (hover) with time constant ``coast_decay_s``; the odometry takes the
failed frame as its new reference and the velocity differencing (with its 1€ filters) restarts,
so the estimator recovers by itself. After ``max_coast_s`` without a good frame it is
``FAILED`` (zero velocity).

A clipped accelerometer sample (any axis at ``accel_full_scale_mps2``, ±2 g on the MK board:
an impact, such as touching the floor or a wall) leaves the acceleration of that sample
unknown, and with it the IMU-propagated velocity: the fusion forgets its velocity (not its
bias) and the estimate holds zero until the next visual velocity or
:meth:`OnboardEstimator.at_rest` initialises it again.

Level calibration: while the vehicle stands on the floor (:meth:`OnboardEstimator.at_rest`),
the accelerometer's offset is taken as its mean (time constant ``level_calibration_s``) minus
the reading of a level vehicle, (0, 0, −g), and subtracted from every sample after it, as the
MK's own accelerometer calibration does on the ground: this assumes a level floor. Without
it an accelerometer offset of 0.05 g tilts the estimated attitude by ≈ 3°, the attitude
controller holds the true attitude 3° off, and the velocity tracker drifts at
g·sin 3° / k_p ≈ 0.07 m/s until its integral catches up (≈ k_p / k_i ≈ 9 s).

Gyro calibration: at rest, likewise, the gyro's offset is taken as its mean (time constant
``gyro_calibration_s``; a vehicle standing on the floor does not turn) and subtracted from every
sample after it. The complementary filter without a bias integrator (the lab's k_I = 0) turns a
gyro offset b into a steady tilt error b / k_P: the 0.3 °/s left by the board's calibration at
start (:data:`drone_link.sim.imu.ADXRS610`) is 0.3° at the lab's k_P = 1 s⁻¹, and the tracker
drifts at g·b / k_P / k_p like the above (docs/estimation.md, "The drift after take-off").

Velocity-aided attitude (with fusion): in flight the specific force points along the thrust, so
the accelerometer's direction pulls the complementary filter's tilt toward level while the
vehicle accelerates (docs/references.md [R-ACCEL-TILT-BIAS]); the fusion rotates the specific
force with that tilt, and a tilt error δ becomes an acceleration error g·δ that the visual
velocity corrects only after its delay (docs/estimation.md, "Why the fused pipeline lost
accuracy with latency"). Once a visual velocity has been accepted, the filter's reference is
instead the specific force the fusion's acceleration error leaves, R_Q^Hᵀ (b_H − g e_z): with
b_H = 0 the filter follows the gyro, and a tilt error, which the visual velocity shows as an
acceleration bias b_H ≈ g δ × e_z, turns the attitude back at k_P·|b_H|/g ([R-VELOCITY-AIDED]).
On the floor (:meth:`OnboardEstimator.at_rest`) and after a clipped sample the accelerometer's
own direction is the reference again. The velocity for the tracker is brought from the newest
IMU sample to the present with that sample's acceleration (:meth:`velocity_for_control`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from drone_link.estimation.complementary import (
    STATE_SIZE as COMPLEMENTARY_STATE_SIZE,
)
from drone_link.estimation.complementary import (
    ComplementaryFilter,
    complementary_update,
    roll_pitch_of,
)
from drone_link.estimation.dvo.odometry import DenseRgbdOdometry, TrackingFailure
from drone_link.estimation.estimator_config import EstimatorConfig
from drone_link.estimation.gyro_lowpass import GyroLowPass, lowpass_update
from drone_link.estimation.velocity_fusion import (
    FusionParams,
    VelocityFusion,
    fusion_lose_velocity,
    fusion_propagate,
)
from drone_link.estimation.vo_velocity import (
    CameraExtrinsics,
    VoVelocityEstimator,
)
from drone_link.frames import GRAVITY
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.messages import ColorImage, DepthImage, Estimate, Health, Imu, Vec3


@dataclass(frozen=True)
class VisualVelocity:
    """One frame's visual velocity, computed but not yet applied to the estimate
    (:meth:`OnboardEstimator.measure_rgbd`, :meth:`OnboardEstimator.apply_visual`).

    ``t_frame`` [s]: the frame's (colour image's) time; ``v_H`` [m/s]: eq. 2–5 in H;
    ``frame_dt_s`` [s]: time since the previous good frame (0 for the first);
    ``confidence`` (0–1) from the odometry's residual."""

    t_frame: float
    v_H: Vec3
    frame_dt_s: float
    confidence: float


REST_GAP_S = 0.1
"""Calls of :meth:`OnboardEstimator.at_rest` further apart than this [s] start a new stay on the
floor (the gyro's offset is taken only after ``gyro_calibration_s`` of one)."""
MAX_AHEAD_S = 0.064
"""Longest time [s] the fused velocity is brought ahead of its newest IMU sample (the IMU
link's capacity: a sample older than this is a stalled stream, not the link's delay)."""
IMU_LINK_CAPACITY = 64
"""IMU samples the link to the estimator holds on their way (64 ms of the 1 kHz IMU)."""
_T, _HAS_T, _MEAN, _HAS_MEAN, _OFFSET, _CLIPS = 0, 1, 2, 5, 6, 9
I_ROLL, I_PITCH, I_GYRO = 10, 11, 12
"""Where :func:`imu_update` leaves the board's roll, pitch [rad] and calibrated gyro (3)
[rad/s], the attitude controller's inputs."""
_GYRO_MEAN, _GYRO_OFFSET, _ROLL, _PITCH = 15, 18, 21, 22
_T_BOARD, _T_SENT, _HAS_SENT, _HEAD, _COUNT, _BOARD = 23, 24, 25, 26, 27, 28
_LINK = _BOARD + COMPLEMENTARY_STATE_SIZE
_SAMPLE = 7
_T_FIRST = _LINK + _SAMPLE * IMU_LINK_CAPACITY
_AIDED = _T_FIRST + 1
IMU_STATE_SIZE = _AIDED + 1
"""State of :func:`imu_update` besides the estimator's filters': time of the estimator's last
sample [s], has one (0/1), accelerometer mean (3) [m/s²], has one (0/1), accelerometer offset
(3) [m/s²], clipped samples, the board's roll and pitch [rad] and calibrated gyro (3) [rad/s],
gyro mean (3) and offset (3) [rad/s], the estimator's roll and pitch [rad], time of the board's
last sample and of the last one sent [s], sent one (0/1), head and count of the link, the
board's complementary filter (``COMPLEMENTARY_STATE_SIZE``), the link's samples (t, gyro,
specific force; ``IMU_LINK_CAPACITY`` × 7), the time of the first sample [s], velocity-aided
attitude on (0/1; :func:`_estimator_sample`)."""


@numba.njit(cache=True)
def _average(
    e: np.ndarray,
    i: int,
    tau: float,
    dt: float,
    since_first: float,
    x: float,
    y: float,
    z: float,
) -> None:
    """Running mean of ``(x, y, z)`` in ``e[i : i + 3]`` with time constant ``tau`` [s] (0: off),
    ``since_first`` [s] after the first sample (0: this is it): the plain mean of the samples
    over the first ``tau`` (no early sample weighs more than the others), then exponential."""
    if tau <= 0.0:
        return
    k = 1.0 if since_first <= 0.0 else min(dt / min(tau, since_first + dt), 1.0)
    e[i] += k * (x - e[i])
    e[i + 1] += k * (y - e[i + 1])
    e[i + 2] += k * (z - e[i + 2])


@numba.njit(cache=True)
def _estimator_sample(
    e: np.ndarray,
    p: np.ndarray,
    attitude: np.ndarray,
    gyro_lp: np.ndarray,
    fusion: np.ndarray,
    history: np.ndarray,
    t: float,
    gx: float,
    gy: float,
    gz: float,
    fx: float,
    fy: float,
    fz: float,
) -> None:
    """One raw IMU sample of time ``t`` [s] through the estimator (:func:`imu_update`).

    Velocity-aided attitude (fusion on, ``e[_AIDED]`` set by an accepted visual velocity,
    cleared on the floor and by a clipped sample): the complementary filter's reference is
    the specific force that the fusion's acceleration error leaves, R_Q^Hᵀ (b_H − g e_z),
    instead of the accelerometer's, which in accelerated flight points along the thrust and
    pulls the tilt toward level (module docstring of :mod:`drone_link.estimation.onboard`)."""
    dt = 0.0 if e[_HAS_T] == 0.0 else t - e[_T]
    e[_T], e[_HAS_T] = t, 1.0
    ax, ay, az = fx - e[_OFFSET], fy - e[_OFFSET + 1], fz - e[_OFFSET + 2]
    gx, gy, gz = gx - e[_GYRO_OFFSET], gy - e[_GYRO_OFFSET + 1], gz - e[_GYRO_OFFSET + 2]
    if p[5] != 0.0 and e[_AIDED] != 0.0:
        sr, cr = math.sin(e[_ROLL]), math.cos(e[_ROLL])
        sp, cp = math.sin(e[_PITCH]), math.cos(e[_PITCH])
        ux, uy, uz = fusion[3], fusion[4], fusion[5] - p[6]
        # R_QH^T u with R_QH = Ry(θ) Rx(φ): Ry(θ)^T, then Rx(φ)^T.
        wx, wz = cp * ux - sp * uz, sp * ux + cp * uz
        rx, ry, rz = wx, cr * uy + sr * wz, -sr * uy + cr * wz
        complementary_update(attitude, p[1], p[2], dt, gx, gy, gz, rx, ry, rz)
    else:
        complementary_update(attitude, p[1], p[2], dt, gx, gy, gz, ax, ay, az)
    roll, pitch = roll_pitch_of(attitude)
    e[_ROLL], e[_PITCH] = roll, pitch
    lowpass_update(gyro_lp, p[3], dt, gx, gy, gz)
    if p[5] != 0.0 and dt > 0.0:
        if max(abs(fx), abs(fy), abs(fz)) >= p[4]:
            fusion_lose_velocity(fusion)
            e[_CLIPS] += 1.0
            e[_AIDED] = 0.0
        else:
            fusion_propagate(fusion, history, p[6], p[7], t, dt, ax, ay, az, gy, gz, roll, pitch)


@numba.njit(cache=True)
def imu_update(
    e: np.ndarray,
    p: np.ndarray,
    attitude: np.ndarray,
    gyro_lp: np.ndarray,
    fusion: np.ndarray,
    history: np.ndarray,
    t: float,
    gx: float,
    gy: float,
    gz: float,
    fx: float,
    fy: float,
    fz: float,
) -> None:
    """The 1 kHz path of one IMU sample taken at ``t`` [s] (gyro [rad/s], specific force
    [m/s²], in Q), on the states ``e`` (``IMU_STATE_SIZE``,), ``attitude``, ``gyro_lp``,
    ``fusion`` and ``history`` in place; ``p`` holds the constants
    (:meth:`OnboardEstimator.imu_constants`). Level and gyro calibration, then the estimator:
    complementary filter, gyro low-pass and the fusion's propagation. With an IMU link
    (``EstimatorConfig.imu_link_delay_s``, ``imu_link_period_s``) the board keeps its own
    attitude from every sample at once (its complementary filter, for the attitude controller)
    and sends a sample every ``imu_link_period_s``, which the estimator takes
    ``imu_link_delay_s`` after it was taken; without one the board's attitude is the
    estimator's. Sensor data only: this is what the simulator's compiled loop calls too."""
    first = e[_HAS_MEAN] == 0.0
    dt = 0.0 if first else t - e[_T_BOARD]
    if first:
        e[_T_FIRST] = t
    since_first = t - e[_T_FIRST]
    e[_T_BOARD], e[_HAS_MEAN] = t, 1.0
    _average(e, _MEAN, p[0], dt, since_first, fx, fy, fz)
    _average(e, _GYRO_MEAN, p[8], dt, since_first, gx, gy, gz)
    cgx, cgy, cgz = gx - e[_GYRO_OFFSET], gy - e[_GYRO_OFFSET + 1], gz - e[_GYRO_OFFSET + 2]
    e[I_GYRO], e[I_GYRO + 1], e[I_GYRO + 2] = cgx, cgy, cgz
    delay, period = p[9], p[10]
    if delay == 0.0 and period == 0.0:
        _estimator_sample(e, p, attitude, gyro_lp, fusion, history, t, gx, gy, gz, fx, fy, fz)
        e[I_ROLL], e[I_PITCH] = e[_ROLL], e[_PITCH]
        return
    board = e[_BOARD:_LINK]
    ax, ay, az = fx - e[_OFFSET], fy - e[_OFFSET + 1], fz - e[_OFFSET + 2]
    complementary_update(board, p[1], p[2], dt, cgx, cgy, cgz, ax, ay, az)
    e[I_ROLL], e[I_PITCH] = roll_pitch_of(board)
    head, count = int(e[_HEAD]), int(e[_COUNT])
    if e[_HAS_SENT] == 0.0 or t - e[_T_SENT] >= period - 1e-9:
        e[_T_SENT], e[_HAS_SENT] = t, 1.0
        i = _LINK + _SAMPLE * ((head + count) % IMU_LINK_CAPACITY)
        e[i], e[i + 1], e[i + 2], e[i + 3] = t, gx, gy, gz
        e[i + 4], e[i + 5], e[i + 6] = fx, fy, fz
        count += 1
    while count > 0:
        i = _LINK + _SAMPLE * head
        if e[i] + delay > t + 1e-9:
            break
        _estimator_sample(
            e, p, attitude, gyro_lp, fusion, history,
            e[i], e[i + 1], e[i + 2], e[i + 3], e[i + 4], e[i + 5], e[i + 6],
        )  # fmt: skip
        head, count = (head + 1) % IMU_LINK_CAPACITY, count - 1
    e[_HEAD], e[_COUNT] = head, count


class OnboardEstimator:
    """Roll, pitch, ω̂ and v̂_H from IMU samples and RGB-D frames (module docstring)."""

    def __init__(
        self,
        config: EstimatorConfig,
        intrinsics: PinholeIntrinsics,
        R_CQ: np.ndarray,
        p_QC_Q: np.ndarray,
    ) -> None:
        self.config = config
        self.attitude = ComplementaryFilter(config.complementary)
        self.gyro = GyroLowPass(config.gyro_lowpass)
        self.odometry = DenseRgbdOdometry(intrinsics, config.dvo)
        self.vo = VoVelocityEstimator(CameraExtrinsics(R_CQ, p_QC_Q), config.vo_velocity)
        self.fusion = None if config.fusion is None else VelocityFusion(config.fusion)
        in_flight = config.imu_link_delay_s / max(config.imu_link_period_s, 1e-3)
        if config.imu_link_delay_s < 0.0 or math.floor(in_flight) + 1 > IMU_LINK_CAPACITY:
            raise ValueError(
                f"IMU link delay {config.imu_link_delay_s} s holds more than "
                f"{IMU_LINK_CAPACITY} samples of a 1 kHz IMU"
            )
        self.imu_state = np.zeros(IMU_STATE_SIZE)
        """State of :func:`imu_update` (``IMU_STATE_SIZE``,)."""
        self.imu_state[_BOARD:_LINK] = self.attitude.state
        fusion = self.fusion or VelocityFusion()
        self.imu_arrays = (
            self.imu_state,
            self.imu_constants(),
            self.attitude.state,
            self.gyro.state,
            fusion.state,
            fusion.history,
        )
        """The arrays :func:`imu_update` takes before the sample, in its order."""
        self._v_H = np.zeros(3)
        self._t_good: float | None = None
        self._t_frame: float | None = None
        self._t_seen: float | None = None
        self._t_rest: float | None = None
        self._rest_since = 0.0
        """Start of the current stay on the floor [s] (:meth:`at_rest`)."""
        self._confidence = 0.0
        self.failures = 0
        """Odometry failures since start."""
        self.last_failure = ""

    def imu_constants(self) -> np.ndarray:
        """The constants of :func:`imu_update`: level-calibration τ [s], k_P, k_I, −2π f_c of
        the gyro low-pass, the accelerometer clip level [m/s²], fusion on (0/1), g [m/s²], the
        fusion's history [s], gyro-calibration τ [s], IMU link delay and period [s]."""
        c = self.config
        fusion = c.fusion or FusionParams()
        return np.array(
            [
                c.level_calibration_s,
                c.complementary.k_p,
                c.complementary.k_i,
                self.gyro.k,
                0.99 * c.accel_full_scale_mps2,
                0.0 if c.fusion is None else 1.0,
                fusion.gravity,
                fusion.history_s,
                c.gyro_calibration_s,
                c.imu_link_delay_s,
                c.imu_link_period_s,
            ]
        )

    @property
    def roll(self) -> float:
        """Estimated roll [rad]."""
        return float(self.imu_state[_ROLL])

    @property
    def pitch(self) -> float:
        """Estimated pitch [rad]."""
        return float(self.imu_state[_PITCH])

    @property
    def imu_time_s(self) -> float | None:
        """Time [s] the newest IMU sample the estimator has was taken (None before the first);
        with an IMU link, ``imu_link_delay_s`` or more before the last :meth:`on_imu`."""
        return float(self.imu_state[_T]) if self.imu_state[_HAS_T] else None

    @property
    def omega_Q(self) -> Vec3:
        """Low-passed gyro ω̂ [rad/s] in Q."""
        return self.gyro.value

    @property
    def accel_clips(self) -> int:
        """Clipped accelerometer samples since start (each made the fusion forget its velocity)."""
        return int(self.imu_state[_CLIPS])

    @property
    def accel_offset(self) -> Vec3:
        """Accelerometer offset [m/s², Q] subtracted from every sample (level calibration)."""
        o = self.imu_state[_OFFSET : _OFFSET + 3].tolist()
        return (o[0], o[1], o[2])

    @property
    def gyro_offset(self) -> Vec3:
        """Gyro offset [rad/s, Q] subtracted from every sample (gyro calibration)."""
        o = self.imu_state[_GYRO_OFFSET : _GYRO_OFFSET + 3].tolist()
        return (o[0], o[1], o[2])

    def on_imu(self, imu: Imu) -> None:
        """One IMU sample (gyro [rad/s], specific force [m/s²], in Q)."""
        g, f = imu.gyro, imu.accel
        imu_update(
            *self.imu_arrays,
            float(imu.t),
            float(g[0]),
            float(g[1]),
            float(g[2]),
            float(f[0]),
            float(f[1]),
            float(f[2]),
        )

    def on_rgbd(self, depth: DepthImage, color: ColorImage) -> None:
        """One registered RGB-D frame, applied at once: :meth:`measure_rgbd` then
        :meth:`apply_visual` at the frame's time."""
        update = self.measure_rgbd(depth, color)
        if update is not None:
            self.apply_visual(update, update.t_frame)

    def measure_rgbd(self, depth: DepthImage, color: ColorImage) -> VisualVelocity | None:
        """One registered RGB-D frame through the odometry and eq. 2–5; the estimate does not
        change until :meth:`apply_visual` (a real computer has it when its computation ends).
        The frame's time is the colour image's; depth taken at another time (an
        unsynchronised camera) is moved to it. None on the first frame, an odometry failure
        (counted; the differencing restarts) or a non-finite velocity."""
        depth_m = depth.depth_mm.astype(np.float32)
        depth_m *= np.float32(self.config.depth_scale_m)
        t_frame = color.t
        result = self.odometry.track(t_frame, color.rgb, depth_m, depth.t)
        if result.reason is TrackingFailure.FIRST_FRAME:
            return None
        if not result.ok:
            # The odometry re-references on this frame; the pose jump over the failed frame is
            # unknown, so the velocity differencing restarts from the next good pose.
            self.failures += 1
            self.last_failure = result.reason.value
            self.vo.reset()
            return None
        v_H = self.vo.update(
            t_frame,
            result.p_C0Ck_C0,
            result.R_CkC0,
            np.asarray(self.omega_Q),
            self.roll,
            self.pitch,
        )
        if v_H is None or not np.all(np.isfinite(v_H)):
            return None
        frame_dt = t_frame - self._t_frame if self._t_frame is not None else 0.0
        self._t_frame = t_frame
        max_residual = self.odometry.params.max_residual
        return VisualVelocity(
            t_frame=t_frame,
            v_H=(float(v_H[0]), float(v_H[1]), float(v_H[2])),
            frame_dt_s=frame_dt,
            confidence=float(np.clip(1.0 - result.residual / max_residual, 0.0, 1.0)),
        )

    def apply_visual(self, update: VisualVelocity, t: float) -> None:
        """Apply a frame's visual velocity at time ``t`` [s] (≥ its frame's time: when its
        computation finished). The fusion corrects its history at the measurement's own
        time; health and the coast decay count from ``t``, when the estimate changed."""
        if self.fusion is not None:
            t_meas = update.t_frame - self.config.measurement_delay_s(update.frame_dt_s)
            if not self.fusion.correct(t_meas, update.v_H, update.frame_dt_s):
                return
            self.imu_state[_AIDED] = 1.0
        self._v_H = np.asarray(update.v_H)
        self._t_good = t
        self._t_seen = update.t_frame - self.config.measurement_delay_s(update.frame_dt_s)
        self._confidence = update.confidence

    def velocity_age_s(self, t: float) -> float:
        """How long ago [s] at time ``t`` the vehicle moved as :meth:`velocity_for_control`
        says: 0 with fusion (propagated to the present) or before the first visual velocity;
        else ``t`` minus its frame's time, plus half a frame interval and the 1€ lag at rest
        (:meth:`EstimatorConfig.measurement_delay_s`)."""
        if self.fusion is not None or self._t_seen is None:
            return 0.0
        return max(t - self._t_seen, 0.0)

    def at_rest(self, t: float) -> None:
        """The vehicle stands on the floor (motors off or idle, flight-mode machine): its
        velocity is zero at ``t`` [s]. With fusion this anchors the IMU propagation, so the
        estimate is usable from the take-off on, before the camera sees anything in range.
        Sets the level and gyro calibrations (module docstring)."""
        if self._t_rest is None or t - self._t_rest > REST_GAP_S:
            self._rest_since = t  # a new stay on the floor
        self._t_rest = t
        e = self.imu_state
        if self.fusion is not None:
            self.fusion.set_velocity((0.0, 0.0, 0.0))
            e[_AIDED] = 0.0
        if self.config.level_calibration_s > 0.0 and e[_HAS_MEAN]:
            e[_OFFSET : _OFFSET + 3] = e[_MEAN : _MEAN + 3]
            e[_OFFSET + 2] += GRAVITY
        tau = self.config.gyro_calibration_s
        if tau > 0.0 and e[_HAS_MEAN] and t - self._rest_since >= tau:
            e[_GYRO_OFFSET : _GYRO_OFFSET + 3] = e[_GYRO_MEAN : _GYRO_MEAN + 3]

    def health(self, t: float) -> Health:
        """``OK`` within ``ok_age_s`` of the last good odometry, then ``DEGRADED`` up to
        ``max_coast_s`` (also that long after :meth:`at_rest`, with fusion), then ``FAILED``
        (also before the first good frame)."""
        if self._t_good is not None and t - self._t_good <= self.config.ok_age_s:
            return Health.OK
        rest = self._t_rest if self.fusion is not None else None
        anchors = [a for a in (self._t_good, rest) if a is not None]
        if anchors and t - max(anchors) <= self.config.max_coast_s:
            return Health.DEGRADED
        return Health.FAILED

    def velocity_for_control(self, t: float) -> Vec3:
        """v̂_H [m/s] for the velocity tracker at time ``t`` [s], decayed while coasting. With
        fusion: brought from the newest IMU sample to ``t`` with that sample's acceleration
        (over an IMU link the sample is ``imu_link_delay_s`` or more old), at most
        :data:`MAX_AHEAD_S` (a stalled IMU does not extrapolate on)."""
        health = self.health(t)
        if health is Health.FAILED:
            return (0.0, 0.0, 0.0)
        if self.fusion is not None:
            t_imu = self.imu_time_s
            ahead = 0.0 if t_imu is None else min(max(t - t_imu, 0.0), MAX_AHEAD_S)
            vx, vy, vz = self.fusion.v_ahead(ahead)
            return (vx, vy, vz)
        gain = 1.0
        if health is Health.DEGRADED and self._t_good is not None:
            gain = math.exp(-(t - self._t_good) / self.config.coast_decay_s)
        v = self._v_H
        return (float(v[0] * gain), float(v[1] * gain), float(v[2] * gain))

    def estimate(self, t: float) -> Estimate:
        """The :class:`~drone_link.messages.Estimate` message at time ``t`` [s]."""
        health = self.health(t)
        confidence = self._confidence if health is Health.OK else 0.0
        return Estimate(
            t=t,
            v=self.velocity_for_control(t),
            roll=self.roll,
            pitch=self.pitch,
            omega=self.omega_Q,
            health=health,
            confidence=confidence,
        )
