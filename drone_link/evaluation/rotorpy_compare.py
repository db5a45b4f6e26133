"""Check of :mod:`drone_link.sim.dynamics` against RotorPy 3.0.0 (an independent multirotor
model; optional dependency, imported when :func:`compare_with_rotorpy` runs).

Both models fly RotorPy's 1.0 kg ``px4_sihsim_quadx`` preset (converted by
:func:`~drone_link.vehicle.airframe.params_from_rotorpy`; its aero terms other than the
parasitic drag are zero) from the same hover state, open loop, under one rotor-speed sequence,
held for ``hold_dt`` each. The sequence comes from our own controllers flying a manoeuvre
(accelerate north, climb, yaw, stop), so it excites every axis while staying flyable. Frames:
RotorPy's world is z-up like W, its body is FLU, so ``R_QW = R_BW diag(1, −1, −1)`` and
``ω_Q = diag(1, −1, −1) ω_B``; its quaternions are scalar-last.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drone_link.control.attitude_controller import AttitudeController, AttitudeGains
from drone_link.control.velocity_tracker import VelocityTracker
from drone_link.frames import R_X_PI, quat_from_matrix, quat_to_matrix, so3_log
from drone_link.sim.dynamics import STATE_SIZE, VehicleState, step
from drone_link.vehicle.airframe import VehicleParams, params_from_rotorpy
from drone_link.vehicle.description import default_vehicle


@dataclass(frozen=True)
class ComparisonResult:
    """Largest differences over the run between our model and RotorPy."""

    duration_s: float
    max_position_error_m: float
    max_velocity_error_m_s: float
    max_attitude_error_rad: float
    max_rate_error_rad_s: float
    max_rotor_speed_error: float
    """[rad/s]"""
    travel_m: float
    """Length of the path flown (for scale)."""


def rotorpy_state(state: VehicleState) -> dict[str, np.ndarray]:
    """RotorPy state dict of our ``state``."""
    R_BW = state.R_QW @ R_X_PI
    w, x, y, z = quat_from_matrix(R_BW)
    return {
        "x": state.p_W.copy(),
        "v": state.v_W.copy(),
        "q": np.array([x, y, z, w]),
        "w": R_X_PI @ state.omega_Q,
        "wind": np.zeros(3),
        "rotor_speeds": state.rotor_speeds.copy(),
    }


def from_rotorpy_state(s: dict[str, np.ndarray]) -> VehicleState:
    """Our state of a RotorPy state dict."""
    x = np.zeros(STATE_SIZE)
    qx, qy, qz, qw = s["q"]
    x[0:3] = s["x"]
    x[3:6] = s["v"]
    x[6:10] = quat_from_matrix(quat_to_matrix(np.array([qw, qx, qy, qz])) @ R_X_PI)
    x[10:13] = R_X_PI @ np.asarray(s["w"])
    x[13:17] = s["rotor_speeds"]
    return VehicleState.from_vector(x)


def manoeuvre_commands(
    params: VehicleParams, start: VehicleState, duration_s: float, hold_dt: float, substeps: int
) -> np.ndarray:
    """Rotor-speed commands (N, 4) [rad/s], one per ``hold_dt``, of our controllers (truth fed
    back) flying: hover, 1 m/s north from 0.5 s, climb 0.5 m/s and yaw 0.8 rad/s from 2 s,
    stop from 3.5 s. Softer attitude gains than the MK defaults suit the preset's 50 ms
    motors and 100 Hz command rate."""
    tracker = VelocityTracker(params, default_vehicle().tracker)  # the MK's tracker gains
    attitude = AttitudeController(
        params, AttitudeGains(k_angle=(150.0, 150.0, 0.0), k_rate=(22.0, 22.0, 8.0))
    )
    state = start
    n = round(duration_s / hold_dt)
    commands = np.empty((n, 4))
    for k in range(n):
        t = k * hold_dt
        v_des = np.array([1.0 if 0.5 <= t < 3.5 else 0.0, 0.0, -0.5 if 2.0 <= t < 3.5 else 0.0])
        yaw_rate = 0.8 if 2.0 <= t < 3.5 else 0.0
        roll, pitch, _ = state.euler
        sp = tracker.update(v_des, state.v_H, yaw_rate, hold_dt)
        commands[k] = attitude.update(sp, roll, pitch, state.omega_Q)
        for _ in range(substeps):
            state = step(state, commands[k], hold_dt / substeps, params)
    return commands


def compare_with_rotorpy(
    duration_s: float = 5.0,
    hold_dt: float = 0.01,
    substeps: int = 5,
    params: VehicleParams | None = None,
) -> ComparisonResult:
    """Fly both models open loop (module docstring); ours steps ``hold_dt / substeps`` with
    RK4, RotorPy integrates each hold with RK45 at rtol 1e-9 (a tight reference). ``params``
    replaces our side's converted preset (to show that a wrong parameter is caught)."""
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.vehicles.px4_sihsim_quadx_params import quad_params

    preset = params_from_rotorpy(quad_params, "rotorpy px4_sihsim_quadx")
    params = params or preset
    x0 = np.zeros(STATE_SIZE)
    x0[2] = 1.0
    x0[6:10] = quat_from_matrix(R_X_PI)
    x0[13:17] = preset.hover_rotor_speed
    ours = VehicleState.from_vector(x0)
    commands = manoeuvre_commands(preset, ours, duration_s, hold_dt, substeps)

    reference = Multirotor(
        quad_params,
        initial_state=rotorpy_state(ours),
        control_abstraction="cmd_motor_speeds",
        aero=True,
        enable_ground=False,
        integrator_kwargs={"method": "RK45", "rtol": 1e-9, "atol": 1e-11},
    )
    theirs = rotorpy_state(ours)
    errors = np.zeros(5)
    travel = 0.0
    for cmd in commands:
        p_prev = ours.p_W
        for _ in range(substeps):
            ours = step(ours, cmd, hold_dt / substeps, params)
        theirs = reference.step(theirs, {"cmd_motor_speeds": cmd}, hold_dt)
        ref = from_rotorpy_state(theirs)
        travel += float(np.linalg.norm(ours.p_W - p_prev))
        e = np.array(
            [
                np.linalg.norm(ours.p_W - ref.p_W),
                np.linalg.norm(ours.v_W - ref.v_W),
                np.linalg.norm(so3_log(ref.R_QW.T @ ours.R_QW)),
                np.linalg.norm(ours.omega_Q - ref.omega_Q),
                np.max(np.abs(ours.rotor_speeds - ref.rotor_speeds)),
            ]
        )
        errors = np.maximum(errors, e)
    position, velocity, attitude, rate, rotor_speed = (float(e) for e in errors)
    return ComparisonResult(
        duration_s, position, velocity, attitude, rate, rotor_speed, travel_m=travel
    )
