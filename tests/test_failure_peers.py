"""Failure injection through real peers (docs/failures.md): a pymavlink client and MAVSDK's
``failure`` plugin against an ``amsim run`` process; what the vehicle did."""

from __future__ import annotations

import math

import pytest

from amsim.mavlink.dialect import decode_param_value, mavlink
from amsim.mavlink.modes import Mode
from tests.helpers.mav import TIMEOUT_S, command, connect, wait_for
from tests.helpers.peers import poll
from tests.helpers.sitl import start_sitl, stop_sitl

M = mavlink
INJECT = M.MAV_CMD_INJECT_FAILURE


def _take_off(conn, alt_m: float = 4.0) -> None:
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert command(conn, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, alt_m) == \
        M.MAV_RESULT_ACCEPTED
    wait_for(conn, "HEARTBEAT", lambda m: m.custom_mode == Mode.FLY.custom_mode)


def _value(m) -> float:
    """A PARAM_VALUE's number (SIM_FAIL_EN is an INT32 parameter, encoded bytewise)."""
    return decode_param_value(m.param_value, m.param_type)


def _text(conn, part: str) -> None:
    """A STATUSTEXT containing ``part`` (chunks of one id joined)."""
    chunks: dict[int, str] = {}

    def joined(m) -> bool:
        chunks[m.id] = chunks.get(m.id, "") + m.text if m.id else m.text
        return part in chunks[m.id]
    wait_for(conn, "STATUSTEXT", joined)


def test_pymavlink_gps_loss_lands_and_a_dead_rotor_is_an_emergency():
    sitl = start_sitl(speedup=10)
    try:
        conn = connect(sitl.tcp_url)
        # the guard: SIM_FAIL_EN 0 refuses (DENIED), 1 allows
        conn.mav.param_set_send(1, 1, b"SIM_FAIL_EN", 0, M.MAV_PARAM_TYPE_REAL32)
        wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "SIM_FAIL_EN" and _value(m) == 0)
        assert command(conn, INJECT, M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF) == \
            M.MAV_RESULT_DENIED
        conn.mav.param_set_send(1, 1, b"SIM_FAIL_EN", 1, M.MAV_PARAM_TYPE_REAL32)
        wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "SIM_FAIL_EN" and _value(m) == 1)
        # GPS lost in the air: LAND on the barometer, CRITICAL, the GPS health bit cleared
        _take_off(conn)
        assert command(conn, INJECT, M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF, 0) == \
            M.MAV_RESULT_ACCEPTED
        _text(conn, "GPS failed (off): holding altitude, landing")
        wait_for(conn, "HEARTBEAT", lambda m: m.custom_mode == Mode.LAND.custom_mode
                 and m.system_status == M.MAV_STATE_CRITICAL)
        wait_for(conn, "SYS_STATUS", lambda m: not m.onboard_control_sensors_health
                 & M.MAV_SYS_STATUS_SENSOR_GPS)
        wait_for(conn, "GPS_RAW_INT", lambda m: m.fix_type < M.GPS_FIX_TYPE_3D_FIX)
        wait_for(conn, "EXTENDED_SYS_STATE", lambda m: m.landed_state
                 == M.MAV_LANDED_STATE_ON_GROUND, timeout=TIMEOUT_S)
        assert command(conn, INJECT, M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OK, 0) == \
            M.MAV_RESULT_ACCEPTED
        _text(conn, "Failure: GPS cleared")
        wait_for(conn, "SYS_STATUS", lambda m: m.onboard_control_sensors_health
                 & M.MAV_SYS_STATUS_SENSOR_GPS)
        # rotor A off in the air: EMERGENCY, and it comes down
        _take_off(conn)
        assert command(conn, INJECT, M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, 1) == \
            M.MAV_RESULT_ACCEPTED
        _text(conn, "rotor A failed (off): cannot hold attitude")
        wait_for(conn, "HEARTBEAT", lambda m: m.system_status == M.MAV_STATE_EMERGENCY)
        wait_for(conn, "SYS_STATUS", lambda m: not m.onboard_control_sensors_health
                 & M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
        wait_for(conn, "GLOBAL_POSITION_INT", lambda m: m.relative_alt < 500)  # fell
        # the MAVLink signal: silent for SIM_FAIL_LINK_S (10 s) of sim time, then back
        before = wait_for(conn, "SYSTEM_TIME").time_boot_ms
        assert command(conn, INJECT, M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL,
                       M.FAILURE_TYPE_OFF, 0) == M.MAV_RESULT_ACCEPTED
        after = wait_for(conn, "SYSTEM_TIME").time_boot_ms
        assert after - before >= 9000, f"no silence of SIM_FAIL_LINK_S: {after - before} ms"
        assert wait_for(conn, "SYSTEM_TIME").time_boot_ms - after < 1500  # back at 1 Hz
        assert sitl.proc.poll() is None
    finally:
        stop_sitl(sitl)


mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.failure import Failure, FailureType, FailureUnit  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, Telemetry  # noqa: E402


def test_mavsdk_failure_plugin_gps_off_in_flight_lands():
    """MAVSDK's ``failure.inject`` (as a user calls it): GPS off while flying; the vehicle
    lands (FlightMode.LAND, then on the ground) and its health says the GPS is gone; an
    airspeed sensor failure is UNSUPPORTED (the robot has none)."""
    sitl = start_sitl(speedup=10)
    try:
        with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as m:
            m.add_any_connection(f"tcpout://127.0.0.1:{sitl.tcp_port}")
            system = m.first_autopilot(15.0)
            assert system is not None, "MAVSDK discovered no autopilot"
            t, action, failure = Telemetry(system), Action(system), Failure(system)
            poll(t.health_all_ok, bool, TIMEOUT_S, "health_all_ok")
            action.set_takeoff_altitude(4.0)
            action.arm()
            action.takeoff()
            poll(t.position, lambda p: p.relative_altitude_m > 3.5, TIMEOUT_S, "climb")
            failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
            poll(t.flight_mode, lambda f: f is FlightMode.LAND, TIMEOUT_S, "LAND after the GPS loss")
            poll(t.health, lambda h: not h.is_global_position_ok, TIMEOUT_S, "GPS health")
            poll(t.in_air, lambda a: not a, TIMEOUT_S, "landed")
            with pytest.raises(Exception, match="UNSUPPORTED"):
                failure.inject(FailureUnit.SENSOR_AIRSPEED, FailureType.OFF, 0)  # none here
        assert sitl.proc.poll() is None, "amsim exited during the test"
    finally:
        stop_sitl(sitl)
