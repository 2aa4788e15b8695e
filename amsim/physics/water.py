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

from amsim.physics.exact import lu_factors, lu_solve
from amsim.physics.rk4 import combine_into, stage_into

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
def allocate_pumps(F_x, M_z, offset_m, thrust_max_N):
    """``(F_act_x, M_act_z)`` wanted -> ``(F_port, F_stbd)`` (eq. 26), each in
    ``[0, F_max]``: the pumps only push forward (Table 1)."""
    half = F_x / 2.0
    turn = M_z / (2.0 * offset_m)
    hi = thrust_max_N
    return min(max(half + turn, 0.0), hi), min(max(half - turn, 0.0), hi)


@njit(cache=True)
def pump_allocation(F_x, M_z, p):
    """:func:`allocate_pumps` with the vessel's parameters ``p``."""
    return allocate_pumps(F_x, M_z, p.pump_offset_m, p.pump_thrust_max_N)


# The parameter array the compiled code takes (:func:`params_array`, built once per set of
# parameters): these fields of WaterParams, the airframe's mass and yaw inertia, then the
# LU factors of M = M_RB + M_A (12 floats, amsim.physics.exact.lu_factors).
PARAMS = ("X_udot_kg", "X_u_kg_s", "X_uu_kg_m", "Y_vdot_kg", "Y_rdot_kg_m", "Y_v_kg_s",
          "Y_r_kg_m_s", "Y_vv_kg_m", "N_v_kg_m_s", "N_r_kg_m2_s", "N_rr_kg_m2", "x_g_m",
          "pump_offset_m", "ca_model")
(P_X_UDOT, P_X_U, P_X_UU, P_Y_VDOT, P_Y_RDOT, P_Y_V, P_Y_R, P_Y_VV, P_N_V, P_N_R, P_N_RR,
 P_X_G, P_OFFSET, P_CA, P_MASS, P_IZ, P_LU) = range(len(PARAMS) + 3)
N_PARAMS = P_LU + 12


def params_array(p, m: float, Iz: float) -> np.ndarray:
    """The vessel's parameters (WaterParams or its kernel tuple), the mass ``m`` (kg) and
    yaw inertia ``Iz`` (kg m^2) as the float64 array the compiled functions read."""
    from amsim.params import kernel

    kp = p if isinstance(p, tuple) else kernel(p)
    M = mass_matrix(kp, float(m), float(Iz))
    return np.concatenate([[float(getattr(p, n)) for n in PARAMS], [float(m), float(Iz)],
                           lu_factors(M)])


@njit(cache=True)
def derivatives_into(xdot, x, F_port, F_stbd, cur_n, cur_e, tau_x, tau_y, tau_n, W):
    """``xdot = f(t, x, u)`` of the vessel (eq. 19, eq. 36) written into ``xdot`` (6): pump
    thrusts, the current (NED), the other body forces; ``W`` the :func:`params_array`.
    Scalars only; ``M^-1`` as ``np.linalg.solve`` applied it (:func:`amsim.physics.exact.lu_solve`)."""
    psi = x[2]
    u, v, r = x[3], x[4], x[5]
    m = W[P_MASS]
    c, s = math.cos(psi), math.sin(psi)
    # current in the body frame; the damping acts on the relative velocity (eq. 29)
    ur = u - (c * cur_n + s * cur_e)
    vr = v - (-s * cur_n + c * cur_e)
    # pumps (eq. 25) and the rest of tau
    t0 = F_port + F_stbd + tau_x
    t1 = 0.0 + tau_y
    t2 = W[P_OFFSET] * (F_port - F_stbd) + tau_n
    # C_RB(nu) nu (eq. 23) + C_A(nu_r) nu_r (eq. 31, chosen by WTR_CA_MODEL; coriolis())
    a = -m * (W[P_X_G] * r + v)
    c0 = a * r
    c1 = m * u * r
    c2 = -a * u - m * u * v
    ca = W[P_CA]
    if ca != _CA_NONE:
        ya = W[P_Y_VV] if ca == _CA_AS_PRINTED else W[P_Y_VDOT] * vr + W[P_Y_RDOT] * r
        xu = W[P_X_UDOT]
        c0 += ya * r
        c1 += -xu * ur * r
        c2 += -ya * ur + xu * ur * vr
    # D(nu_r) nu_r, eq. 32
    d0 = -W[P_X_U] * ur - W[P_X_UU] * abs(ur) * ur
    d1 = -W[P_Y_V] * vr - W[P_Y_R] * r - W[P_Y_VV] * abs(vr) * vr
    d2 = -W[P_N_V] * vr - W[P_N_R] * r - W[P_N_RR] * abs(r) * r
    n0, n1, n2 = lu_solve(W, P_LU, t0 - c0 - d0, t1 - c1 - d1, t2 - c2 - d2)
    # kinematics, eq. 19
    xdot[0] = c * u - s * v
    xdot[1] = s * u + c * v
    xdot[2] = r
    xdot[3], xdot[4], xdot[5] = n0, n1, n2


@njit(cache=True)
def step_into(x_out, x, F_port, F_stbd, cur_n, cur_e, tau_x, tau_y, tau_n, W, dt, work):
    """One RK4 step (:mod:`amsim.physics.rk4`) of :func:`derivatives_into`
    from ``x`` into ``x_out`` (may be ``x``); ``work`` (5 x 6) holds the stages."""
    xs = work[4]
    h = 0.5 * dt
    derivatives_into(work[0], x, F_port, F_stbd, cur_n, cur_e, tau_x, tau_y, tau_n, W)
    stage_into(xs, x, work[0], h)
    derivatives_into(work[1], xs, F_port, F_stbd, cur_n, cur_e, tau_x, tau_y, tau_n, W)
    stage_into(xs, x, work[1], h)
    derivatives_into(work[2], xs, F_port, F_stbd, cur_n, cur_e, tau_x, tau_y, tau_n, W)
    stage_into(xs, x, work[2], dt)
    derivatives_into(work[3], xs, F_port, F_stbd, cur_n, cur_e, tau_x, tau_y, tau_n, W)
    combine_into(x_out, x, work, dt)


def derivatives(t, x, u, p, m, Iz):
    """``xdot = f(t, x, u, p)`` of the vessel (eq. 19, eq. 36); ``m``, ``Iz`` (kg, kg m^2)
    are the airframe's (Table 2), shared by every environment."""
    xdot = np.empty(N_STATE)
    u = np.asarray(u, dtype=float)
    derivatives_into(xdot, np.ascontiguousarray(x, dtype=float), *(float(v) for v in u[:7]),
                     params_array(p, m, Iz))
    return xdot


def step(x, u, p, m, Iz, dt):
    """One RK4 step of :func:`derivatives`; returns the new state."""
    out = np.empty(N_STATE)
    u = np.asarray(u, dtype=float)
    step_into(out, np.ascontiguousarray(x, dtype=float), *(float(v) for v in u[:7]),
              params_array(p, m, Iz), float(dt), np.empty((5, N_STATE)))
    return out


def steady_surge_speed(F_x_N, p):
    """Surge speed (m/s) at which damping balances a steady thrust ``F_x`` (eq. 32)."""
    a, b = -p.X_uu_kg_m, -p.X_u_kg_s
    if a == 0.0:
        return F_x_N / b
    return (-b + math.sqrt(b * b + 4.0 * a * F_x_N)) / (2.0 * a)
