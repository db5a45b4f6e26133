"""One servo cycle of the haptic loop as one compiled call (numba, no allocation).

:func:`mock_cycle` runs a whole cycle on the mock device: the scripted hand (when one runs),
the mock's integration to ``t`` (:func:`haptics.mock.advance_into`), then :func:`_core`: the
dead-man bit, eq. 6–10 (:func:`station.teleop.mapping.command_xyz`), the 100 Hz command grid,
the force cue with its flight-mode and telemetry gating (:func:`station.teleop.force_cue.cue_into`),
the passivity layer on its mismatch term (:func:`station.teleop.passivity.passive_step`), the
loop's saturation, and the device's limit and ramp-in (:func:`haptics.force_shaping.shape_into`),
writing the force to the mock and the whole cycle into one row (``ROW_*``).
:func:`device_cycle` is :func:`_core` for a device behind an SDK (the omega.6): the caller
puts the reading into the row and sends the returned force through
:meth:`~haptics.device.HapticDevice.set_force`, so the SDK's calls stay in Python.

The arrays (float64):

* ``row`` (``ROW_*``, :data:`ROW_SIZE`): t [s], p [m, D], ṗ [m/s, D], force sent [N, D],
  buttons, the command (v*_des in H [m/s], ψ̇* [rad/s]), sent (1.0 when due on the command
  grid), dead-man, the cue's terms (:data:`station.teleop.force_cue.CUE_SIZE` from
  :data:`ROW_CUE`);
* ``prm`` (``PRM_*``): the loop's configuration (:func:`loop_params`);
* ``st`` (``ST_*``): what the loop knows between cycles: ĉ, whether the estimate may drive the
  cue, its arrival time, whether the vehicle flies under the operator's command, the next
  command time, the previous cycle's time, the scripted hand's start (NaN: none).

numba caches each kernel by the file of its top function only, with the kernels it calls
compiled in: after editing one of those (mapping, cue, passivity, force shaping, mock,
scripted hand), delete ``station/teleop/__pycache__/cycle_kernel*.nb?``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from haptics.force_shaping import SHAPER_F, saturate_xyz, shape_into
from haptics.mock import MOCK_BUTTONS, MOCK_F, MOCK_P, MOCK_V, advance_into
from haptics.scripted_hand import apply_into
from station.teleop.force_cue import CUE_DAMPING, CUE_MISMATCH, CUE_SIZE, CUE_TOTAL, cue_into
from station.teleop.mapping import command_xyz
from station.teleop.passivity import passive_step

ROW_T, ROW_P, ROW_V, ROW_F, ROW_BUTTONS, ROW_CMD, ROW_SENT, ROW_DEADMAN = 0, 1, 4, 7, 10, 11, 15, 16
ROW_CUE = 17
ROW_SIZE = ROW_CUE + CUE_SIZE

PRM_MAPPING, PRM_COS, PRM_SIN, PRM_ALPHA_KNOWN, PRM_GAINS = 0, 6, 7, 8, 9
PRM_MAX_FORCE, PRM_DEADMAN_BIT, PRM_COMMAND_PERIOD, PRM_DT_NOMINAL, PRM_SIZE = 14, 15, 16, 17, 18
"""``prm``: :meth:`MappingParams.as_tuple` (6), cos α, sin α, 1.0 once α is known, the cue's
gains (:func:`station.teleop.force_cue.cue_gains`, 5), the loop's force limit [N], the
dead-man bit, the command period [s], the nominal cycle [s]."""

ST_EXEC, ST_ESTIMATE_OK, ST_ESTIMATE_T, ST_OPERATED, ST_NEXT_SEND = 0, 4, 5, 6, 7
ST_LAST_T, ST_SCRIPT_T0, ST_SIZE = 8, 9, 10
"""``st``: ĉ (v̂ in H [m/s], yaw rate [rad/s]), 1.0 while the estimate may drive the cue,
its arrival [s, loop clock], 1.0 while the vehicle is under the operator's command (or its
mode unknown), the next command time [s], the previous cycle's time [s] (NaN before the
first), the scripted hand's start [s] (NaN: none)."""

DT_MIN_S, DT_MAX_S = 1e-6, 0.05
"""Bounds of the cycle length the passivity layer integrates over [s]."""


def new_state() -> np.ndarray:
    """A loop state before the first cycle: no estimate, mode unknown, no script."""
    st = np.zeros(ST_SIZE)
    st[ST_ESTIMATE_T] = -math.inf
    st[ST_OPERATED] = 1.0
    st[ST_NEXT_SEND] = -math.inf
    st[ST_LAST_T] = math.nan
    st[ST_SCRIPT_T0] = math.nan
    return st


@numba.njit(cache=True)
def _core(
    t: float, row: np.ndarray, prm: np.ndarray, st: np.ndarray, passive: np.ndarray
) -> tuple[float, float, float]:
    """The cycle from the reading in ``row`` (p, ṗ, buttons): command, cue, passivity and the
    loop's saturation into ``row``; returns the force to send [N, D] (before the device's
    limit and ramp)."""
    row[ROW_T] = t
    deadman = (int(row[ROW_BUTTONS]) >> int(prm[PRM_DEADMAN_BIT])) & 1 == 1
    alpha_known = prm[PRM_ALPHA_KNOWN] != 0.0
    cos_a, sin_a = prm[PRM_COS], prm[PRM_SIN]
    k_v, k_psi = prm[PRM_MAPPING], prm[PRM_MAPPING + 1]
    vx = vy = vz = r = 0.0
    if deadman and alpha_known:
        vx, vy, vz, r = command_xyz(
            row[ROW_P],
            row[ROW_P + 1],
            row[ROW_P + 2],
            cos_a,
            sin_a,
            k_v,
            k_psi,
            prm[PRM_MAPPING + 2],
            prm[PRM_MAPPING + 3],
            prm[PRM_MAPPING + 4],
            prm[PRM_MAPPING + 5],
        )
    row[ROW_CMD], row[ROW_CMD + 1], row[ROW_CMD + 2], row[ROW_CMD + 3] = vx, vy, vz, r
    sent = t >= st[ST_NEXT_SEND]
    if sent:
        st[ST_NEXT_SEND] = max(st[ST_NEXT_SEND] + prm[PRM_COMMAND_PERIOD], t)
    row[ROW_SENT] = 1.0 if sent else 0.0
    row[ROW_DEADMAN] = 1.0 if deadman else 0.0
    if not alpha_known:  # the drone has not described its camera: no cue
        row[ROW_CUE : ROW_CUE + CUE_SIZE] = 0.0
    else:
        gated_on = deadman and st[ST_OPERATED] != 0.0 and st[ST_ESTIMATE_OK] != 0.0
        v = row[ROW_V : ROW_V + 3]
        cue_into(
            row,
            ROW_CUE,
            row[ROW_P : ROW_P + 3],
            v,
            row[ROW_CMD : ROW_CMD + 4],
            st[ST_EXEC : ST_EXEC + 4],
            gated_on,
            t - st[ST_ESTIMATE_T],
            cos_a,
            sin_a,
            k_v,
            k_psi,
            prm[PRM_GAINS : PRM_GAINS + 5],
        )
        last = st[ST_LAST_T]
        dt = prm[PRM_DT_NOMINAL] if math.isnan(last) else t - last
        dt = min(max(dt, DT_MIN_S), DT_MAX_S)
        damper_W = -prm[PRM_GAINS + 1] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        m = ROW_CUE + CUE_MISMATCH
        mx, my, mz = passive_step(
            passive, row[m], row[m + 1], row[m + 2], v[0], v[1], v[2], dt, damper_W
        )
        row[m], row[m + 1], row[m + 2] = mx, my, mz
        c, d, total = ROW_CUE, ROW_CUE + CUE_DAMPING, ROW_CUE + CUE_TOTAL
        for k in range(3):
            row[total + k] = row[c + k] + row[d + k] + row[m + k]
    st[ST_LAST_T] = t
    f = ROW_CUE + CUE_TOTAL
    return saturate_xyz(row[f], row[f + 1], row[f + 2], prm[PRM_MAX_FORCE])


@numba.njit(cache=True)
def device_cycle(
    t: float, row: np.ndarray, prm: np.ndarray, st: np.ndarray, passive: np.ndarray
) -> tuple[float, float, float]:
    """One cycle from the reading the caller put into ``row`` (``ROW_P``, ``ROW_V``,
    ``ROW_BUTTONS``); returns the force to send [N, D] through the device's shaper."""
    return _core(t, row, prm, st, passive)


@numba.njit(cache=True)
def mock_cycle(
    t: float,
    row: np.ndarray,
    prm: np.ndarray,
    st: np.ndarray,
    passive: np.ndarray,
    shaper: np.ndarray,
    x: np.ndarray,
    mock_par: np.ndarray,
    times: np.ndarray,
    points: np.ndarray,
    buttons: np.ndarray,
    grips: np.ndarray,
    linear: bool,
) -> bool:
    """One whole cycle on the mock (state ``x``, parameters ``mock_par``, force shaper
    ``shaper``) with the scripted hand's arrays (empty: none); True when the command is due."""
    t0 = st[ST_SCRIPT_T0]
    if times.size > 0 and not math.isnan(t0):
        apply_into(x, times, points, buttons, grips, linear, t - t0)
    advance_into(x, mock_par, t)
    for k in range(3):
        row[ROW_P + k] = x[MOCK_P + k]
        row[ROW_V + k] = x[MOCK_V + k]
    row[ROW_BUTTONS] = x[MOCK_BUTTONS]
    fx, fy, fz = _core(t, row, prm, st, passive)
    shape_into(shaper, fx, fy, fz, t)
    for k in range(3):
        x[MOCK_F + k] = row[ROW_F + k] = shaper[SHAPER_F + k]
    return row[ROW_SENT] != 0.0
