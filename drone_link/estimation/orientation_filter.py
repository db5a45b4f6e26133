"""The 1€ filter on SO(3): adaptive smoothing of an orientation, used for eq. 2's R̂.

The paper 1€-filters the visual-odometry orientation :math:`R_{C_k}^{C_0}` (eq. 2). Filtering
the four quaternion components separately (as the lab code did) leaves the unit sphere and
breaks at the quaternion sign ambiguity; this filter works on the rotation itself. Per sample,
with rate ``f = 1/Δt`` [Hz] from the timestamps and unit quaternions ``q`` (w, x, y, z):

    δ    = log(q_ref* ⊗ q)             rotation vector [rad] since the previous filtered (or raw)
    ω    = δ·f,  ω̂ ← ω̂ + a(f_d)(ω − ω̂)  angular-rate low-pass [rad/s], cutoff f_d
    f_c  = f_min + β·|ω̂|               adaptive cutoff [Hz]
    q̂   ← q̂ ⊗ exp(a(f_c)·log(q̂* ⊗ q))  geodesic step (slerp) toward the sample

with ``a`` of :func:`drone_link.estimation.one_euro.smoothing_factor`. For rotations about a
fixed axis this is exactly the scalar 1€ filter on the angle (the tests check it against the
PyPI reference). Each sample is first put in the hemisphere of the previous one (``q`` and
``−q`` are the same rotation), and the output always moves along the shortest arc from the
previous output, so it stays a unit quaternion with no sign flips.
"""

from __future__ import annotations

import numpy as np

from drone_link.estimation.one_euro import DerivativeSource, OneEuroParams, smoothing_factor
from drone_link.frames import quat_conjugate, quat_from_rotvec, quat_multiply, quat_to_rotvec


def _log_between(q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of ``q_from* ⊗ q_to`` (shortest arc, in q_from's frame)."""
    return quat_to_rotvec(quat_multiply(quat_conjugate(q_from), q_to))


class OrientationOneEuroFilter:
    """Stateful 1€ filter of a unit quaternion ``(w, x, y, z)``; see the module docstring.

    ``params.beta`` is in Hz per (rad/s). Call :meth:`update` once per sample.
    """

    def __init__(self, params: OneEuroParams | None = None) -> None:
        self.params = params if params is not None else OneEuroParams()
        self.reset()

    def reset(self) -> None:
        """Forget the state: the next sample is returned unchanged."""
        self._rate_hz = self.params.freq_hz
        self._t_last: float | None = None
        self._q_hat: np.ndarray | None = None
        self._q_raw: np.ndarray | None = None
        self._omega_hat = np.zeros(3)

    @property
    def angular_rate(self) -> np.ndarray:
        """Low-passed angular rate ω̂ [rad/s] of the last update (local frame of the sample)."""
        return self._omega_hat.copy()

    def update(self, t: float, q: np.ndarray) -> np.ndarray:
        """Filter the orientation ``q`` (unit quaternion, w x y z) sampled at ``t`` [s].

        Returns the filtered unit quaternion (a new array).
        """
        if self._t_last is not None and t > self._t_last:
            self._rate_hz = 1.0 / (t - self._t_last)
        self._t_last = t
        q = np.asarray(q, dtype=float)
        q = q / np.linalg.norm(q)
        if self._q_hat is None or self._q_raw is None:
            self._q_hat = q.copy()
            self._q_raw = q
            self._omega_hat[:] = 0.0
            return q.copy()
        if float(q @ self._q_raw) < 0.0:
            q = -q
        p = self.params
        rate = self._rate_hz
        delta_hat = _log_between(self._q_hat, q)
        if p.derivative is DerivativeSource.FILTERED:
            omega = delta_hat * rate
        else:
            omega = _log_between(self._q_raw, q) * rate
        self._omega_hat += smoothing_factor(rate, p.d_cutoff_hz) * (omega - self._omega_hat)
        cutoff = p.min_cutoff_hz + p.beta * float(np.linalg.norm(self._omega_hat))
        step = quat_from_rotvec(smoothing_factor(rate, cutoff) * delta_hat)
        q_hat = quat_multiply(self._q_hat, step)
        self._q_hat = q_hat / np.linalg.norm(q_hat)
        self._q_raw = q
        return self._q_hat.copy()
