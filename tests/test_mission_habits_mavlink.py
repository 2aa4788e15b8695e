"""Issue 13's habits over MAVLink on a real ``amsim run``: DO_PAUSE_CONTINUE, DO_LAND_START
and MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN (the vehicle comes back as after a restart)."""

from __future__ import annotations

import math

from pymavlink import mavutil

from amsim.geo import Home
from tests.helpers.mav import command, connect, upload_mission, wait_for
from tests.helpers.sitl import start_sitl, stop_sitl

M = mavutil.mavlink
HOME = Home()
ACCEPTED, DENIED = M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_DENIED


def _wp(seq: int, north_m: float, east_m: float, command: int = M.MAV_CMD_NAV_WAYPOINT):
    lat, lon, _ = HOME.lla_from_ned(north_m, east_m, 0.0)
    return M.MAVLink_mission_item_message(1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, command,
                                          0, 1, 0, 0, 0, 0, lat, lon, 0.0)


def _north_m(conn) -> float:
    pos = wait_for(conn, "GLOBAL_POSITION_INT")
    return HOME.ned_from_lla(pos.lat / 1e7, pos.lon / 1e7, HOME.alt_m)[0]


def _text(conn, start: str):
    return wait_for(conn, "STATUSTEXT", lambda m: m.text.startswith(start))


def test_pause_continue_land_start_and_reboot_with_the_stored_state():
    s = start_sitl("--perfect-sensors", speedup=10.0)
    try:
        conn = connect(s.tcp_url)
        items = [_wp(0, 30.0, 0.0), _wp(1, 0.0, 0.0, M.MAV_CMD_DO_LAND_START), _wp(2, 0.0, 4.0)]
        assert upload_mission(conn, items) == M.MAV_MISSION_ACCEPTED
        conn.mav.param_set_send(1, 1, b"NAV_TKO_ALT", 4.0, M.MAV_PARAM_TYPE_REAL32)
        wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "NAV_TKO_ALT" and m.param_value == 4.0)
        assert command(conn, M.MAV_CMD_DO_PAUSE_CONTINUE, 0) == DENIED  # not in AUTO
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
        assert command(conn, M.MAV_CMD_MISSION_START) == ACCEPTED
        wait_for(conn, "GLOBAL_POSITION_INT", lambda m: _north_m(conn) > 3.0)
        assert command(conn, M.MAV_CMD_DO_PAUSE_CONTINUE, 0) == ACCEPTED
        _text(conn, "Mission paused at item #0")
        held = _north_m(conn)
        wait_for(conn, "SYSTEM_TIME")
        t0 = wait_for(conn, "SYSTEM_TIME").time_boot_ms
        wait_for(conn, "SYSTEM_TIME", lambda m: m.time_boot_ms > t0 + 3000)  # 3 s of sim time
        assert abs(_north_m(conn) - held) < 1.0  # it held
        hb = wait_for(conn, "HEARTBEAT", lambda m: m.get_srcComponent() == 1)
        assert command(conn, M.MAV_CMD_DO_PAUSE_CONTINUE, 1) == ACCEPTED
        _text(conn, "Mission resumed at item #0")
        wait_for(conn, "GLOBAL_POSITION_INT", lambda m: _north_m(conn) > held + 2.0)
        # a landing request: the mission goes on from its DO_LAND_START marker
        assert command(conn, M.MAV_CMD_DO_LAND_START) == ACCEPTED
        _text(conn, "Landing sequence from item #1")
        wait_for(conn, "MISSION_ITEM_REACHED", lambda m: m.seq == 2, timeout=120)
        assert command(conn, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == DENIED  # armed
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == ACCEPTED
        before = wait_for(conn, "SYSTEM_TIME").time_boot_ms
        assert command(conn, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == ACCEPTED
        _text(conn, "Rebooted")
        after = wait_for(conn, "SYSTEM_TIME").time_boot_ms
        assert after < before  # the boot clock started again
        pos = wait_for(conn, "GLOBAL_POSITION_INT")
        n, e, _ = HOME.ned_from_lla(pos.lat / 1e7, pos.lon / 1e7, HOME.alt_m)
        assert math.hypot(n, e) < 0.5  # fresh at home (it stopped some 4 m east)
        hb = wait_for(conn, "HEARTBEAT", lambda m: m.get_srcComponent() == 1)
        assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        conn.mav.param_request_read_send(1, 1, b"NAV_TKO_ALT", -1)
        assert wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "NAV_TKO_ALT").param_value == 4.0
        conn.mav.mission_request_list_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
        assert wait_for(conn, "MISSION_COUNT").count == 3  # the stored mission is back
    finally:
        stop_sitl(s)
