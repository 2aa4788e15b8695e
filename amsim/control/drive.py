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
from amsim.physics import ground as ground_model
from amsim.physics.frames import ssa
from amsim.physics.ground import P_RADIUS, P_SPEED_MAX, P_TRACK, wheel_speeds_rl

N_CTRL = 1
N_DEBUG = 3
DEBUG_NAMES = ("u_des_m_s", "psi_des_rad", "r_des_rad_s")

# The gains and limits array the compiled code takes (:func:`params_array`): these fields of
# DriveGains, then these of Limits.
GAINS = ("K_ptXY", "K_phXY", "K_pr", "K_ir", "hold_radius_m")
LIMITS = ("drive_speed_max_m_s",)
K_PTXY, K_PHXY, K_PR, K_IR, K_HOLD, L_SPEED = range(len(GAINS) + len(LIMITS))


def params_array(gains, limits) -> np.ndarray:
    """DriveGains and Limits (or their kernel tuples) as the float64 array of :data:`GAINS`
    then :data:`LIMITS` that :func:`control_into` reads."""
    return np.array([float(getattr(gains, n)) for n in GAINS]
                    + [float(getattr(limits, n)) for n in LIMITS])


@njit(cache=True)
def control_into(x, target, ctrl, K, G, dt):
    """One update on ``x = [n, e, psi]``; ``ctrl`` (1) updated in place; ``K`` the
    :func:`params_array`, ``G`` the rover's (:func:`amsim.physics.ground.params_array`).
    Returns ``(omega_l, omega_r, u_des, psi_des, r_des)``."""
    dx, dy = target[0] - x[0], target[1] - x[1]
    dist = math.hypot(dx, dy)
    vmax = min(K[L_SPEED], target[2])
    u_des = clip(K[K_PTXY] * dist, -vmax, vmax)  # eq. 45
    if dist <= K[K_HOLD]:
        u_des = 0.0
    if dist > K[K_HOLD]:
        psi_des = clip(K[K_PHXY] * math.atan2(dy, dx), -math.pi, math.pi)  # eq. 46
        e = ssa(psi_des - x[2])
        r_des, ctrl[0] = pid(e, 0.0, ctrl[0], K[K_PR], K[K_IR], 0.0, -1e9, 1e9, dt)
    else:
        psi_des, r_des = x[2], 0.0
    wl, wr = wheel_speeds_rl(u_des, r_des, G[P_RADIUS], G[P_TRACK], G[P_SPEED_MAX])
    return wl, wr, u_des, psi_des, r_des


def control(x, target, ctrl, k, lim, gp, dt):
    """One update; ``x`` is ``[n, e, psi]``; returns ``(wheels[2], new ctrl, debug[3])``
    (``k``, ``lim``, ``gp``: DriveGains, Limits, GroundParams)."""
    new = np.array(ctrl, dtype=float)
    out = control_into(np.ascontiguousarray(x, dtype=float),
                       np.ascontiguousarray(target, dtype=float), new, params_array(k, lim),
                       ground_model.params_array(gp), float(dt))
    return np.array(out[:2]), new, np.array(out[2:])


def make_target(x_m: float, y_m: float, u_max_m_s: float = math.inf) -> np.ndarray:
    """The ``target`` vector of :func:`control`."""
    return np.array([x_m, y_m, u_max_m_s])
