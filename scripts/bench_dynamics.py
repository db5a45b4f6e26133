"""Speed of the vehicle simulation: physics step, IMU sample, onboard control; prints medians.

    .venv/bin/python scripts/bench_dynamics.py

Each figure is the median over 7 runs [µs per step], with the best run in brackets (robust to
other load on a shared machine). Baselines measured in the same run: one bare
:func:`drone_link.sim.dynamics.derivative` call (RK4 needs four) and, when installed, one
RotorPy ``Multirotor.step`` (default RK45) of the same 1 ms.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from drone_link.control.attitude_controller import AttitudeController
from drone_link.control.velocity_tracker import VelocityTracker
from drone_link.frames import R_X_PI, quat_from_matrix
from drone_link.sim.dynamics import STATE_SIZE, VehicleState, derivative, step
from drone_link.sim.imu import ImuModel
from drone_link.vehicle.description import default_vehicle

DT = 0.001
REPEATS = 7


def _time_us(cycle: Callable[[], None], n: int) -> tuple[float, float]:
    """(median, best) over ``REPEATS`` runs of ``n`` cycles [µs per cycle]."""
    samples = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(n):
            cycle()
        samples.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(samples), min(samples)


def _report(label: str, us: tuple[float, float], note: str = "") -> None:
    median, best = us
    print(f"{label:38s} {median:7.1f} µs ({best:6.1f})  {1e6 / median:8.0f} steps/s  {note}")


def main() -> None:
    vehicle = default_vehicle()
    P = vehicle.airframe
    x = np.zeros(STATE_SIZE)
    x[2] = 1.0
    x[6:10] = quat_from_matrix(R_X_PI)
    x[13:17] = P.hover_rotor_speed
    state = [VehicleState.from_vector(x)]
    cmd = np.array([440.0, 430.0, 436.0, 431.0])
    rng = np.random.default_rng(0)
    imu = ImuModel(rng)
    tracker = VelocityTracker(P, vehicle.tracker)
    attitude = AttitudeController(P, vehicle.attitude)
    v_des = np.array([0.3, 0.0, 0.0])

    def physics() -> None:
        state[0] = step(state[0], cmd, DT, P)

    def physics_imu() -> None:
        state[0] = step(state[0], cmd, DT, P)
        imu.sample(0.0, DT, state[0], rng)

    def full() -> None:
        s = state[0]
        roll, pitch, _ = s.euler
        u = attitude.update(tracker.update(v_des, s.v_H, 0.0, DT), roll, pitch, s.omega_Q)
        state[0] = step(s, u, DT, P)
        imu.sample(0.0, DT, state[0], rng)

    x_list, cmd_list = x.tolist(), cmd.tolist()
    d = _time_us(lambda: derivative(x_list, cmd_list, P), 5000)
    _report("baseline derivative()", d)
    phys = _time_us(physics, 2000)
    _report("physics step (RK4)", phys, f"({phys[0] / d[0]:.1f}× derivative)")
    state[0] = VehicleState.from_vector(x)
    phys_imu = _time_us(physics_imu, 2000)
    _report("physics + IMU", phys_imu)
    state[0] = VehicleState.from_vector(x)
    _report("physics + IMU + tracker + attitude", _time_us(full, 2000))
    try:
        from rotorpy.vehicles.multirotor import Multirotor
        from rotorpy.vehicles.px4_sihsim_quadx_params import quad_params
    except ImportError:
        print("rotorpy not installed: no RotorPy baseline")
        return
    from drone_link.evaluation.rotorpy_compare import rotorpy_state

    vehicle = Multirotor(quad_params, control_abstraction="cmd_motor_speeds")
    s_ref = [rotorpy_state(VehicleState.from_vector(x))]
    control = {"cmd_motor_speeds": np.full(4, 700.0)}

    def rotorpy_step() -> None:
        s_ref[0] = vehicle.step(s_ref[0], control, DT)

    ref = _time_us(rotorpy_step, 300)
    _report(
        "RotorPy Multirotor.step (RK45)",
        ref,
        f"(ours physics+IMU {ref[0] / phys_imu[0]:.1f}× faster)",
    )


if __name__ == "__main__":
    main()
