"""Driving: the differential-drive rover (eq. 15–18).

State ``x`` (3): ``[n, e, psi]`` — NED position (m) and heading (rad); the robot stays
level on the surface (phi = theta = 0, v = w = 0, eq. 15).

Input ``u`` (2): ``[omega_l, omega_r]`` — rear-left (E) and rear-right (F) wheel speeds
(rad/s), already limited to ``|omega| <= wheel_speed_max`` by the caller.
"""

import math

import numpy as np
from numba import njit

from amsim.physics.rk4 import combine

N_STATE = 3
N_INPUT = 2


@njit(cache=True)
def body_velocity(omega_l, omega_r, p):
    """Wheel speeds -> ``(u, r)``: forward speed (m/s, eq. 16), yaw rate (rad/s, eq. 17)."""
    R, L = p.wheel_radius_m, p.track_m
    return R * (omega_l + omega_r) / 2.0, R / L * (omega_l - omega_r)


@njit(cache=True)
def wheel_speeds(u_m_s, r_rad_s, p):
    """``(u, r)`` wanted -> ``(omega_l, omega_r)``, eq. 16–17 inverted, each clipped."""
    R, L, lim = p.wheel_radius_m, p.track_m, p.wheel_speed_max_rad_s
    common = u_m_s / R
    diff = L * r_rad_s / (2.0 * R)
    wl = min(max(common + diff, -lim), lim)
    wr = min(max(common - diff, -lim), lim)
    return wl, wr


@njit(cache=True)
def derivatives(t, x, u, p):
    """``xdot = f(t, x, u, p)`` of the rover (eq. 18)."""
    ub, r = body_velocity(u[0], u[1], p)
    xdot = np.empty(N_STATE)
    xdot[0] = ub * math.cos(x[2])
    xdot[1] = ub * math.sin(x[2])
    xdot[2] = r
    return xdot


@njit(cache=True)
def step(x, u, p, dt):
    """One RK4 step of :func:`derivatives`; returns the new state."""
    k1 = derivatives(0.0, x, u, p)
    k2 = derivatives(0.0, x + 0.5 * dt * k1, u, p)
    k3 = derivatives(0.0, x + 0.5 * dt * k2, u, p)
    k4 = derivatives(0.0, x + dt * k3, u, p)
    return combine(x, k1, k2, k3, k4, dt)
