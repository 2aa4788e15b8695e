"""QGroundControl cannot run here: play its connect sequence with pymavlink instead.

QGC (``Vehicle/InitialConnectStateMachine.cc``): AUTOPILOT_VERSION → PROTOCOL_VERSION →
AVAILABLE_MODES → COMPONENT_METADATA → the full parameter list → mission → fence → rally.
Also: several ground stations at once all get telemetry and can all command.
"""

from __future__ import annotations

import time

from pymavlink import mavutil

import amsim.mavlink.dialect  # noqa: F401  (registers PROTOCOL_VERSION with pymavlink)
from tests.helpers.mav import M, command, connect, wait_for


def request_message(conn, msg_id: int, *params: float) -> int:
    return command(conn, M.MAV_CMD_REQUEST_MESSAGE, msg_id, *params)


def test_qgc_connect_sequence(sitl):
    conn = connect(sitl.tcp_url)
    # 1. AUTOPILOT_VERSION with the capabilities of DESIGN §3
    assert request_message(conn, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == M.MAV_RESULT_ACCEPTED
    av = wait_for(conn, "AUTOPILOT_VERSION")
    for cap in (M.MAV_PROTOCOL_CAPABILITY_MAVLINK2, M.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
                M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT, M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT,
                M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE, M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
                M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT):
        assert av.capabilities & cap, cap
    # 2. PROTOCOL_VERSION, by REQUEST_MESSAGE and by the older command
    assert request_message(conn, 300) == M.MAV_RESULT_ACCEPTED
    pv = wait_for(conn, "PROTOCOL_VERSION")
    assert pv.version == 200 and pv.max_version >= 200
    assert command(conn, M.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1) == M.MAV_RESULT_ACCEPTED
    # 3. AVAILABLE_MODES: all eight with names, then one by its index
    assert request_message(conn, M.MAVLINK_MSG_ID_AVAILABLE_MODES, 0) == M.MAV_RESULT_ACCEPTED
    names = {}
    deadline = time.monotonic() + 30
    while len(names) < 8 and time.monotonic() < deadline:
        m = conn.recv_match(type="AVAILABLE_MODES", blocking=True, timeout=1)
        if m:
            assert m.number_modes == 8
            names[m.mode_index] = m.mode_name
    assert sorted(names.values()) == sorted(
        ["FLY", "TAKEOFF", "HOLD", "AUTO", "RTL", "LAND", "DRIVE", "SAIL"])
    assert request_message(conn, M.MAVLINK_MSG_ID_AVAILABLE_MODES, 99) == M.MAV_RESULT_DENIED
    # 4. COMPONENT_METADATA is not offered: a clear UNSUPPORTED, QGC then goes on without it
    assert request_message(conn, 397) == M.MAV_RESULT_UNSUPPORTED
    # 5. the full parameter list
    conn.mav.param_request_list_send(1, 1)
    seen, count = set(), None
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (count is None or len(seen) < count):
        m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=1)
        if m:
            count = m.param_count
            seen.add(m.param_index)
    assert count and seen == set(range(count))
    # 6-8. mission, fence and rally downloads (empty lists, answered with a count of 0)
    for mtype in (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE,
                  M.MAV_MISSION_TYPE_RALLY):
        conn.mav.mission_request_list_send(1, 1, mtype)
        cnt = wait_for(conn, "MISSION_COUNT", lambda m, t=mtype: m.mission_type == t)
        assert cnt.count == 0
    # CURRENT_MODE streams, matching the heartbeat's custom mode
    cur = wait_for(conn, "CURRENT_MODE")
    hb = wait_for(conn, "HEARTBEAT", lambda m: m.get_srcSystem() == 1)
    assert cur.custom_mode == hb.custom_mode


def test_several_ground_stations_at_once(sitl):
    tcp_a, tcp_b = connect(sitl.tcp_url), connect(sitl.tcp_url)
    udp = mavutil.mavlink_connection(f"udpin:127.0.0.1:{sitl.udp_port}", source_system=252)
    assert udp.wait_heartbeat(timeout=30) is not None
    for conn in (tcp_a, tcp_b, udp):
        wait_for(conn, "ATTITUDE")
    # every one can command, and every one hears the result
    assert command(tcp_a, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    for conn in (tcp_b, udp):
        wait_for(conn, "HEARTBEAT",
                 lambda m: m.get_srcSystem() == 1 and m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert command(udp, M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
    wait_for(tcp_a, "HEARTBEAT",
             lambda m: m.get_srcSystem() == 1 and not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert command(tcp_b, 31999) == M.MAV_RESULT_UNSUPPORTED


def test_timesync_and_mission_set_current(sitl):
    from pymavlink import mavwp

    from tests.helpers.mav import upload_mission
    from tests.helpers.sitl import ROOT

    conn = connect(sitl.tcp_url)
    conn.mav.timesync_send(0, 123456789)
    ts = wait_for(conn, "TIMESYNC", lambda m: m.ts1 == 123456789)
    assert ts.tc1 > 0
    loader = mavwp.MAVWPLoader()
    loader.load(str(ROOT / "missions" / "ground_hop.waypoints"))
    assert upload_mission(conn, [loader.wp(i) for i in range(loader.count())]) == M.MAV_MISSION_ACCEPTED
    conn.mav.mission_set_current_send(1, 1, 3)
    assert wait_for(conn, "MISSION_CURRENT", lambda m: m.seq == 3).total == loader.count()
    assert command(conn, M.MAV_CMD_DO_SET_MISSION_CURRENT, 9) == M.MAV_RESULT_DENIED
