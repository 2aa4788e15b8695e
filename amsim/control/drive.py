"""Mobile controllers: throttle and heading (eq. 45–46, Fig. 13–14).

::

    distance to goal -> [K_ptXY] -> u_des (|u_des| <= 2 m/s, Table 4)          eq. 45
    bearing to goal  -> [K_phXY] -> psi_des (-pi..pi, Table 4)                  eq. 46
    psi_des - psi (wrapped) -> [K_pr] -> r_des
    (u_des, r_des) -> eq. 16-17 inverted -> omega_l (E), omega_r (F), |omega| <= 26 rad/s

Eq. 46's ``arctan(dy/dx)`` is ``atan2(dy, dx)`` (all four quadrants) and the heading error
is wrapped to [-pi, pi), so a robot facing away (Table 5 starts at psi = pi) turns the
short way. ``K_pr`` is not in Table 3 (see :class:`amsim.params.DriveGains`).

``target`` (3): ``[x_des, y_des, u_max]`` — NED goal (m) and a speed cap (m/s).
``ctrl`` (1): the heading-error integral.
"""

import math

import numpy as np
from numba import njit

from amsim.control.pid import clip, pid
from amsim.physics.frames import ssa
from amsim.physics.ground import wheel_speeds

N_CTRL = 1
N_DEBUG = 3
DEBUG_NAMES = ("u_des_m_s", "psi_des_rad", "r_des_rad_s")


@njit(cache=True)
def control(x, target, ctrl, k, lim, gp, dt):
    """One update; ``x`` is ``[n, e, psi]``; returns ``(wheels[2], new ctrl, debug[3])``."""
    dx, dy = target[0] - x[0], target[1] - x[1]
    dist = math.hypot(dx, dy)
    vmax = min(lim.drive_speed_max_m_s, target[2])
    u_des = clip(k.K_ptXY * dist, -vmax, vmax)  # eq. 45
    new = ctrl.copy()
    if dist <= k.hold_radius_m:
        u_des = 0.0
    if dist > k.hold_radius_m:
        psi_des = clip(k.K_phXY * math.atan2(dy, dx), -math.pi, math.pi)  # eq. 46
        e = ssa(psi_des - x[2])
        r_des, new[0] = pid(e, 0.0, ctrl[0], k.K_pr, k.K_ir, 0.0, -1e9, 1e9, dt)
    else:
        psi_des, r_des = x[2], 0.0
    wl, wr = wheel_speeds(u_des, r_des, gp)
    wheels = np.empty(2)
    wheels[0], wheels[1] = wl, wr
    debug = np.empty(N_DEBUG)
    debug[0], debug[1], debug[2] = u_des, psi_des, r_des
    return wheels, new, debug


def make_target(x_m: float, y_m: float, u_max_m_s: float = math.inf) -> np.ndarray:
    """The ``target`` vector of :func:`control`."""
    return np.array([x_m, y_m, u_max_m_s])
