"""Failsafes on sim time (issue 6): geofence from the FENCE mission (inclusion/exclusion,
polygons and circles), the altitude ceiling, GCS heartbeat loss — each announced by
STATUSTEXT and visible in HEARTBEAT/SYS_STATUS; in process and over MAVLink."""

from __future__ import annotations

import dataclasses
import math
import time

import pytest

from amsim.geo import Home
from amsim.geofence import (
    CIRCLE_EXCLUSION,
    CIRCLE_INCLUSION,
    POLYGON_EXCLUSION,
    POLYGON_INCLUSION,
    Geofence,
)
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params, with_values
from amsim.vehicle import Vehicle
from amsim.world import World

HOME = Home()
FENCE_TYPE = 1


def _vertex(seq: int, command: int, count: int, n_m: float, e_m: float) -> MissionItem:
    lat, lon, _ = HOME.lla_from_ned(n_m, e_m, 0.0)
    return MissionItem(seq=seq, frame=3, command=command, param1=count, x=round(lat * 1e7),
                       y=round(lon * 1e7), z=0.0, mission_type=FENCE_TYPE)


def _square(first_seq: int, command: int, half_m: float, center=(0.0, 0.0)) -> list[MissionItem]:
    cn, ce = center
    corners = [(cn - half_m, ce - half_m), (cn - half_m, ce + half_m), (cn + half_m, ce + half_m),
               (cn + half_m, ce - half_m)]
    return [_vertex(first_seq + i, command, 4, n, e) for i, (n, e) in enumerate(corners)]


def _circle(seq: int, command: int, radius_m: float, n_m: float, e_m: float) -> MissionItem:
    return dataclasses.replace(_vertex(seq, command, 0, n_m, e_m), param1=radius_m)


def test_geofence_shapes_inclusion_and_exclusion():
    fence = Geofence.from_items(
        [*_square(0, POLYGON_INCLUSION, 10.0), _circle(4, CIRCLE_INCLUSION, 5.0, 30.0, 0.0),
         _circle(5, CIRCLE_EXCLUSION, 2.0, 5.0, 5.0), *_square(6, POLYGON_EXCLUSION, 1.0, (-5, -5))],
        HOME)
    assert fence.breach(0.0, 0.0) == ""
    assert fence.breach(30.0, 3.0) == ""  # inside the second inclusion shape
    assert fence.breach(20.0, 0.0) == "outside the inclusion fence"
    assert fence.breach(5.5, 5.5) == "inside an exclusion fence"
    assert fence.breach(-5.2, -4.8) == "inside an exclusion fence"
    assert Geofence().breach(1e6, 1e6) == ""


def _run(v: Vehicle, seconds: float, until=lambda v: False) -> bool:
    for _ in range(round(seconds * 50)):
        v.advance()
        if until(v):
            return True
    return False


def _flying(params: Params | None = None) -> Vehicle:
    v = Vehicle(params or Params(), HOME, World.flat(HOME))
    assert v.arm().ok and v.takeoff(2.0).ok
    assert _run(v, 15, lambda v: v.mode is Mode.FLY)
    return v


@pytest.mark.parametrize(("action", "mode"), [(1, Mode.HOLD), (2, Mode.RTL), (3, Mode.LAND)])
def test_leaving_the_inclusion_fence_runs_fence_action(action, mode):
    v = _flying(with_values(Params(), {"FENCE_ACTION": float(action)}))
    v.set_fence(tuple(_square(0, POLYGON_INCLUSION, 6.0)))
    assert v.goto(20.0, 0.0).ok
    assert _run(v, 30, lambda v: bool(v.fence_breach))
    assert v.mode is mode and v.failsafe_active
    assert 5.5 < v.xe[0] < 8.0  # caught at the fence line
    assert any(e.text == "Failsafe: geofence breach: outside the inclusion fence" for e in v.events)
    if mode is Mode.RTL:
        assert _run(v, 60, lambda v: not v.airborne)
        assert math.hypot(v.x[0], v.x[1]) < 1.0 and not v.fence_breach
        assert any(e.text == "Geofence breach cleared" for e in v.events)


def test_entering_an_exclusion_circle_returns_home():
    v = _flying()
    v.set_fence((_circle(0, CIRCLE_EXCLUSION, 3.0, 10.0, 0.0),))
    assert v.goto(20.0, 0.0).ok
    assert _run(v, 30, lambda v: bool(v.fence_breach))
    assert v.mode is Mode.RTL and v.fence_breach == "inside an exclusion fence"


def test_altitude_ceiling_breach_and_fence_disabled():
    v = _flying()
    v.set_params(with_values(v.params, {"LIM_ALT_MAX": 0.5, "FENCE_ALT_MARGIN": 0.5}))
    v.advance()
    assert v.fence_breach == "above the 1 m ceiling" and v.mode is Mode.RTL
    off = _flying(with_values(Params(), {"FENCE_ENABLE": 0.0}))
    off.set_fence(tuple(_square(0, POLYGON_INCLUSION, 1.0, (50.0, 50.0))))
    _run(off, 2)
    assert off.fence_breach == "" and off.mode is Mode.FLY


# ---------------------------------------------------------------- over MAVLink

def test_fence_uploaded_over_mavlink_is_enforced_and_reported():
    from tests.helpers.mav import M, command, connect, custom_mode, wait_for
    from tests.helpers.sitl import start_sitl, stop_sitl

    sitl = start_sitl(speedup=20.0)
    try:
        conn = connect(sitl.tcp_url)
        items = _square(0, POLYGON_INCLUSION, 6.0)
        conn.mav.mission_count_send(1, 1, len(items), M.MAV_MISSION_TYPE_FENCE)
        while True:
            m = wait_for(conn, ["MISSION_REQUEST_INT", "MISSION_ACK"])
            if m.get_type() == "MISSION_ACK":
                assert m.type == M.MAV_MISSION_ACCEPTED
                break
            it = items[m.seq]
            conn.mav.mission_item_int_send(1, 1, it.seq, it.frame, it.command, 0, 1, it.param1,
                                           0, 0, 0, it.x, it.y, it.z, M.MAV_MISSION_TYPE_FENCE)
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert command(conn, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.0) == 0
        wait_for(conn, "HEARTBEAT", lambda h: h.custom_mode == custom_mode(3, 0))
        lat, lon, _ = HOME.lla_from_ned(20.0, 0.0, 0.0)
        conn.mav.command_int_send(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                  M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, math.nan,
                                  round(lat * 1e7), round(lon * 1e7), 2.0)
        wait_for(conn, "STATUSTEXT", lambda t: "geofence breach" in t.text)
        hb = wait_for(conn, "HEARTBEAT", lambda h: h.system_status == M.MAV_STATE_CRITICAL)
        assert hb.custom_mode == custom_mode(4, 5)  # RTL
        st = wait_for(conn, "SYS_STATUS", lambda s: not s.onboard_control_sensors_health
                      & M.MAV_SYS_STATUS_GEOFENCE)
        assert st.onboard_control_sensors_enabled & M.MAV_SYS_STATUS_GEOFENCE
        wait_for(conn, "STATUSTEXT", lambda t: t.text == "Geofence breach cleared")
    finally:
        stop_sitl(sitl)


def test_gcs_heartbeat_loss_failsafe_scales_with_speedup_and_recovers(tmp_path):
    from tests.helpers.mav import M, command, connect, custom_mode, wait_for
    from tests.helpers.sitl import start_sitl, stop_sitl

    params = tmp_path / "p.toml"
    params.write_text("[params]\nFS_GCS_TIMEOUT = 1.0\nFS_GCS_ACTION = 1.0\n")
    sitl = start_sitl("--params", str(params), speedup=10.0)
    try:
        conn = connect(sitl.tcp_url)

        def beat_for(beats: int) -> list[str]:  # a GCS beating at 2 Hz on its own clock
            texts = []
            for _ in range(beats):
                conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                end = time.monotonic() + 0.5
                while time.monotonic() < end:
                    m = conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.1)
                    if m is not None:
                        texts.append(m.text)
            return texts

        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        # 5 s of sim time between heartbeats at 10x, yet no failsafe: the 1 s timeout is
        # stretched by the speed-up, as a real GCS beats on the wall clock
        assert "Failsafe: GCS heartbeat lost" not in beat_for(6)
        # silence: the failsafe holds the vehicle
        wait_for(conn, "STATUSTEXT", lambda t: t.text == "Failsafe: GCS heartbeat lost")
        hb = wait_for(conn, "HEARTBEAT", lambda h: h.custom_mode == custom_mode(4, 3))
        assert hb.system_status == M.MAV_STATE_CRITICAL
        assert "GCS link regained" in beat_for(4)
        wait_for(conn, "HEARTBEAT", lambda h: h.system_status == M.MAV_STATE_ACTIVE)
    finally:
        stop_sitl(sitl)
