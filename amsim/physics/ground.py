"""Driving: the differential-drive rover (eq. 15–18).

State ``x`` (3): ``[n, e, psi]`` — NED position (m) and heading (rad); the robot stays
level on the surface (phi = theta = 0, v = w = 0, eq. 15).

Input ``u`` (2): ``[omega_l, omega_r]`` — rear-left (E) and rear-right (F) wheel speeds
(rad/s), already limited to ``|omega| <= wheel_speed_max`` by the caller.
"""

import math

import numpy as np
from numba import njit

from amsim.physics.rk4 import combine_into, stage_into

N_STATE = 3
N_INPUT = 2


@njit(cache=True)
def body_velocity(omega_l, omega_r, p):
    """Wheel speeds -> ``(u, r)``: forward speed (m/s, eq. 16), yaw rate (rad/s, eq. 17)."""
    return body_velocity_rl(omega_l, omega_r, p.wheel_radius_m, p.track_m)


@njit(cache=True)
def wheel_speeds(u_m_s, r_rad_s, p):
    """``(u, r)`` wanted -> ``(omega_l, omega_r)``, eq. 16–17 inverted, each clipped."""
    return wheel_speeds_rl(u_m_s, r_rad_s, p.wheel_radius_m, p.track_m, p.wheel_speed_max_rad_s)


@njit(cache=True)
def body_velocity_rl(omega_l, omega_r, R, L):
    """:func:`body_velocity` for the wheel radius ``R`` and track ``L`` (m)."""
    return R * (omega_l + omega_r) / 2.0, R / L * (omega_l - omega_r)


@njit(cache=True)
def wheel_speeds_rl(u_m_s, r_rad_s, R, L, lim):
    """:func:`wheel_speeds` for the wheel radius ``R``, track ``L`` (m), limit ``lim`` (rad/s)."""
    common = u_m_s / R
    diff = L * r_rad_s / (2.0 * R)
    wl = min(max(common + diff, -lim), lim)
    wr = min(max(common - diff, -lim), lim)
    return wl, wr


# The parameter array the compiled code takes (:func:`params_array`): these fields of
# GroundParams.
PARAMS = ("wheel_radius_m", "track_m", "wheel_speed_max_rad_s")
P_RADIUS, P_TRACK, P_SPEED_MAX = range(len(PARAMS))


def params_array(p) -> np.ndarray:
    """The rover's parameters (GroundParams or its kernel tuple) as the float64 array of
    :data:`PARAMS` the compiled functions read."""
    return np.array([float(getattr(p, name)) for name in PARAMS])


@njit(cache=True)
def step_into(x_out, x, omega_l, omega_r, G, dt, work):
    """One RK4 step of the rover (eq. 18, :func:`derivatives`) from ``x`` into ``x_out``
    (may be ``x``); ``work`` (5 x 3) holds the stages."""
    ub, r = body_velocity_rl(omega_l, omega_r, G[P_RADIUS], G[P_TRACK])
    xs = work[4]
    h = 0.5 * dt
    _velocities_into(work[0], x, ub, r)
    stage_into(xs, x, work[0], h)
    _velocities_into(work[1], xs, ub, r)
    stage_into(xs, x, work[1], h)
    _velocities_into(work[2], xs, ub, r)
    stage_into(xs, x, work[2], dt)
    _velocities_into(work[3], xs, ub, r)
    combine_into(x_out, x, work, dt)


@njit(cache=True)
def _velocities_into(xdot, x, ub, r):
    """Eq. 18 into ``xdot`` for the body velocities ``ub``, ``r`` (:func:`derivatives`)."""
    xdot[0] = ub * math.cos(x[2])
    xdot[1] = ub * math.sin(x[2])
    xdot[2] = r


@njit(cache=True)
def derivatives(t, x, u, p):
    """``xdot = f(t, x, u, p)`` of the rover (eq. 18)."""
    ub, r = body_velocity(u[0], u[1], p)
    xdot = np.empty(N_STATE)
    _velocities_into(xdot, x, ub, r)
    return xdot


def step(x, u, p, dt):
    """One RK4 step of :func:`derivatives`; returns the new state."""
    out = np.empty(N_STATE)
    u = np.asarray(u, dtype=float)
    step_into(out, np.ascontiguousarray(x, dtype=float), float(u[0]), float(u[1]),
              params_array(p), float(dt), np.empty((5, N_STATE)))
    return out
