"""When the plain force cue goes unstable under delay: a linear analysis, pure logic.

One axis of the handle held by the hand, the cue's local terms and its mismatch term
(:mod:`station.teleop.force_cue`, without deadband and saturation): with c = k_v p the
command and v̂ the estimate that comes back a round trip T later,

    m p̈ + b ṗ + k p = f_m,     f_m = −K_e (c − v̂)/k_v = −K_e p + K_e G(s) e^{−sT} p,

m the handle's mass, b = b_mechanism + b_hand − K_d and k = k_hand − K_p (:class:`HeldHandle`),
and G(s) the drone's response from the command it receives to its estimate
(:class:`VelocityResponse`: ω²/(s² + 2ζωs + ω²); None: a drone that tracks at once, G = 1,
which makes f_m a stiff local spring minus the same spring delayed, the delayed-spring case).
The characteristic equation is 1 − L(s) e^{−sT} = 0 with the loop gain

    L(s) = K_e G(s) / (m s² + b s + k + K_e).

Where |L(jω)| < 1 at every ω the loop is stable at every delay (small gain). Otherwise it loses
stability at the smallest T for which L(jω) e^{−jωT} = 1 at a frequency where |L(jω)| = 1:
T = (arg L(jω) mod 2π)/ω (:func:`delay_margin_s`). k_v drops out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from haptics.mock import MockParams
from station.teleop.force_cue import ForceCueParams

OMEGA_GRID_RAD_S = np.logspace(-2, 4, 60001)
"""Frequencies searched for the crossings |L| = 1 [rad/s] (0.01 to 10⁴, 10⁴ per decade)."""


@dataclass(frozen=True)
class HeldHandle:
    """The held handle with the cue's local terms: mass [kg], damping b [N·s/m] and stiffness
    k [N/m] (hand, mechanism, centring spring and damper of the cue together)."""

    mass_kg: float
    damping_Ns_per_m: float
    stiffness_N_per_m: float

    @classmethod
    def of(cls, mock: MockParams, cue: ForceCueParams) -> HeldHandle:
        """The mock's handle in the mock's hand, with the cue's K_p and K_d."""
        return cls(
            mock.mass_kg,
            mock.damping_Ns_per_m + mock.hand_damping_Ns_per_m - cue.k_d_Ns_per_m,
            mock.hand_stiffness_N_per_m - cue.k_p_N_per_m,
        )


@dataclass(frozen=True)
class VelocityResponse:
    """G(s) = ω²/(s² + 2ζωs + ω²): the drone's estimate against the command it received
    (``omega_rad_s`` ω > 0, ``damping_ratio`` ζ > 0)."""

    omega_rad_s: float
    damping_ratio: float

    def __post_init__(self) -> None:
        if not (self.omega_rad_s > 0.0 and self.damping_ratio > 0.0):
            raise ValueError(f"need omega_rad_s > 0 and damping_ratio > 0, got {self}")

    def at(self, w_rad_s: np.ndarray) -> np.ndarray:
        """G(jω) at the frequencies ``w_rad_s`` [rad/s]."""
        s = 1j * w_rad_s
        w2 = self.omega_rad_s**2
        return w2 / (s * s + 2.0 * self.damping_ratio * self.omega_rad_s * s + w2)


def loop_gain(
    w_rad_s: np.ndarray, k_e: float, handle: HeldHandle, response: VelocityResponse | None
) -> np.ndarray:
    """L(jω) of the module docstring at ``w_rad_s`` [rad/s] for the mismatch gain ``k_e``
    [N/m] (``response`` None: G = 1)."""
    s = 1j * w_rad_s
    g = 1.0 if response is None else response.at(w_rad_s)
    z = handle.mass_kg * s * s + handle.damping_Ns_per_m * s + handle.stiffness_N_per_m
    return k_e * g / (z + k_e)


def delay_margin_s(
    k_e: float,
    handle: HeldHandle,
    response: VelocityResponse | None,
    w_rad_s: np.ndarray = OMEGA_GRID_RAD_S,
) -> float:
    """The smallest round trip T [s] at which the loop is on the edge of stability (module
    docstring); ``math.inf`` when |L(jω)| < 1 at every searched ω."""
    magnitude = np.abs(loop_gain(w_rad_s, k_e, handle, response))
    above = magnitude >= 1.0
    crossings = np.flatnonzero(above[1:] != above[:-1])
    best = math.inf
    for i in crossings:  # interpolate ω where |L| = 1 between grid points i and i + 1
        a, b = magnitude[i] - 1.0, magnitude[i + 1] - 1.0
        w = float(w_rad_s[i] + (w_rad_s[i + 1] - w_rad_s[i]) * a / (a - b))
        phase = float(np.angle(loop_gain(np.array([w]), k_e, handle, response))[0])
        best = min(best, (phase % (2.0 * math.pi)) / w)
    return best


def fit_velocity_response(
    t_s: np.ndarray, command: np.ndarray, estimate: np.ndarray
) -> VelocityResponse:
    """The :class:`VelocityResponse` whose output to ``command`` best fits ``estimate``
    (least squares; one axis, both sampled at the uniform times ``t_s`` [s], starting at
    rest: the response's state is zero at ``t_s[0]``)."""
    from scipy import optimize, signal

    def residual(x: np.ndarray) -> np.ndarray:
        w, zeta = x
        system = (np.array([w * w]), np.array([1.0, 2.0 * zeta * w, w * w]))
        _, y, _ = signal.lsim(system, command - command[0], t_s - t_s[0])
        return np.real(y) + command[0] - estimate

    starts = [(w, zeta) for w in (2.0, 6.0, 15.0) for zeta in (0.4, 0.9)]
    fits = [
        optimize.least_squares(residual, start, bounds=([0.1, 0.05], [200.0, 5.0]))
        for start in starts
    ]
    best = min(fits, key=lambda fit: fit.cost)
    return VelocityResponse(float(best.x[0]), float(best.x[1]))
