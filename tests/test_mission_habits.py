"""Mission items and habits (issue 13): NAV_LOITER_UNLIM, NAV_LOITER_TURNS, DO_SET_HOME and
DO_LAND_START in a mission, DO_PAUSE_CONTINUE, auto-disarm after a landing -- in process on
sim time (the MAVLink side: tests/test_mission_habits_mavlink.py)."""

from __future__ import annotations

import dataclasses
import math

from amsim.actuators import Environment
from amsim.geo import Home
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params
from amsim.vehicle import (
    DO_LAND_START,
    DO_SET_HOME,
    NAV_LAND,
    NAV_LOITER_TURNS,
    NAV_LOITER_UNLIM,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    Result,
    Vehicle,
)
from tests.helpers.vehicle import run as _run
from tests.helpers.vehicle import texts as _texts

HOME = Home()
REL = 3  # MAV_FRAME_GLOBAL_RELATIVE_ALT


def _item(seq: int, command: int, north_m: float = 0.0, east_m: float = 0.0, alt_m: float = 0.0,
          p1: float = 0.0, p3: float = 0.0) -> MissionItem:
    lat, lon, _ = HOME.lla_from_ned(north_m, east_m, 0.0)
    return MissionItem(seq=seq, frame=REL, command=command, x=round(lat * 1e7),
                       y=round(lon * 1e7), z=alt_m, param1=p1, param3=p3)


def _circle_run(p3: float) -> tuple[Vehicle, list[float], float]:
    """Fly a 2-turn loiter of radius |p3| around (10 N, 0 E) at 3 m; the distances from the
    centre while circling and the angle the vehicle went round (signed, rad)."""
    v = Vehicle(Params(), HOME)
    v.set_mission((_item(0, NAV_TAKEOFF, alt_m=3.0),
                   _item(1, NAV_LOITER_TURNS, 10.0, 0.0, 3.0, p1=2.0, p3=p3),
                   _item(2, NAV_WAYPOINT, 0.0, 0.0, 3.0)))
    assert v.arm().ok and v.start_mission().ok
    radii: list[float] = []
    angle = [0.0, None]

    def watch(v: Vehicle) -> None:
        if v.mission_seq == 1 and v.executor.circled_rad > 0.0:
            radii.append(math.hypot(v.x[0] - 10.0, v.x[1]))
            b = math.atan2(v.x[1], v.x[0] - 10.0)
            if angle[1] is not None:
                angle[0] += (b - angle[1] + math.pi) % (2 * math.pi) - math.pi
            angle[1] = b

    assert _run(v, 240, lambda v: v.mission_seq >= 2, watch), "the loiter never completed"
    return v, radii, angle[0]


def test_loiter_turns_by_air_circles_the_radius_the_turns_and_the_sense():
    v, radii, angle = _circle_run(4.0)
    assert v.env is Environment.AIR and 1 in [e.seq for e in v.reached]
    assert len(radii) > 100
    assert min(radii) > 3.0 and max(radii) < 5.0, (min(radii), max(radii))
    # two turns clockwise seen from above: the bearing from north grows by 4 pi
    assert 4 * math.pi - 0.5 < angle < 4 * math.pi + 1.5, angle
    _, _, ccw = _circle_run(-4.0)
    assert -4 * math.pi - 1.5 < ccw < -4 * math.pi + 0.5, ccw  # negative radius: counter-clockwise


def test_loiter_turns_on_the_surface_drives_there_and_holds():
    v = Vehicle(Params(), HOME)
    v.set_mission((_item(0, NAV_LOITER_TURNS, 4.0, 0.0, 0.0, p1=1.0, p3=2.0),
                   _item(1, NAV_WAYPOINT, 0.0, 0.0)))
    assert v.arm().ok and v.start_mission().ok
    assert _run(v, 60, lambda v: v.executor.phase.name == "HOLDING")
    arrived = v.time_s
    assert not v.airborne and math.hypot(v.x[0] - 4.0, v.x[1]) < 0.6
    assert _run(v, 60, lambda v: v.mission_seq >= 1)
    hold_s = 2 * math.pi * 2.0 / Params().nav.fly_speed_m_s  # one turn of 2 m at NAV_FLY_SPD
    assert v.time_s - arrived >= hold_s - 0.05
    assert v.env is Environment.GROUND


def test_loiter_unlim_stays_until_moved_on():
    v = Vehicle(Params(), HOME)
    v.set_mission((_item(0, NAV_TAKEOFF, alt_m=2.0), _item(1, NAV_LOITER_UNLIM, 5.0, 0.0, 2.0),
                   _item(2, NAV_LAND)))
    assert v.arm().ok and v.start_mission().ok
    _run(v, 90)
    assert v.mode is Mode.AUTO and v.mission_seq == 1 and v.airborne
    assert math.hypot(v.x[0] - 5.0, v.x[1]) < 0.5
    assert v.set_mission_current(2).ok
    assert _run(v, 60, lambda v: v.mission_done)
    assert v.env is Environment.GROUND


def test_set_home_items_here_and_at_a_position():
    v = Vehicle(Params(), HOME)
    lat, lon, _ = HOME.lla_from_ned(-20.0, 30.0, 0.0)
    at = MissionItem(seq=3, frame=0, command=DO_SET_HOME, x=round(lat * 1e7), y=round(lon * 1e7),
                     z=HOME.alt_m + 1.0)
    v.set_mission((_item(0, NAV_WAYPOINT, 3.0, 0.0), _item(1, DO_SET_HOME, p1=1.0),
                   _item(2, NAV_WAYPOINT, 3.0, 3.0), at))
    homes = []
    assert v.arm().ok and v.start_mission().ok
    _run(v, 60, lambda v: v.mission_done, lambda v: homes.append(v.home))
    assert v.mission_done
    here = next(h for h in homes if h != HOME)
    n, e, _ = HOME.ned_from_lla(here.lat_deg, here.lon_deg, here.alt_m)
    assert math.hypot(n - 3.0, e) < 0.6  # param1 1: where the vehicle was
    assert math.isclose(v.home.lat_deg, round(lat * 1e7) / 1e7, abs_tol=1e-7)
    assert math.isclose(v.home.alt_m, HOME.alt_m + 1.0)
    assert sum("Home set to" in t for t in _texts(v)) == 2


def test_pause_holds_in_auto_and_continue_resumes():
    v = Vehicle(Params(), HOME)
    v.set_mission((_item(0, NAV_WAYPOINT, 20.0, 0.0), _item(1, NAV_WAYPOINT, 0.0, 0.0)))
    assert v.pause_mission(True).result is Result.DENIED  # not in AUTO
    assert v.arm().ok and v.start_mission().ok
    _run(v, 4)
    assert v.pause_mission(True).ok
    paused_at = (float(v.x[0]), float(v.x[1]))
    _run(v, 10)
    assert v.mode is Mode.AUTO and v.mission_seq == 0
    assert math.hypot(v.x[0] - paused_at[0], v.x[1] - paused_at[1]) < 0.5
    assert 2.0 < paused_at[0] < 18.0
    assert v.pause_mission(False).ok
    assert _run(v, 60, lambda v: v.mission_done)
    assert [e.seq for e in v.reached] == [0, 1]
    assert "Mission paused at item #0" in _texts(v) and "Mission resumed at item #0" in _texts(v)


def test_land_start_jumps_to_the_marker_and_lands():
    v = Vehicle(Params(), HOME)
    assert v.land_start().result is Result.DENIED  # no mission, no marker
    v.set_mission((_item(0, NAV_TAKEOFF, alt_m=2.0), _item(1, NAV_LOITER_UNLIM, 5.0, 0.0, 2.0),
                   _item(2, DO_LAND_START), _item(3, NAV_WAYPOINT, 0.0, 3.0, 2.0),
                   _item(4, NAV_LAND, 0.0, 3.0)))
    assert v.arm().ok and v.start_mission().ok
    _run(v, 30)
    assert v.mission_seq == 1
    v.set_mode(Mode.FLY)  # a landing request from another mode, as ArduPilot takes it
    assert v.land_start().ok and v.mode is Mode.AUTO
    assert _run(v, 90, lambda v: v.mission_done)
    assert [e.seq for e in v.reached][-3:] == [2, 3, 4]
    assert v.env is Environment.GROUND and math.hypot(v.x[0], v.x[1] - 3.0) < 0.6


def _landed_vehicle(delay_s: float) -> Vehicle:
    nav = dataclasses.replace(Params().nav, disarm_delay_s=delay_s)
    v = Vehicle(dataclasses.replace(Params(), nav=nav), HOME)
    assert v.arm().ok and v.takeoff(2.0).ok
    _run(v, 10, lambda v: v.mode is Mode.FLY)
    assert v.land().ok
    assert _run(v, 30, lambda v: not v.airborne)
    return v


def test_auto_disarm_after_landing_and_standing_still():
    v = _landed_vehicle(3.0)
    landed = v.time_s
    assert _run(v, 10, lambda v: not v.armed)
    assert 3.0 - 0.05 <= v.time_s - landed <= 3.5
    assert any("NAV_DISARM_DLY" in t for t in _texts(v))


def test_no_auto_disarm_when_off_or_driving_on():
    v = _landed_vehicle(0.0)  # the default: off
    _run(v, 10)
    assert v.armed
    v = _landed_vehicle(3.0)
    assert v.goto(10.0, 0.0).ok  # it drives on: it is not waiting to be disarmed
    _run(v, 10)
    assert v.armed and v.x[0] > 3.0


def test_a_waypoint_above_the_surface_takes_off_as_px4_does():
    v = Vehicle(Params(), HOME)
    v.set_mission((_item(0, NAV_WAYPOINT, 4.0, 0.0, 0.0), _item(1, NAV_WAYPOINT, 8.0, 0.0, 3.0),
                   _item(2, NAV_LAND, 8.0, 0.0)))
    assert v.arm().ok and v.start_mission().ok
    flown = []
    assert _run(v, 30, lambda v: v.mission_seq >= 1,
                lambda v: flown.append(v.airborne) if v.mission_seq == 0 else None)
    assert flown and not any(flown)  # item 0 is at the surface: driven there
    assert _run(v, 60, lambda v: v.mission_seq >= 2)
    assert v.airborne and abs(-v.x[2] - 3.0) < 0.4 and abs(v.x[0] - 8.0) < 0.6
    assert "Item #1: waypoint 3.0 m above the surface: taking off" in _texts(v)
    assert _run(v, 60, lambda v: v.mission_done) and not v.airborne


def test_a_waypoint_above_the_surface_without_lift_stops_in_hold():
    air = dataclasses.replace(Params().air, mass_kg=100.0)
    v = Vehicle(dataclasses.replace(Params(), air=air), HOME)
    v.set_mission((_item(0, NAV_WAYPOINT, 4.0, 0.0, 3.0),))
    assert v.arm().ok and v.start_mission().ok
    _run(v, 2)
    assert v.mode is Mode.HOLD and not v.airborne
    assert any(t.startswith("Item #0: 3.0 m above the surface, no lift") for t in _texts(v))
