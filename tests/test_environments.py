"""One robot, three environments (issue 4): transitions in both directions, the shoreline
rule, actuators per environment, mode refusals, the battery's life per environment, the
battery failsafes and the headline fly-sail-drive mission — in process, on sim time, in
the default world (a lake 20..100 m east of home)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from amsim import mission_files as mission_files
from amsim.actuators import ACTIVE, Environment
from amsim.geo import Home
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params
from amsim.vehicle import LandedState, Result, Vehicle
from amsim.world import default_world, load_world
from tests.helpers.sitl import ROOT
from tests.helpers.vehicle import run as _run
from tests.helpers.vehicle import texts as _texts

HOME = Home()
LAKE_WEST_SHORE_E_M = 20.0  # on the n = 0 line
LAKE_EAST_SHORE_E_M = 100.0


def _vehicle(params: Params | None = None, world=None) -> Vehicle:
    return Vehicle(params or Params(), HOME, world or default_world(HOME))


def _airborne_at(v: Vehicle, alt_m: float = 2.5) -> None:
    assert v.arm().ok and v.takeoff(alt_m).ok
    assert _run(v, 15, lambda v: v.mode is Mode.FLY)


def _fly_to(v: Vehicle, n_m: float, e_m: float) -> None:
    assert v.goto(n_m, e_m).ok
    assert _run(v, 90, lambda v: math.hypot(v.x[0] - n_m, v.x[1] - e_m) < 0.3)


def _only_active_actuators(v: Vehicle) -> None:
    idle = [i for i in range(8) if i not in ACTIVE[v.env]]
    assert np.all(v.actuators[idle] == 0.0), (v.env, v.actuators)


def test_default_world_has_the_lake_beside_home():
    w = default_world(HOME)
    assert w.surface_at(0.0, 0.0)[0].name == "GROUND"
    assert w.surface_at(0.0, 60.0)[0].name == "WATER"
    assert w.surface_at(0.0, LAKE_WEST_SHORE_E_M - 1.0)[0].name == "GROUND"
    assert w.surface_at(0.0, LAKE_WEST_SHORE_E_M + 1.0)[0].name == "WATER"
    assert w.surface_at(0.0, LAKE_EAST_SHORE_E_M + 1.0)[0].name == "GROUND"


def test_land_on_ground_touches_down_without_sinking_or_bouncing():
    v = _vehicle()
    _airborne_at(v)
    _fly_to(v, -5.0, 5.0)
    heights: list[float] = []
    assert v.land().ok
    assert _run(v, 30, lambda v: not v.airborne, lambda v: heights.append(float(v.x[2])))
    assert max(heights) <= v.surface[1] + 1e-9  # never below the surface (NED down)
    assert v.env is Environment.GROUND and v.mode is Mode.DRIVE
    assert v.landed_state is LandedState.ON_GROUND
    touchdown = [t for t in _texts(v) if t.startswith("Touchdown on ground")]
    assert touchdown and "now DRIVE" in touchdown[0] and "J)" in touchdown[0]
    speed = float(touchdown[0].split(" at ")[1].split(" m/s")[0])
    assert 0.2 < speed <= Params().nav.land_speed_m_s + 0.1
    after: list[float] = []
    _run(v, 5, each=lambda v: after.append(float(v.x[2])))  # it stays put: no bounce
    assert after == [v.surface[1]] * len(after)
    assert v.env is Environment.GROUND


def test_land_on_water_floats_then_sails_and_takes_off_again():
    v = _vehicle()
    _airborne_at(v)
    _fly_to(v, 0.0, 40.0)
    assert v.land().ok
    assert _run(v, 30, lambda v: not v.airborne)
    assert v.env is Environment.WATER and v.mode is Mode.SAIL
    assert any(t.startswith("Touchdown on water") and "now SAIL" in t for t in _texts(v))
    _run(v, 0.2)
    assert v.nav.water_detected and "Water sensor: wet" in _texts(v)
    dips: list[float] = []
    _run(v, 4, each=lambda v: dips.append(float(v.x[2] - v.surface[1])))
    assert 0.005 < max(dips) < 0.1  # the hull dips into the water, buoyancy lifts it back
    assert abs(dips[-1]) < 1e-4  # floating at rest
    _only_active_actuators(v)
    assert v.takeoff(2.0).ok and v.env is Environment.AIR
    assert _run(v, 15, lambda v: v.mode is Mode.FLY)
    assert v.height_above_surface_m > 1.5
    texts = _texts(v)
    assert not v.nav.water_detected
    assert texts.index("Water sensor: dry") > texts.index("Water sensor: wet")


def test_takeoff_from_ground_lifts_it_out_and_flies():
    v = _vehicle()
    assert v.env is Environment.GROUND and v.mode is Mode.DRIVE
    assert v.arm().ok and v.takeoff(2.0).ok
    assert v.env is Environment.AIR and v.landed_state is LandedState.TAKEOFF
    assert _run(v, 15, lambda v: v.mode is Mode.FLY)
    assert v.landed_state is LandedState.IN_AIR and v.height_above_surface_m > 1.5
    _only_active_actuators(v)


def test_driving_into_the_lake_sails_on_and_beaching_drives_on():
    v = _vehicle()
    assert v.arm().ok and v.goto(0.0, 40.0).ok
    assert _run(v, 60, lambda v: v.env is Environment.WATER)
    assert v.mode is Mode.SAIL and "Shoreline: entered the water, sailing" in _texts(v)
    assert v.x[1] == pytest.approx(LAKE_WEST_SHORE_E_M, abs=0.2)
    _only_active_actuators(v)
    assert v.goto(0.0, 0.0).ok  # back out onto the west shore
    assert _run(v, 300, lambda v: v.env is Environment.GROUND)
    assert v.mode is Mode.DRIVE and "Shoreline: beached, driving" in _texts(v)
    _only_active_actuators(v)


def test_shoreline_stop_rule_holds_at_the_water_edge():
    params = Params()
    params = dataclasses.replace(params, nav=dataclasses.replace(params.nav, shore_action=0.0))
    v = _vehicle(params)
    assert v.arm().ok and v.goto(0.0, 40.0).ok
    _run(v, 30)
    assert v.env is Environment.GROUND and v.mode is Mode.HOLD
    assert v.surface[0].name == "GROUND"
    assert v.world.surface_at(v.x[0], v.x[1] + 0.2)[0].name == "WATER"  # right at the edge
    warnings = [t for t in _texts(v) if t.startswith("Stopped at the shoreline")]
    assert len(warnings) == 1 and "water ahead" in warnings[0]


@pytest.mark.parametrize(("where", "mode", "reason"), [
    ("ground", Mode.SAIL, "on dry land"),
    ("water", Mode.DRIVE, "on water"),
    ("air", Mode.DRIVE, "airborne"),
    ("air", Mode.SAIL, "airborne"),
    ("ground", Mode.FLY, "not airborne"),
])
def test_modes_that_do_not_fit_the_environment_are_refused(where, mode, reason):
    v = _vehicle()
    assert v.arm().ok
    if where == "water":
        assert v.goto(0.0, 30.0).ok and _run(v, 60, lambda v: v.env is Environment.WATER)
    elif where == "air":
        _airborne_at(v)
    before = v.mode
    out = v.set_mode(mode)
    assert out.result is Result.DENIED and reason in out.reason
    assert v.mode is before
    assert any(reason in t and "refused" in t for t in _texts(v))


def _mission(path) -> tuple[MissionItem, ...]:
    return mission_files.load(path).items


@pytest.mark.parametrize("name", ["fly_sail_drive.plan", "fly_sail_drive.waypoints"])
def test_headline_mission_completes_through_every_environment(name):
    v = _vehicle()
    v.set_mission(_mission(ROOT / "missions" / name))
    assert v.arm().ok and v.start_mission().ok
    envs: list[Environment] = [v.env]
    surface_ok: list[bool] = []

    def watch(v: Vehicle) -> None:
        if v.env is not envs[-1]:
            envs.append(v.env)
        if v.env is not Environment.WATER:
            surface_ok.append(bool(v.x[2] <= v.surface[1] + 1e-9))
        _only_active_actuators(v)
        assert v.mode is Mode.AUTO or v.mission_done

    assert _run(v, 900, lambda v: v.mission_done, watch)
    G, A, W = Environment.GROUND, Environment.AIR, Environment.WATER
    assert envs == [G, A, W, G, A, G]
    assert all(surface_ok)
    assert [e.seq for e in v.reached] == list(range(len(v.mission)))
    assert math.hypot(v.x[0], v.x[1]) < 0.6 and v.env is G and v.mode is Mode.HOLD
    texts = _texts(v)
    assert texts.index("Shoreline: beached, driving") > next(
        i for i, t in enumerate(texts) if t.startswith("Touchdown on water"))


def test_amphibious_loop_mission_crosses_shorelines_without_flying():
    v = _vehicle()
    v.set_mission(_mission(ROOT / "missions" / "amphibious_loop.plan"))
    assert v.arm().ok and v.start_mission().ok
    envs = [v.env]
    assert _run(v, 1200, lambda v: v.mission_done,
                lambda v: envs.append(v.env) if v.env is not envs[-1] else None)
    assert envs == [Environment.GROUND, Environment.WATER, Environment.GROUND]


def _no_battery_failsafes(params: Params) -> Params:
    return dataclasses.replace(params, failsafe=dataclasses.replace(
        params.failsafe, batt_low_action=0.0, batt_crit_action=0.0))


def _minutes_until_empty(v: Vehicle, keep_going=lambda v: None) -> float:
    start = v.time_s
    while v.battery.remaining_pct > 0.0 and v.time_s - start < 3600.0:
        v.advance(40)  # 0.1 s per update: the same physics, fewer mode-logic passes
        keep_going(v)
    return (v.time_s - start) / 60.0


def test_battery_lasts_the_papers_ten_minutes_hovering():
    v = _vehicle(_no_battery_failsafes(Params()))
    _airborne_at(v)
    v.battery.used_ah = 0.0
    assert 9.0 <= _minutes_until_empty(v) <= 11.0


def test_battery_lasts_the_papers_twenty_minutes_driving():
    v = _vehicle(_no_battery_failsafes(Params()), world=_world_all(tmp_kind="ground"))
    assert v.arm().ok

    def far_away(v: Vehicle) -> None:  # keep a goal 100 m ahead: full speed all the time
        if v.mode is Mode.DRIVE and math.hypot(v._target[0] - v.x[0], v._target[1] - v.x[1]) < 50:
            v.goto(v.x[0] + 100.0 * math.cos(v.x[5]), v.x[1] + 100.0 * math.sin(v.x[5]))

    far_away(v)
    assert 18.0 <= _minutes_until_empty(v, far_away) <= 22.0


def test_battery_lasts_the_papers_twenty_minutes_sailing():
    v = _vehicle(_no_battery_failsafes(Params()), world=_world_all(tmp_kind="water"))
    assert v.env is Environment.WATER and v.arm().ok

    def far_away(v: Vehicle) -> None:
        if math.hypot(v._target[0] - v.x[0], v._target[1] - v.x[1]) < 50:
            v.goto(v.x[0] + 100.0 * math.cos(v.x[5]), v.x[1] + 100.0 * math.sin(v.x[5]))

    far_away(v)
    assert 18.0 <= _minutes_until_empty(v, far_away) <= 22.0


def _world_all(tmp_kind: str):
    """A world that is all ground, or a 10 km lake around home."""
    import tempfile
    from pathlib import Path

    text = "[ground]\n"
    if tmp_kind == "water":
        ring = [HOME.lla_from_ned(5000.0 * math.cos(a), 5000.0 * math.sin(a), 0.0)[:2]
                for a in np.linspace(0.0, 2.0 * math.pi, 17)[:-1]]
        ring.append(ring[0])
        coords = ", ".join(f"[{lon:.7f}, {lat:.7f}]" for lat, lon in ring)
        text += ('[[water]]\nname = "sea"\n'
                 f'geometry = {{ type = "Polygon", coordinates = [[{coords}]] }}\n')
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "world.toml"
        path.write_text(text)
        return load_world(path, HOME)


def test_battery_low_returns_home_and_critical_lands():
    v = _vehicle()
    _airborne_at(v)
    _fly_to(v, 8.0, 0.0)
    fs = v.params.failsafe
    v.battery.used_ah = v.battery.capacity_ah * (1.0 - fs.batt_low_pct / 100.0) + 1e-3
    v.advance()
    assert v.mode is Mode.RTL
    assert any(t.startswith("Failsafe: battery low") for t in _texts(v))
    v.battery.used_ah = v.battery.capacity_ah * (1.0 - fs.batt_crit_pct / 100.0) + 1e-3
    v.advance()
    assert v.mode is Mode.LAND
    assert any(t.startswith("Failsafe: battery critical") for t in _texts(v))
    assert _run(v, 30, lambda v: not v.airborne)
    assert v.env is Environment.GROUND
    assert v.arm().ok  # still armed: it is on the ground; a new arm is refused when disarmed
    v.disarm()
    assert v.arm().result is Result.DENIED


def test_battery_low_on_the_lake_sails_and_drives_home():
    v = _vehicle()
    assert v.arm().ok and v.goto(0.0, 30.0).ok
    assert _run(v, 60, lambda v: v.env is Environment.WATER)
    fs = v.params.failsafe
    v.battery.used_ah = v.battery.capacity_ah * (1.0 - fs.batt_low_pct / 100.0) + 1e-3
    v.advance()
    assert v.mode is Mode.RTL and v.env is Environment.WATER  # amphibious: no need to fly
    assert _run(v, 300, lambda v: "Home reached" in _texts(v))
    assert v.env is Environment.GROUND and v.mode is Mode.HOLD


def test_headline_mission_over_mavlink_mav_type_and_landed_state_follow_each_leg():
    import time

    from pymavlink import mavwp

    from tests.helpers.mav import M, command, connect, upload_mission
    from tests.helpers.sitl import start_sitl, stop_sitl

    sitl = start_sitl(speedup=50.0)
    try:
        conn = connect(sitl.tcp_url)
        types: list[int] = [conn.messages["HEARTBEAT"].type]  # before the mission: ground
        loader = mavwp.MAVWPLoader()
        loader.load(str(ROOT / "missions" / "fly_sail_drive.waypoints"))
        assert upload_mission(conn, [loader.wp(i) for i in range(loader.count())]) == M.MAV_MISSION_ACCEPTED
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert command(conn, M.MAV_CMD_MISSION_START, 0, 0) == M.MAV_RESULT_ACCEPTED
        landed: list[int] = []
        texts: list[str] = []
        # the mission takes ~295 s of sim time: the limit is the vehicle's clock (SYSTEM_TIME), a
        # loaded machine only slows it; the wall-clock bound only catches a vehicle that stopped
        sim_s, hang_guard = 0.0, time.monotonic() + 1200.0
        while sim_s < 900.0 and time.monotonic() < hang_guard and "Mission complete" not in texts:
            m = conn.recv_match(type=["HEARTBEAT", "EXTENDED_SYS_STATE", "STATUSTEXT", "SYSTEM_TIME"],
                                blocking=True, timeout=1.0)
            if m is None:
                continue
            if m.get_type() == "SYSTEM_TIME":
                sim_s = m.time_boot_ms / 1000.0
            elif m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1:
                if not types or types[-1] != m.type:
                    types.append(m.type)
            elif m.get_type() == "EXTENDED_SYS_STATE":
                if not landed or landed[-1] != m.landed_state:
                    landed.append(m.landed_state)
            elif m.get_type() == "STATUSTEXT":
                texts.append(m.text)
        assert "Mission complete" in texts, f"at {sim_s:.0f} s of sim time: {texts}"
        G, A, W = M.MAV_TYPE_GROUND_ROVER, M.MAV_TYPE_QUADROTOR, M.MAV_TYPE_SURFACE_BOAT
        assert types == [G, A, W, G, A, G]
        on, air, landing = (M.MAV_LANDED_STATE_ON_GROUND, M.MAV_LANDED_STATE_IN_AIR,
                            M.MAV_LANDED_STATE_LANDING)
        # (1 Hz EXTENDED_SYS_STATE may miss the short TAKEOFF state; it starts ON_GROUND)
        assert [s for s in landed if s in (on, air, landing)] == [air, landing, on, air,
                                                                  landing, on]
        assert any(t.startswith("Touchdown on water") for t in texts)
        assert "Shoreline: beached, driving" in texts
    finally:
        stop_sitl(sitl)


def test_shipped_cross_environment_missions_are_what_generate_writes(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("generate", ROOT / "missions" / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    for name, (items, _) in gen.MISSIONS.items():
        for ext in (".plan", ".waypoints"):
            mission_files.save(gen.plan_of(items), tmp_path / f"{name}{ext}")
            assert (tmp_path / f"{name}{ext}").read_text() == (ROOT / "missions" / f"{name}{ext}"
                                                               ).read_text(), name + ext


def test_a_parked_rover_does_not_chase_the_gps_error():
    from amsim.sensors import SensorConfig

    v = Vehicle(Params(), HOME, default_world(HOME), sensors=SensorConfig(seed=3))
    assert v.arm().ok
    path: list[np.ndarray] = []
    _run(v, 120, each=lambda v: path.append(v.x[:2].copy()))
    travelled_m = float(np.sum(np.hypot(*np.diff(np.array(path), axis=0).T)))
    # it re-parks only when its estimate wanders NAV_LOIT_R (2 m) from the goal
    assert travelled_m < 15.0, travelled_m
    assert v.mode is Mode.DRIVE and v.env is Environment.GROUND
