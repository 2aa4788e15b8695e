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
from amsim.physics.water import allocate_pumps

N_CTRL = 1
N_DEBUG = 4
DEBUG_NAMES = ("u_des_m_s", "F_act_des_N", "psi_des_rad", "M_z_des_N_m")

# The gains and limits array the compiled code takes (:func:`params_array`): these fields of
# SailGains, then these of Limits, then the pumps' of WaterParams.
GAINS = ("K_ptXY", "K_pa", "K_phXY", "K_ppsi", "K_ppsidot", "K_ipsidot", "hold_radius_m")
LIMITS = ("sail_speed_max_m_s", "sail_force_max_N", "sail_moment_max_N_m")
PUMPS = ("pump_offset_m", "pump_thrust_max_N")
(K_PTXY, K_PA, K_PHXY, K_PPSI, K_PPSIDOT, K_IPSIDOT, K_HOLD, L_SPEED, L_FORCE, L_MOMENT,
 W_OFFSET, W_FMAX) = range(len(GAINS) + len(LIMITS) + len(PUMPS))


def params_array(gains, limits, water) -> np.ndarray:
    """SailGains, Limits and WaterParams (or their kernel tuples) as the float64 array of
    :data:`GAINS`, :data:`LIMITS`, :data:`PUMPS` that :func:`control_into` reads."""
    return np.array([float(getattr(gains, n)) for n in GAINS]
                    + [float(getattr(limits, n)) for n in LIMITS]
                    + [float(getattr(water, n)) for n in PUMPS])


@njit(cache=True)
def control_into(x, target, ctrl, K, dt):
    """One update on ``x = [n, e, psi, u, v, r]``; ``ctrl`` (1) updated in place; ``K`` the
    :func:`params_array`. Returns ``(F_port, F_stbd, u_des, F_des, psi_des, M_des)``."""
    dx, dy = target[0] - x[0], target[1] - x[1]
    dist = math.hypot(dx, dy)
    u_des = clip(K[K_PTXY] * dist, 0.0, min(K[L_SPEED], target[2]))  # eq. 47
    if dist > K[K_HOLD]:
        psi_des = clip(K[K_PHXY] * math.atan2(dy, dx), -math.pi, math.pi)  # eq. 48
    else:
        psi_des, u_des = x[2], 0.0
    e_psi = ssa(psi_des - x[2])
    F_des = clip(K[K_PA] * u_des, 0.0, K[L_FORCE])
    psidot_des = K[K_PPSI] * e_psi
    e = psidot_des - x[5]
    m_lim = K[L_MOMENT]
    M_des, ctrl[0] = pid(e, 0.0, ctrl[0], K[K_PPSIDOT], K[K_IPSIDOT], 0.0, -m_lim, m_lim, dt)
    fp, fs = allocate_pumps(F_des, M_des, K[W_OFFSET], K[W_FMAX])  # eq. 26
    return fp, fs, u_des, F_des, psi_des, M_des


def control(x, target, ctrl, k, lim, wp, dt):
    """One update; ``x`` is ``[n, e, psi, u, v, r]``; returns ``(pumps[2] in N, new ctrl,
    debug[4])`` (``k``, ``lim``, ``wp``: SailGains, Limits, WaterParams)."""
    new = np.array(ctrl, dtype=float)
    out = control_into(np.ascontiguousarray(x, dtype=float),
                       np.ascontiguousarray(target, dtype=float), new,
                       params_array(k, lim, wp), float(dt))
    return np.array(out[:2]), new, np.array(out[2:])


def make_target(x_m: float, y_m: float, u_max_m_s: float = math.inf) -> np.ndarray:
    """The ``target`` vector of :func:`control`."""
    return np.array([x_m, y_m, u_max_m_s])
