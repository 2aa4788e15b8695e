"""Truthful state after a fall: touchdown is found from contact whatever brought the robot
down (a LAND, a forced disarm in the air, a mass it cannot lift), and the estimate rests on
the surface it sits on (docs/environments.md, docs/sensors.md).

The first tests drive :class:`Vehicle` in process on sim time; the last ones a real
``amsim`` over MAVLink.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from amsim.actuators import Environment
from amsim.autopilot.land_detector import LandDetector
from amsim.geo import Home
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params, with_values
from amsim.sensors import SensorConfig
from amsim.vehicle import NAV_TAKEOFF, NAV_WAYPOINT, LandedState, Result, Vehicle
from amsim.world import default_world

HOME = Home()
LAKE_EAST_M = 50.0  # the default world's lake lies 20–100 m east of home
DT = 0.02


def _vehicle(params: Params | None = None, seed: int = 0) -> Vehicle:
    return Vehicle(params or Params(), HOME, default_world(HOME), sensors=SensorConfig(seed=seed))


def _run(v: Vehicle, seconds: float, until=lambda v: False, each=lambda v: None) -> bool:
    for _ in range(round(seconds / DT)):
        v.advance()
        each(v)
        if until(v):
            return True
    return False


def _texts(v: Vehicle) -> list[str]:
    return [e.text for e in v.events]


def _hovering(east_m: float = 0.0, params: Params | None = None, seed: int = 0) -> Vehicle:
    v = _vehicle(params, seed)
    assert v.arm().ok and v.takeoff(2.5).ok
    assert _run(v, 15, lambda v: v.mode is Mode.FLY)
    if east_m:
        assert v.goto(0.0, east_m).ok
        assert _run(v, 60, lambda v: abs(v.xe[1] - east_m) < 0.5 and math.hypot(*v.x[6:9]) < 0.1)
    return v


def _surface_d_under_estimate(v: Vehicle) -> float:
    return v.world.surface_at(float(v.xe[0]), float(v.xe[1]))[1]


class _ContactClock:
    """Sim time of the first update that ends with the truth on the surface."""

    def __init__(self) -> None:
        self.first_s: float | None = None

    def __call__(self, v: Vehicle) -> None:
        if self.first_s is None and v.x[2] >= v.surface[1] - 1e-6:
            self.first_s = v.time_s


# ------------------------------------------------------------------ the land detector
def test_land_detector_needs_a_rest_of_the_trigger_time_not_climbing():
    d = LandDetector()
    assert not d.update(0.0, True, 0.0, 1.0)
    assert not d.update(0.98, True, 0.0, 1.0)
    assert d.update(1.0, True, 0.0, 1.0)
    assert not d.update(1.02, False, 0.0, 1.0)  # left the surface: starts again
    assert not d.update(1.04, True, 0.0, 1.0)
    assert not d.update(2.0, True, 0.5, 1.0)  # lifting off: not resting
    assert not d.update(2.02, True, 0.0, 1.0)
    assert d.update(3.02, True, 0.1, 1.0)  # creeping up slower than 0.25 m/s is resting


# ------------------------------------------------------------------ in process
@pytest.mark.parametrize("land_detect_s", [1.0, 3.0])
def test_too_heavy_to_fly_falls_and_is_detected_on_the_ground(land_detect_s):
    v = _hovering(params=with_values(Params(), {"NAV_LAND_DET": land_detect_s}))
    v.set_params(with_values(v.params, {"AIR_MASS": 100.0}))  # what PARAM_SET does
    contact = _ContactClock()
    off_surface: list[float] = []  # estimate minus the surface while the body rests on it

    def each(v: Vehicle) -> None:
        contact(v)
        if contact.first_s is not None:
            off_surface.append(v.xe[2] - _surface_d_under_estimate(v))

    assert _run(v, 10, lambda v: not v.airborne, each)
    # found by contact: NAV_LAND_DET after the first update that ended on the ground
    assert contact.first_s is not None
    assert v.time_s - contact.first_s == pytest.approx(land_detect_s, abs=0.03)
    assert v.env is Environment.GROUND and v.landed_state is LandedState.ON_GROUND
    assert v.mode is Mode.DRIVE and v.armed  # ArduPilot reports landed; it stays armed
    texts = _texts(v)
    assert "No lift: weight 980.0 N > max thrust 47.0 N" in texts
    fell = [t for t in texts if t.startswith("Fell: hard touchdown on ground at ")]
    assert fell and fell[0].endswith("now DRIVE")
    speed = float(fell[0].split(" at ")[1].split(" m/s")[0])
    assert 5.0 < speed < 8.0  # ~2.4 m at g - 47 N / 100 kg
    assert v.max_touchdown_speed_m_s == pytest.approx(speed, abs=0.006)
    # and the estimate sits on the ground from the impact on, not metres below it (the
    # land detector's second included)
    assert len(off_surface) > 40 and max(abs(d) for d in off_surface) < 1e-9
    # it cannot take off again while it is that heavy, and says why
    out = v.takeoff(2.0)
    assert out.result is Result.DENIED and out.reason.startswith("no lift: weight 980.0 N")


@pytest.mark.parametrize("where,east_m,env,mode", [
    ("ground", 0.0, Environment.GROUND, Mode.DRIVE),
    ("water", LAKE_EAST_M, Environment.WATER, Mode.SAIL),
])
def test_forced_disarm_in_the_air_falls_and_touches_down(where, east_m, env, mode):
    v = _hovering(east_m)
    assert v.surface[0].value == where
    assert v.disarm(force=True).ok and not v.armed
    assert _run(v, 5, lambda v: not v.airborne)
    assert v.env is env and v.mode is mode and v.landed_state is LandedState.ON_GROUND
    assert any(t.startswith(f"Fell: hard touchdown on {where} at ") for t in _texts(v))
    worst = []
    _run(v, 10, each=lambda v: worst.append(abs(v.xe[2] - _surface_d_under_estimate(v))))
    assert max(worst) < 1e-9  # every update: the estimate on the surface
    assert abs(v.nav.velocity_ned_m_s[2]) < 1e-9


def test_unplanned_touchdown_ends_the_mission():
    lat, lon, _ = HOME.lla_from_ned(10.0, 0.0, 0.0)
    v = _vehicle()
    v.set_mission((MissionItem(seq=0, frame=3, command=NAV_TAKEOFF, z=2.5),
                   MissionItem(seq=1, frame=3, command=NAV_WAYPOINT, x=round(lat * 1e7),
                               y=round(lon * 1e7), z=2.5)))
    assert v.arm().ok and v.start_mission().ok
    assert _run(v, 20, lambda v: v.mission_seq == 1 and v.landed_state is LandedState.IN_AIR)
    v.set_params(with_values(v.params, {"AIR_MASS": 100.0}))
    assert _run(v, 10, lambda v: not v.airborne)
    assert v.mode is Mode.DRIVE  # not AUTO driving on to an airborne waypoint
    _run(v, 3)
    assert v.mode is Mode.DRIVE and not v.mission_done


def test_the_estimate_rests_on_the_ground_and_a_takeoff_after_it_climbs_true():
    """After a fall the accelerometer (clipped at 16 g by the impact) has lost most of the
    deceleration; without the contact constraint the estimate sank 1.5 m below the ground.
    With it the estimate stays on the surface, and the next flight's altitude is right."""
    v = _hovering(seed=1)
    assert v.disarm(force=True).ok
    assert _run(v, 5, lambda v: not v.airborne)
    _run(v, 30)
    assert v.xe[2] == pytest.approx(_surface_d_under_estimate(v), abs=1e-9)
    assert v.arm().ok and v.takeoff(2.0).ok
    worst = []
    _run(v, 15, each=lambda v: worst.append(abs(v.xe[2] - v.x[2])))
    assert v.mode is Mode.FLY and max(worst) < 1.0  # docs/sensors.md: within 1 m flying


def test_a_normal_landing_is_still_a_touchdown_without_fall_words():
    v = _hovering()
    assert v.land().ok
    assert _run(v, 20, lambda v: not v.airborne)
    texts = _texts(v)
    assert any(t.startswith("Touchdown on ground at ") for t in texts)
    assert not any(t.startswith(("Fell:", "Landed:", "No lift")) for t in texts)


# ------------------------------------------------------------------ over MAVLink
def _sim_s(m) -> float:
    return m.time_boot_ms / 1000.0


def _wait_until_down(conn, M, mav_type: int, mode: Mode, timeout_s: float = 60.0):
    """Collect HEARTBEAT, EXTENDED_SYS_STATE, GLOBAL_POSITION_INT and STATUSTEXT until the
    vehicle shows ``mav_type`` in ``mode``, ON_GROUND and relative_alt within 0.1 m; returns
    (sim time it all held, texts)."""
    seen = {"type": None, "mode": None, "landed": None}
    texts: list[str] = []
    deadline = time.monotonic() + timeout_s  # a guard only: the asserts are on sim time
    while time.monotonic() < deadline:
        m = conn.recv_match(type=["HEARTBEAT", "EXTENDED_SYS_STATE", "GLOBAL_POSITION_INT",
                                  "STATUSTEXT"], blocking=True, timeout=0.5)
        if m is None:
            continue
        kind = m.get_type()
        if kind == "HEARTBEAT" and m.get_srcSystem() == 1:
            seen["type"], seen["mode"] = m.type, m.custom_mode
        elif kind == "EXTENDED_SYS_STATE":
            seen["landed"] = m.landed_state
        elif kind == "STATUSTEXT":
            texts.append(m.text)
        elif (kind == "GLOBAL_POSITION_INT" and seen["type"] == mav_type
              and seen["mode"] == mode.custom_mode
              and seen["landed"] == M.MAV_LANDED_STATE_ON_GROUND and abs(m.relative_alt) < 100):
            return _sim_s(m), texts
    raise AssertionError(f"not down as {mode.name}: last {seen}, texts {texts}")


def _hover_over_mavlink(conn, M, east_m: float) -> None:
    from tests.helpers.mav import command, wait_for

    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert command(conn, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.5) == \
        M.MAV_RESULT_ACCEPTED
    wait_for(conn, "HEARTBEAT", lambda m: m.custom_mode == Mode.FLY.custom_mode)
    if east_m:
        home = wait_for(conn, "HOME_POSITION")
        lat, lon, _ = Home(home.latitude / 1e7, home.longitude / 1e7, home.altitude / 1e3
                           ).lla_from_ned(0.0, east_m, 0.0)
        conn.mav.command_int_send(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                  M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, math.nan,
                                  round(lat * 1e7), round(lon * 1e7), 2.5)
        wait_for(conn, "LOCAL_POSITION_NED", lambda m: abs(m.y - east_m) < 1.0
                 and math.hypot(m.vx, m.vy) < 0.2, timeout=120.0)
    wait_for(conn, "GLOBAL_POSITION_INT", lambda m: abs(m.relative_alt - 2500) < 400)


def test_param_set_of_a_mass_it_cannot_lift_lands_it_truthfully_over_mavlink():
    from tests.helpers.mav import M, connect, wait_for
    from tests.helpers.sitl import start_sitl, stop_sitl

    sitl = start_sitl(speedup=20.0)
    try:
        conn = connect(sitl.tcp_url)
        _hover_over_mavlink(conn, M, 0.0)
        conn.mav.param_set_send(1, 1, b"AIR_MASS", 100.0, M.MAV_PARAM_TYPE_REAL32)
        ack = wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "AIR_MASS")
        assert ack.param_value == pytest.approx(100.0)
        t_set = _sim_s(wait_for(conn, "GLOBAL_POSITION_INT"))
        t_down, texts = _wait_until_down(conn, M, M.MAV_TYPE_GROUND_ROVER, Mode.DRIVE)
        # the fall (~0.7 s), NAV_LAND_DET (1 s), one 1 Hz EXTENDED_SYS_STATE
        assert t_down - t_set < 4.0
        assert "No lift: weight 980.0 N > max thrust 47.0 N" in texts
        assert any(t.startswith("Fell: hard touchdown on ground") for t in texts)
    finally:
        stop_sitl(sitl)


@pytest.mark.parametrize("east_m,mav_type,mode", [(0.0, "GROUND_ROVER", Mode.DRIVE),
                                                  (LAKE_EAST_M, "SURFACE_BOAT", Mode.SAIL)])
def test_forced_disarm_in_the_air_lands_it_truthfully_over_mavlink(east_m, mav_type, mode):
    from tests.helpers.mav import M, command, connect, wait_for
    from tests.helpers.sitl import start_sitl, stop_sitl

    sitl = start_sitl(speedup=20.0)
    try:
        conn = connect(sitl.tcp_url)
        _hover_over_mavlink(conn, M, east_m)
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196) == M.MAV_RESULT_ACCEPTED
        t_disarmed = _sim_s(wait_for(conn, "GLOBAL_POSITION_INT"))  # sent after the disarm
        t_down, texts = _wait_until_down(conn, M, getattr(M, f"MAV_TYPE_{mav_type}"), mode)
        # the fall (~0.7 s), touchdown at contact, one 1 Hz EXTENDED_SYS_STATE
        assert t_down - t_disarmed < 3.0
        where = "water" if mode is Mode.SAIL else "ground"
        assert any(t.startswith(f"Fell: hard touchdown on {where}") for t in texts)
    finally:
        stop_sitl(sitl)


def test_noisy_estimate_without_contact_is_not_pinned():
    """The constraint applies only on a surface: hovering, the altitude estimate is the
    barometer's and accelerometer's, not a copy of the truth."""
    v = _hovering(seed=2)
    errs = []
    _run(v, 10, each=lambda v: errs.append(v.xe[2] - v.x[2]))
    assert np.std(errs) > 1e-3 and max(abs(e) for e in errs) < 1.0
