"""Closed-loop runs of one environment: model + controller stepped together, compiled.

Each ``run_*`` advances ``n`` fixed steps of ``dt`` — control update, then one RK4 step
of the model with the commands held (zero-order hold) — and returns the final state and
controller state plus the history: when ``record`` is true one row per step, each the
state *before* the step (time 0 is the initial state) with the commands applied in it;
otherwise a single row, the last step's. Rows are ``[state..., actuator commands...,
debug...]``.
The vehicle loop calls these in chunks between telemetry events; ``amsim paper`` calls
them once per Table 5 run.
"""

import numpy as np
from numba import njit

from amsim.control import drive as drive_ctl
from amsim.control import fly as fly_ctl
from amsim.control import sail as sail_ctl
from amsim.physics import air, ground, water
from amsim.physics import state as ix
from amsim.physics.frames import R_BE

FLY_COLUMNS = air.N_STATE + 4 + fly_ctl.N_DEBUG
DRIVE_COLUMNS = ground.N_STATE + 2 + drive_ctl.N_DEBUG
SAIL_COLUMNS = water.N_STATE + 2 + sail_ctl.N_DEBUG
# places in the 16-vector (module-level ints: numba freezes them as constants)
_D, _ROLL, _PITCH, _YAW, _U, _W, _R = ix.D, ix.ROLL, ix.PITCH, ix.YAW, ix.U, ix.W, ix.R


@njit(cache=True)
def run_fly(x, target, ctrl, wind_ned, k, lim, ap, dt, n, record, floor_d=np.inf, armed=True):
    """Flying: :func:`amsim.control.fly.control` + :func:`amsim.physics.air.step`.

    ``floor_d`` is the surface below (NED down, m): the robot rests on it and never goes
    through it (contact zeroes the velocity into the surface and levels the body).
    Disarmed, the rotors are commanded to 0. Returns ``(x, ctrl, hist, touchdown_speed)``
    where ``touchdown_speed`` is the largest downward speed at contact (m/s, 0 if none).
    The controller sees the true state (the paper's assumption); see :func:`run_fly_estimated`.
    """
    return run_fly_estimated(x, target, ctrl, wind_ned, k, lim, ap, dt, n, record, floor_d, armed,
                             np.zeros(air.N_STATE))


@njit(cache=True)
def run_fly_estimated(x, target, ctrl, wind_ned, k, lim, ap, dt, n, record, floor_d, armed,
                      x_err):
    """:func:`run_fly` with the controller seeing ``x + x_err``: the estimator's error
    (estimate minus truth, 16), held over the chunk as the vehicle's estimator runs at the
    vehicle update rate."""
    hist = np.empty((n if record else 1, FLY_COLUMNS))
    u = np.zeros(air.N_INPUT)
    u[4:7] = wind_ned
    impact = 0.0
    for i in range(n):
        cmd, ctrl, dbg = fly_ctl.control(x + x_err, target, ctrl, k, lim, ap, dt)
        if not armed:
            cmd[:] = 0.0
        row = i if record else 0
        hist[row, 0:air.N_STATE] = x
        hist[row, air.N_STATE:air.N_STATE + 4] = cmd
        hist[row, air.N_STATE + 4:] = dbg
        u[0:4] = cmd
        x = air.step(x, u, ap, dt)
        if x[_D] >= floor_d:
            vd = R_BE(x[_ROLL], x[_PITCH], x[_YAW])[2, :] @ x[_U:_W + 1]
            if vd > 0.0:
                impact = max(impact, vd)
                x[_ROLL] = 0.0
                x[_PITCH] = 0.0
                x[_U:_R + 1] = 0.0
            x[_D] = floor_d
    return x, ctrl, hist, impact


@njit(cache=True)
def run_drive(x, target, ctrl, k, lim, gp, dt, n, record):
    """Driving: :func:`amsim.control.drive.control` + :func:`amsim.physics.ground.step`."""
    return run_drive_estimated(x, target, ctrl, k, lim, gp, dt, n, record, np.zeros(ground.N_STATE))


@njit(cache=True)
def run_drive_estimated(x, target, ctrl, k, lim, gp, dt, n, record, x_err):
    """:func:`run_drive` with the controller seeing ``x + x_err`` (``n, e, psi`` error)."""
    hist = np.empty((n if record else 1, DRIVE_COLUMNS))
    for i in range(n):
        wheels, ctrl, dbg = drive_ctl.control(x + x_err, target, ctrl, k, lim, gp, dt)
        row = i if record else 0
        hist[row, 0:3] = x
        hist[row, 3:5] = wheels
        hist[row, 5:] = dbg
        x = ground.step(x, wheels, gp, dt)
    return x, ctrl, hist


@njit(cache=True)
def run_sail(x, target, ctrl, disturbance, k, lim, wp, m, Iz, dt, n, record):
    """Sailing: :func:`amsim.control.sail.control` + :func:`amsim.physics.water.step`.

    ``disturbance`` (5): ``[current_n, current_e, tau_x, tau_y, tau_n]``.
    """
    return run_sail_estimated(x, target, ctrl, disturbance, k, lim, wp, m, Iz, dt, n, record,
                              np.zeros(water.N_STATE))


@njit(cache=True)
def run_sail_estimated(x, target, ctrl, disturbance, k, lim, wp, m, Iz, dt, n, record, x_err):
    """:func:`run_sail` with the controller seeing ``x + x_err`` (``n, e, psi, u, v, r``)."""
    hist = np.empty((n if record else 1, SAIL_COLUMNS))
    u = np.zeros(water.N_INPUT)
    u[2:7] = disturbance
    for i in range(n):
        pumps, ctrl, dbg = sail_ctl.control(x + x_err, target, ctrl, k, lim, wp, dt)
        row = i if record else 0
        hist[row, 0:6] = x
        hist[row, 6:8] = pumps
        hist[row, 8:] = dbg
        u[0:2] = pumps
        x = water.step(x, u, wp, m, Iz, dt)
    return x, ctrl, hist
