"""Flying: the quadrotor as a 6-DOF rigid body driven by four rotors (eq. 5–14).

State ``x`` (16): ``[n, e, d, phi, theta, psi, u, v, w, p, q, r, Om_A, Om_B, Om_C, Om_D]``
— NED position (m), ZYX Euler angles (rad), FRD body velocity (m/s), body rates (rad/s),
rotor speeds (rad/s).

Input ``u`` (7): ``[Om_A_cmd, Om_B_cmd, Om_C_cmd, Om_D_cmd, wind_n, wind_e, wind_d]`` —
rotor speed commands (rad/s) that the rotors follow with a first-order lag, and the air's
velocity in NED (m/s) for the drag term.

Rotor layout, read off eq. 13 (and Table 1): A front-left, B front-right, C rear-right,
D rear-left. The ``-d, +d, -d, +d`` yaw row means the drag torque of A and C on the body
is negative, so A and C spin about +z_B and B and D about -z_B.
"""

import math

import numpy as np
from numba import njit

from amsim.physics.frames import R_BE, J_euler
from amsim.physics.rk4 import combine

N_STATE = 16
N_INPUT = 7


@njit(cache=True)
def mixer(Om2, p):
    """Rotor speeds squared -> ``(F_T, M_actx, M_acty, M_actz)`` (eq. 13)."""
    b, d, bl = p.b_N_s2, p.d_N_m_s2, p.b_N_s2 * p.arm_m
    a, bb, c, dd = Om2[0], Om2[1], Om2[2], Om2[3]
    out = np.empty(4)
    out[0] = b * (a + bb + c + dd)
    out[1] = bl * (a - bb - c + dd)
    out[2] = bl * (a + bb - c - dd)
    out[3] = d * (-a + bb - c + dd)
    return out


@njit(cache=True)
def mixer_inverse(wrench, p):
    """``(F_T, M_x, M_y, M_z)`` wanted -> rotor speeds (rad/s), eq. 13 inverted.

    Each rotor's squared speed is clipped to what the motor can do,
    ``[Om_min^2, Om_max^2]``, so an unreachable wrench gives the nearest the rotors give.
    """
    F, Mx, My, Mz = wrench[0], wrench[1], wrench[2], wrench[3]
    kf = F / (4.0 * p.b_N_s2)
    kl = 1.0 / (4.0 * p.b_N_s2 * p.arm_m)
    kd = 1.0 / (4.0 * p.d_N_m_s2)
    Om2 = np.empty(4)
    Om2[0] = kf + kl * Mx + kl * My - kd * Mz
    Om2[1] = kf - kl * Mx + kl * My + kd * Mz
    Om2[2] = kf - kl * Mx - kl * My - kd * Mz
    Om2[3] = kf + kl * Mx - kl * My + kd * Mz
    lo, hi = p.rotor_speed_min_rad_s ** 2, p.rotor_speed_max_rad_s ** 2
    Om = np.empty(4)
    for i in range(4):
        Om[i] = math.sqrt(min(max(Om2[i], lo), hi))
    return Om


@njit(cache=True)
def hover_rotor_speed(p):
    """Rotor speed at which ``F_T = m g`` (rad/s)."""
    return math.sqrt(p.mass_kg * p.g_m_s2 / (4.0 * p.b_N_s2))


@njit(cache=True)
def derivatives(t, x, u, p):
    """``xdot = f(t, x, u, p)`` of the flying robot (eq. 5, 11–14)."""
    phi, theta, psi = x[3], x[4], x[5]
    ub, vb, wb = x[6], x[7], x[8]
    pr, qr, rr = x[9], x[10], x[11]
    Om = x[12:16]
    m, g = p.mass_kg, p.g_m_s2
    R = R_BE(phi, theta, psi)

    # rotors follow their command with a first-order lag (ESC + motor)
    Om_dot = np.empty(4)
    for i in range(4):
        Om_dot[i] = (u[i] - Om[i]) / p.motor_time_constant_s
    wrench = mixer(Om * Om, p)  # eq. 13
    F_T, Mx, My, Mz = wrench[0], wrench[1], wrench[2], wrench[3]

    # air drag on the air-relative velocity, quadratic per body axis (f_air of eq. 11)
    wind_b = R.T @ u[4:7]
    ar, br, cr = ub - wind_b[0], vb - wind_b[1], wb - wind_b[2]
    k = 0.5 * p.rho_air_kg_m3
    fax = -k * p.drag_area_x_m2 * abs(ar) * ar
    fay = -k * p.drag_area_y_m2 * abs(br) * br
    faz = -k * p.drag_area_z_m2 * abs(cr) * cr

    # propeller gyro effect and inertial counter-torque (M_gC of eq. 10, 12)
    Jr = p.rotor_inertia_kg_m2
    Om_r = Om[0] - Om[1] + Om[2] - Om[3]
    Om_r_dot = Om_dot[0] - Om_dot[1] + Om_dot[2] - Om_dot[3]
    M_pgx = -Jr * qr * Om_r
    M_pgy = Jr * pr * Om_r
    M_ICz = -Jr * Om_r_dot

    Ixx, Iyy, Izz = p.Ixx_kg_m2, p.Iyy_kg_m2, p.Izz_kg_m2
    xdot = np.empty(N_STATE)
    # kinematics, eq. 5
    xdot[0:3] = R @ x[6:9]
    xdot[3:6] = J_euler(phi, theta) @ x[9:12]
    # dynamics, eq. 14 (gravity of eq. 11 in the body frame)
    xdot[6] = -g * math.sin(theta) + fax / m + (rr * vb - qr * wb)
    xdot[7] = g * math.cos(theta) * math.sin(phi) + fay / m + (pr * wb - rr * ub)
    xdot[8] = g * math.cos(theta) * math.cos(phi) + faz / m - F_T / m + (qr * ub - pr * vb)
    xdot[9] = (Mx + M_pgx) / Ixx - (Izz - Iyy) / Ixx * qr * rr
    xdot[10] = (My + M_pgy) / Iyy - (Ixx - Izz) / Iyy * pr * rr
    xdot[11] = (Mz + M_ICz) / Izz - (Iyy - Ixx) / Izz * pr * qr
    xdot[12:16] = Om_dot
    return xdot


@njit(cache=True)
def step(x, u, p, dt):
    """One RK4 step of :func:`derivatives`; returns the new state (``x`` is untouched)."""
    k1 = derivatives(0.0, x, u, p)
    k2 = derivatives(0.0, x + 0.5 * dt * k1, u, p)
    k3 = derivatives(0.0, x + 0.5 * dt * k2, u, p)
    k4 = derivatives(0.0, x + dt * k3, u, p)
    return combine(x, k1, k2, k3, k4, dt)
