"""The compiled models, controllers and loops as they were before they became scalar
(main 9e7fcd9, 2026-12-18): arrays, numba's ``@`` (BLAS) and ``np.linalg.solve`` (LAPACK).
Kept as the reference ``tests/test_physics_before.py`` compares the scalar code with, bit
for bit, on random states and parameters the golden traces do not reach."""

import math

import numpy as np
from numba import njit

from amsim.control.pid import clip, pid
from amsim.physics.frames import R_BE, J_euler, ssa

N_STATE = 16
_CA_AS_PRINTED = 1.0
_CA_NONE = 2.0
_D, _ROLL, _PITCH, _YAW, _U, _W, _R = 2, 3, 4, 5, 6, 8, 11


@njit(cache=True)
def combine(x, k1, k2, k3, k4, dt):
    """``x + dt/6 (k1 + 2 k2 + 2 k3 + k4)``, the RK4 update."""
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)



@njit(cache=True)
def air_mixer(Om2, p):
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
def air_mixer_inverse(wrench, p):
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
def air_derivatives(t, x, u, p):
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
    wrench = air_mixer(Om * Om, p)  # eq. 13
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
    xdot = np.empty(x.shape[0])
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
def air_step(x, u, p, dt):
    """One RK4 step of :func:`derivatives`; returns the new state (``x`` is untouched)."""
    k1 = air_derivatives(0.0, x, u, p)
    k2 = air_derivatives(0.0, x + 0.5 * dt * k1, u, p)
    k3 = air_derivatives(0.0, x + 0.5 * dt * k2, u, p)
    k4 = air_derivatives(0.0, x + dt * k3, u, p)
    return combine(x, k1, k2, k3, k4, dt)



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
def water_derivatives(t, x, u, p, m, Iz):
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
    xdot = np.empty(x.shape[0])
    # kinematics, eq. 19
    xdot[0] = c * nu[0] - s * nu[1]
    xdot[1] = s * nu[0] + c * nu[1]
    xdot[2] = nu[2]
    xdot[3:6] = nu_dot
    return xdot


@njit(cache=True)
def water_step(x, u, p, m, Iz, dt):
    """One RK4 step of :func:`derivatives`; returns the new state."""
    k1 = water_derivatives(0.0, x, u, p, m, Iz)
    k2 = water_derivatives(0.0, x + 0.5 * dt * k1, u, p, m, Iz)
    k3 = water_derivatives(0.0, x + 0.5 * dt * k2, u, p, m, Iz)
    k4 = water_derivatives(0.0, x + dt * k3, u, p, m, Iz)
    return combine(x, k1, k2, k3, k4, dt)


@njit(cache=True)
def body_velocity(omega_l, omega_r, p):
    """Wheel speeds -> ``(u, r)``: forward speed (m/s, eq. 16), yaw rate (rad/s, eq. 17)."""
    R, L = p.wheel_radius_m, p.track_m
    return R * (omega_l + omega_r) / 2.0, R / L * (omega_l - omega_r)


@njit(cache=True)
def wheel_speeds(u_m_s, r_rad_s, p):
    """``(u, r)`` wanted -> ``(omega_l, omega_r)``, eq. 16–17 inverted, each clipped."""
    R, L, lim = p.wheel_radius_m, p.track_m, p.wheel_speed_max_rad_s
    common = u_m_s / R
    diff = L * r_rad_s / (2.0 * R)
    wl = min(max(common + diff, -lim), lim)
    wr = min(max(common - diff, -lim), lim)
    return wl, wr


@njit(cache=True)
def ground_derivatives(t, x, u, p):
    """``xdot = f(t, x, u, p)`` of the rover (eq. 18)."""
    ub, r = body_velocity(u[0], u[1], p)
    xdot = np.empty(x.shape[0])
    xdot[0] = ub * math.cos(x[2])
    xdot[1] = ub * math.sin(x[2])
    xdot[2] = r
    return xdot


@njit(cache=True)
def ground_step(x, u, p, dt):
    """One RK4 step of :func:`derivatives`; returns the new state."""
    k1 = ground_derivatives(0.0, x, u, p)
    k2 = ground_derivatives(0.0, x + 0.5 * dt * k1, u, p)
    k3 = ground_derivatives(0.0, x + 0.5 * dt * k2, u, p)
    k4 = ground_derivatives(0.0, x + dt * k3, u, p)
    return combine(x, k1, k2, k3, k4, dt)



@njit(cache=True)
def fly_control(x, target, ctrl, k, lim, air, dt):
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
    rotor_cmd = air_mixer_inverse(wrench, air)  # eq. 13 inverted, clipped to the motors
    debug = np.empty(8)
    debug[0], debug[1], debug[2], debug[3] = F_T, Mx, My, Mz
    debug[4], debug[5], debug[6], debug[7] = phi_des, theta_des, psi_des, zdot_des
    return rotor_cmd, new, debug


@njit(cache=True)
def sail_control(x, target, ctrl, k, lim, wp, dt):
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
    debug = np.empty(4)
    debug[0], debug[1], debug[2], debug[3] = u_des, F_des, psi_des, M_des
    return pumps, new, debug


@njit(cache=True)
def drive_control(x, target, ctrl, k, lim, gp, dt):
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
    debug = np.empty(3)
    debug[0], debug[1], debug[2] = u_des, psi_des, r_des
    return wheels, new, debug


@njit(cache=True)
def run_fly_estimated(x, target, ctrl, wind_ned, k, lim, ap, dt, n, record, floor_d, armed,
                      x_err, rotor_fault):
    """:func:`run_fly` with the controller seeing ``x + x_err``: the estimator's error
    (estimate minus truth, 16), held over the chunk as the vehicle's estimator runs at the
    vehicle update rate. ``rotor_fault`` (8): per rotor A-D the scale of its commanded speed
    ``[0:4]`` (0 a dead rotor, 1 healthy) and a speed it is stuck at ``[4:8]`` (rad/s, < 0
    none): injected failures (:mod:`amsim.failures`); the rotor model sees what the motor does."""
    hist = np.empty((n if record else 1, 28))
    u = np.zeros(7)
    u[4:7] = wind_ned
    impact = 0.0
    for i in range(n):
        cmd, ctrl, dbg = fly_control(x + x_err, target, ctrl, k, lim, ap, dt)
        if not armed:
            cmd[:] = 0.0
        for j in range(4):
            cmd[j] = rotor_fault[4 + j] if rotor_fault[4 + j] >= 0.0 else cmd[j] * rotor_fault[j]
        row = i if record else 0
        hist[row, 0:16] = x
        hist[row, 16:16 + 4] = cmd
        hist[row, 16 + 4:] = dbg
        u[0:4] = cmd
        x = air_step(x, u, ap, dt)
        if x[_D] >= floor_d:
            vd = R_BE(x[_ROLL], x[_PITCH], x[_YAW])[2, :] @ x[_U:_W + 1]
            if vd > 0.0:
                impact = max(impact, vd)
                x[_ROLL] = 0.0
                x[_PITCH] = 0.0
                x[_U:_R + 1] = 0.0
            x[_D] = floor_d
    return x, ctrl, hist, impact


@njit(cache=True)
def _pair_fault(cmd, fault):
    """Two actuators' commands as failed motors give them (in place): scaled, or stuck."""
    for j in range(2):
        cmd[j] = fault[2 + j] if fault[2 + j] >= 0.0 else cmd[j] * fault[j]


@njit(cache=True)
def run_drive_estimated(x, target, ctrl, k, lim, gp, dt, n, record, x_err, wheel_fault):
    """:func:`run_drive` with the controller seeing ``x + x_err`` (``n, e, psi`` error);
    ``wheel_fault`` (4): wheels E, F's scales ``[0:2]`` and stuck commands ``[2:4]`` (< 0 none)."""
    hist = np.empty((n if record else 1, 8))
    for i in range(n):
        wheels, ctrl, dbg = drive_control(x + x_err, target, ctrl, k, lim, gp, dt)
        _pair_fault(wheels, wheel_fault)
        row = i if record else 0
        hist[row, 0:3] = x
        hist[row, 3:5] = wheels
        hist[row, 5:] = dbg
        x = ground_step(x, wheels, gp, dt)
    return x, ctrl, hist


@njit(cache=True)
def run_sail_estimated(x, target, ctrl, disturbance, k, lim, wp, m, Iz, dt, n, record, x_err,
                       pump_fault):
    """:func:`run_sail` with the controller seeing ``x + x_err`` (``n, e, psi, u, v, r``);
    ``pump_fault`` (4): pumps G, H's scales and stuck commands, as ``wheel_fault``."""
    hist = np.empty((n if record else 1, 12))
    u = np.zeros(7)
    u[2:7] = disturbance
    for i in range(n):
        pumps, ctrl, dbg = sail_control(x + x_err, target, ctrl, k, lim, wp, dt)
        _pair_fault(pumps, pump_fault)
        row = i if record else 0
        hist[row, 0:6] = x
        hist[row, 6:8] = pumps
        hist[row, 8:] = dbg
        u[0:2] = pumps
        x = water_step(x, u, wp, m, Iz, dt)
    return x, ctrl, hist

