"""Sailing: the twin-pump surface vessel, 3-DOF Fossen model (eq. 19–36).

State ``x`` (6): ``eta = [n, e, psi]`` (NED position m, heading rad) then
``nu = [u, v, r]`` (surge, sway m/s, yaw rate rad/s) — Fossen's notation.

Input ``u`` (7): ``[F_port, F_stbd, current_n, current_e, tau_x, tau_y, tau_n]`` — pump
thrusts (N, eq. 25–27: port is G, starboard is H), the water current in NED (m/s; the
damping acts on the velocity relative to the water, V_r of eq. 29) and any other body
force/moment (wind and waves of eq. 33, N and N m).

The model, eq. 36:  ``(M_RB + M_A) nu' + (C_RB(nu) + C_A(nu_r)) nu + D(nu_r) nu_r = tau``.
``C_A`` is Fossen's (Handbook of Marine Craft Hydrodynamics, eq. 6.43) by default: the
paper's eq. 31 prints ``Y_v|v|, Y_r|r|`` where the added-mass terms ``Y_v̇ v + Y_ṙ r``
belong. ``WTR_CA_MODEL`` (``p.ca_model``, :class:`CaModel`) selects eq. 31 as printed or
no ``C_A`` at all instead; ``amsim paper`` runs the sail test under all three
(docs/paper-notes.md).
"""

import math
from enum import IntEnum

import numpy as np
from numba import njit

from amsim.physics.rk4 import combine

N_STATE = 6
N_INPUT = 7


class CaModel(IntEnum):
    """The hydrodynamic Coriolis matrix ``C_A`` of eq. 36 (parameter ``WTR_CA_MODEL``)."""

    FOSSEN = 0  #: Fossen eq. 6.43: ``C_A(0,2) = Y_v̇ v + Y_ṙ r``, with the Munk moment
    AS_PRINTED = 1  #: eq. 31 as printed: ``C_A(0,2) = Y_v|v| + Y_r|r|``
    NONE = 2  #: no ``C_A``: the added mass is in ``M_A`` only


# the kernel's parameters are floats; numba freezes these globals at compile time
_CA_AS_PRINTED = float(CaModel.AS_PRINTED)
_CA_NONE = float(CaModel.NONE)


@njit(cache=True)
def mass_matrix(p, m, Iz):
    """``M = M_RB + M_A`` (eq. 22, eq. 30), 3x3."""
    mxg = m * p.x_g_m
    M = np.empty((3, 3))
    M[0, 0] = m - p.X_udot_kg
    M[0, 1] = 0.0
    M[0, 2] = 0.0
    M[1, 0] = 0.0
    M[1, 1] = m - p.Y_vdot_kg
    M[1, 2] = mxg - p.Y_rdot_kg_m
    M[2, 0] = 0.0
    M[2, 1] = mxg - p.N_vdot_kg_m
    M[2, 2] = Iz - p.N_rdot_kg_m2
    return M


@njit(cache=True)
def coriolis(nu, nu_r, p, m):
    """``C_RB(nu) nu + C_A(nu_r) nu_r`` (eq. 23, eq. 31); ``C_A`` is the one
    ``p.ca_model`` names (:class:`CaModel`)."""
    u, v, r = nu[0], nu[1], nu[2]
    ur, vr = nu_r[0], nu_r[1]
    c = np.empty(3)
    # C_RB, eq. 23
    a = -m * (p.x_g_m * r + v)
    c[0] = a * r
    c[1] = m * u * r
    c[2] = -a * u - m * u * v
    # C_A (relative velocity), chosen by WTR_CA_MODEL
    if p.ca_model == _CA_NONE:
        return c
    # C_A(0,2) = -C_A(2,0): Fossen eq. 6.43 Y_v̇ v + Y_ṙ r; eq. 31 as printed
    # Y_v|v| + Y_r|r| (this model has no Y_r|r|: 0), which with Table 2 (no quadratic
    # terms) is 0: no Munk moment, the yaw moment left is -X_u̇ u v
    ya = p.Y_vv_kg_m if p.ca_model == _CA_AS_PRINTED else p.Y_vdot_kg * vr + p.Y_rdot_kg_m * r
    c[0] += ya * r
    c[1] += -p.X_udot_kg * ur * r
    c[2] += -ya * ur + p.X_udot_kg * ur * vr
    return c


@njit(cache=True)
def damping(nu_r, p):
    """``D(nu_r) nu_r``, linear plus quadratic damping (eq. 32)."""
    u, v, r = nu_r[0], nu_r[1], nu_r[2]
    d = np.empty(3)
    d[0] = -p.X_u_kg_s * u - p.X_uu_kg_m * abs(u) * u
    d[1] = -p.Y_v_kg_s * v - p.Y_r_kg_m_s * r - p.Y_vv_kg_m * abs(v) * v
    d[2] = -p.N_v_kg_m_s * v - p.N_r_kg_m2_s * r - p.N_rr_kg_m2 * abs(r) * r
    return d


@njit(cache=True)
def pump_wrench(F_port, F_stbd, p):
    """Pump thrusts -> ``tau_act = [F_x, F_y, M_z]`` (eq. 25)."""
    tau = np.empty(3)
    tau[0] = F_port + F_stbd
    tau[1] = 0.0
    tau[2] = p.pump_offset_m * (F_port - F_stbd)
    return tau


@njit(cache=True)
def pump_allocation(F_x, M_z, p):
    """``(F_act_x, M_act_z)`` wanted -> ``(F_port, F_stbd)`` (eq. 26), each in
    ``[0, F_max]``: the pumps only push forward (Table 1)."""
    half = F_x / 2.0
    turn = M_z / (2.0 * p.pump_offset_m)
    hi = p.pump_thrust_max_N
    return min(max(half + turn, 0.0), hi), min(max(half - turn, 0.0), hi)


@njit(cache=True)
def derivatives(t, x, u, p, m, Iz):
    """``xdot = f(t, x, u, p)`` of the vessel (eq. 19, eq. 36); ``m``, ``Iz`` (kg, kg m^2)
    are the airframe's (Table 2), shared by every environment."""
    psi = x[2]
    nu = x[3:6]
    c, s = math.cos(psi), math.sin(psi)
    # current in the body frame; the damping acts on the relative velocity (eq. 29)
    nu_r = nu.copy()
    nu_r[0] -= c * u[2] + s * u[3]
    nu_r[1] -= -s * u[2] + c * u[3]
    tau = pump_wrench(u[0], u[1], p)
    tau[0] += u[4]
    tau[1] += u[5]
    tau[2] += u[6]
    rhs = tau - coriolis(nu, nu_r, p, m) - damping(nu_r, p)
    nu_dot = np.linalg.solve(mass_matrix(p, m, Iz), rhs)
    xdot = np.empty(N_STATE)
    # kinematics, eq. 19
    xdot[0] = c * nu[0] - s * nu[1]
    xdot[1] = s * nu[0] + c * nu[1]
    xdot[2] = nu[2]
    xdot[3:6] = nu_dot
    return xdot


@njit(cache=True)
def step(x, u, p, m, Iz, dt):
    """One RK4 step of :func:`derivatives`; returns the new state."""
    k1 = derivatives(0.0, x, u, p, m, Iz)
    k2 = derivatives(0.0, x + 0.5 * dt * k1, u, p, m, Iz)
    k3 = derivatives(0.0, x + 0.5 * dt * k2, u, p, m, Iz)
    k4 = derivatives(0.0, x + dt * k3, u, p, m, Iz)
    return combine(x, k1, k2, k3, k4, dt)


def steady_surge_speed(F_x_N, p):
    """Surge speed (m/s) at which damping balances a steady thrust ``F_x`` (eq. 32)."""
    a, b = -p.X_uu_kg_m, -p.X_u_kg_s
    if a == 0.0:
        return F_x_N / b
    return (-b + math.sqrt(b * b + 4.0 * a * F_x_N)) / (2.0 * a)
