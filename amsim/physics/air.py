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

from amsim.physics.exact import dot, mv
from amsim.physics.rk4 import combine_into, stage_into

N_STATE = 16
N_INPUT = 7

# The parameter array the compiled code takes (:func:`params_array`, built once per set of
# parameters): these fields of AirframeParams, in this order.
PARAMS = ("mass_kg", "g_m_s2", "Ixx_kg_m2", "Iyy_kg_m2", "Izz_kg_m2", "arm_m", "b_N_s2",
          "d_N_m_s2", "rotor_inertia_kg_m2", "motor_time_constant_s", "rotor_speed_min_rad_s",
          "rotor_speed_max_rad_s", "rho_air_kg_m3", "drag_area_x_m2", "drag_area_y_m2",
          "drag_area_z_m2")
(P_MASS, P_G, P_IXX, P_IYY, P_IZZ, P_ARM, P_B, P_D, P_JR, P_TAU, P_OM_MIN, P_OM_MAX, P_RHO,
 P_AX, P_AY, P_AZ) = range(len(PARAMS))


def params_array(p) -> np.ndarray:
    """The airframe's parameters (AirframeParams or its kernel tuple) as the float64 array
    of :data:`PARAMS` the compiled functions read."""
    return np.array([float(getattr(p, name)) for name in PARAMS])


@njit(cache=True)
def mixer4(a, bb, c, dd, P):
    """Rotor speeds squared -> ``(F_T, M_actx, M_acty, M_actz)`` (eq. 13), ``P`` the
    :func:`params_array`."""
    b, d = P[P_B], P[P_D]
    bl = b * P[P_ARM]
    return (b * (a + bb + c + dd), bl * (a - bb - c + dd), bl * (a + bb - c - dd),
            d * (-a + bb - c + dd))


@njit(cache=True)
def mixer_inverse4(F, Mx, My, Mz, P):
    """``(F_T, M_x, M_y, M_z)`` wanted -> the four rotor speeds (rad/s), eq. 13 inverted,
    each squared speed clipped to ``[Om_min^2, Om_max^2]`` (:func:`mixer_inverse`)."""
    b = P[P_B]
    kf = F / (4.0 * b)
    kl = 1.0 / (4.0 * b * P[P_ARM])
    kd = 1.0 / (4.0 * P[P_D])
    lo, hi = P[P_OM_MIN] ** 2, P[P_OM_MAX] ** 2
    return (math.sqrt(min(max(kf + kl * Mx + kl * My - kd * Mz, lo), hi)),
            math.sqrt(min(max(kf - kl * Mx + kl * My + kd * Mz, lo), hi)),
            math.sqrt(min(max(kf - kl * Mx - kl * My - kd * Mz, lo), hi)),
            math.sqrt(min(max(kf + kl * Mx - kl * My + kd * Mz, lo), hi)))


def mixer(Om2, p):
    """Rotor speeds squared -> ``(F_T, M_actx, M_acty, M_actz)`` (eq. 13)."""
    return np.array(mixer4(float(Om2[0]), float(Om2[1]), float(Om2[2]), float(Om2[3]),
                           params_array(p)))


def mixer_inverse(wrench, p):
    """``(F_T, M_x, M_y, M_z)`` wanted -> rotor speeds (rad/s), eq. 13 inverted.

    Each rotor's squared speed is clipped to what the motor can do,
    ``[Om_min^2, Om_max^2]``, so an unreachable wrench gives the nearest the rotors give.
    """
    return np.array(mixer_inverse4(*(float(w) for w in wrench[:4]), params_array(p)))


@njit(cache=True)
def hover_rotor_speed(p):
    """Rotor speed at which ``F_T = m g`` (rad/s)."""
    return math.sqrt(p.mass_kg * p.g_m_s2 / (4.0 * p.b_N_s2))


@njit(cache=True)
def derivatives_into(xdot, x, u0, u1, u2, u3, wind_n, wind_e, wind_d, P):
    """``xdot = f(t, x, u)`` of the flying robot (eq. 5, 11–14) written into ``xdot`` (16):
    rotor commands ``u0..u3``, the wind (NED), ``P`` the :func:`params_array`. Scalars
    only; the products of ``R_BE`` and ``J`` as BLAS computed them (:mod:`amsim.physics.exact`)."""
    phi, theta, psi = x[3], x[4], x[5]
    ub, vb, wb = x[6], x[7], x[8]
    pr, qr, rr = x[9], x[10], x[11]
    O0, O1, O2, O3 = x[12], x[13], x[14], x[15]
    m, g = P[P_MASS], P[P_G]
    # R_BE (eq. 3) and J (eq. 4), as amsim.physics.frames builds them
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    tt = math.tan(theta)
    r00, r01, r02 = ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp
    r10, r11, r12 = ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp
    r20, r21, r22 = -st, sf * ct, cf * ct

    # rotors follow their command with a first-order lag (ESC + motor)
    tau = P[P_TAU]
    d0, d1, d2, d3 = (u0 - O0) / tau, (u1 - O1) / tau, (u2 - O2) / tau, (u3 - O3) / tau
    F_T, Mx, My, Mz = mixer4(O0 * O0, O1 * O1, O2 * O2, O3 * O3, P)  # eq. 13

    # air drag on the air-relative velocity, quadratic per body axis (f_air of eq. 11)
    ar = ub - dot(r00, r10, r20, wind_n, wind_e, wind_d)  # R^T wind
    br = vb - dot(r01, r11, r21, wind_n, wind_e, wind_d)
    cr = wb - dot(r02, r12, r22, wind_n, wind_e, wind_d)
    k = 0.5 * P[P_RHO]
    fax = -k * P[P_AX] * abs(ar) * ar
    fay = -k * P[P_AY] * abs(br) * br
    faz = -k * P[P_AZ] * abs(cr) * cr

    # propeller gyro effect and inertial counter-torque (M_gC of eq. 10, 12)
    Jr = P[P_JR]
    Om_r = O0 - O1 + O2 - O3
    Om_r_dot = d0 - d1 + d2 - d3
    M_pgx = -Jr * qr * Om_r
    M_pgy = Jr * pr * Om_r
    M_ICz = -Jr * Om_r_dot

    Ixx, Iyy, Izz = P[P_IXX], P[P_IYY], P[P_IZZ]
    # kinematics, eq. 5
    xdot[0] = mv(r00, r01, r02, ub, vb, wb)
    xdot[1] = mv(r10, r11, r12, ub, vb, wb)
    xdot[2] = mv(r20, r21, r22, ub, vb, wb)
    xdot[3] = mv(1.0, sf * tt, cf * tt, pr, qr, rr)
    xdot[4] = mv(0.0, cf, -sf, pr, qr, rr)
    xdot[5] = mv(0.0, sf / ct, cf / ct, pr, qr, rr)
    # dynamics, eq. 14 (gravity of eq. 11 in the body frame)
    xdot[6] = -g * st + fax / m + (rr * vb - qr * wb)
    xdot[7] = g * ct * sf + fay / m + (pr * wb - rr * ub)
    xdot[8] = g * ct * cf + faz / m - F_T / m + (qr * ub - pr * vb)
    xdot[9] = (Mx + M_pgx) / Ixx - (Izz - Iyy) / Ixx * qr * rr
    xdot[10] = (My + M_pgy) / Iyy - (Ixx - Izz) / Iyy * pr * rr
    xdot[11] = (Mz + M_ICz) / Izz - (Iyy - Ixx) / Izz * pr * qr
    xdot[12], xdot[13], xdot[14], xdot[15] = d0, d1, d2, d3


@njit(cache=True)
def step_into(x_out, x, u0, u1, u2, u3, wind_n, wind_e, wind_d, P, dt, work):
    """One RK4 step (:mod:`amsim.physics.rk4`) of :func:`derivatives_into`
    from ``x`` into ``x_out`` (may be ``x``); ``work`` (5 x 16) holds the stages."""
    xs = work[4]
    h = 0.5 * dt
    derivatives_into(work[0], x, u0, u1, u2, u3, wind_n, wind_e, wind_d, P)
    stage_into(xs, x, work[0], h)
    derivatives_into(work[1], xs, u0, u1, u2, u3, wind_n, wind_e, wind_d, P)
    stage_into(xs, x, work[1], h)
    derivatives_into(work[2], xs, u0, u1, u2, u3, wind_n, wind_e, wind_d, P)
    stage_into(xs, x, work[2], dt)
    derivatives_into(work[3], xs, u0, u1, u2, u3, wind_n, wind_e, wind_d, P)
    combine_into(x_out, x, work, dt)


def derivatives(t, x, u, p):
    """``xdot = f(t, x, u, p)`` of the flying robot (eq. 5, 11–14); ``u`` (7) the rotor
    commands and the wind, ``p`` the airframe's parameters."""
    xdot = np.empty(N_STATE)
    u = np.asarray(u, dtype=float)
    derivatives_into(xdot, np.ascontiguousarray(x, dtype=float), *(float(v) for v in u[:7]),
                     params_array(p))
    return xdot


def step(x, u, p, dt):
    """One RK4 step of :func:`derivatives`; returns the new state (``x`` is untouched)."""
    out = np.empty(N_STATE)
    u = np.asarray(u, dtype=float)
    step_into(out, np.ascontiguousarray(x, dtype=float), *(float(v) for v in u[:7]),
              params_array(p), float(dt), np.empty((5, N_STATE)))
    return out
