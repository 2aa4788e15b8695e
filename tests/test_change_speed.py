"""DO_CHANGE_SPEED sets the speed (ArduPilot's behaviour): in a mission on sim time (the
speed measured from the truth over each leg), and as a COMMAND_LONG to a real amsim process."""

from __future__ import annotations

import math

import numpy as np

from amsim.actuators import Environment
from amsim.autopilot.speed import Speeds
from amsim.geo import Home
from amsim.mavlink.mission_items import MissionItem
from amsim.params import Params
from amsim.vehicle import DO_CHANGE_SPEED, NAV_TAKEOFF, NAV_WAYPOINT, Vehicle
from tests.helpers.mav import M, command, connect, wait_for
from tests.helpers.sitl import start_sitl, stop_sitl

HOME = Home()
REL = 3  # MAV_FRAME_GLOBAL_RELATIVE_ALT
NAV_LAND = 21
MARGIN_M = 12.0  # the speed is measured on a leg this far from both of its ends


def _wp(seq: int, command: int, north_m: float = 0.0, east_m: float = 0.0, alt_m: float = 3.0):
    lat, lon, _ = HOME.lla_from_ned(north_m, east_m, 0.0)
    return MissionItem(seq=seq, frame=REL, command=command, x=round(lat * 1e7), y=round(lon * 1e7),
                       z=alt_m)


def _speed(seq: int, speed_m_s: float, kind: float = 1.0) -> MissionItem:
    return MissionItem(seq=seq, frame=2, command=DO_CHANGE_SPEED, param1=kind, param2=speed_m_s,
                       param3=-1.0)


def _fly(v: Vehicle, seconds: float) -> list[tuple[int, float, float, float]]:
    """(mission item, north, east, horizontal speed) of the truth every tick until done."""
    out = []
    for _ in range(round(seconds * 50)):
        v.advance()
        vn, ve = v.velocity_ned_m_s[:2]
        out.append((v.mission_seq, float(v.x[0]), float(v.x[1]), math.hypot(vn, ve)))
        if v.mission_done:
            break
    assert v.mission_done, "mission did not finish"
    return out


def _leg_speed(track, seq: int, start: tuple[float, float], end: tuple[float, float]) -> float:
    """Mean truth speed flying to item ``seq`` more than MARGIN_M from both ends of the leg."""
    speeds = [s for q, n, e, s in track if q == seq
              and math.hypot(n - start[0], e - start[1]) > MARGIN_M
              and math.hypot(n - end[0], e - end[1]) > MARGIN_M]
    assert len(speeds) > 25, f"leg to {seq}: {len(speeds)} samples"
    return float(np.mean(speeds))


def test_mission_change_speed_sets_restores_and_clamps():
    v = Vehicle(Params(), HOME)
    corners = [(0.0, 0.0), (60.0, 0.0), (60.0, 30.0), (0.0, 30.0), (0.0, 90.0)]
    v.set_mission((
        _wp(0, NAV_TAKEOFF, alt_m=3.0),
        _speed(1, 4.0),                         # faster than NAV_FLY_SPD (2): set, not capped
        _wp(2, NAV_WAYPOINT, *corners[1]),
        _speed(3, 1.0),                         # slower
        _wp(4, NAV_WAYPOINT, *corners[2]),
        _speed(5, -2.0),                        # back to NAV_FLY_SPD
        _wp(6, NAV_WAYPOINT, *corners[3]),
        _speed(7, 9.0),                         # above NAV_FLY_SPD_MAX (5): clamped
        _speed(8, -1.0),                        # no change
        _wp(9, NAV_WAYPOINT, *corners[4]),
        _wp(10, NAV_LAND, *corners[4], alt_m=0.0),
    ))
    assert v.arm().ok and v.start_mission().ok
    track = _fly(v, 240.0)
    fast, slow, default, clamped = (_leg_speed(track, seq, corners[i], corners[i + 1])
                                    for i, seq in enumerate((2, 4, 6, 9)))
    assert 3.7 < fast < 4.1, fast
    assert 0.9 < slow < 1.05, slow
    assert 1.9 < default < 2.05, default
    assert 4.5 < clamped < 5.05, clamped
    texts = [e.text for e in v.events]
    assert "Speed: 4.0 m/s" in texts and "Speed: 1.0 m/s" in texts
    assert any("above NAV_FLY_SPD_MAX: 5.0 m/s" in t for t in texts), texts


def test_surface_speed_is_bounded_by_the_drive_limit():
    v = Vehicle(Params(), HOME)
    v.set_mission((_speed(0, 4.0), _wp(1, NAV_WAYPOINT, 40.0, 0.0, alt_m=0.0)))
    assert v.arm().ok and v.start_mission().ok
    track = _fly(v, 120.0)
    assert v.env is Environment.GROUND
    drive = _leg_speed(track, 1, (0.0, 0.0), (40.0, 0.0))
    assert 1.85 < drive < 2.0 + 1e-6, drive  # LIM_DRV_SPD
    assert any("above LIM_DRV_SPD: 2.0 m/s" in e.text for e in v.events)


def test_speed_types_and_sentinels():
    p, s = Params(), Speeds()
    ok = s.change(2, 3.0, p, Environment.AIR)[0].ok and s.change(3, 0.8, p, Environment.AIR)[0].ok
    assert ok and s.vertical_m_s(p, climbing=True) == 3.0 and s.vertical_m_s(p, False) == 0.8
    _, text = s.change(2, 50.0, p, Environment.AIR)
    assert s.climb_m_s == 10.0 and "outside NAV_CLIMB_SPD's range" in text
    s.change(3, -2.0, p, Environment.AIR)
    assert s.vertical_m_s(p, False) == p.nav.climb_speed_m_s
    s.change(0, 3.0, p, Environment.AIR)
    s.change(1, -1.0, p, Environment.AIR)
    assert s.fly_m_s(p) == 3.0
    s.change(1, 0.0, p, Environment.AIR)
    assert s.fly_m_s(p) == p.nav.fly_speed_m_s and s.surface_m_s() == math.inf
    for kind, speed in ((4, 1.0), (1.5, 1.0), (math.nan, 1.0), (1, -3.0), (1, math.inf)):
        assert not s.change(kind, speed, p, Environment.AIR)[0].ok, (kind, speed)


def test_command_long_sets_the_flying_speed_of_a_real_process():
    sitl = start_sitl(speedup=20.0)
    try:
        conn = connect(sitl.tcp_url)
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert command(conn, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 3.0) == \
            M.MAV_RESULT_ACCEPTED
        wait_for(conn, "GLOBAL_POSITION_INT", lambda m: abs(m.relative_alt - 3000) < 150)
        assert command(conn, M.MAV_CMD_DO_CHANGE_SPEED, 5, 1.0, -1) == M.MAV_RESULT_DENIED
        assert command(conn, M.MAV_CMD_DO_CHANGE_SPEED, 1, 4.0, -1) == M.MAV_RESULT_ACCEPTED
        conn.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                    80.0, 0.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0)
        wait_for(conn, "LOCAL_POSITION_NED", lambda m: m.x > 20.0)
        seen: list = []
        wait_for(conn, "LOCAL_POSITION_NED", lambda m: m.x > 60.0, seen=seen)
        speeds = [math.hypot(m.vx, m.vy) for m in seen if m.get_type() == "LOCAL_POSITION_NED"]
        assert len(speeds) > 10 and 3.7 < float(np.median(speeds)) < 4.2, speeds
        assert command(conn, M.MAV_CMD_DO_CHANGE_SPEED, 1, 12.0, -1) == M.MAV_RESULT_ACCEPTED
        wait_for(conn, "STATUSTEXT", lambda m: "above NAV_FLY_SPD_MAX: 5.0" in m.text)
    finally:
        stop_sitl(sitl)
