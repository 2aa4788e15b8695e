"""Closed-loop runs of one environment: model + controller stepped together, compiled.

Each ``run_*`` advances ``n`` fixed steps of ``dt`` — control update, then one RK4 step
of the model with the commands held (zero-order hold) — and returns the final state and
controller state plus the history: when ``record`` is true one row per step, each the
state *before* the step (time 0 is the initial state) with the commands applied in it;
otherwise a single row, the last step's. Rows are ``[state..., actuator commands...,
debug...]``.
The vehicle loop calls these in chunks between telemetry events; ``amsim paper`` calls
them once per Table 5 run.

The compiled loops themselves (``fly_loop``, ``drive_loop``, ``sail_loop``) take the
parameters as float64 arrays built once per set of parameters (each module's
``params_array``), write the new state and controller state into the caller's arrays and
the history into the caller's ``hist``, and allocate nothing: the plant calls them through
their compiled entry points every control period with arrays it owns (:mod:`amsim.plant`).
The ``run_*`` functions are their allocating front ends.
"""

import math

import numpy as np
from numba import njit

from amsim.control import drive as drive_ctl
from amsim.control import fly as fly_ctl
from amsim.control import sail as sail_ctl
from amsim.physics import air, ground, water
from amsim.physics import state as ix
from amsim.physics.exact import dot

FLY_COLUMNS = air.N_STATE + 4 + fly_ctl.N_DEBUG
DRIVE_COLUMNS = ground.N_STATE + 2 + drive_ctl.N_DEBUG
SAIL_COLUMNS = water.N_STATE + 2 + sail_ctl.N_DEBUG
# a loop's work array: the four RK4 stages, the stage state, the estimate; a surface
# period's (sail_period, drive_period) also the model's state, its error and the target
WORK_ROWS = 9
# places in the 16-vector (module-level ints: numba freezes them as constants)
NO_ROTOR_FAULT = np.array([1.0, 1.0, 1.0, 1.0, -1.0, -1.0, -1.0, -1.0])  # healthy rotors
NO_PAIR_FAULT = np.array([1.0, 1.0, -1.0, -1.0])  # healthy wheels or pumps
_N, _E, _D, _ROLL, _PITCH, _YAW = ix.N, ix.E, ix.D, ix.ROLL, ix.PITCH, ix.YAW
_U, _V, _W, _R = ix.U, ix.V, ix.W, ix.R
_WATER, _GROUND = ix.WATER_STATE, ix.GROUND_STATE  # the surface models' places in the 16-vector


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


@njit(cache=True)
def fly_loop(x, x_out, target, ctrl, wind_ned, P, K, dt, n, floor_d, armed, x_err, rotor_fault,
             hist, record, work):
    """``n`` steps of :func:`amsim.control.fly.control_into` + :func:`amsim.physics.air.step_into`
    from ``x`` into ``x_out``, ``ctrl`` updated in place, rows into ``hist``; ``P``, ``K``
    the airframe's and the loops' parameter arrays, ``work`` (``WORK_ROWS`` x 16). Returns
    the touchdown speed (see :func:`run_fly_estimated`)."""
    xe = work[5]
    for j in range(air.N_STATE):
        x_out[j] = x[j]
    wn, we, wd = wind_ned[0], wind_ned[1], wind_ned[2]
    impact = 0.0
    for i in range(n):
        for j in range(air.N_STATE):
            xe[j] = x_out[j] + x_err[j]
        c0, c1, c2, c3, f0, f1, f2, f3, f4, f5, f6, f7 = fly_ctl.control_into(xe, target, ctrl, K,
                                                                              P, dt)
        if not armed:
            c0 = c1 = c2 = c3 = 0.0
        c0 = rotor_fault[4] if rotor_fault[4] >= 0.0 else c0 * rotor_fault[0]
        c1 = rotor_fault[5] if rotor_fault[5] >= 0.0 else c1 * rotor_fault[1]
        c2 = rotor_fault[6] if rotor_fault[6] >= 0.0 else c2 * rotor_fault[2]
        c3 = rotor_fault[7] if rotor_fault[7] >= 0.0 else c3 * rotor_fault[3]
        row = hist[i if record else 0]
        for j in range(air.N_STATE):
            row[j] = x_out[j]
        row[16], row[17], row[18], row[19] = c0, c1, c2, c3
        row[20], row[21], row[22], row[23] = f0, f1, f2, f3
        row[24], row[25], row[26], row[27] = f4, f5, f6, f7
        air.step_into(x_out, x_out, c0, c1, c2, c3, wn, we, wd, P, dt, work)
        if x_out[_D] >= floor_d:
            phi, theta = x_out[_ROLL], x_out[_PITCH]
            ct = math.cos(theta)
            # the third row of R_BE (eq. 3) times the body velocity: the NED down speed
            vd = dot(-math.sin(theta), math.sin(phi) * ct, math.cos(phi) * ct, x_out[_U],
                     x_out[_V], x_out[_W])
            if vd > 0.0:
                impact = max(impact, vd)
                x_out[_ROLL] = 0.0
                x_out[_PITCH] = 0.0
                for j in range(_U, _R + 1):
                    x_out[j] = 0.0
            x_out[_D] = floor_d
    return impact


def run_fly(x, target, ctrl, wind_ned, k, lim, ap, dt, n, record, floor_d=np.inf, armed=True):
    """Flying: :func:`amsim.control.fly.control` + :func:`amsim.physics.air.step`.

    ``floor_d`` is the surface below (NED down, m): the robot rests on it and never goes
    through it (contact zeroes the velocity into the surface and levels the body).
    Disarmed, the rotors are commanded to 0. Returns ``(x, ctrl, hist, touchdown_speed)``
    where ``touchdown_speed`` is the largest downward speed at contact (m/s, 0 if none).
    The controller sees the true state (the paper's assumption); see :func:`run_fly_estimated`.
    """
    return run_fly_estimated(x, target, ctrl, wind_ned, k, lim, ap, dt, n, record, floor_d, armed,
                             np.zeros(air.N_STATE), NO_ROTOR_FAULT)


def run_fly_estimated(x, target, ctrl, wind_ned, k, lim, ap, dt, n, record, floor_d, armed,
                      x_err, rotor_fault):
    """:func:`run_fly` with the controller seeing ``x + x_err``: the estimator's error
    (estimate minus truth, 16), held over the chunk as the vehicle's estimator runs at the
    vehicle update rate. ``rotor_fault`` (8): per rotor A-D the scale of its commanded speed
    ``[0:4]`` (0 a dead rotor, 1 healthy) and a speed it is stuck at ``[4:8]`` (rad/s, < 0
    none): injected failures (:mod:`amsim.failures`); the rotor model sees what the motor does."""
    x_out, ctrl_out = np.empty(air.N_STATE), np.array(ctrl, dtype=np.float64)
    hist = np.empty((n if record else 1, FLY_COLUMNS))
    impact = fly_loop(_f64(x), x_out, _f64(target), ctrl_out, _f64(wind_ned),
                      air.params_array(ap), fly_ctl.params_array(k, lim), float(dt), int(n),
                      float(floor_d), bool(armed), _f64(x_err), _f64(rotor_fault), hist,
                      bool(record), np.empty((WORK_ROWS, air.N_STATE)))
    return x_out, ctrl_out, hist, impact


@njit(cache=True)
def drive_loop(x, target, ctrl, K, G, dt, n, x_err, wheel_fault, hist, record, work):
    """``n`` steps of :func:`amsim.control.drive.control_into` + :func:`amsim.physics.ground.step_into`,
    ``x`` (3) and ``ctrl`` updated in place, rows into ``hist``; ``work`` (``WORK_ROWS`` x 3)."""
    xe = work[5]
    for i in range(n):
        for j in range(ground.N_STATE):
            xe[j] = x[j] + x_err[j]
        wl, wr, d0, d1, d2 = drive_ctl.control_into(xe, target, ctrl, K, G, dt)
        wl = wheel_fault[2] if wheel_fault[2] >= 0.0 else wl * wheel_fault[0]
        wr = wheel_fault[3] if wheel_fault[3] >= 0.0 else wr * wheel_fault[1]
        row = hist[i if record else 0]
        row[0], row[1], row[2] = x[0], x[1], x[2]
        row[3], row[4] = wl, wr
        row[5], row[6], row[7] = d0, d1, d2
        ground.step_into(x, x, wl, wr, G, dt, work)


def run_drive(x, target, ctrl, k, lim, gp, dt, n, record):
    """Driving: :func:`amsim.control.drive.control` + :func:`amsim.physics.ground.step`."""
    return run_drive_estimated(x, target, ctrl, k, lim, gp, dt, n, record, np.zeros(ground.N_STATE),
                               NO_PAIR_FAULT)


def run_drive_estimated(x, target, ctrl, k, lim, gp, dt, n, record, x_err, wheel_fault):
    """:func:`run_drive` with the controller seeing ``x + x_err`` (``n, e, psi`` error);
    ``wheel_fault`` (4): wheels E, F's scales ``[0:2]`` and stuck commands ``[2:4]`` (< 0 none)."""
    x_out, ctrl_out = np.array(x, dtype=np.float64), np.array(ctrl, dtype=np.float64)
    hist = np.empty((n if record else 1, DRIVE_COLUMNS))
    drive_loop(x_out, _f64(target), ctrl_out, drive_ctl.params_array(k, lim),
               ground.params_array(gp), float(dt), int(n), _f64(x_err), _f64(wheel_fault), hist,
               bool(record), np.empty((WORK_ROWS, ground.N_STATE)))
    return x_out, ctrl_out, hist


@njit(cache=True)
def sail_loop(x, target, ctrl, disturbance, K, W, dt, n, x_err, pump_fault, hist, record, work):
    """``n`` steps of :func:`amsim.control.sail.control_into` + :func:`amsim.physics.water.step_into`,
    ``x`` (6) and ``ctrl`` updated in place, rows into ``hist``; ``work`` (``WORK_ROWS`` x 6)."""
    xe = work[5]
    cn, ce = disturbance[0], disturbance[1]
    tx, ty, tn = disturbance[2], disturbance[3], disturbance[4]
    for i in range(n):
        for j in range(water.N_STATE):
            xe[j] = x[j] + x_err[j]
        fp, fs, d0, d1, d2, d3 = sail_ctl.control_into(xe, target, ctrl, K, dt)
        fp = pump_fault[2] if pump_fault[2] >= 0.0 else fp * pump_fault[0]
        fs = pump_fault[3] if pump_fault[3] >= 0.0 else fs * pump_fault[1]
        row = hist[i if record else 0]
        for j in range(water.N_STATE):
            row[j] = x[j]
        row[6], row[7] = fp, fs
        row[8], row[9], row[10], row[11] = d0, d1, d2, d3
        water.step_into(x, x, fp, fs, cn, ce, tx, ty, tn, W, dt, work)


def run_sail(x, target, ctrl, disturbance, k, lim, wp, m, Iz, dt, n, record):
    """Sailing: :func:`amsim.control.sail.control` + :func:`amsim.physics.water.step`.

    ``disturbance`` (5): ``[current_n, current_e, tau_x, tau_y, tau_n]``.
    """
    return run_sail_estimated(x, target, ctrl, disturbance, k, lim, wp, m, Iz, dt, n, record,
                              np.zeros(water.N_STATE), NO_PAIR_FAULT)


def run_sail_estimated(x, target, ctrl, disturbance, k, lim, wp, m, Iz, dt, n, record, x_err,
                       pump_fault):
    """:func:`run_sail` with the controller seeing ``x + x_err`` (``n, e, psi, u, v, r``);
    ``pump_fault`` (4): pumps G, H's scales and stuck commands, as ``wheel_fault``."""
    x_out, ctrl_out = np.array(x, dtype=np.float64), np.array(ctrl, dtype=np.float64)
    hist = np.empty((n if record else 1, SAIL_COLUMNS))
    sail_loop(x_out, _f64(target), ctrl_out, _f64(disturbance), sail_ctl.params_array(k, lim, wp),
              water.params_array(wp, m, Iz), float(dt), int(n), _f64(x_err), _f64(pump_fault),
              hist, bool(record), np.empty((WORK_ROWS, water.N_STATE)))
    return x_out, ctrl_out, hist


# ------------------------------------------------------------ the plant's surface periods


@njit(cache=True)
def _model_state(x16, estimate, places, x_out, err_out):
    """A surface model's state (``places`` of the 16-vector) and the estimator's error
    there (estimate minus truth, the heading wrapped to [-pi, pi) as
    :meth:`amsim.plant.Plant.estimate_error` does)."""
    for j in range(len(places)):
        k = places[j]
        x_out[j] = x16[k]
        e = estimate[k] - x16[k]
        if k == _YAW:
            e = (e + math.pi) % (2.0 * math.pi) - math.pi
        err_out[j] = e


@njit(cache=True)
def sail_period(x16, estimate, n_m, e_m, u_max, ctrl, disturbance, K, W, dt, n, pump_fault,
                hist, work):
    """The plant's sailing period: :func:`sail_loop` from the truth ``x16`` toward
    ``(n_m, e_m)`` at up to ``u_max``, the controller seeing ``estimate``; the new
    ``(n, e, psi, u, v, r)`` in ``work[6]``, the last step's row in ``hist[0]``
    (``work``: ``WORK_ROWS`` x 6). ``x16`` itself is untouched (:func:`settle`)."""
    x6, err, target = work[6], work[7], work[8]
    _model_state(x16, estimate, _WATER, x6, err)
    target[0], target[1], target[2] = n_m, e_m, u_max
    sail_loop(x6, target, ctrl, disturbance, K, W, dt, n, err, pump_fault, hist, False, work)


@njit(cache=True)
def drive_period(x16, estimate, n_m, e_m, u_max, ctrl, K, G, dt, n, wheel_fault, hist, work):
    """The plant's driving period, as :func:`sail_period` with :func:`drive_loop`: the new
    ``(n, e, psi)`` in ``work[6]``; returns the body velocities ``(u, r)`` of the last
    step's wheel speeds (eq. 16-17)."""
    x3, err, target = work[6], work[7], work[8]
    _model_state(x16, estimate, _GROUND, x3, err)
    target[0], target[1], target[2] = n_m, e_m, u_max
    drive_loop(x3, target, ctrl, K, G, dt, n, err, wheel_fault, hist, False, work)
    return ground.body_velocity_rl(hist[0, 3], hist[0, 4], G[ground.P_RADIUS], G[ground.P_TRACK])


@njit(cache=True)
def settle(x16, xs, surface_d, u, v, r):
    """Put the truth at the surface model's new ``(n, e, psi)`` (``xs``), on the surface
    there (its height ``surface_d``, NED down), level, still, rotors stopped, with the
    planar velocities ``u, v, r`` (:func:`amsim.plant.contact.settle`)."""
    x16[_N], x16[_E], x16[_YAW] = xs[0], xs[1], xs[2]
    x16[_D] = surface_d
    x16[_ROLL] = 0.0
    x16[_PITCH] = 0.0
    for j in range(_U, x16.shape[0]):
        x16[j] = 0.0
    x16[_U], x16[_V], x16[_R] = u, v, r
