"""Sailing controllers: surge and heading (eq. 47–48, Fig. 15–16).

::

    distance -> [K_ptXY] -> u_des (0..2 m/s) -> [K_pa] -> F_act_des (0..2 N)      eq. 47
    bearing  -> [K_phXY] -> psi_des -> [K_ppsi] -> psidot_des
             -> [K_ppsidot] -> M_actz_des (|M| <= 0.9 N m)                       eq. 48
    (F_act_des, M_actz_des) -> eq. 26 -> F_port (G), F_stbd (H), each 0..F_max

``arctan`` is ``atan2`` and the heading error is wrapped, as for the rover.

``target`` (3): ``[x_des, y_des, u_max]``. ``ctrl`` (1): the yaw-rate-error integral.
"""

import math

import numpy as np
from numba import njit

from amsim.control.pid import clip, pid
from amsim.physics.frames import ssa
from amsim.physics.water import pump_allocation

N_CTRL = 1
N_DEBUG = 4
DEBUG_NAMES = ("u_des_m_s", "F_act_des_N", "psi_des_rad", "M_z_des_N_m")


@njit(cache=True)
def control(x, target, ctrl, k, lim, wp, dt):
    """One update; ``x`` is ``[n, e, psi, u, v, r]``; returns ``(pumps[2] in N, new ctrl,
    debug[4])``."""
    dx, dy = target[0] - x[0], target[1] - x[1]
    dist = math.hypot(dx, dy)
    u_des = clip(k.K_ptXY * dist, 0.0, min(lim.sail_speed_max_m_s, target[2]))  # eq. 47
    new = ctrl.copy()
    if dist > k.hold_radius_m:
        psi_des = clip(k.K_phXY * math.atan2(dy, dx), -math.pi, math.pi)  # eq. 48
    else:
        psi_des, u_des = x[2], 0.0
    e_psi = ssa(psi_des - x[2])
    F_des = clip(k.K_pa * u_des, 0.0, lim.sail_force_max_N)
    psidot_des = k.K_ppsi * e_psi
    e = psidot_des - x[5]
    m_lim = lim.sail_moment_max_N_m
    M_des, new[0] = pid(e, 0.0, ctrl[0], k.K_ppsidot, k.K_ipsidot, 0.0, -m_lim, m_lim, dt)
    fp, fs = pump_allocation(F_des, M_des, wp)  # eq. 26
    pumps = np.empty(2)
    pumps[0], pumps[1] = fp, fs
    debug = np.empty(N_DEBUG)
    debug[0], debug[1], debug[2], debug[3] = u_des, F_des, psi_des, M_des
    return pumps, new, debug


def make_target(x_m: float, y_m: float, u_max_m_s: float = math.inf) -> np.ndarray:
    """The ``target`` vector of :func:`control`."""
    return np.array([x_m, y_m, u_max_m_s])
