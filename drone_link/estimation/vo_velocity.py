"""Velocity of the quadrotor in H from visual-odometry poses (paper §3.2, eq. 1–5).

Inputs per camera frame k: the VO pose of C_k in C_0 (``p_C0Ck_C0`` = :math:`{}^{C_0}p_{C_k}`,
``R_CkC0`` = :math:`R_{C_k}^{C_0}`), the low-passed gyro :math:`{}^Q\\hat ω_Q`, the roll/pitch
estimates, and the extrinsics :math:`R_C^Q` (``R_CQ``) and :math:`{}^Q p_C` (``p_QC_Q``).

    eq. 1/2  v_C = R_{C_0}^{C_k} (p_k − p_{k−1}) / ΔT       camera velocity in C_k
             (eq. 2: the same on 1€-filtered p̂ and R̂, see :mod:`.one_euro`,
             :mod:`.orientation_filter`)
    eq. 4    v_Q = R_C^Q v_C − ω̂_Q × p_QC_Q                 body velocity in Q
    eq. 5    v_H = R_Q^H(φ̂, θ̂) v_Q                           body velocity in H

Differencing (:class:`Differencing`): ``FIRST_ORDER`` is eq. 1/2 as printed; for a body
turning at ω it is off by ≈ ½|ω × v|·ΔT (8 mm/s at 0.5 rad/s, 0.5 m/s, 30 Hz). ``SCREW``
(the default) takes the SE(3) logarithm of the relative pose
:math:`T_{C_k}^{C_{k−1}}`, which is exact when the camera's body twist is constant over the
frame interval (constant velocity with a constant yaw rate and tilt) and equals eq. 1 to
first order in ΔT. Both give the mean velocity over [t_{k−1}, t_k].

When the VO re-initialises its reference frame C_0, call :meth:`VoVelocityEstimator.reset`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from drone_link.errors import DroneLinkError
from drone_link.estimation.one_euro import LAB_ONE_EURO, OneEuroFilter, OneEuroParams
from drone_link.estimation.orientation_filter import OrientationOneEuroFilter
from drone_link.frames import R_QH_from_roll_pitch, quat_from_matrix, quat_to_matrix
from drone_link.se3 import make_T, se3_log


class VoVelocityError(DroneLinkError, ValueError):
    """Inputs the velocity estimator cannot use (e.g. a non-increasing frame time)."""


class Differencing(Enum):
    """How the camera velocity is taken from two consecutive poses (module docstring)."""

    FIRST_ORDER = "first_order"
    SCREW = "screw"


@dataclass(frozen=True, eq=False)
class CameraExtrinsics:
    """Camera mounting: ``R_CQ`` (3×3, C optical → Q) and ``p_QC_Q`` (3,) [m], constant."""

    R_CQ: np.ndarray
    p_QC_Q: np.ndarray

    def __post_init__(self) -> None:
        R = np.array(self.R_CQ, dtype=float)
        p = np.array(self.p_QC_Q, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
            raise VoVelocityError("R_CQ must be a 3×3 rotation matrix")
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise VoVelocityError("p_QC_Q must be a finite 3-vector [m]")
        R.flags.writeable = False
        p.flags.writeable = False
        object.__setattr__(self, "R_CQ", R)
        object.__setattr__(self, "p_QC_Q", p)


@dataclass(frozen=True)
class VoVelocityParams:
    """1€ settings for the VO position and orientation (``None`` = unfiltered, i.e. eq. 1
    instead of eq. 2; defaults are the lab's) and the differencing scheme."""

    position_filter: OneEuroParams | None = LAB_ONE_EURO
    orientation_filter: OneEuroParams | None = LAB_ONE_EURO
    differencing: Differencing = Differencing.SCREW


def camera_velocity_C(
    p_prev_C0: np.ndarray,
    R_prev_C0: np.ndarray,
    p_C0: np.ndarray,
    R_C0: np.ndarray,
    dt: float,
    differencing: Differencing = Differencing.SCREW,
) -> np.ndarray:
    """Eq. 1 (or 2 on filtered poses): camera velocity [m/s] in C_k from two poses in C_0.

    ``p_prev_C0``, ``p_C0`` are :math:`{}^{C_0}p_{C_{k−1}}`, :math:`{}^{C_0}p_{C_k}` [m];
    ``R_prev_C0``, ``R_C0`` are :math:`R_{C_{k−1}}^{C_0}`, :math:`R_{C_k}^{C_0}`; ``dt`` [s].
    """
    dp_C0 = np.asarray(p_C0, dtype=float) - p_prev_C0
    if differencing is Differencing.FIRST_ORDER:
        return (R_C0.T @ dp_C0) / dt
    R_rel = R_prev_C0.T @ R_C0
    return se3_log(make_T(R_rel, R_prev_C0.T @ dp_C0))[:3] / dt


def body_velocity_Q(
    v_C: np.ndarray, omega_Q: np.ndarray, R_CQ: np.ndarray, p_QC_Q: np.ndarray
) -> np.ndarray:
    """Eq. 4: body velocity :math:`{}^Q v_Q` [m/s] from the camera velocity in C [m/s] and
    the body rate :math:`{}^Q ω_Q` [rad/s]."""
    return R_CQ @ v_C - np.cross(omega_Q, p_QC_Q)


def horizontal_velocity_H(v_Q: np.ndarray, roll: float, pitch: float) -> np.ndarray:
    """Eq. 5: :math:`{}^H v = R_Q^H(φ, θ)\\, {}^Q v` [m/s], roll φ and pitch θ [rad]."""
    return R_QH_from_roll_pitch(roll, pitch) @ v_Q


class VoVelocityEstimator:
    """Stateful eq. 1–5: call :meth:`update` once per camera frame.

    Parameters
    ----------
    extrinsics : camera mounting on the body.
    params : filter and differencing settings.
    """

    def __init__(self, extrinsics: CameraExtrinsics, params: VoVelocityParams | None = None):
        self.extrinsics = extrinsics
        self.params = params if params is not None else VoVelocityParams()
        p = self.params
        self._p_filter = None
        if p.position_filter is not None:
            self._p_filter = OneEuroFilter(p.position_filter)
        self._q_filter = None
        if p.orientation_filter is not None:
            self._q_filter = OrientationOneEuroFilter(p.orientation_filter)
        self.reset()

    def reset(self) -> None:
        """Forget the previous frame and the filter states (e.g. new VO reference C_0)."""
        self._t_prev: float | None = None
        self._p_prev = np.zeros(3)
        self._R_prev = np.eye(3)
        self._v_C: np.ndarray | None = None
        if self._p_filter is not None:
            self._p_filter.reset()
        if self._q_filter is not None:
            self._q_filter.reset()

    @property
    def v_C(self) -> np.ndarray | None:
        """Camera velocity in C_k [m/s] of the last update (eq. 1/2), ``None`` before."""
        return None if self._v_C is None else self._v_C.copy()

    def update(
        self,
        t: float,
        p_C0Ck_C0: np.ndarray,
        R_CkC0: np.ndarray,
        omega_Q: np.ndarray,
        roll: float,
        pitch: float,
    ) -> np.ndarray | None:
        """One camera frame at time ``t`` [s]: returns :math:`{}^H\\hat v` [m/s] (3,), or
        ``None`` on the first frame after construction or :meth:`reset`.

        ``omega_Q`` is the low-passed gyro [rad/s] in Q, ``roll``/``pitch`` the estimates [rad].
        Raises :class:`VoVelocityError` if ``t`` does not increase.
        """
        if self._t_prev is not None and not t > self._t_prev:
            raise VoVelocityError(f"frame time {t!r} s does not follow {self._t_prev!r} s")
        p = np.asarray(p_C0Ck_C0, dtype=float)
        R = np.asarray(R_CkC0, dtype=float)
        if self._p_filter is not None:
            p = self._p_filter.update(t, p)
        if self._q_filter is not None:
            R = quat_to_matrix(self._q_filter.update(t, quat_from_matrix(R)))
        t_prev, p_prev, R_prev = self._t_prev, self._p_prev, self._R_prev
        self._t_prev, self._p_prev, self._R_prev = t, p, R
        if t_prev is None:
            return None
        ext = self.extrinsics
        self._v_C = camera_velocity_C(p_prev, R_prev, p, R, t - t_prev, self.params.differencing)
        v_Q = body_velocity_Q(self._v_C, np.asarray(omega_Q, dtype=float), ext.R_CQ, ext.p_QC_Q)
        return horizontal_velocity_H(v_Q, roll, pitch)
