"""The simulated drone's 1 kHz inner loop, compiled (numba): per physics step the attitude
controller on the board's attitude, one RK4 step of the dynamics, one IMU sample, the IMU path
(:func:`drone_link.estimation.onboard.imu_update`, which sees that sample only: the board's
attitude at once, the estimator's over the IMU link) and the contact check against the arena's
walls, ceiling and boxes. numba caches :func:`run_steps` by this file only, with the kernels it
calls compiled in: after editing one of them, delete ``drone_link/sim/__pycache__/*.nb?``.

:func:`run_steps` runs a block of steps between two events of the slower loops (control,
barometer, camera, telemetry), with the IMU noise of the whole block drawn beforehand from the
simulation's ``numpy.random.Generator``: the same numbers in the same order as one draw of
twelve per step. The arena comes in as arrays (:func:`arena_arrays`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from drone_link.control.attitude_controller import rotor_command
from drone_link.estimation.onboard import I_GYRO, I_PITCH, I_ROLL, imu_update
from drone_link.sim.arena import Arena
from drone_link.sim.dynamics import rk4_step_into
from drone_link.sim.imu import imu_sample_into
from drone_link.vehicle.airframe import KC_G

MOTORS_OFF, MOTORS_IDLE, MOTORS_CONTROL = 0, 1, 2
"""Motor modes of :func:`run_steps`."""


def arena_arrays(arena: Arena) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(room_min_W, room_max_W, boxes)`` [m]: the room's corners (3,) and per box its centre
    and half size (n, 6), for :func:`clearance`."""
    boxes = np.array(
        [[*b.center_m, *(0.5 * np.asarray(b.size_m))] for b in arena.boxes], dtype=float
    ).reshape(-1, 6)
    return (
        np.asarray(arena.room.min_m, dtype=float),
        np.asarray(arena.room.max_m, dtype=float),
        boxes,
    )


@numba.njit(cache=True)
def clearance(
    lo: np.ndarray, hi: np.ndarray, boxes: np.ndarray, px: float, py: float, pz: float
) -> float:
    """Distance [m] from ``p_W`` to the nearest wall, the ceiling or a box (the floor is
    excluded); negative inside an obstacle. Arena arrays of :func:`arena_arrays`."""
    d = min(px - lo[0], hi[0] - px, py - lo[1], hi[1] - py, hi[2] - pz)
    for b in range(boxes.shape[0]):
        qx = abs(px - boxes[b, 0]) - boxes[b, 3]
        qy = abs(py - boxes[b, 1]) - boxes[b, 4]
        qz = abs(pz - boxes[b, 2]) - boxes[b, 5]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        d = min(d, math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, qy, qz), 0.0))
    return d


@numba.njit(cache=True)
def push_out(
    x: np.ndarray, lo: np.ndarray, hi: np.ndarray, boxes: np.ndarray, radius_m: float
) -> None:
    """Move the body sphere (``radius_m``) of the state vector ``x`` out of a wall, the ceiling
    or a box along the surface normal and remove the velocity into the surface, in place:
    contact, no pass-through."""
    h = 1e-4
    px, py, pz = x[0], x[1], x[2]
    nx = clearance(lo, hi, boxes, px + h, py, pz) - clearance(lo, hi, boxes, px - h, py, pz)
    ny = clearance(lo, hi, boxes, px, py + h, pz) - clearance(lo, hi, boxes, px, py - h, pz)
    nz = clearance(lo, hi, boxes, px, py, pz + h) - clearance(lo, hi, boxes, px, py, pz - h)
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    if norm == 0.0:
        return
    nx, ny, nz = nx / norm, ny / norm, nz / norm
    depth = radius_m - clearance(lo, hi, boxes, px, py, pz)
    x[0], x[1], x[2] = px + depth * nx, py + depth * ny, pz + depth * nz
    inward = x[3] * nx + x[4] * ny + x[5] * nz
    if inward < 0.0:
        x[3] -= inward * nx
        x[4] -= inward * ny
        x[5] -= inward * nz


@numba.njit(cache=True)
def run_steps(
    n0: int,
    n_steps: int,
    dt: float,
    x: np.ndarray,
    a_W: np.ndarray,
    work: np.ndarray,
    motors: int,
    setpoint: np.ndarray,
    idle_speed: float,
    rotor_cmd: np.ndarray,
    ac: np.ndarray,
    c: np.ndarray,
    imu_bias: np.ndarray,
    ic: np.ndarray,
    noise: np.ndarray,
    imu_out: np.ndarray,
    room_lo: np.ndarray,
    room_hi: np.ndarray,
    boxes: np.ndarray,
    radius_m: float,
    est: np.ndarray,
    est_constants: np.ndarray,
    est_attitude: np.ndarray,
    est_gyro: np.ndarray,
    est_fusion: np.ndarray,
    est_history: np.ndarray,
) -> tuple[float, bool, bool]:
    """Physics steps ``n0 + 1 … n0 + n_steps`` (step k ends at ``k dt`` [s]) on the state
    vector ``x`` and its mean acceleration ``a_W``, in place: rotor command (``motors``: off,
    idle at ``idle_speed``, or :func:`rotor_command` of ``setpoint`` on the estimate),
    dynamics, IMU (``noise`` (n_steps, 12) standard normals; the last sample left in
    ``imu_out``), estimator, contact. Returns the smallest clearance minus ``radius_m`` [m],
    whether any step touched and whether the last one did."""
    min_clear = math.inf
    touched = False
    touching = False
    inv_dt = 1.0 / dt
    for j in range(n_steps):
        if motors == MOTORS_CONTROL:
            rotor_command(
                ac,
                c,
                setpoint,
                est[I_ROLL],
                est[I_PITCH],
                est[I_GYRO],
                est[I_GYRO + 1],
                est[I_GYRO + 2],
                rotor_cmd,
            )
        elif motors == MOTORS_IDLE:
            rotor_cmd[:] = idle_speed
        else:
            rotor_cmd[:] = 0.0
        v0, v1, v2 = x[3], x[4], x[5]
        rk4_step_into(x, rotor_cmd, dt, c, work)
        a_W[0], a_W[1], a_W[2] = (x[3] - v0) * inv_dt, (x[4] - v1) * inv_dt, (x[5] - v2) * inv_dt
        t = (n0 + j + 1) * dt
        imu_sample_into(x, a_W, imu_bias, noise[j], dt, ic, c[KC_G], imu_out)
        imu_update(
            est,
            est_constants,
            est_attitude,
            est_gyro,
            est_fusion,
            est_history,
            t,
            imu_out[0],
            imu_out[1],
            imu_out[2],
            imu_out[3],
            imu_out[4],
            imu_out[5],
        )
        gap = clearance(room_lo, room_hi, boxes, x[0], x[1], x[2]) - radius_m
        min_clear = min(min_clear, gap)
        touching = gap <= 0.0
        touched |= touching
        if gap < 0.0:
            push_out(x, room_lo, room_hi, boxes, radius_m)
    return min_clear, touched, touching
