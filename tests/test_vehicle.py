"""The vehicle's modes and mission executor, in process on sim time (no MAVLink)."""

from __future__ import annotations

import math

from amsim.actuators import Environment
from amsim.geo import Home
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params
from amsim.vehicle import NAV_RETURN_TO_LAUNCH, NAV_TAKEOFF, NAV_WAYPOINT, LandedState, Vehicle

HOME = Home()
REL = 3  # MAV_FRAME_GLOBAL_RELATIVE_ALT


def _item(seq: int, command: int, north_m: float = 0.0, east_m: float = 0.0, alt_m: float = 0.0):
    lat, lon, _ = HOME.lla_from_ned(north_m, east_m, 0.0)
    return MissionItem(seq=seq, frame=REL, command=command, x=round(lat * 1e7), y=round(lon * 1e7),
                       z=alt_m)


def _run(v: Vehicle, seconds: float, until=lambda v: False) -> None:
    for _ in range(round(seconds * 50)):
        v.advance()
        if until(v):
            return


def test_rtl_by_air_lands_at_home_and_drives_on():
    v = Vehicle(Params(), HOME)
    assert v.arm().ok and v.takeoff(2.0).ok
    _run(v, 10, lambda v: v.mode is Mode.FLY)
    assert v.goto(6.0, 4.0).ok
    _run(v, 20)
    assert v.return_to_launch().ok
    _run(v, 60, lambda v: v.env is Environment.GROUND)
    assert v.env is Environment.GROUND and v.landed_state is LandedState.ON_GROUND
    assert math.hypot(v.x[0], v.x[1]) < Params().nav.wp_radius_m + 0.1
    assert v.mode is Mode.DRIVE


def test_mission_return_to_launch_item_completes_by_air():
    v = Vehicle(Params(), HOME)
    v.set_mission((_item(0, NAV_TAKEOFF, alt_m=2.0), _item(1, NAV_WAYPOINT, 5.0, 0.0, 2.0),
                   _item(2, NAV_RETURN_TO_LAUNCH)))
    assert v.arm().ok and v.start_mission().ok
    _run(v, 120, lambda v: v.mission_done)
    assert v.mission_done
    assert [e.seq for e in v.reached] == [0, 1, 2]
    assert v.env is Environment.GROUND
    assert math.hypot(v.x[0], v.x[1]) < Params().nav.wp_radius_m + 0.1


def test_leaving_rtl_for_a_goto_cancels_the_return():
    v = Vehicle(Params(), HOME)
    assert v.arm().ok and v.takeoff(2.0).ok
    _run(v, 10, lambda v: v.mode is Mode.FLY)
    assert v.goto(4.0, 0.0).ok
    _run(v, 10)
    assert v.return_to_launch().ok
    assert v.goto(8.0, 0.0).ok  # leaves RTL: the robot must not land when it passes home
    _run(v, 20)
    assert v.airborne and v.mode is Mode.FLY
    assert abs(v.x[0] - 8.0) < 0.3
