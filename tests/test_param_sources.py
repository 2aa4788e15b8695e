"""Every parameter has one source: the world's hull forces and the battery's loads follow
the vehicle's live parameters (a PARAM_SET of the mass changes them), and no other module
re-declares what amsim/params.py declares."""

from __future__ import annotations

import ast
import dataclasses
import math
import statistics

import numpy as np
import pytest

from amsim import params as params_module
from amsim.actuators import Environment
from amsim.geo import Home
from amsim.mavlink.modes import Mode
from amsim.params import Params, with_values
from amsim.vehicle import Vehicle
from amsim.world import World, world_from_mapping
from tests.helpers.sitl import ROOT

HOME = Home()
P = Params()
DT = 0.02


def _run(v: Vehicle, seconds: float, each=lambda v: None) -> None:
    for _ in range(round(seconds / DT)):
        v.advance()
        each(v)


def _sea(waves: dict | None = None, seed: int = 3) -> World:
    """A 10 km lake around home, with waves."""
    ring = [HOME.lla_from_ned(5000.0 * math.cos(a), 5000.0 * math.sin(a), 0.0)[:2]
            for a in np.linspace(0.0, 2.0 * math.pi, 17)[:-1]]
    ring.append(ring[0])
    data = {"water": [{"name": "sea", "geometry": {
        "type": "Polygon", "coordinates": [[[lon, lat] for lat, lon in ring]]}}],
        "waves": waves or {"significant_height_m": 0.3, "peak_period_s": 2.0, "from_deg": 200.0}}
    return world_from_mapping(data, HOME, seed=seed)


def _no_failsafes(p: Params) -> Params:
    return dataclasses.replace(p, failsafe=dataclasses.replace(
        p.failsafe, batt_low_action=0.0, batt_crit_action=0.0, fence_enable=0.0))


# ------------------------------------------------------------------ waves and wind
def test_the_wave_force_follows_a_param_set_of_the_mass():
    v = Vehicle(P, HOME, _sea())
    assert v.env is Environment.WATER
    forces = []
    for mass in (3.9, 8.0, 39.0):
        v.set_params(with_values(P, {"AIR_MASS": mass}))  # what PARAM_SET does
        forces.append(v.hull_disturbance())
    f0 = forces[0]
    assert abs(f0[2]) > 0.05  # there is a wave force to scale
    for mass, f in zip((8.0, 39.0), forces[1:], strict=True):
        ratio = (mass - P.water.X_udot_kg) / (3.9 - P.water.X_udot_kg)
        assert f[2:4] == pytest.approx(f0[2:4] * np.array(
            [ratio, (mass - P.water.Y_vdot_kg) / (3.9 - P.water.Y_vdot_kg)]), rel=1e-12)


def test_a_heavier_hull_still_rides_the_waves():
    """The wave force is the water's acceleration times the hull's (added) mass, so a hull
    ten times heavier moves with the waves much as the light one does; with a force fixed
    at the paper's mass it would barely move (a fifth of the light hull's motion). The
    velocity is taken along the waves' travel (they come from 200 deg), in NED: the hull
    turns broadside to them."""
    travel = np.array([math.cos(math.radians(20.0)), math.sin(math.radians(20.0))])
    speed_std = []
    for mass in (3.9, 39.0):
        v = Vehicle(with_values(P, {"AIR_MASS": mass}), HOME, _sea())
        along: list[float] = []
        _run(v, 60.0, lambda v, a=along: a.append(float(v.velocity_ned_m_s[:2] @ travel)))
        speed_std.append(float(np.std(along[500:])))
    assert speed_std[0] > 0.05
    assert 0.8 < speed_std[1] / speed_std[0] < 1.25


def test_the_wind_force_uses_the_air_density_and_hull_area_parameters():
    wind = {"speed_m_s": 4.0, "from_deg": 270.0}
    world = world_from_mapping({"wind": wind}, HOME)
    thin = with_values(P, {"AIR_RHO": 0.6, "WTR_WIND_CDA": 0.3})
    f = world.water_disturbance(0.0, params=thin)
    assert f[3] == pytest.approx(0.5 * 0.6 * 0.3 * 16.0, rel=1e-12)


# ------------------------------------------------------------------ the battery
def _hover_current_a(v: Vehicle, seconds: float = 4.0) -> float:
    currents: list[float] = []
    _run(v, seconds, lambda v: currents.append(v.battery.current_a))
    return statistics.median(currents[len(currents) // 2:])


def test_a_heavier_robot_drains_the_battery_faster_in_the_air():
    v = Vehicle(_no_failsafes(P), HOME)
    assert v.arm().ok and v.takeoff(2.0).ok
    _run(v, 10.0)
    assert v.mode is Mode.FLY
    light = _hover_current_a(v)
    assert light == pytest.approx(0.3 + 62.4, rel=0.01)  # the paper's 10 min hover
    v.set_params(with_values(v.params, {"AIR_MASS": 4.5}))
    _run(v, 4.0)
    heavy = _hover_current_a(v)
    # hover power (m g)^1.5 / sqrt(b) (momentum theory; eq. 13's d Omega^3): 77.6 A
    assert (heavy - 0.3) / (light - 0.3) == pytest.approx((4.5 / 3.9) ** 1.5, rel=0.02)
    # and bigger rotor blades of the same lift (b up, d the same) hover on less power
    v.set_params(with_values(v.params, {"AIR_MASS": 3.9, "AIR_B": 1.2e-3}))
    _run(v, 4.0)
    assert (_hover_current_a(v) - 0.3) / 62.4 == pytest.approx((8.4e-4 / 1.2e-3) ** 1.5, rel=0.02)


def test_a_heavier_rover_drains_the_battery_faster_at_the_same_speed():
    currents = []
    for mass in (3.9, 7.8):
        v = Vehicle(_no_failsafes(with_values(P, {"AIR_MASS": mass})), HOME)
        assert v.arm().ok and v.goto(200.0, 0.0).ok
        _run(v, 10.0)
        assert v.x[6] == pytest.approx(P.limits.drive_speed_max_m_s, rel=0.01)
        currents.append(v.battery.current_a)
    assert currents[0] == pytest.approx(0.3 + 31.2, rel=0.01)  # the paper's 20 min drive
    assert (currents[1] - 0.3) / (currents[0] - 0.3) == pytest.approx(2.0, rel=0.01)


def test_an_absurd_load_saturates_the_reported_current():
    """Loads follow the parameters without a cap (AIR_D at its 1.0 maximum is 22 700 times
    the paper's rotor drag); the int16 cA of SYS_STATUS / BATTERY_STATUS saturates."""
    v = Vehicle(_no_failsafes(with_values(P, {"AIR_D": 1.0})), HOME)
    assert v.arm().ok and v.takeoff(2.0).ok
    _run(v, 1.0)
    assert v.battery.current_a > 327.67 and v.battery.current_cA == 32767


def test_param_set_of_the_mass_raises_the_current_over_mavlink():
    """Perfect sensors: with the data-sheet ones the hover current is the rotors' response to
    the sensors' noise, swinging between 6 A and the pack's limit from period to period, and a
    few 1 Hz samples of it say little (their median drifted 7 % off in CI). Without noise the
    hover current is steady within a second of the change, and the ratio is the law's."""
    from tests.helpers.mav import M, command, connect, wait_for
    from tests.helpers.sitl import start_sitl, stop_sitl

    def settled_current_a(conn) -> float:
        for _ in range(3):  # 3 s of sim: the altitude loop settles on the weight
            wait_for(conn, "BATTERY_STATUS")
        return statistics.median(wait_for(conn, "BATTERY_STATUS").current_battery / 100.0
                                 for _ in range(3))

    sitl = start_sitl("--perfect-sensors", speedup=20.0)
    try:
        conn = connect(sitl.tcp_url)
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert command(conn, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.0) == \
            M.MAV_RESULT_ACCEPTED
        wait_for(conn, "HEARTBEAT", lambda m: m.custom_mode == Mode.FLY.custom_mode)
        wait_for(conn, "GLOBAL_POSITION_INT", lambda m: abs(m.relative_alt - 2000) < 150)
        light = settled_current_a(conn)
        conn.mav.param_set_send(1, 1, b"AIR_MASS", 4.5, M.MAV_PARAM_TYPE_REAL32)
        # on TCP what follows the PARAM_VALUE was sent after the change
        wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "AIR_MASS")
        heavy = settled_current_a(conn)
        assert (heavy - 0.3) / (light - 0.3) == pytest.approx((4.5 / 3.9) ** 1.5, rel=0.01)
    finally:
        stop_sitl(sitl)


# ------------------------------------------------------------------ one source
def _distinctive_defaults() -> dict[float, str]:
    """Default values of the robot's physical parameters that a copy would give away:
    not integers and with at least two significant digits (0.1 or 2.0 are everywhere)."""
    out: dict[float, str] = {}
    for section in ("air", "ground", "water"):
        for info in params_module.param_table():
            v = abs(info.default)
            if info.section != section or v == 0.0 or v == round(v):
                continue
            if len(f"{v:.6g}".replace(".", "").replace("-", "").lstrip("0").split("e")[0]) < 2:
                continue
            out[v] = info.name
    out[9.81] = "AIR_G (a common g)"  # the g a copy is usually written with
    return out


#: Literals that equal a parameter's default by coincidence: (file, value) -> what it is.
_NOT_PARAMETERS = {
    ("amsim/paper.py", 3.9): "Table 5's fly X/Y settling time (s), the paper's result",
}


def test_no_module_but_params_holds_the_robots_numbers():
    """A number literal anywhere in amsim equal to a distinctive default of the airframe,
    ground or water parameters (or 9.81) is a copy that a PARAM_SET would not reach."""
    wanted = _distinctive_defaults()
    assert {3.9, 9.8, 1.225, 2.45, 6.06, 0.082, 0.14, 8.4e-4, 4.4e-5} <= set(wanted)
    found = []
    for path in sorted((ROOT / "amsim").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel == "amsim/params.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Constant) and isinstance(node.value, float)
                    and abs(node.value) in wanted and (rel, abs(node.value)) not in _NOT_PARAMETERS):
                found.append(f"{rel}:{node.lineno}: {node.value} ({wanted[abs(node.value)]})")
    assert not found, "parameters re-declared outside amsim/params.py:\n" + "\n".join(found)
