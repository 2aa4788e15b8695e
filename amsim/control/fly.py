"""Flying controllers, nested as the paper draws them (Fig. 7–12, eq. 37–44).

::

    X_des -> [K_pX] -> Xdot_des -> [K_pXdot] -> theta_des -> [K_ptheta] -> thetadot_des
          -> [K_pthetadot] -> M_acty_des                            (Fig. 11, Fig. 9)
    Z_des -> [K_pz] -> Zdot_des -> [K_pzdot] + F_Tbias -> F_Tdes     (Fig. 7)
    (F_Tdes, M_actx, M_acty, M_actz) -> eq. 13 inverted -> rotor speeds A-D

Signs. Eq. 37 (hover, small angles) gives ``x'' = -g sin(theta)`` and
``y'' = g sin(phi)`` in NED/FRD; eq. 38 as printed has both signs flipped, which would
make the x/y loops unstable. We follow eq. 37: ``theta_des = -K_pXdot (Xdot_des - Xdot)``,
``phi_des = +K_pYdot (Ydot_des - Ydot)``. Table 3's ``K_pXdot = 0.102`` is ``1/g``: the
velocity loop asks an acceleration of 1 m/s^2 per m/s of error. The paper assumes
``psi = 0``; for any heading the velocity error is first rotated into the heading frame
(at psi = 0 it is the paper's law unchanged).

Thrust: eq. 39 writes ``F_Tdes`` as the (negative, upward) body-z force with saturation
0 .. -47.04 N; here ``F_T`` is the rotor thrust magnitude (eq. 13), so
``F_T = F_Tbias - K_pzdot (Zdot_des - Zdot)`` with ``F_Tbias = m g`` and
``0 <= F_T <= 47.04 N``.

``target`` (6): ``[x_des, y_des, z_des, psi_des, v_xy_max, v_z_max]`` — NED position (m),
heading (rad), and speed caps (m/s; ``inf`` for none) a mission may set
(DO_CHANGE_SPEED). ``ctrl`` (9): integrals of the climb-rate, x/y-velocity and p/q/r rate
errors, then the previous rate errors (for the D term).
"""

import math

import numpy as np
from numba import njit

from amsim.control.pid import clip, pid
from amsim.physics.air import mixer_inverse
from amsim.physics.frames import R_BE, J_euler, ssa

N_CTRL = 9
N_DEBUG = 8
DEBUG_NAMES = ("F_T_des_N", "M_x_des_N_m", "M_y_des_N_m", "M_z_des_N_m",
               "phi_des_rad", "theta_des_rad", "psi_des_rad", "zdot_des_m_s")


@njit(cache=True)
def control(x, target, ctrl, k, lim, air, dt):
    """One update of the flying loops; returns ``(rotor_cmd[4], new ctrl, debug[8])``."""
    phi, theta, psi = x[3], x[4], x[5]
    R = R_BE(phi, theta, psi)
    v_ned = R @ x[6:9]
    euler_dot = J_euler(phi, theta) @ x[9:12]
    new = ctrl.copy()
    big = 1e9

    # Table 4: X_des, Y_des within +/-10 m, read as the step the loop is given (a goal
    # further away is approached through a carrot 10 m ahead: the paper's runs start at
    # the origin, where both readings agree); Z_des from 0 to -5 m is a ceiling 5 m above
    # the origin (home). The floor is the surface itself: a landing aims below it and the
    # contact stops the robot, so it descends at the landing speed until touchdown.
    x_des = clip(target[0], x[0] - lim.xy_max_m, x[0] + lim.xy_max_m)
    y_des = clip(target[1], x[1] - lim.xy_max_m, x[1] + lim.xy_max_m)
    z_des = max(target[2], -lim.altitude_max_m)

    # altitude, eq. 39 (Fig. 7)
    zdot_des = k.K_pz * (z_des - x[2])
    zdot_des = clip(zdot_des, -target[5], target[5])
    e_zdot = zdot_des - v_ned[2]
    dF, new[0] = pid(e_zdot, 0.0, ctrl[0], k.K_pzdot, k.K_iz_dot, 0.0, -big, big, dt)
    F_T = clip(air.mass_kg * air.g_m_s2 - dF, 0.0, lim.thrust_max_N)

    # x/y position through pitch/roll, eq. 43-44 with eq. 37 (Fig. 11-12)
    vx_des = k.K_pX * (x_des - x[0])
    vy_des = k.K_pY * (y_des - x[1])
    speed = math.hypot(vx_des, vy_des)
    if speed > target[4]:
        vx_des *= target[4] / speed
        vy_des *= target[4] / speed
    ex, ey = vx_des - v_ned[0], vy_des - v_ned[1]
    c, s = math.cos(psi), math.sin(psi)
    e_fwd, e_right = c * ex + s * ey, -s * ex + c * ey
    tilt = lim.tilt_max_rad
    a_fwd, new[1] = pid(e_fwd, 0.0, ctrl[1], k.K_pXdot, k.K_iXYdot, 0.0, -tilt, tilt, dt)
    a_right, new[2] = pid(e_right, 0.0, ctrl[2], k.K_pYdot, k.K_iXYdot, 0.0, -tilt, tilt, dt)
    theta_des = -a_fwd
    phi_des = a_right
    psi_des = target[3]

    # attitude, eq. 40-42 (Fig. 8-10): angle -> Euler rate -> moment
    rate_des_phi = k.K_pphi * (phi_des - phi)
    rate_des_theta = k.K_ptheta * (theta_des - theta)
    rate_des_psi = k.K_ppsi * ssa(psi_des - psi)
    ep = rate_des_phi - euler_dot[0]
    eq = rate_des_theta - euler_dot[1]
    er = rate_des_psi - euler_dot[2]
    mxy, mz = lim.moment_xy_max_N_m, lim.moment_z_max_N_m
    Mx, new[3] = pid(ep, (ep - ctrl[6]) / dt, ctrl[3], k.K_pphidot, 0.0, k.K_drate, -mxy, mxy, dt)
    My, new[4] = pid(eq, (eq - ctrl[7]) / dt, ctrl[4], k.K_pthetadot, 0.0, k.K_drate,
                     -mxy, mxy, dt)
    Mz, new[5] = pid(er, (er - ctrl[8]) / dt, ctrl[5], k.K_ppsidot, 0.0, k.K_drate, -mz, mz, dt)
    new[6], new[7], new[8] = ep, eq, er

    wrench = np.empty(4)
    wrench[0], wrench[1], wrench[2], wrench[3] = F_T, Mx, My, Mz
    rotor_cmd = mixer_inverse(wrench, air)  # eq. 13 inverted, clipped to the motors
    debug = np.empty(N_DEBUG)
    debug[0], debug[1], debug[2], debug[3] = F_T, Mx, My, Mz
    debug[4], debug[5], debug[6], debug[7] = phi_des, theta_des, psi_des, zdot_des
    return rotor_cmd, new, debug


def make_target(x_m: float, y_m: float, z_m: float, psi_rad: float = 0.0,
                v_xy_max_m_s: float = math.inf, v_z_max_m_s: float = math.inf) -> np.ndarray:
    """The ``target`` vector of :func:`control`."""
    return np.array([x_m, y_m, z_m, psi_rad, v_xy_max_m_s, v_z_max_m_s])
