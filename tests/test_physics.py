"""The physics of the robot against the paper's equations: frames and flying (eq. 1–14,
Table 1). Driving, sailing and the integrator: test_physics_ground_water.py.

Every test is deterministic: hypothesis runs derandomised, with a fixed example budget.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from amsim.params import Params, kernel
from amsim.physics import air
from amsim.physics.frames import R_BE, J_euler, ssa

SETTINGS = settings(derandomize=True, deadline=None, max_examples=60,
                    suppress_health_check=[HealthCheck.too_slow])

P = Params()
AP = kernel(P.air)
GP = kernel(P.ground)
WP = kernel(P.water)
M_KG, IZ = P.air.mass_kg, P.air.Izz_kg_m2
DT = 1.0 / 400.0

angle = st.floats(-math.pi, math.pi, allow_nan=False)
pitch = st.floats(-1.4, 1.4, allow_nan=False)  # away from J's singularity at +-pi/2


# ---------------------------------------------------------------- frames (eq. 1–4)


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


@SETTINGS
@given(angle, st.floats(-math.pi / 2, math.pi / 2), angle)
def test_R_BE_is_a_rotation(phi, theta, psi):
    R = R_BE(phi, theta, psi)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


@SETTINGS
@given(angle, st.floats(-math.pi / 2, math.pi / 2), angle)
def test_R_BE_is_zyx_product(phi, theta, psi):
    np.testing.assert_allclose(R_BE(phi, theta, psi), _rz(psi) @ _ry(theta) @ _rx(phi),
                               atol=1e-12)


@pytest.mark.parametrize(("phi", "theta", "psi", "body", "earth"), [
    (0.0, 0.0, math.pi / 2, (1, 0, 0), (0, 1, 0)),   # nose east: body x is east
    (0.0, math.pi / 2, 0.0, (1, 0, 0), (0, 0, -1)),  # nose up: body x points up (-d)
    (math.pi / 2, 0.0, 0.0, (0, 1, 0), (0, 0, 1)),   # right wing down: body y is down
])
def test_R_BE_directions(phi, theta, psi, body, earth):
    np.testing.assert_allclose(R_BE(phi, theta, psi) @ np.array(body, float), earth, atol=1e-15)


@SETTINGS
@given(angle, pitch, angle, st.lists(st.floats(-3, 3), min_size=3, max_size=3))
def test_J_gives_euler_rates_of_body_rates(phi, theta, psi, w):
    """d/dt R(euler) with euler' = J w is R [w]x (eq. 2, 4): central finite difference."""
    w = np.array(w)
    e = np.array([phi, theta, psi])
    edot = J_euler(phi, theta) @ w
    h = 1e-6
    Rp = R_BE(*(e + h * edot))
    Rm = R_BE(*(e - h * edot))
    dR = (Rp - Rm) / (2 * h)
    np.testing.assert_allclose(dR, R_BE(phi, theta, psi) @ _skew(w), atol=2e-6)


def test_J_at_level_is_identity():
    np.testing.assert_array_equal(J_euler(0.0, 0.0), np.eye(3))


@SETTINGS
@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_ssa_wraps_into_half_open_interval(a):
    s = ssa(a)
    assert -math.pi <= s < math.pi
    k = (a - s) / (2 * math.pi)
    assert abs(k - round(k)) < 1e-9


@pytest.mark.parametrize(("a", "expected"), [
    (0.0, 0.0), (1.0, 1.0), (-1.0, -1.0), (math.pi, -math.pi), (-math.pi, -math.pi),
    (3 * math.pi / 2, -math.pi / 2), (-3 * math.pi / 2, math.pi / 2), (2 * math.pi, 0.0),
    (7.0, 7.0 - 2 * math.pi),
])
def test_ssa_values(a, expected):
    assert ssa(a) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("a", [math.nextafter(-math.pi, -4.0), math.nextafter(-math.pi, 0.0),
                               math.nextafter(math.pi, 4.0), math.nextafter(math.pi, 0.0),
                               math.nextafter(-3 * math.pi, -10.0), -1e-300])
def test_ssa_rounding_edge_never_returns_pi(a):
    """(a + pi) % 2pi rounds up to exactly 2pi just below -pi; the result must stay < pi."""
    s = ssa(a)
    assert -math.pi <= s < math.pi


# ---------------------------------------------------------------- air (eq. 5–14)


def _air_state(rotor=0.0):
    x = np.zeros(air.N_STATE)
    x[12:16] = rotor
    return x


def _air_run(x, u, ap, dt, n):
    for _ in range(n):
        x = air.step(x, u, ap, dt)
    return x


def test_hover_stays_put():
    om = air.hover_rotor_speed(AP)
    assert 4 * AP.b_N_s2 * om ** 2 == pytest.approx(AP.mass_kg * AP.g_m_s2, rel=1e-14)
    x0 = _air_state(om)
    u = np.zeros(air.N_INPUT)
    u[0:4] = om
    x = _air_run(x0, u, AP, DT, 4000)  # 10 s
    np.testing.assert_allclose(x[0:12], 0.0, atol=1e-9)
    np.testing.assert_allclose(x[12:16], om, rtol=1e-14)


def test_free_fall_without_drag_is_g_t2_over_2():
    ap = kernel(dataclasses.replace(P.air, drag_area_x_m2=0.0, drag_area_y_m2=0.0,
                                    drag_area_z_m2=0.0))
    x = _air_state(0.0)
    u = np.zeros(air.N_INPUT)
    n = 400
    for i in range(1, n + 1):
        x = air.step(x, u, ap, DT)
        t = i * DT
        assert x[2] == pytest.approx(0.5 * ap.g_m_s2 * t * t, abs=1e-6)
        assert x[8] == pytest.approx(ap.g_m_s2 * t, abs=1e-6)
    np.testing.assert_allclose(x[[0, 1, 3, 4, 5, 6, 7, 9, 10, 11]], 0.0, atol=1e-12)


def test_free_fall_with_drag_is_slower_and_tends_to_terminal_speed():
    x = _air_state(0.0)
    u = np.zeros(air.N_INPUT)
    x1 = _air_run(x, u, AP, DT, 400)
    assert 0.0 < x1[2] < 0.5 * AP.g_m_s2 - 1e-3
    x20 = _air_run(x1, u, AP, DT, 400 * 19)
    v_term = math.sqrt(2 * AP.mass_kg * AP.g_m_s2 / (AP.rho_air_kg_m3 * AP.drag_area_z_m2))
    assert x20[8] == pytest.approx(v_term, rel=1e-3)


def test_wind_drags_a_hovering_robot_along():
    """f_air of eq. 11 acts on the air-relative velocity, quadratic per body axis."""
    om = air.hover_rotor_speed(AP)
    u = np.zeros(air.N_INPUT)
    u[0:4] = om
    u[5] = 3.0  # air moving east at 3 m/s
    x0 = _air_state(om)
    xdot = air.derivatives(0.0, x0, u, AP)
    k = 0.5 * AP.rho_air_kg_m3 * AP.drag_area_y_m2 / AP.mass_kg
    assert xdot[7] == pytest.approx(k * 9.0, rel=1e-12)
    x = _air_run(x0, u, AP, DT, 400 * 30)
    assert 1.0 < x[7] < 3.0  # quadratic drag: approaches the wind speed like 1/t
    assert x[1] > 0
    np.testing.assert_allclose(x[[0, 2, 3, 4, 5, 6, 8, 9, 10, 11]], 0.0, atol=1e-9)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pure_yaw_torque_gives_pure_yaw(sign):
    """Table 1 Yaw +ve: B, D faster than A, C (eq. 13's -d, d, -d, d row); lag irrelevant."""
    om = air.hover_rotor_speed(AP)
    hi = om * 1.1
    lo = math.sqrt(2 * om * om - hi * hi)  # same total thrust: F_T = m g
    speeds = np.array([lo, hi, lo, hi]) if sign > 0 else np.array([hi, lo, hi, lo])
    x = _air_state()
    x[12:16] = speeds
    u = np.zeros(air.N_INPUT)
    u[0:4] = speeds
    x = _air_run(x, u, AP, DT, 800)  # 2 s
    assert sign * x[5] > 0.1
    assert sign * x[11] > 0.0
    np.testing.assert_allclose(x[[0, 1, 3, 4, 6, 7, 9, 10]], 0.0, atol=1e-9)
    # the yaw acceleration is M_z / I_zz, eq. 14
    Mz = AP.d_N_m_s2 * (hi * hi - lo * lo) * 2 * sign
    assert x[11] == pytest.approx(Mz / AP.Izz_kg_m2 * 2.0, rel=1e-9)


rotor_speeds = st.lists(st.floats(0.0, P.air.rotor_speed_max_rad_s), min_size=4, max_size=4)


@SETTINGS
@given(rotor_speeds)
def test_mixer_inverse_round_trip(speeds):
    om = np.array(speeds)
    wrench = air.mixer(om * om, AP)
    back = air.mixer_inverse(wrench, AP)
    scale = AP.rotor_speed_max_rad_s ** 2
    np.testing.assert_allclose(back * back, om * om, atol=1e-9 * scale)
    np.testing.assert_allclose(air.mixer(back * back, AP), wrench, rtol=1e-9, atol=1e-9)


@SETTINGS
@given(st.floats(-500, 500), st.floats(-50, 50), st.floats(-50, 50), st.floats(-50, 50),
       st.floats(0.0, 60.0))
def test_mixer_inverse_clips_to_motor_range(F, Mx, My, Mz, om_min):
    ap = kernel(dataclasses.replace(P.air, rotor_speed_min_rad_s=om_min))
    om = air.mixer_inverse(np.array([F, Mx, My, Mz]), ap)
    assert np.all(np.isfinite(om))
    assert np.all(om >= om_min - 1e-9)  # (a subnormal om_min squares to 0)
    assert np.all(om <= ap.rotor_speed_max_rad_s)


#: Table 1, air columns: rotor speed levels A-D, then which of (F_T, M_x, M_y, M_z)
#: has which sign (None: the row does not move it).
TABLE1_AIR = {
    "Roll +ve": ((2, 1, 1, 2), (None, 1, 0, 0)),
    "Roll -ve": ((1, 2, 2, 1), (None, -1, 0, 0)),
    "Pitch +ve": ((2, 2, 1, 1), (None, 0, 1, 0)),
    "Pitch -ve": ((1, 1, 2, 2), (None, 0, -1, 0)),
    "Yaw +ve": ((1, 2, 1, 2), (None, 0, 0, 1)),
    "Yaw -ve": ((2, 1, 2, 1), (None, 0, 0, -1)),
}


@pytest.mark.parametrize("row", sorted(TABLE1_AIR))
def test_table1_air_rows_from_mixer(row):
    levels, signs = TABLE1_AIR[row]
    om = 40.0 * np.array(levels, float)
    w = air.mixer(om * om, AP)
    for value, sign in zip(w, signs, strict=True):
        if sign is None:
            continue
        if sign == 0:
            assert abs(value) < 1e-12
        else:
            assert np.sign(value) == sign


def test_table1_up_has_more_thrust_than_down():
    up = air.mixer((40.0 * np.full(4, 2.0)) ** 2, AP)
    down = air.mixer((40.0 * np.full(4, 1.0)) ** 2, AP)
    assert up[0] > down[0] > 0
    np.testing.assert_allclose(up[1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(down[1:], 0.0, atol=1e-12)


@pytest.mark.parametrize(("axis", "faster"), [
    (1, {0, 3}),  # +roll: A, D faster (Table 1 Roll +ve)
    (2, {0, 1}),  # +pitch: A, B faster (Table 1 Pitch +ve)
    (3, {1, 3}),  # +yaw: B, D faster (Table 1 Yaw +ve)
])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_table1_air_rows_from_mixer_inverse(axis, faster, sign):
    wrench = np.zeros(4)
    wrench[0] = AP.mass_kg * AP.g_m_s2
    wrench[axis] = 0.3 * sign
    om = air.mixer_inverse(wrench, AP)
    fast = faster if sign > 0 else {0, 1, 2, 3} - faster
    slow = {0, 1, 2, 3} - fast
    assert min(om[i] for i in fast) > max(om[i] for i in slow)
    a, b = sorted(fast)
    c, d = sorted(slow)
    assert om[a] == pytest.approx(om[b], rel=1e-12)
    assert om[c] == pytest.approx(om[d], rel=1e-12)


@pytest.mark.parametrize("p_sign", [1.0, -1.0])
@pytest.mark.parametrize("r_sign", [1.0, -1.0])
def test_gyro_term_couples_roll_rate_into_pitch(p_sign, r_sign):
    """eq. 12/14: q' = J_r p Om_r / I_yy with Om_r = Om_A - Om_B + Om_C - Om_D."""
    om = air.hover_rotor_speed(AP)
    hi, lo = om * 1.05, om * 0.95
    speeds = np.array([hi, lo, hi, lo]) if r_sign > 0 else np.array([lo, hi, lo, hi])
    x = _air_state()
    x[12:16] = speeds
    x[9] = 0.5 * p_sign
    u = np.zeros(air.N_INPUT)
    u[0:4] = speeds
    om_r = speeds[0] - speeds[1] + speeds[2] - speeds[3]
    xdot = air.derivatives(0.0, x, u, AP)
    expected = AP.rotor_inertia_kg_m2 * x[9] * om_r / AP.Iyy_kg_m2
    assert expected != 0.0
    assert xdot[10] == pytest.approx(expected, rel=1e-12)
    assert xdot[9] == pytest.approx(0.0, abs=1e-12)  # M_x = 0, q = 0
    x1 = air.step(x, u, AP, 1e-3)
    assert np.sign(x1[10]) == np.sign(p_sign * om_r)
    # with a pitch rate instead, the roll rate responds: p' = -J_r q Om_r / I_xx
    x2 = x.copy()
    x2[9], x2[10] = 0.0, 0.5 * p_sign
    xdot2 = air.derivatives(0.0, x2, u, AP)
    assert xdot2[9] == pytest.approx(-AP.rotor_inertia_kg_m2 * x2[10] * om_r / AP.Ixx_kg_m2,
                                     rel=1e-12)


_vec3 = st.lists(st.floats(-3, 3), min_size=3, max_size=3)
_speeds4 = st.lists(st.floats(0.0, 120.0), min_size=4, max_size=4)


@SETTINGS
@given(_vec3, _vec3, _speeds4, st.one_of(st.none(), _speeds4),
       st.floats(0.05, 0.2), st.floats(0.05, 0.2), st.floats(0.05, 0.3))
def test_force_free_body_conserves_momentum(w, v, speeds, cmd, ixx, iyy, izz):
    """No thrust, drag or gravity, rotors held or spinning up (cmd): the earth-frame
    velocity R V and the total angular momentum L^E = R (I w + [0, 0, J_r Om_r]) are
    conserved. This checks eq. 14's Coriolis, Euler, gyroscopic (M_pg) and counter-torque
    (M_IC) terms and their signs against the mechanics they come from. With the rotors
    held, the gyro term does no work: 1/2 w^T I w is conserved too."""
    jr = 1e-3
    ap = kernel(dataclasses.replace(P.air, b_N_s2=0.0, d_N_m_s2=0.0, g_m_s2=0.0,
                                    Ixx_kg_m2=ixx, Iyy_kg_m2=iyy, Izz_kg_m2=izz,
                                    rotor_inertia_kg_m2=jr, drag_area_x_m2=0.0,
                                    drag_area_y_m2=0.0, drag_area_z_m2=0.0,
                                    motor_time_constant_s=0.05))
    x = _air_state()
    x[6:9] = v
    x[9:12] = w
    x[12:16] = speeds
    u = np.zeros(air.N_INPUT)
    u[0:4] = speeds if cmd is None else cmd
    inertia = np.diag([ixx, iyy, izz])

    def momentum(x):
        om = x[12:16]
        h = np.array([0.0, 0.0, jr * (om[0] - om[1] + om[2] - om[3])])
        return R_BE(x[3], x[4], x[5]) @ (inertia @ x[9:12] + h)

    def velocity(x):
        return R_BE(x[3], x[4], x[5]) @ x[6:9]

    def energy(x):
        return 0.5 * x[9:12] @ inertia @ x[9:12]

    L0, V0, E0 = momentum(x), velocity(x), energy(x)
    for _ in range(200):
        x = air.step(x, u, ap, 1e-3)
        if abs(x[4]) > 1.3:  # ZYX Euler angles near their singularity: stop there
            break
    np.testing.assert_allclose(momentum(x), L0, atol=1e-6 * (1 + np.abs(L0).max()))
    np.testing.assert_allclose(velocity(x), V0, atol=1e-6 * (1 + np.abs(V0).max()))
    if cmd is None:
        assert energy(x) == pytest.approx(E0, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize(("faster", "sign"), [((0, 2), -1.0), ((1, 3), 1.0)])
def test_rotor_spin_up_counter_torque(faster, sign):
    """M_IC of eq. 12: spinning up A, C (which turn about +z_B) yaws the body the other
    way, -J_r dOm_r/dt; B, D the opposite. Rotor drag torque is switched off (d = 0)."""
    ap = kernel(dataclasses.replace(P.air, d_N_m_s2=0.0))
    om = air.hover_rotor_speed(ap)
    x = _air_state(om)
    u = np.zeros(air.N_INPUT)
    u[0:4] = om
    for i in faster:
        u[i] = om + 10.0
    xdot = air.derivatives(0.0, x, u, ap)
    om_r_dot = sign * -2 * 10.0 / ap.motor_time_constant_s
    assert xdot[11] == pytest.approx(-ap.rotor_inertia_kg_m2 * om_r_dot / ap.Izz_kg_m2,
                                     rel=1e-12)
    assert np.sign(xdot[11]) == sign


def test_motor_lag_is_first_order():
    x = _air_state(0.0)
    u = np.zeros(air.N_INPUT)
    u[0:4] = 100.0
    tau = AP.motor_time_constant_s
    n = round(tau / 1e-4)
    x = _air_run(x, u, AP, 1e-4, n)
    np.testing.assert_allclose(x[12:16], 100.0 * (1 - math.exp(-1)), rtol=1e-6)
