"""Integer-valued parameters (modes, actions, switches) are MAV_PARAM_TYPE_INT32, encoded
bytewise with MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE in AUTOPILOT_VERSION: MAVSDK's
``get_param_int`` reads them and MAVProxy shows them (real peers on a real ``amsim run``)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from pymavlink import mavutil

from amsim.mavlink.dialect import decode_param_value, encode_int32
from amsim.params import INTEGER_PARAMS
from tests.helpers.mav import command, connect, wait_for
from tests.helpers.peers import MavProxy
from tests.helpers.sitl import SitlProcess, start_sitl, stop_sitl

M = mavutil.mavlink


@pytest.fixture
def vehicle() -> Iterator[SitlProcess]:
    s = start_sitl(speedup=10)
    yield s
    stop_sitl(s)


def test_the_integer_parameters_are_the_modes_actions_and_switches():
    assert {"NAV_SHORE", "FS_GCS_ACTION", "FS_BATT_LOW_ACT", "FS_BATT_CRT_ACT", "FENCE_ENABLE",
            "FENCE_ACTION", "WTR_CA_MODEL"} <= INTEGER_PARAMS
    assert "NAV_TKO_ALT" not in INTEGER_PARAMS
    for v in (0, 1, 3, -2, 70000):
        assert decode_param_value(encode_int32(v), M.MAV_PARAM_TYPE_INT32) == v
    assert decode_param_value(2.5, M.MAV_PARAM_TYPE_REAL32) == 2.5


def test_pymavlink_sees_int32_bytewise_and_the_capability(vehicle):
    conn = connect(vehicle.tcp_url)
    assert command(conn, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    caps = wait_for(conn, "AUTOPILOT_VERSION").capabilities
    assert caps & M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert not caps & M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
    conn.mav.param_request_read_send(1, 1, b"FENCE_ACTION", -1)
    m = wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FENCE_ACTION")
    assert m.param_type == M.MAV_PARAM_TYPE_INT32
    assert decode_param_value(m.param_value, m.param_type) == 2.0
    # a bytewise INT32 PARAM_SET (as MAVSDK sends it) and a REAL32 one (as MAVProxy does)
    conn.mav.param_set_send(1, 1, b"FENCE_ACTION", encode_int32(3), M.MAV_PARAM_TYPE_INT32)
    m = wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FENCE_ACTION")
    assert decode_param_value(m.param_value, m.param_type) == 3.0
    conn.mav.param_set_send(1, 1, b"FENCE_ACTION", 1.0, M.MAV_PARAM_TYPE_REAL32)
    m = wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FENCE_ACTION")
    assert decode_param_value(m.param_value, m.param_type) == 1.0
    conn.mav.param_set_send(1, 1, b"FENCE_ACTION", 1.5, M.MAV_PARAM_TYPE_REAL32)  # not whole
    m = wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FENCE_ACTION")
    assert decode_param_value(m.param_value, m.param_type) == 1.0


mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.param import Param  # noqa: E402


def test_mavsdk_get_and_set_param_int(vehicle):
    with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as m:
        m.add_any_connection(f"tcpout://127.0.0.1:{vehicle.tcp_port}")
        system = m.first_autopilot(15.0)
        assert system is not None
        param = Param(system)
        assert param.get_param_int("FENCE_ACTION") == 2
        assert param.get_param_int("NAV_SHORE") == 1
        assert param.get_param_float("NAV_TKO_ALT") == pytest.approx(2.5)
        param.set_param_int("FS_GCS_ACTION", 3)
        assert param.get_param_int("FS_GCS_ACTION") == 3
    conn = connect(vehicle.tcp_url)  # the vehicle took it as the number 3
    conn.mav.param_request_read_send(1, 1, b"FS_GCS_ACTION", -1)
    m = wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FS_GCS_ACTION")
    assert decode_param_value(m.param_value, m.param_type) == 3.0


def test_mavproxy_shows_and_sets_an_integer_parameter(vehicle, tmp_path):
    mp = MavProxy(vehicle.tcp_url, tmp_path)
    try:
        mp.wait_for("Detected vehicle")
        mp.wait_for("parameters", timeout=60)  # its parameter fetch (FTP param.pck) is done
        mark = mp.send("param show FENCE_ACTION")
        end = mp.wait_for("FENCE_ACTION", start=mark)
        line = mp.output[end:].splitlines()[0]
        assert line.split()[0] == "2", line
        mark = mp.send("param set FENCE_ACTION 1")
        conn = connect(vehicle.tcp_url)
        conn.mav.param_request_read_send(1, 1, b"FENCE_ACTION", -1)
        wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FENCE_ACTION"
                 and decode_param_value(m.param_value, m.param_type) == 1.0)
    finally:
        mp.close()
