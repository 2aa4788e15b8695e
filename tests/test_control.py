"""The paper's controllers (eq. 37–48), the PID element, and closed-loop runs.

Closed-loop checks read the debug columns of the history (DEBUG_NAMES of each control
module), which hold the commanded values before the actuators.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from amsim import actuators, closed_loop, paper
from amsim.control import drive as drive_ctl
from amsim.control import fly as fly_ctl
from amsim.control import sail as sail_ctl
from amsim.control.pid import clip, pid
from amsim.metrics import step_metrics
from amsim.params import Params, kernel
from amsim.physics import air, water

SETTINGS = settings(derandomize=True, deadline=None, max_examples=100)
P = Params()
HZ = 400.0
DT = 1.0 / HZ


# ---------------------------------------------------------------- closed-loop helpers


def fly(params=P, target=(2.0, 2.0, -2.0, 0.0), seconds=12.0, x0=None, wind=(0.0, 0.0, 0.0)):
    ap = kernel(params.air)
    if x0 is None:
        x0 = np.zeros(air.N_STATE)
        x0[12:16] = air.hover_rotor_speed(ap)
    n = round(seconds * HZ) + 1
    out = closed_loop.run_fly(x0, fly_ctl.make_target(*target), np.zeros(fly_ctl.N_CTRL),
                              np.array(wind, float), kernel(params.fly), kernel(params.limits),
                              ap, DT, n, True)
    return out[0], out[2]


def drive(params=P, target=(8.0, 8.0), seconds=12.0, x0=(0.0, 0.0, math.pi)):
    n = round(seconds * HZ) + 1
    out = closed_loop.run_drive(np.array(x0, float), drive_ctl.make_target(*target),
                                np.zeros(drive_ctl.N_CTRL), kernel(params.drive),
                                kernel(params.limits), kernel(params.ground), DT, n, True)
    return out[0], out[2]


def sail(params=P, target=(5.0, 5.0), seconds=40.0, x0=None, disturbance=(0.0,) * 5):
    x0 = np.zeros(water.N_STATE) if x0 is None else np.array(x0, float)
    n = round(seconds * HZ) + 1
    out = closed_loop.run_sail(x0, sail_ctl.make_target(*target), np.zeros(sail_ctl.N_CTRL),
                               np.array(disturbance, float), kernel(params.sail),
                               kernel(params.limits), kernel(params.water), params.air.mass_kg,
                               params.air.Izz_kg_m2, DT, n, True)
    return out[0], out[2]


def _debug(hist, module, name):
    n_before = hist.shape[1] - module.N_DEBUG
    return hist[:, n_before + module.DEBUG_NAMES.index(name)]


def _scaled(params, section, factor, fields=None):
    group = getattr(params, section)
    names = fields or [f.name for f in dataclasses.fields(group) if f.name.startswith("K_p")]
    return dataclasses.replace(params, **{section: dataclasses.replace(
        group, **{f: getattr(group, f) * factor for f in names})})


# ---------------------------------------------------------------- pid


@SETTINGS
@given(st.floats(-100, 100), st.floats(0, 10), st.floats(0.1, 50))
def test_pid_is_p_only_without_ki_kd(error, kp, lim):
    out, integral = pid(error, 123.0, 5.0, kp, 0.0, 0.0, -lim, lim, 0.01)
    assert out == clip(kp * error, -lim, lim)
    assert integral == 0.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pid_anti_windup_holds_integral_while_saturated(sign):
    integral = 0.0
    history = []
    for _ in range(200):
        out, integral = pid(sign * 5.0, 0.0, integral, 1.0, 2.0, 0.0, -1.0, 1.0, 0.01)
        history.append(integral)
        assert out == sign * 1.0
    assert history[-1] == history[0]
    # once the error reverses the integral unwinds right away
    _, after = pid(-sign * 0.1, 0.0, integral, 1.0, 2.0, 0.0, -1.0, 1.0, 0.01)
    assert sign * (after - integral) < 0


def test_pid_integrates_when_not_saturated():
    integral = 0.0
    for _ in range(100):
        out, integral = pid(0.2, 0.0, integral, 1.0, 2.0, 0.0, -10.0, 10.0, 0.01)
    assert integral == pytest.approx(0.2, rel=1e-12)
    assert out == pytest.approx(0.2 + 2.0 * 0.2, rel=1e-12)


def test_pid_integral_grows_up_to_saturation_then_stops():
    integral, outs = 0.0, []
    for _ in range(1000):
        out, integral = pid(0.5, 0.0, integral, 1.0, 1.0, 0.0, -1.0, 1.0, 0.01)
        outs.append(out)
    assert 1.0 - 0.5 * 0.01 - 1e-12 <= max(outs) <= 1.0  # within one step of hi
    assert integral <= 0.5 + 1e-12  # and the integral stops where kp e + ki I = hi


def test_pid_derivative_term():
    out, _ = pid(0.0, 2.0, 0.0, 1.0, 0.0, 0.25, -10.0, 10.0, 0.01)
    assert out == 0.5


# ---------------------------------------------------------------- single controller updates


def _hover_state():
    x = np.zeros(air.N_STATE)
    x[12:16] = air.hover_rotor_speed(kernel(P.air))
    return x


def _fly_once(target, x=None):
    x = _hover_state() if x is None else x
    cmd, _, dbg = fly_ctl.control(x, fly_ctl.make_target(*target), np.zeros(fly_ctl.N_CTRL),
                                  kernel(P.fly), kernel(P.limits), kernel(P.air), DT)
    return cmd, dict(zip(fly_ctl.DEBUG_NAMES, dbg, strict=True))


def test_fly_at_target_commands_hover():
    cmd, d = _fly_once((0.0, 0.0, 0.0, 0.0))
    assert d["F_T_des_N"] == pytest.approx(P.air.mass_kg * P.air.g_m_s2, rel=1e-15)
    for name in ("M_x_des_N_m", "M_y_des_N_m", "M_z_des_N_m", "phi_des_rad", "theta_des_rad"):
        assert d[name] == 0.0
    np.testing.assert_allclose(cmd, air.hover_rotor_speed(kernel(P.air)), rtol=1e-12)


@pytest.mark.parametrize(("target", "name", "sign"), [
    ((1.0, 0.0, 0.0, 0.0), "theta_des_rad", -1),  # north: nose down (eq. 37: x'' = -g sin)
    ((-1.0, 0.0, 0.0, 0.0), "theta_des_rad", 1),
    ((0.0, 1.0, 0.0, 0.0), "phi_des_rad", 1),     # east: right wing down
    ((0.0, -1.0, 0.0, 0.0), "phi_des_rad", -1),
    ((0.0, 0.0, -1.0, 0.0), "zdot_des_m_s", -1),  # up is -d
    ((0.0, 0.0, 0.0, 0.5), "M_z_des_N_m", 1),
    ((0.0, 0.0, 0.0, -0.5), "M_z_des_N_m", -1),
])
def test_fly_command_signs(target, name, sign):
    _, d = _fly_once(target)
    assert np.sign(d[name]) == sign


def test_fly_climb_asks_more_thrust():
    _, d = _fly_once((0.0, 0.0, -1.0, 0.0))
    assert d["F_T_des_N"] > P.air.mass_kg * P.air.g_m_s2


def test_fly_altitude_is_capped_at_table4_ceiling():
    """Z_des from 0 to -5 m (Table 4): a goal 50 m up asks only for the 5 m climb."""
    _, d = _fly_once((0.0, 0.0, -50.0, 0.0))
    assert d["zdot_des_m_s"] == pytest.approx(P.fly.K_pz * -P.limits.altitude_max_m)


def test_fly_position_error_is_rotated_into_heading():
    """Facing east (psi = pi/2), a goal to the north is to the left: roll left."""
    x = _hover_state()
    x[5] = math.pi / 2
    _, d = _fly_once((1.0, 0.0, 0.0, math.pi / 2), x)
    assert d["phi_des_rad"] < 0
    assert abs(d["theta_des_rad"]) < 1e-12


@pytest.mark.parametrize(("axis", "moment"), [(9, "M_x_des_N_m"), (10, "M_y_des_N_m"),
                                              (11, "M_z_des_N_m")])
@pytest.mark.parametrize("rate", [0.5, -0.5])
def test_fly_rate_loops_damp(axis, moment, rate):
    """eq. 40-42: at the target, a body rate is met by an opposing moment."""
    x = _hover_state()
    x[axis] = rate
    _, d = _fly_once((0.0, 0.0, 0.0, 0.0), x)
    assert np.sign(d[moment]) == -np.sign(rate)


def test_fly_yaw_error_is_wrapped():
    """From psi = 3 to psi_des = -3 the short way is positive (through pi)."""
    x = _hover_state()
    x[5] = 3.0
    _, d = _fly_once((0.0, 0.0, 0.0, -3.0), x)
    assert d["M_z_des_N_m"] > 0


def _drive_once(x, target):
    wheels, _, dbg = drive_ctl.control(np.array(x, float), drive_ctl.make_target(*target),
                                       np.zeros(1), kernel(P.drive), kernel(P.limits),
                                       kernel(P.ground), DT)
    return wheels, dict(zip(drive_ctl.DEBUG_NAMES, dbg, strict=True))


@pytest.mark.parametrize(("x", "target", "r_sign"), [
    ((0, 0, 0.0), (1.0, 1.0), 1),    # goal to the right (east of north): turn right
    ((0, 0, 0.0), (1.0, -1.0), -1),
    ((0, 0, math.pi), (8.0, 8.0), -1),  # Table 5: facing south, goal NE: the short way
    ((0, 0, 0.0), (5.0, 0.0), 0),
])
def test_drive_heading_signs(x, target, r_sign):
    wheels, d = _drive_once(x, target)
    assert np.sign(d["r_des_rad_s"]) == r_sign
    assert np.sign(wheels[0] - wheels[1]) == r_sign  # eq. 17: left faster turns right


def test_drive_speed_cap_and_hold_radius():
    _, d = _drive_once((0, 0, 0.0), (100.0, 0.0))
    assert d["u_des_m_s"] == P.limits.drive_speed_max_m_s
    _, d = _drive_once((0, 0, 0.0), (100.0, 0.0, 0.5))
    assert d["u_des_m_s"] == 0.5
    wheels, d = _drive_once((0, 0, 0.3), (0.01, 0.01))
    assert d["u_des_m_s"] == 0.0 and d["r_des_rad_s"] == 0.0
    np.testing.assert_array_equal(wheels, 0.0)


@pytest.mark.parametrize(("x", "target", "m_sign"), [
    ((0, 0, 0.0, 0, 0, 0), (1.0, 1.0), 1),
    ((0, 0, 0.0, 0, 0, 0), (1.0, -1.0), -1),
    ((0, 0, 3.0, 0, 0, 0), (-1.0, -0.2), 1),  # psi_des = -2.94: +0.34 through pi
])
def test_sail_heading_signs(x, target, m_sign):
    pumps, _, dbg = sail_ctl.control(np.array(x, float), sail_ctl.make_target(*target),
                                     np.zeros(1), kernel(P.sail), kernel(P.limits),
                                     kernel(P.water), DT)
    d = dict(zip(sail_ctl.DEBUG_NAMES, dbg, strict=True))
    assert np.sign(d["M_z_des_N_m"]) == m_sign
    assert np.sign(pumps[0] - pumps[1]) == m_sign  # port (G) harder turns right (Table 1)


@pytest.mark.parametrize("rate", [0.3, -0.3])
def test_sail_yaw_rate_loop_damps(rate):
    """eq. 48: on the goal's bearing, a yaw rate is met by an opposing moment."""
    x = np.array([0.0, 0.0, 0.0, 0.5, 0.0, rate])
    _, _, dbg = sail_ctl.control(x, sail_ctl.make_target(10.0, 0.0), np.zeros(1),
                                 kernel(P.sail), kernel(P.limits), kernel(P.water), DT)
    d = dict(zip(sail_ctl.DEBUG_NAMES, dbg, strict=True))
    assert d["M_z_des_N_m"] == pytest.approx(-P.sail.K_ppsidot * rate)


# ---------------------------------------------------------------- determinism


def test_closed_loop_fly_is_deterministic():
    a, b = fly(seconds=4.0), fly(seconds=4.0)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_closed_loop_drive_is_deterministic():
    a, b = drive(seconds=4.0), drive(seconds=4.0)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_closed_loop_sail_is_deterministic():
    a, b = sail(seconds=10.0), sail(seconds=10.0)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_closed_loop_history_starts_at_initial_state():
    x0 = _hover_state()
    _, h = fly(seconds=1.0, x0=x0)
    assert np.array_equal(h[0, 0:16], x0)
    assert h.shape == (round(1.0 * HZ) + 1, closed_loop.FLY_COLUMNS)


def test_closed_loop_runs_in_chunks_like_one_run():
    """The vehicle loop calls run_* in chunks: two halves equal one whole, bit for bit."""
    ap, k, lim = kernel(P.air), kernel(P.fly), kernel(P.limits)
    target = fly_ctl.make_target(2.0, -1.0, -2.0, 1.0)
    x0 = _hover_state()
    whole = closed_loop.run_fly(x0, target, np.zeros(fly_ctl.N_CTRL), np.zeros(3), k, lim, ap,
                                DT, 800, False)
    half = closed_loop.run_fly(x0, target, np.zeros(fly_ctl.N_CTRL), np.zeros(3), k, lim, ap,
                               DT, 400, False)
    rest = closed_loop.run_fly(half[0], target, half[1], np.zeros(3), k, lim, ap, DT, 400, False)
    assert np.array_equal(whole[0], rest[0]) and np.array_equal(whole[1], rest[1])


# ---------------------------------------------------------------- saturations (Table 4)

AGGRESSIVE = {
    "paper": P,
    "gains x10": _scaled(_scaled(_scaled(P, "fly", 10.0), "drive", 10.0), "sail", 10.0),
}

FLY_TARGETS = [(2.0, 2.0, -2.0, 0.0), (50.0, 50.0, -50.0, 3.0), (-50.0, 20.0, 0.0, -3.0),
               (0.0, 0.0, -5.0, math.pi)]


def _check_fly_limits(h, params):
    lim = params.limits
    assert np.all(np.isfinite(h))
    thrust = _debug(h, fly_ctl, "F_T_des_N")
    assert lim.thrust_max_N == 47.04
    assert np.all((thrust >= 0.0) & (thrust <= lim.thrust_max_N))
    for name in ("M_x_des_N_m", "M_y_des_N_m"):
        assert np.all(np.abs(_debug(h, fly_ctl, name)) <= lim.moment_xy_max_N_m)
    assert np.all(np.abs(_debug(h, fly_ctl, "M_z_des_N_m")) <= lim.moment_z_max_N_m)
    assert lim.moment_xy_max_N_m == lim.moment_z_max_N_m == 3.0
    for name in ("phi_des_rad", "theta_des_rad"):
        assert np.all(np.abs(_debug(h, fly_ctl, name)) <= lim.tilt_max_rad)
    cmd = h[:, 16:20]
    assert np.all(cmd >= params.air.rotor_speed_min_rad_s)
    assert np.all(cmd <= params.air.rotor_speed_max_rad_s)


@pytest.mark.parametrize("gains", sorted(AGGRESSIVE))
@pytest.mark.parametrize("target", FLY_TARGETS)
def test_fly_saturations_hold(gains, target):
    params = AGGRESSIVE[gains]
    _, h = fly(params, target, seconds=15.0)
    _check_fly_limits(h, params)
    # the commanded thrust and moments reach their limits on a far step, and stay inside
    if abs(target[2]) >= 5.0 and gains == "paper":
        assert _debug(h, fly_ctl, "F_T_des_N").max() == params.limits.thrust_max_N


def test_fly_saturations_hold_from_a_tumble():
    """Upside down, spinning, falling: the loops still command only what Table 4 allows."""
    x0 = _hover_state()
    x0[3], x0[4], x0[9:12], x0[8] = 2.5, 0.4, (4.0, -3.0, 2.0), 5.0
    _, h = fly(target=(0.0, 0.0, -2.0, 0.0), seconds=5.0, x0=x0)
    _check_fly_limits(h, P)
    thrust = _debug(h, fly_ctl, "F_T_des_N")
    assert thrust.min() == 0.0 or thrust.max() == P.limits.thrust_max_N


DRIVE_TARGETS = [(8.0, 8.0), (50.0, 0.0), (-50.0, -50.0), (0.0, 50.0)]


@pytest.mark.parametrize("gains", sorted(AGGRESSIVE))
@pytest.mark.parametrize("target", DRIVE_TARGETS)
def test_drive_saturations_hold(gains, target):
    params = AGGRESSIVE[gains]
    _, h = drive(params, target, seconds=12.0)
    assert np.all(np.isfinite(h))
    wheels = h[:, 3:5]
    assert params.ground.wheel_speed_max_rad_s == 26.0
    assert np.all(np.abs(wheels) <= 26.0)
    u_des = _debug(h, drive_ctl, "u_des_m_s")
    assert np.all(np.abs(u_des) <= params.limits.drive_speed_max_m_s)
    assert u_des.max() == params.limits.drive_speed_max_m_s  # a far goal hits the 2 m/s cap
    psi_des = _debug(h, drive_ctl, "psi_des_rad")
    assert np.all(np.abs(psi_des) <= math.pi)


SAIL_TARGETS = [(5.0, 5.0), (50.0, -50.0), (-50.0, 0.0), (0.0, -50.0)]


@pytest.mark.parametrize("gains", sorted(AGGRESSIVE))
@pytest.mark.parametrize("target", SAIL_TARGETS)
def test_sail_saturations_hold(gains, target):
    params = AGGRESSIVE[gains]
    _, h = sail(params, target, seconds=30.0)
    lim = params.limits
    assert np.all(np.isfinite(h))
    pumps = h[:, 6:8]
    assert np.all((pumps >= 0.0) & (pumps <= params.water.pump_thrust_max_N))
    force = _debug(h, sail_ctl, "F_act_des_N")
    assert np.all((force >= 0.0) & (force <= lim.sail_force_max_N))
    M = _debug(h, sail_ctl, "M_z_des_N_m")
    assert np.all(np.abs(M) <= lim.sail_moment_max_N_m)
    assert (lim.sail_force_max_N, lim.sail_moment_max_N_m) == (2.0, 0.9)
    assert force.max() == lim.sail_force_max_N
    u_des = _debug(h, sail_ctl, "u_des_m_s")
    assert np.all((u_des >= 0.0) & (u_des <= lim.sail_speed_max_m_s))


def test_paper_runs_respect_actuator_limits():
    runs = {r.name: r for r in paper.run_all(Params())}
    c = runs["fly"].columns
    for name in ("A_rotor_rad_s", "B_rotor_rad_s", "C_rotor_rad_s", "D_rotor_rad_s"):
        assert np.all((c[name] >= 0.0) & (c[name] <= P.air.rotor_speed_max_rad_s))
    c = runs["drive"].columns
    for name in ("E_wheel_rad_s", "F_wheel_rad_s"):
        assert np.all(np.abs(c[name]) <= 26.0)
    c = runs["sail"].columns
    for name in ("G_pump_N", "H_pump_N"):
        assert np.all((c[name] >= 0.0) & (c[name] <= P.water.pump_thrust_max_N))


# ---------------------------------------------------------------- gains change the response


def _rise(y, target):
    return step_metrics(np.arange(y.size) * DT, y, target).rise_time_s


def test_doubling_K_pX_shortens_fly_x_rise():
    _, base = fly(seconds=12.0)
    _, fast = fly(_scaled(P, "fly", 2.0, ["K_pX"]), seconds=12.0)
    r0, r1 = _rise(base[:, 0], 2.0), _rise(fast[:, 0], 2.0)
    assert r1 < 0.8 * r0


def test_halving_K_pz_lengthens_fly_z_rise():
    _, base = fly(target=(0.0, 0.0, -1.0, 0.0), seconds=8.0)
    _, slow = fly(_scaled(P, "fly", 0.5, ["K_pz"]), target=(0.0, 0.0, -1.0, 0.0), seconds=8.0)
    assert _rise(slow[:, 2], -1.0) > 1.3 * _rise(base[:, 2], -1.0)


def test_doubling_K_ppsi_speeds_up_fly_yaw():
    _, base = fly(target=(0.0, 0.0, 0.0, 1.0), seconds=6.0)
    _, fast = fly(_scaled(P, "fly", 2.0, ["K_ppsi"]), target=(0.0, 0.0, 0.0, 1.0), seconds=6.0)
    assert _rise(fast[:, 5], 1.0) < 0.8 * _rise(base[:, 5], 1.0)


def test_drive_K_pr_changes_how_fast_the_rover_turns():
    target = (0.0, 5.0)  # east, from heading 0: turn by pi/2
    _, base = drive(target=target, seconds=4.0, x0=(0.0, 0.0, 0.0))
    _, slow = drive(_scaled(P, "drive", 0.25, ["K_pr"]), target=target, seconds=4.0,
                    x0=(0.0, 0.0, 0.0))
    i = round(0.5 * HZ)
    assert slow[i, 2] < base[i, 2]
    assert not np.array_equal(slow[:, 0:2], base[:, 0:2])


def test_sail_K_pa_changes_surge():
    """K_pa below 1 leaves F_act = K_pa u_des under its 2 N limit: slower surge."""
    _, base = sail(target=(5.0, 0.0), seconds=20.0)
    _, slow = sail(_scaled(P, "sail", 0.25, ["K_pa"]), target=(5.0, 0.0), seconds=20.0)
    for t in (2.0, 5.0, 10.0, 20.0):
        i = round(t * HZ)
        assert slow[i, 0] < base[i, 0]
    assert _debug(slow, sail_ctl, "F_act_des_N").max() <= 0.25 * P.limits.sail_speed_max_m_s


# ---------------------------------------------------------------- closed loops reach goals


def test_fly_reaches_a_nearby_goal():
    x, _ = fly(target=(1.0, -1.5, -3.0, 0.5), seconds=20.0)
    np.testing.assert_allclose(x[[0, 1, 2, 5]], [1.0, -1.5, -3.0, 0.5], atol=0.02)


def test_drive_reaches_the_goal():
    x, _ = drive(target=(-3.0, 4.0), seconds=15.0, x0=(1.0, 1.0, 0.5))
    assert math.hypot(x[0] + 3.0, x[1] - 4.0) < 0.1


def test_sail_heads_for_the_goal():
    _, h = sail(target=(0.0, 20.0), seconds=15.0)
    assert h[-1, 1] > 3.0 and abs(h[-1, 0]) < 3.0


# ---------------------------------------------------------------- actuators (Table 1, Fig. 2)


@pytest.mark.parametrize(("env", "commands", "active"), [
    (actuators.Environment.AIR, [60.0, 70.0, 80.0, 90.0], (0, 1, 2, 3)),
    (actuators.Environment.GROUND, [-13.0, 26.0], (4, 5)),
    (actuators.Environment.WATER, [1.0, 0.5], (6, 7)),
])
def test_only_the_environments_own_actuators_move(env, commands, active):
    assert actuators.ACTIVE[env] == active
    norm = actuators.normalised(env, np.array(commands), P)
    others = [i for i in range(8) if i not in active]
    np.testing.assert_array_equal(norm[others], 0.0)
    assert np.all(norm[list(active)] != 0.0)
    assert np.all(np.abs(norm) <= 1.0)
    pwm = actuators.pwm_us(norm)
    assert all(1000 <= v <= 2000 for v in pwm)
    idle = [1500 if i in (4, 5) else 1000 for i in range(8)]
    assert [pwm[i] for i in others] == [idle[i] for i in others]
    assert all(pwm[i] != idle[i] for i in active)
