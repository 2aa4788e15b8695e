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
from amsim.physics import air as air_model
from amsim.physics.air import P_G, P_MASS, mixer_inverse4
from amsim.physics.exact import mv
from amsim.physics.frames import ssa

N_CTRL = 9
N_DEBUG = 8
DEBUG_NAMES = ("F_T_des_N", "M_x_des_N_m", "M_y_des_N_m", "M_z_des_N_m",
               "phi_des_rad", "theta_des_rad", "psi_des_rad", "zdot_des_m_s")

# The gains and limits array the compiled code takes (:func:`params_array`): these fields of
# FlyGains, then these of Limits.
GAINS = ("K_pz", "K_pzdot", "K_iz_dot", "K_pX", "K_pXdot", "K_pY", "K_pYdot", "K_iXYdot",
         "K_pphi", "K_pphidot", "K_ptheta", "K_pthetadot", "K_ppsi", "K_ppsidot", "K_drate")
LIMITS = ("xy_max_m", "altitude_max_m", "thrust_max_N", "tilt_max_rad", "moment_xy_max_N_m",
          "moment_z_max_N_m")
(K_PZ, K_PZDOT, K_IZDOT, K_PX, K_PXDOT, K_PY, K_PYDOT, K_IXYDOT, K_PPHI, K_PPHIDOT, K_PTHETA,
 K_PTHETADOT, K_PPSI, K_PPSIDOT, K_DRATE, L_XY, L_ALT, L_THRUST, L_TILT, L_MXY,
 L_MZ) = range(len(GAINS) + len(LIMITS))


def params_array(gains, limits) -> np.ndarray:
    """FlyGains and Limits (or their kernel tuples) as the float64 array of :data:`GAINS`
    then :data:`LIMITS` that :func:`control_into` reads."""
    return np.array([float(getattr(gains, n)) for n in GAINS]
                    + [float(getattr(limits, n)) for n in LIMITS])


@njit(cache=True)
def control_into(x, target, ctrl, K, P, dt):
    """One update of the flying loops on the state ``x`` (16); ``ctrl`` (9) updated in
    place; ``K`` the :func:`params_array`, ``P`` the airframe's
    (:func:`amsim.physics.air.params_array`). Returns the four rotor commands then the eight
    debug values. Scalars only (the products as BLAS computed them, :mod:`amsim.physics.exact`)."""
    phi, theta, psi = x[3], x[4], x[5]
    ub, vb, wb = x[6], x[7], x[8]
    # v_ned = R_BE v_b (eq. 3), Euler rates = J omega (eq. 4)
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    tt = math.tan(theta)
    v_n = mv(ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp, ub, vb, wb)
    v_e = mv(ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp, ub, vb, wb)
    v_d = mv(-st, sf * ct, cf * ct, ub, vb, wb)
    pr, qr, rr = x[9], x[10], x[11]
    phi_dot = mv(1.0, sf * tt, cf * tt, pr, qr, rr)
    theta_dot = mv(0.0, cf, -sf, pr, qr, rr)
    psi_dot = mv(0.0, sf / ct, cf / ct, pr, qr, rr)
    big = 1e9

    # Table 4: X_des, Y_des within +/-10 m, read as the step the loop is given (a goal
    # further away is approached through a carrot 10 m ahead: the paper's runs start at
    # the origin, where both readings agree); Z_des from 0 to -5 m is a ceiling 5 m above
    # the origin (home). The floor is the surface itself: a landing aims below it and the
    # contact stops the robot, so it descends at the landing speed until touchdown.
    x_des = clip(target[0], x[0] - K[L_XY], x[0] + K[L_XY])
    y_des = clip(target[1], x[1] - K[L_XY], x[1] + K[L_XY])
    z_des = max(target[2], -K[L_ALT])

    # altitude, eq. 39 (Fig. 7)
    zdot_des = K[K_PZ] * (z_des - x[2])
    zdot_des = clip(zdot_des, -target[5], target[5])
    e_zdot = zdot_des - v_d
    dF, ctrl[0] = pid(e_zdot, 0.0, ctrl[0], K[K_PZDOT], K[K_IZDOT], 0.0, -big, big, dt)
    F_T = clip(P[P_MASS] * P[P_G] - dF, 0.0, K[L_THRUST])

    # x/y position through pitch/roll, eq. 43-44 with eq. 37 (Fig. 11-12)
    vx_des = K[K_PX] * (x_des - x[0])
    vy_des = K[K_PY] * (y_des - x[1])
    speed = math.hypot(vx_des, vy_des)
    if speed > target[4]:
        vx_des *= target[4] / speed
        vy_des *= target[4] / speed
    ex, ey = vx_des - v_n, vy_des - v_e
    e_fwd, e_right = cp * ex + sp * ey, -sp * ex + cp * ey
    tilt = K[L_TILT]
    a_fwd, ctrl[1] = pid(e_fwd, 0.0, ctrl[1], K[K_PXDOT], K[K_IXYDOT], 0.0, -tilt, tilt, dt)
    a_right, ctrl[2] = pid(e_right, 0.0, ctrl[2], K[K_PYDOT], K[K_IXYDOT], 0.0, -tilt, tilt, dt)
    theta_des = -a_fwd
    phi_des = a_right
    psi_des = target[3]

    # attitude, eq. 40-42 (Fig. 8-10): angle -> Euler rate -> moment
    rate_des_phi = K[K_PPHI] * (phi_des - phi)
    rate_des_theta = K[K_PTHETA] * (theta_des - theta)
    rate_des_psi = K[K_PPSI] * ssa(psi_des - psi)
    ep = rate_des_phi - phi_dot
    eq = rate_des_theta - theta_dot
    er = rate_des_psi - psi_dot
    mxy, mz = K[L_MXY], K[L_MZ]
    kd = K[K_DRATE]
    Mx, ctrl[3] = pid(ep, (ep - ctrl[6]) / dt, ctrl[3], K[K_PPHIDOT], 0.0, kd, -mxy, mxy, dt)
    My, ctrl[4] = pid(eq, (eq - ctrl[7]) / dt, ctrl[4], K[K_PTHETADOT], 0.0, kd, -mxy, mxy, dt)
    Mz, ctrl[5] = pid(er, (er - ctrl[8]) / dt, ctrl[5], K[K_PPSIDOT], 0.0, kd, -mz, mz, dt)
    ctrl[6], ctrl[7], ctrl[8] = ep, eq, er

    c0, c1, c2, c3 = mixer_inverse4(F_T, Mx, My, Mz, P)  # eq. 13 inverted, clipped
    return (c0, c1, c2, c3, F_T, Mx, My, Mz, phi_des, theta_des, psi_des, zdot_des)


def control(x, target, ctrl, k, lim, air, dt):
    """One update of the flying loops; returns ``(rotor_cmd[4], new ctrl, debug[8])``
    (``k``, ``lim``, ``air``: FlyGains, Limits, the airframe's parameters)."""
    new = np.array(ctrl, dtype=float)
    out = control_into(np.ascontiguousarray(x, dtype=float),
                       np.ascontiguousarray(target, dtype=float), new, params_array(k, lim),
                       air_model.params_array(air), float(dt))
    return np.array(out[:4]), new, np.array(out[4:])


def make_target(x_m: float, y_m: float, z_m: float, psi_rad: float = 0.0,
                v_xy_max_m_s: float = math.inf, v_z_max_m_s: float = math.inf) -> np.ndarray:
    """The ``target`` vector of :func:`control`."""
    return np.array([x_m, y_m, z_m, psi_rad, v_xy_max_m_s, v_z_max_m_s])
