"""``amsim run`` against pymavlink over real TCP/UDP on loopback, faster than real time."""

from __future__ import annotations

import itertools
import math
import signal
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil, mavwp

from amsim.mavlink.dialect import decode_param_value
from amsim.params import INTEGER_PARAMS
from tests.helpers.mav import TIMEOUT_S, M, command, connect, custom_mode, upload_mission, wait_for
from tests.helpers.sitl import ROOT, free_port, start_sitl, stop_sitl


def test_heartbeat_starts_on_ground_disarmed_in_drive(sitl):
    conn = connect(sitl.tcp_url)
    hb = wait_for(conn, "HEARTBEAT", lambda m: m.get_srcSystem() == 1)
    assert hb.type == M.MAV_TYPE_GROUND_ROVER
    assert hb.autopilot == M.MAV_AUTOPILOT_GENERIC
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == custom_mode(16, 0)
    ext = wait_for(conn, "EXTENDED_SYS_STATE")
    assert ext.landed_state == M.MAV_LANDED_STATE_ON_GROUND
    gps = wait_for(conn, "GPS_RAW_INT")
    assert gps.fix_type == M.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible > 0
    st = wait_for(conn, "SYS_STATUS")
    for bit in (M.MAV_SYS_STATUS_SENSOR_3D_GYRO, M.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
                M.MAV_SYS_STATUS_SENSOR_GPS):
        assert st.onboard_control_sensors_present & bit and st.onboard_control_sensors_health & bit
    assert 11.0 < st.voltage_battery / 1000 < 12.7


def test_udp_link_gets_telemetry(sitl):
    conn = connect(f"udpin:127.0.0.1:{sitl.udp_port}")
    wait_for(conn, "ATTITUDE")


def test_arm_takeoff_fly_land_drive(sitl):
    conn = connect(sitl.tcp_url)
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert command(conn, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.0) == \
        M.MAV_RESULT_ACCEPTED
    wait_for(conn, "HEARTBEAT", lambda m: m.type == M.MAV_TYPE_QUADROTOR)
    wait_for(conn, "GLOBAL_POSITION_INT", lambda m: abs(m.relative_alt - 2000) < 150)
    wait_for(conn, "HEARTBEAT", lambda m: m.custom_mode == custom_mode(3, 0))  # FLY
    # DRIVE while airborne is refused with a reason
    assert command(conn, M.MAV_CMD_DO_SET_MODE, 1, 16, 0) == M.MAV_RESULT_DENIED
    txt = wait_for(conn, "STATUSTEXT", lambda m: "DRIVE" in m.text)
    assert "ground" in txt.text
    assert command(conn, M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
    wait_for(conn, "EXTENDED_SYS_STATE", lambda m: m.landed_state == M.MAV_LANDED_STATE_LANDING)
    wait_for(conn, "HEARTBEAT", lambda m: m.custom_mode == custom_mode(16, 0)
             and m.type == M.MAV_TYPE_GROUND_ROVER)
    wait_for(conn, "EXTENDED_SYS_STATE", lambda m: m.landed_state == M.MAV_LANDED_STATE_ON_GROUND)
    # GLOBAL_POSITION_INT carries the estimate: resting on the ground it is held to the
    # ground (the ground-contact constraint, docs/sensors.md); the truth never goes below
    # the surface (tests/test_environments.py checks it every update)
    pos = wait_for(conn, "GLOBAL_POSITION_INT")
    assert abs(pos.relative_alt) < 100


@pytest.mark.parametrize("transport", ["udp", "tcp"])
def test_each_fresh_connection_gets_its_command_run(sitl, transport):
    """Separate ground-station processes, one after the other, each with its MAVLink sequence
    from 0: each sends its heartbeat (seq 0) and a mode change (seq 1), byte for byte what the
    previous one sent for the same mode. Over UDP they share one address (udpin on the port the
    vehicle sends to). Each command runs: the HEARTBEAT shows the new mode every time. (It once
    answered the third with the first one's cached ACCEPTED, and the vehicle stayed in DRIVE.)"""
    url = sitl.tcp_url if transport == "tcp" else f"udpin:127.0.0.1:{sitl.udp_port}"
    hold, drive = (4, 3), (16, 0)
    for main, sub in (hold, drive, hold, drive, hold):
        conn = mavutil.mavlink_connection(url, source_system=255, source_component=190)
        try:
            assert conn.wait_heartbeat(timeout=TIMEOUT_S) is not None
            conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            assert command(conn, M.MAV_CMD_DO_SET_MODE, 1, main, sub) == M.MAV_RESULT_ACCEPTED
            want = custom_mode(main, sub)
            wait_for(conn, "HEARTBEAT", lambda m, want=want:
                     m.get_srcSystem() == 1 and m.custom_mode == want)
        finally:
            conn.close()


def test_unknown_command_unsupported_and_repeat_not_executed_twice(sitl):
    conn = connect(sitl.tcp_url)
    assert command(conn, 31999) == M.MAV_RESULT_UNSUPPORTED
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    armed = [m for m in iter(lambda: conn.recv_match(type="STATUSTEXT", blocking=True,
                                                      timeout=1.0), None) if "Armed" in m.text]
    assert len(armed) == 1
    # the same command again with confirmation 1 is a retransmission: answered, not re-run
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1, confirmation=1) == \
        M.MAV_RESULT_ACCEPTED
    again = [m for m in iter(lambda: conn.recv_match(type="STATUSTEXT", blocking=True,
                                                      timeout=1.0), None) if "Armed" in m.text]
    assert again == []


def test_param_list_read_set_takes_effect(sitl):
    conn = connect(sitl.tcp_url)
    conn.mav.param_request_list_send(1, 1)
    seen = {}
    deadline = time.monotonic() + TIMEOUT_S
    count = None
    while time.monotonic() < deadline and (count is None or len(seen) < count):
        m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=1.0)
        if m:
            count = m.param_count
            seen[m.param_id] = m.param_value
            # whole-number parameters are INT32, bytewise (amsim.mavlink.param_protocol)
            want = M.MAV_PARAM_TYPE_INT32 if m.param_id in INTEGER_PARAMS else M.MAV_PARAM_TYPE_REAL32
            assert m.param_type == want, m.param_id
    assert count and len(seen) == count
    assert decode_param_value(seen["FENCE_ACTION"], M.MAV_PARAM_TYPE_INT32) == 2.0
    assert seen["AIR_MASS"] == pytest.approx(3.9)
    assert seen["FLY_KP_Z"] == pytest.approx(2.5)
    conn.mav.param_set_send(1, 1, b"FLY_KP_Z", 3.0, M.MAV_PARAM_TYPE_REAL32)
    m = wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FLY_KP_Z")
    assert m.param_value == pytest.approx(3.0)
    conn.mav.param_set_send(1, 1, b"FLY_KP_Z", -5.0, M.MAV_PARAM_TYPE_REAL32)
    m = wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FLY_KP_Z")
    assert m.param_value == pytest.approx(3.0)  # refused: the value in force stays


def test_mission_upload_download_and_fly_to_the_end(sitl):
    conn = connect(sitl.tcp_url)
    loader = mavwp.MAVWPLoader()
    loader.load(str(ROOT / "missions" / "ground_hop.waypoints"))
    items = [loader.wp(i) for i in range(loader.count())]
    assert upload_mission(conn, items) == M.MAV_MISSION_ACCEPTED
    conn.mav.mission_request_list_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
    cnt = wait_for(conn, "MISSION_COUNT")
    assert cnt.count == len(items)
    for seq in range(cnt.count):
        conn.mav.mission_request_int_send(1, 1, seq, M.MAV_MISSION_TYPE_MISSION)
        got = wait_for(conn, "MISSION_ITEM_INT", lambda m, s=seq: m.seq == s)
        assert got.command == items[seq].command
        assert got.x == int(items[seq].x * 1e7)
    conn.mav.mission_ack_send(1, 1, M.MAV_MISSION_ACCEPTED, M.MAV_MISSION_TYPE_MISSION)
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert command(conn, M.MAV_CMD_MISSION_START, 0, 0) == M.MAV_RESULT_ACCEPTED
    reached = set()
    deadline = time.monotonic() + 2 * TIMEOUT_S
    while time.monotonic() < deadline:
        m = conn.recv_match(type=["MISSION_ITEM_REACHED", "STATUSTEXT"], blocking=True,
                            timeout=1.0)
        if m is None:
            continue
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.add(m.seq)
        elif "Mission complete" in m.text:
            break
    else:
        raise AssertionError(f"mission not complete; reached {sorted(reached)}")
    assert reached == set(range(len(items)))
    cur = wait_for(conn, "MISSION_CURRENT")
    assert cur.mission_state == M.MISSION_STATE_COMPLETE


def test_bad_upload_keeps_old_mission(sitl):
    conn = connect(sitl.tcp_url)
    loader = mavwp.MAVWPLoader()
    loader.load(str(ROOT / "missions" / "ground_hop.waypoints"))
    items = [loader.wp(i) for i in range(loader.count())]
    assert upload_mission(conn, items) == M.MAV_MISSION_ACCEPTED
    bad = list(items)
    bad[2] = M.MAVLink_mission_item_message(1, 1, 2, 3, 31000, 0, 1, 0, 0, 0, 0, 47.0, 8.0, 3)
    assert upload_mission(conn, bad) == M.MAV_MISSION_UNSUPPORTED
    conn.mav.mission_request_list_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
    assert wait_for(conn, "MISSION_COUNT").count == len(items)


def test_port_in_use_is_one_line_error():
    port = free_port()
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))
        s.listen()
        res = subprocess.run([sys.executable, "-m", "amsim.cli", "run", "--tcp",
                              f"127.0.0.1:{port}", "--duration", "1", "--state", "off"],
                             capture_output=True,
                             text=True, timeout=60, cwd=ROOT)
    assert res.returncode != 0
    assert "Traceback" not in res.stderr
    assert str(port) in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_sigterm_stops_cleanly():
    s = start_sitl()
    connect(s.tcp_url)
    s.proc.send_signal(signal.SIGTERM)
    assert s.proc.wait(timeout=5) == 0
    assert "stopped" in s.proc.stdout.read()


def test_two_vehicles_side_by_side():
    a, b = start_sitl(sysid=1), start_sitl(sysid=2)
    try:
        ca, cb = connect(a.tcp_url), connect(b.tcp_url)
        assert wait_for(ca, "HEARTBEAT").get_srcSystem() == 1
        assert wait_for(cb, "HEARTBEAT").get_srcSystem() == 2
    finally:
        stop_sitl(a)
        stop_sitl(b)


def _drain(conn) -> None:
    """Drop what is already queued on ``conn``."""
    while conn.recv_match(blocking=False) is not None:
        pass


def _boot_times_ms(conn, kind: str, span_ms: int) -> list[int]:
    """time_boot_ms of every ``kind`` received over ``span_ms`` of the vehicle's time."""
    first = wait_for(conn, kind).time_boot_ms
    times = [first]
    while times[-1] - first < span_ms:
        times.append(wait_for(conn, kind).time_boot_ms)
    return times


def test_message_rates_change_on_request(sitl):
    conn = connect(sitl.tcp_url)
    # SET_MESSAGE_INTERVAL: ATTITUDE at 5 Hz, counted on the vehicle's clock
    assert command(conn, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 200000) == \
        M.MAV_RESULT_ACCEPTED
    wait_for(conn, "HEARTBEAT")  # the change is in force from here on
    _drain(conn)
    times = _boot_times_ms(conn, "ATTITUDE", 4000)
    gaps = [b - a for a, b in itertools.pairwise(times)]
    assert all(180 <= g <= 220 for g in gaps[1:]), gaps
    assert command(conn, M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE) == \
        M.MAV_RESULT_ACCEPTED
    assert wait_for(conn, "MESSAGE_INTERVAL").interval_us == 200000
    # -1 stops it
    assert command(conn, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1) == \
        M.MAV_RESULT_ACCEPTED
    wait_for(conn, "HEARTBEAT")
    _drain(conn)
    t_end = wait_for(conn, "SYSTEM_TIME").time_boot_ms + 2000
    while wait_for(conn, "SYSTEM_TIME").time_boot_ms < t_end:
        assert conn.recv_match(type="ATTITUDE", blocking=False) is None
    # REQUEST_DATA_STREAM: EXTRA1 (ATTITUDE) back on at 2 Hz
    conn.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_EXTRA1, 2, 1)
    wait_for(conn, "ATTITUDE")
    times = _boot_times_ms(conn, "ATTITUDE", 3000)
    assert all(450 <= b - a <= 550 for a, b in itertools.pairwise(times[1:]))


def test_standard_mode_reposition_and_position_target(sitl):
    conn = connect(sitl.tcp_url)
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert command(conn, M.MAV_CMD_DO_SET_STANDARD_MODE, M.MAV_STANDARD_MODE_TAKEOFF) == \
        M.MAV_RESULT_ACCEPTED
    wait_for(conn, "HEARTBEAT", lambda m: m.custom_mode == custom_mode(3, 0))  # then FLY
    cur = wait_for(conn, "CURRENT_MODE", lambda m: m.standard_mode == M.MAV_STANDARD_MODE_POSITION_HOLD)
    assert cur.custom_mode == custom_mode(3, 0)
    assert command(conn, M.MAV_CMD_DO_SET_STANDARD_MODE, M.MAV_STANDARD_MODE_ORBIT) == \
        M.MAV_RESULT_DENIED  # not offered
    home = wait_for(conn, "HOME_POSITION")
    # DO_REPOSITION as COMMAND_INT: 3 m north of home at 2 m relative
    conn.mav.command_int_send(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                              M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, math.nan,
                              home.latitude + 270, home.longitude, 2.0)  # ~3 m north
    assert wait_for(conn, "COMMAND_ACK", lambda m: m.command == M.MAV_CMD_DO_REPOSITION).result == \
        M.MAV_RESULT_ACCEPTED
    wait_for(conn, "LOCAL_POSITION_NED", lambda m: abs(m.x - 3.0) < 0.2 and abs(m.y) < 0.2
             and abs(m.z + 2.0) < 0.2)
    # SET_POSITION_TARGET_LOCAL_NED: 1 m east, 3 m up
    conn.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                3.0, 1.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0)
    wait_for(conn, "LOCAL_POSITION_NED", lambda m: abs(m.y - 1.0) < 0.2 and abs(m.z + 3.0) < 0.2)


def test_params_file_loaded_and_saved(tmp_path):
    params = tmp_path / "vehicle.toml"
    params.write_text("[fly]\nK_pz = 3.5\n")
    s = start_sitl("--params", str(params))
    try:
        conn = connect(s.tcp_url)
        conn.mav.param_request_read_send(1, 1, b"FLY_KP_Z", -1)
        assert wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FLY_KP_Z").param_value == \
            pytest.approx(3.5)
        conn.mav.param_set_send(1, 1, b"DRV_KP_R", 1.5, M.MAV_PARAM_TYPE_REAL32)
        wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "DRV_KP_R")
        assert command(conn, M.MAV_CMD_PREFLIGHT_STORAGE, 1) == M.MAV_RESULT_ACCEPTED
    finally:
        stop_sitl(s)
    from amsim.params import load_toml
    saved = load_toml(params)
    assert saved.fly.K_pz == pytest.approx(3.5) and saved.drive.K_pr == pytest.approx(1.5)
    assert not list(tmp_path.glob("*.part"))
