"""``amsim run`` driven by real external tools: MAVProxy (subprocess) and MAVSDK (C++ core)."""

from __future__ import annotations

import math
import re
from collections.abc import Iterator

import pytest
from pymavlink import mavwp

from tests.helpers.peers import MavProxy, poll
from tests.helpers.sitl import ROOT, SitlProcess, start_sitl, stop_sitl

WAYPOINTS = ROOT / "missions" / "ground_hop.waypoints"
PLAN = ROOT / "missions" / "ground_hop.plan"
TIMEOUT_S = 30.0
MISSION_TIMEOUT_S = 60.0


# --------------------------------------------------------------------------- MAVProxy

@pytest.fixture
def sitl10() -> Iterator[SitlProcess]:
    s = start_sitl(speedup=10)
    yield s
    stop_sitl(s)


def _same_items(a: mavwp.MAVWPLoader, b: mavwp.MAVWPLoader) -> None:
    assert a.count() == b.count()
    for i in range(a.count()):
        x, y = a.wp(i), b.wp(i)
        assert (x.seq, x.frame, x.command, x.autocontinue) == \
            (y.seq, y.frame, y.command, y.autocontinue), f"item {i}"
        for f in ("param1", "param2", "param3", "param4", "z"):
            u, v = getattr(x, f), getattr(y, f)
            assert (math.isnan(u) and math.isnan(v)) or abs(u - v) < 1e-3, f"item {i} {f}"
        for f in ("x", "y"):
            assert abs(getattr(x, f) - getattr(y, f)) < 2e-6, f"item {i} {f}"


def test_mavproxy_tcp_mode_names_mission_roundtrip_and_run(sitl10, tmp_path):
    mp = MavProxy(sitl10.tcp_url, tmp_path)
    try:
        mp.wait_for("Detected vehicle")
        mp.wait_for("DRIVE>")  # prompt shows the custom mode name from the mode map
        mark = mp.send(f"wp load {WAYPOINTS}")
        mp.wait_for("Loaded 5 waypoints", start=mark)
        mp.wait_for("Sent all 5 waypoints", start=mark)
        mp.wait_for("MISSION_ACK: TYPE_MISSION: ACCEPTED", start=mark)

        saved = tmp_path / "saved.waypoints"
        mark = mp.send(f"wp save {saved}")
        mp.wait_for(f"Saved 5 waypoints to {saved}", start=mark)
        original, back = mavwp.MAVWPLoader(), mavwp.MAVWPLoader()
        original.load(str(WAYPOINTS))
        back.load(str(saved))
        _same_items(original, back)

        mark = mp.send("arm throttle")
        mp.wait_for("COMPONENT_ARM_DISARM: ACCEPTED", start=mark)
        mark = mp.send("mode AUTO")
        mp.wait_for("DO_SET_MODE: ACCEPTED", start=mark)
        mp.wait_for("AUTO>", start=mark)
        mp.wait_for("Mission complete", timeout=MISSION_TIMEOUT_S, start=mark)
        # SYS_STATUS reports the geofence as not breached: MAVProxy must not cry breach
        assert "fence breach" not in mp.output
    finally:
        mp.close()


def test_mavproxy_udp_heartbeat_and_mode_name(sitl10, tmp_path):
    mp = MavProxy(f"udpin:127.0.0.1:{sitl10.udp_port}", tmp_path)
    try:
        mp.wait_for("Detected vehicle")
        mp.wait_for("DRIVE>")
    finally:
        mp.close()


# --------------------------------------------------------------------------- MAVSDK

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan  # noqa: E402
from mavsdk.plugins.mission_raw import MissionRaw  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, Telemetry  # noqa: E402


class SdkVehicle:
    def __init__(self, system) -> None:
        self.system = system
        self.telemetry = Telemetry(system)
        self.action = Action(system)
        self.mission = MissionRaw(system)


@pytest.fixture
def sdk(sitl10) -> Iterator[SdkVehicle]:
    with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as m:
        m.add_any_connection(f"tcpout://127.0.0.1:{sitl10.tcp_port}")
        system = m.first_autopilot(15.0)
        assert system is not None, "MAVSDK discovered no autopilot"
        yield SdkVehicle(system)
    assert sitl10.proc.poll() is None, \
        f"amsim exited during the test: {sitl10.proc.stderr.read()[-2000:]}"


def test_readme_mavsdk_url_connects_without_a_deprecation_warning(sitl10, capfd):
    """README told MAVSDK users ``tcp://``, which MAVSDK deprecates (a warning each time)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    found = re.search(r"MAVSDK to `([a-z]+)://127\.0\.0\.1:5760`", readme)
    assert found, "README names no MAVSDK URL"
    with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as m:
        m.add_any_connection(f"{found.group(1)}://127.0.0.1:{sitl10.tcp_port}")
        assert m.first_autopilot(15.0) is not None
    captured = capfd.readouterr()
    assert "deprecated" not in (captured.out + captured.err).lower(), captured


def test_mavsdk_telemetry(sdk):
    t = sdk.telemetry
    pos = poll(t.position, lambda p: not math.isnan(p.latitude_deg), 10.0, "position")
    assert abs(pos.latitude_deg - 47.397742) < 1e-3 and abs(pos.longitude_deg - 8.545594) < 1e-3
    att = t.attitude_euler()
    assert all(math.isfinite(v) for v in (att.roll_deg, att.pitch_deg, att.yaw_deg))
    bat = poll(t.battery, lambda b: b.voltage_v > 0, 10.0, "battery")
    assert 11.0 < bat.voltage_v < 12.7 and 0 < bat.remaining_percent <= 100
    assert isinstance(t.flight_mode(), FlightMode)  # DRIVE (16, 0) has no PX4 name
    assert poll(t.health_all_ok, bool, 10.0, "health_all_ok")
    h = t.health()
    assert h.is_global_position_ok and h.is_home_position_ok and h.is_armable


def test_mavsdk_mission_raw_roundtrip_and_run(sdk):
    imported = sdk.mission.import_qgroundcontrol_mission(str(PLAN))
    items = imported.mission_items
    assert len(items) == 5
    sdk.mission.upload_mission(items)
    back = sdk.mission.download_mission()
    assert len(back) == len(items)
    for a, b in zip(items, back, strict=True):
        assert (a.seq, a.frame, a.command, a.current, a.autocontinue, a.x, a.y) == \
            (b.seq, b.frame, b.command, b.current, b.autocontinue, b.x, b.y)
        for f in ("param1", "param2", "param3", "param4", "z"):
            u, v = getattr(a, f), getattr(b, f)
            assert (math.isnan(u) and math.isnan(v)) or abs(u - v) < 1e-3, f"{a.seq} {f}"
    poll(sdk.telemetry.health_all_ok, bool, 10.0, "health_all_ok")
    sdk.action.arm()
    sdk.mission.start_mission()
    poll(sdk.telemetry.flight_mode, lambda m: m == FlightMode.MISSION, 5.0, "flight_mode")
    poll(sdk.mission.mission_progress, lambda p: p.total == 5 and p.current == p.total,
         MISSION_TIMEOUT_S, "mission_progress")


def test_mavsdk_mission_plugin_with_a_speed_uploads_and_runs_to_the_end(sdk):
    """MAVSDK's Mission plugin (not mission_raw) puts a DO_CHANGE_SPEED (x = y = 0, z = NaN,
    frame 2) after each item with ``speed_m_s``: the upload was refused ("altitude not
    finite"). Three waypoints on the ground at 0 m, driven at 1.5 m/s."""
    lat0, lon0 = 47.397742, 8.545594
    m_per_deg_lat = 111319.49
    m_per_deg_lon = m_per_deg_lat * math.cos(math.radians(lat0))
    legs = ((4.0, 0.0), (4.0, 4.0), (0.0, 4.0))  # north, east (m)
    items = [MissionItem(latitude_deg=lat0 + n / m_per_deg_lat, longitude_deg=lon0 + e / m_per_deg_lon,
                         relative_altitude_m=0.0, speed_m_s=1.5, is_fly_through=True,
                         acceptance_radius_m=0.5, camera_action=MissionItem.CameraAction.NONE,
                         vehicle_action=MissionItem.VehicleAction.NONE)
             for n, e in legs]
    mission = Mission(sdk.system)
    mission.upload_mission(MissionPlan(items))
    raw = sdk.mission.download_mission()
    speeds = [i for i in raw if i.command == 178]  # MAV_CMD_DO_CHANGE_SPEED
    assert speeds and all(i.param2 == pytest.approx(1.5) and math.isnan(i.z) for i in speeds)
    poll(sdk.telemetry.health_all_ok, bool, 10.0, "health_all_ok")
    sdk.action.arm()
    mission.start_mission()
    poll(mission.mission_progress, lambda p: p.total == len(legs) and p.current == p.total,
         MISSION_TIMEOUT_S, "mission_progress")
    assert poll(mission.is_mission_finished, bool, MISSION_TIMEOUT_S, "is_mission_finished")
    pos = sdk.telemetry.position()
    n, e = legs[-1]
    assert abs((pos.latitude_deg - lat0) * m_per_deg_lat - n) < 1.5
    assert abs((pos.longitude_deg - lon0) * m_per_deg_lon - e) < 1.5


def test_mavsdk_actions_takeoff_hold_rtl_land(sdk):
    poll(sdk.telemetry.health_all_ok, bool, 10.0, "health_all_ok")
    sdk.action.set_takeoff_altitude(3.0)
    sdk.action.arm()
    sdk.action.takeoff()
    poll(sdk.telemetry.in_air, bool, TIMEOUT_S, "in_air")
    poll(sdk.telemetry.position, lambda p: p.relative_altitude_m > 2.0, TIMEOUT_S, "altitude")
    sdk.action.hold()
    poll(sdk.telemetry.flight_mode, lambda m: m == FlightMode.HOLD, 5.0, "flight_mode HOLD")
    sdk.action.return_to_launch()
    poll(sdk.telemetry.flight_mode, lambda m: m == FlightMode.RETURN_TO_LAUNCH, 5.0,
         "flight_mode RTL")
    sdk.action.land()
    poll(sdk.telemetry.flight_mode, lambda m: m == FlightMode.LAND, 5.0, "flight_mode LAND")
    poll(sdk.telemetry.in_air, lambda v: not v, TIMEOUT_S, "landed")
