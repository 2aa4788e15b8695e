"""The physics of the robot against the paper's equations: driving and sailing (eq. 15–36,
Table 1) and the integrator. Frames and flying: test_physics.py.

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
from amsim.physics import ground, water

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


# ---------------------------------------------------------------- ground (eq. 15–18)


def _ground_run(x, wheels, n, dt=DT):
    for _ in range(n):
        x = ground.step(x, wheels, GP, dt)
    return x


@pytest.mark.parametrize("psi0", [0.0, 0.7, math.pi, -2.0])
@pytest.mark.parametrize("omega", [10.0, -5.0])
def test_straight_drive_along_heading(psi0, omega):
    x = _ground_run(np.array([1.0, -2.0, psi0]), np.array([omega, omega]), 800)
    dist = GP.wheel_radius_m * omega * 2.0
    np.testing.assert_allclose(x, [1.0 + dist * math.cos(psi0), -2.0 + dist * math.sin(psi0),
                                   psi0], atol=1e-12)


@pytest.mark.parametrize("omega", [3.0, -7.0])
def test_spin_in_place(omega):
    x = _ground_run(np.array([0.5, 0.5, 0.0]), np.array([omega, -omega]), 400)
    np.testing.assert_allclose(x[0:2], [0.5, 0.5], atol=1e-12)
    r = GP.wheel_radius_m / GP.track_m * (omega - (-omega))  # eq. 17
    assert x[2] == pytest.approx(r * 1.0, rel=1e-12)


def test_circle_at_constant_wheel_speeds():
    """Unequal constant wheel speeds drive a circle of radius u / r (eq. 18)."""
    wl, wr = 12.0, 8.0
    _, r = ground.body_velocity(wl, wr, GP)
    period = 2 * math.pi / abs(r)
    n = 2000
    x = _ground_run(np.zeros(3), np.array([wl, wr]), n, dt=period / n)
    np.testing.assert_allclose(x[0:2], 0.0, atol=1e-9)
    assert x[2] == pytest.approx(2 * math.pi, rel=1e-12)


#: Table 1, ground columns: (E, F) -> sign of (u, r)
TABLE1_GROUND = {
    "Forward": ((1, 1), (1, 0)),
    "Backward": ((-1, -1), (-1, 0)),
    "Yaw +ve": ((1, -1), (0, 1)),
    "Yaw -ve": ((-1, 1), (0, -1)),
}


@pytest.mark.parametrize("row", sorted(TABLE1_GROUND))
def test_table1_ground_rows(row):
    (e, f), signs = TABLE1_GROUND[row]
    u, r = ground.body_velocity(10.0 * e, 10.0 * f, GP)
    assert (np.sign(u), np.sign(r)) == signs
    x = _ground_run(np.zeros(3), np.array([10.0 * e, 10.0 * f]), 40)
    assert np.sign(x[2]) == signs[1]


@SETTINGS
@given(st.floats(-100, 100), st.floats(-100, 100))
def test_wheel_speeds_clip_to_table4(u, r):
    wl, wr = ground.wheel_speeds(u, r, GP)
    lim = GP.wheel_speed_max_rad_s
    assert lim == 26.0
    assert -lim <= wl <= lim
    assert -lim <= wr <= lim


@SETTINGS
@given(st.floats(-26, 26), st.floats(-26, 26))
def test_wheel_speeds_invert_body_velocity(wl, wr):
    u, r = ground.body_velocity(wl, wr, GP)
    wl2, wr2 = ground.wheel_speeds(u, r, GP)
    assert wl2 == pytest.approx(wl, abs=1e-9)
    assert wr2 == pytest.approx(wr, abs=1e-9)


# ---------------------------------------------------------------- water (eq. 19–36)


def _water_run(x, u, n, wp=WP, dt=DT):
    for _ in range(n):
        x = water.step(x, u, wp, M_KG, IZ, dt)
    return x


@pytest.mark.parametrize("thrust", [0.3, 1.0, 2.0])
def test_steady_surge_speed(thrust):
    u = np.zeros(water.N_INPUT)
    u[0] = u[1] = thrust / 2
    x = _water_run(np.zeros(6), u, 400 * 30)
    expected = water.steady_surge_speed(thrust, WP)
    assert expected == pytest.approx(thrust / -WP.X_u_kg_s, rel=1e-15)
    assert x[3] == pytest.approx(expected, abs=1e-4)
    np.testing.assert_allclose(x[[1, 2, 4, 5]], 0.0, atol=1e-12)
    assert x[0] > 0.9 * expected * 30 - 2.0


def test_steady_surge_speed_with_quadratic_damping():
    wp = kernel(dataclasses.replace(P.water, X_uu_kg_m=-3.0))
    u = np.zeros(water.N_INPUT)
    u[0] = u[1] = 1.0
    x = _water_run(np.zeros(6), u, 400 * 30, wp=wp)
    v = water.steady_surge_speed(2.0, wp)
    assert 5.7 * v + 3.0 * v * v == pytest.approx(2.0, rel=1e-12)
    assert x[3] == pytest.approx(v, abs=1e-4)


#: Table 1, water columns: (G, H) -> sign of yaw rate r
TABLE1_WATER = {
    "Forward": ((1.0, 1.0), 0),
    "Yaw +ve": ((1.0, 0.0), 1),
    "Yaw -ve": ((0.0, 1.0), -1),
}


@pytest.mark.parametrize("row", sorted(TABLE1_WATER))
def test_table1_water_rows(row):
    (g, h), sign = TABLE1_WATER[row]
    tau = water.pump_wrench(g, h, WP)
    assert tau[0] > 0 and tau[1] == 0.0
    assert np.sign(tau[2]) == sign
    u = np.zeros(water.N_INPUT)
    u[0], u[1] = g, h
    x = _water_run(np.zeros(6), u, 400)
    assert x[3] > 0
    if sign == 0:
        assert abs(x[5]) < 1e-12 and abs(x[2]) < 1e-12
    else:
        assert np.sign(x[5]) == sign and np.sign(x[2]) == sign


@SETTINGS
@given(st.floats(-10, 10), st.floats(-3, 3))
def test_pump_allocation_in_range(F, M):
    fp, fs = water.pump_allocation(F, M, WP)
    assert 0.0 <= fp <= WP.pump_thrust_max_N
    assert 0.0 <= fs <= WP.pump_thrust_max_N


@SETTINGS
@given(st.floats(0.0, 2.0), st.floats(0.0, 2.0))
def test_pump_allocation_reproduces_eq26_when_unclipped(fp, fs):
    tau = water.pump_wrench(fp, fs, WP)
    F, M = tau[0], tau[2]
    fp2, fs2 = water.pump_allocation(F, M, WP)
    # eq. 26, written out
    assert fp2 == pytest.approx(F / 2 + M / (2 * WP.pump_offset_m), abs=1e-12)
    assert fs2 == pytest.approx(F / 2 - M / (2 * WP.pump_offset_m), abs=1e-12)
    assert fp2 == pytest.approx(fp, abs=1e-12)
    assert fs2 == pytest.approx(fs, abs=1e-12)


def _kinetic_energy(nu, wp):
    return 0.5 * nu @ water.mass_matrix(wp, M_KG, IZ) @ nu


nu_strategy = st.tuples(st.floats(-2, 2), st.floats(-1, 1), st.floats(-2, 2)).filter(
    lambda v: max(abs(c) for c in v) > 1e-3)


@SETTINGS
@given(nu_strategy, st.floats(-0.1, 0.1), st.floats(-2.0, 0.0), st.floats(-0.5, 0.5))
def test_kinetic_energy_decreases_without_thrust(nu, x_g, quad, cross):
    """Damping dissipates and Coriolis (C_RB + C_A) does no work: d/dt 1/2 nu^T M nu
    = -nu^T D nu, so the energy falls at every step."""
    wp = kernel(dataclasses.replace(P.water, x_g_m=x_g, X_uu_kg_m=quad, Y_vv_kg_m=quad,
                                    N_rr_kg_m2=quad, Y_rdot_kg_m=cross, N_vdot_kg_m=cross))
    x = np.zeros(6)
    x[3:6] = nu
    u = np.zeros(water.N_INPUT)
    # power balance, at the start
    xdot = water.derivatives(0.0, x, u, wp, M_KG, IZ)
    M = water.mass_matrix(wp, M_KG, IZ)
    power = x[3:6] @ M @ xdot[3:6]
    dissipation = x[3:6] @ water.damping(x[3:6], wp)
    assert power == pytest.approx(-dissipation, rel=1e-9, abs=1e-12)
    assert abs(x[3:6] @ water.coriolis(x[3:6], x[3:6], wp, M_KG)) < 1e-12
    energy = _kinetic_energy(x[3:6], wp)
    for _ in range(100):
        x = water.step(x, u, wp, M_KG, IZ, 0.01)
        e = _kinetic_energy(x[3:6], wp)
        assert e < energy
        energy = e


def test_mass_matrix_is_symmetric_positive_definite():
    M = water.mass_matrix(WP, M_KG, IZ)
    np.testing.assert_array_equal(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    np.testing.assert_allclose(np.diag(M), [M_KG + 2.45, M_KG + 6.06, IZ + 0.12])


def test_mass_matrix_is_eq22_plus_eq30():
    wp = kernel(dataclasses.replace(P.water, x_g_m=0.05, Y_rdot_kg_m=-0.3, N_vdot_kg_m=-0.2))
    m, iz = M_KG, IZ
    expected = np.array([[m + 2.45, 0, 0],
                         [0, m + 6.06, m * 0.05 + 0.3],
                         [0, m * 0.05 + 0.2, iz + 0.12]])
    np.testing.assert_allclose(water.mass_matrix(wp, m, iz), expected, rtol=1e-14)


def test_current_carries_the_boat():
    """Damping acts on the water-relative velocity (eq. 29): with no thrust the boat
    ends up moving with the current."""
    u = np.zeros(water.N_INPUT)
    u[2], u[3] = 0.3, -0.2
    x = _water_run(np.zeros(6), u, 400 * 40)
    xdot = water.derivatives(0.0, x, u, WP, M_KG, IZ)
    np.testing.assert_allclose(xdot[0:2], [0.3, -0.2], atol=1e-4)


def test_sway_force_pushes_sideways():
    u = np.zeros(water.N_INPUT)
    u[5] = 1.0  # tau_y, N
    x = _water_run(np.zeros(6), u, 400 * 30)
    assert x[4] == pytest.approx(1.0 / -WP.Y_v_kg_s, abs=1e-4)
    assert x[1] > 0  # east, at heading 0


# ---------------------------------------------------------------- integrator


@pytest.mark.parametrize("dt", [0.1, 0.05])
def test_rk4_is_fourth_order(dt):
    """Halving dt divides the error of a spinning rover (exact solution known) by ~16."""
    wl, wr = 14.0, 6.0
    u, r = ground.body_velocity(wl, wr, GP)

    def err(h):
        n = round(2.0 / h)
        x = _ground_run(np.zeros(3), np.array([wl, wr]), n, dt=h)
        t = n * h
        exact = np.array([u / r * math.sin(r * t), u / r * (1 - math.cos(r * t)), r * t])
        return np.abs(x - exact).max()

    ratio = err(dt) / err(dt / 2)
    assert 12.0 < ratio < 20.0
