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


def _cmd(seq: int, command: int, p1: float = 0.0, p2: float = 0.0, p3: float = 0.0):
    return MissionItem(seq=seq, frame=2, command=command, param1=p1, param2=p2, param3=p3)


def test_jump_delay_loiter_speed_and_set_mode_items():
    from amsim.vehicle import DO_CHANGE_SPEED, DO_JUMP, DO_SET_MODE, NAV_DELAY, NAV_LOITER_TIME

    v = Vehicle(Params(), HOME)
    v.set_mission((
        _cmd(0, DO_SET_MODE, 1, Mode.DRIVE.main, Mode.DRIVE.sub),  # on the ground: drive on
        _cmd(1, DO_CHANGE_SPEED, 1, 0.5),
        _item(2, NAV_WAYPOINT, 2.0, 0.0),
        _item(3, NAV_WAYPOINT, 0.0, 0.0),
        _cmd(4, DO_JUMP, 2, 1),  # repeat the out-and-back once more
        _cmd(5, NAV_DELAY, 3.0),
        _cmd(6, NAV_LOITER_TIME, 2.0),
    ))
    assert v.arm().ok and v.start_mission().ok
    speeds, times = [], {}
    for _ in range(50 * 120):
        v.advance()
        speeds.append(abs(v.x[6]))
        for ev in v.reached:
            times.setdefault(ev.seq, []).append(ev.time_s)
        v.reached.clear()
        if v.mission_done:
            break
    assert v.mission_done and v.mode is Mode.HOLD
    assert max(speeds) <= 0.5 + 1e-9  # DO_CHANGE_SPEED capped the drive
    assert len(times[2]) == 2 and len(times[3]) == 2 and len(times[4]) == 2  # jumped once
    assert times[5][0] - times[4][-1] >= 3.0 - 0.03  # NAV_DELAY waited 3 s
    assert times[6][0] - times[5][0] >= 2.0 - 0.03  # NAV_LOITER_TIME held 2 s


def test_set_mode_item_that_does_not_fit_stops_in_hold():
    from amsim.vehicle import DO_SET_MODE

    v = Vehicle(Params(), HOME)
    v.set_mission((_cmd(0, DO_SET_MODE, 1, Mode.SAIL.main, Mode.SAIL.sub),
                   _item(1, NAV_WAYPOINT, 2.0, 0.0)))
    assert v.arm().ok and v.start_mission().ok
    _run(v, 2)
    assert v.mode is Mode.HOLD and not v.mission_done
    assert any("SAIL refused" in e.text for e in v.events)
