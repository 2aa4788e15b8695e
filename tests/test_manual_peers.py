"""Manual control through real peers against a real ``amsim run`` (docs/manual.md): a
pymavlink client's MANUAL_CONTROL, MAVSDK's ``manual_control`` plugin, MAVProxy's ``rc``
command, in the air, on the ground and on water (a vehicle started afloat on the default
lake, SAIL). Positions are read from the vehicle's own LOCAL_POSITION_NED, or, where holding
or sailing is in question, from the truth (SIM_STATE, MAVSDK ground_truth); every wait is a
generous bound on polling, never an assertion on wall-clock time."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator

import pytest

from tests.helpers.mav import M, command, connect, wait_for
from tests.helpers.sitl import SitlProcess, start_sitl, stop_sitl

TIMEOUT_S = 60.0


@pytest.fixture
def sitl10() -> Iterator[SitlProcess]:
    s = start_sitl(speedup=10)
    yield s
    stop_sitl(s)


def _drive(conn, send: Callable[[], None] | None, until: Callable, what: str,
           timeout: float = TIMEOUT_S, kind: str = "LOCAL_POSITION_NED"):
    """Send (each 50 ms of wall time) and read until ``until(last message of kind)``."""
    deadline, next_send, last = time.monotonic() + timeout, 0.0, None
    while time.monotonic() < deadline:
        if send is not None and time.monotonic() >= next_send:
            send()
            next_send = time.monotonic() + 0.05
        m = conn.recv_match(blocking=True, timeout=0.05)
        if m is None:
            continue
        if m.get_type() == "STATUSTEXT":
            conn.texts = [*getattr(conn, "texts", []), m]
        if m.get_type() == kind:
            last = m
            if until(m):
                return m
    raise AssertionError(f"{what}: last {kind} {last}")


def _metres(a, b) -> float:
    """Horizontal distance between two SIM_STATE positions (m)."""
    dn = (a.lat_int - b.lat_int) * 1e-7 * 111_319.5
    de = (a.lon_int - b.lon_int) * 1e-7 * 111_319.5 * math.cos(math.radians(a.lat_int * 1e-7))
    return math.hypot(dn, de)


def _texts(conn) -> list[str]:
    return [t.text for t in getattr(conn, "texts", [])]


def test_pymavlink_manual_control_drives_holds_and_goes_stale(sitl10):
    conn = connect(sitl10.tcp_url)
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    start = wait_for(conn, "LOCAL_POSITION_NED")

    def throttle(z: int):
        return lambda: conn.mav.manual_control_send(1, 0, 0, z, 0, 0)

    # DRIVE: throttle above centre is forward speed (the rover faces north)
    far = _drive(conn, throttle(1000), lambda m: m.x - start.x > 3.0, "drive forward")
    assert abs(far.y - start.y) < 1.0 and far.vx > 0.5
    # centred: it stops and stays
    _drive(conn, throttle(500), lambda m: math.hypot(m.vx, m.vy) < 0.15, "stop")
    # the estimate wanders with the GPS; whether the rover stands still is the truth's
    assert command(conn, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_SIM_STATE,
                   100_000) == M.MAV_RESULT_ACCEPTED
    stopped = _drive(conn, throttle(500), lambda m: True, "stopped", kind="SIM_STATE")
    for _ in range(50):  # 5 s of sim time
        held = _drive(conn, throttle(500), lambda m: True, "hold", kind="SIM_STATE")
    assert _metres(held, stopped) < 0.3
    # silence: after MAN_TIMEOUT (stretched by the speed-up) the input is stale
    _drive(conn, None, lambda m: any(t.startswith("Manual: input lost") for t in _texts(conn)),
           "stale text")
    assert wait_for(conn, "HEARTBEAT", lambda m: m.get_srcSystem() == 1).custom_mode == 16 << 16


def test_mavproxy_rc_override_drives_and_releases(sitl10, tmp_path):
    from tests.helpers.peers import MavProxy

    watch = connect(f"udpin:127.0.0.1:{sitl10.udp_port}")
    mp = MavProxy(sitl10.tcp_url, tmp_path)
    try:
        mp.wait_for("DRIVE>")
        mark = mp.send("arm throttle")
        mp.wait_for("COMPONENT_ARM_DISARM: ACCEPTED", start=mark)
        while watch.recv_match(blocking=False) is not None:
            pass  # what queued while MAVProxy started
        start = _drive(watch, None, lambda m: True, "position")
        assert math.hypot(start.vx, start.vy) < 0.2  # standing (the estimate's noise)
        mp.send("rc 3 1800")  # throttle up: forward at 0.6 x LIM_DRV_SPD
        far = _drive(watch, None, lambda m: math.hypot(m.x - start.x, m.y - start.y) > 3.0,
                     "rc 3 1800 drives")
        yaw = wait_for(watch, "ATTITUDE").yaw  # forward is along the heading (parked, the
        assert math.hypot(far.vx, far.vy) > 0.8  # rover may have turned to its estimate)
        assert abs(math.remainder(math.atan2(far.vy, far.vx) - yaw, math.tau)) < 0.4
        mp.send("rc 4 1900")  # yaw right: the heading turns clockwise
        turned = [wait_for(watch, "ATTITUDE").yaw]
        wait_for(watch, "ATTITUDE", lambda m: math.remainder(m.yaw - turned[0], math.tau) > 0.8)
        mp.send("rc all 0")  # released: centred, it stops
        _drive(watch, None, lambda m: math.hypot(m.vx, m.vy) < 0.15, "released stops")
    finally:
        mp.close()


def test_mavsdk_manual_control_takes_off_flies_and_holds(sitl10):
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.manual_control import ManualControl
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    from tests.helpers.peers import poll

    with mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(
            mavsdk.ComponentType.GROUND_STATION)) as m:
        m.add_any_connection(f"tcpout://127.0.0.1:{sitl10.tcp_port}")
        system = m.first_autopilot(15.0)
        assert system is not None
        telemetry, action, manual = Telemetry(system), Action(system), ManualControl(system)
        poll(telemetry.health_all_ok, bool, 10.0, "health_all_ok")
        action.arm()
        for _ in range(5):
            manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)  # centred (z 0.5)
            time.sleep(0.05)
        manual.start_position_control()  # POSCTL = FLY, accepted on the ground with input
        poll(telemetry.flight_mode, lambda f: f == FlightMode.POSCTL, 5.0, "POSCTL")

        def fly(x: float, z: float, pred, what: str):
            deadline = time.monotonic() + TIMEOUT_S
            while time.monotonic() < deadline:
                manual.set_manual_control_input(x, 0.0, z, 0.0)
                value = telemetry.position_velocity_ned()
                if pred(value):
                    return value
                time.sleep(0.05)
            raise AssertionError(f"{what}: {value}")

        assert not telemetry.in_air()
        up = fly(0.0, 0.9, lambda p: -p.position.down_m > 2.0, "throttle takes off")
        assert telemetry.in_air()
        fwd = fly(1.0, 0.5, lambda p: p.position.north_m - up.position.north_m > 3.0, "forward")
        assert abs(fwd.position.down_m - up.position.down_m) < 1.0
        fly(0.0, 0.5, lambda p: math.hypot(p.velocity.north_m_s, p.velocity.east_m_s) < 0.1,
            "centred brakes")
        # whether it holds is the truth's (the estimate wanders with the GPS noise)
        telemetry.set_rate_ground_truth(10.0)

        def centred_for(wall_s: float) -> None:
            t_end = time.monotonic() + wall_s
            while time.monotonic() < t_end:
                manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
                time.sleep(0.05)

        def metres(a, b) -> float:
            dn = (a.latitude_deg - b.latitude_deg) * 111_319.5
            de = (a.longitude_deg - b.longitude_deg) * 111_319.5 * math.cos(
                math.radians(a.latitude_deg))
            return math.hypot(dn, de)

        # centred, it brakes and then stays: within a bound, a second of wall time (10 s of
        # sim time at 10x, fewer on a loaded machine) in which the truth moves < 0.5 m and
        # keeps its height; it holds its estimate, which wanders with the GPS
        deadline, moved = time.monotonic() + TIMEOUT_S, math.inf
        while time.monotonic() < deadline:
            stop = telemetry.ground_truth()
            centred_for(1.0)
            held = telemetry.ground_truth()
            moved = metres(held, stop)
            if moved < 0.5 and abs(held.absolute_altitude_m - stop.absolute_altitude_m) < 0.3:
                break
        assert moved < 0.5, f"still moving {moved:.2f} m per second of wall time"
        assert telemetry.flight_mode() == FlightMode.POSCTL


def test_pymavlink_sticks_drive_into_the_lake_and_sail_on(sitl10):
    """DRIVE → SAIL under the sticks: turn right to face east, full throttle across the
    shoreline (NAV_SHORE = 1) into the default world's lake, 20 m east; then SAIL takes
    the same sticks (surge along the heading)."""
    conn = connect(sitl10.tcp_url)
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED

    def sticks(z: int, r: int):
        return lambda: conn.mav.manual_control_send(1, 0, 0, z, r, 0)

    _drive(conn, sticks(500, 1000), lambda m: abs(m.yaw - math.pi / 2) < 0.15, "turn east",
           kind="ATTITUDE")
    _drive(conn, sticks(1000, 0), lambda m: m.type == M.MAV_TYPE_SURFACE_BOAT,
           "into the lake", kind="HEARTBEAT")
    boat = _drive(conn, sticks(1000, 0), lambda m: m.custom_mode == 17 << 16, "SAIL",
                  kind="HEARTBEAT")
    assert boat.type == M.MAV_TYPE_SURFACE_BOAT
    assert any(t.startswith("Shoreline: entered the water") for t in _texts(conn))
    wet = _drive(conn, sticks(1000, 0), lambda m: True, "position")
    on = _drive(conn, sticks(1000, 0), lambda m: m.time_boot_ms - wet.time_boot_ms > 5000,
                "sail on")
    assert on.y - wet.y > 1.0 and on.vy > 0.2  # east, along the heading


# the default world's lake: an ellipse 20..100 m east of the default home, centred 60 m
# east (amsim/data/default_world.toml); a home at its centre starts the vehicle afloat, SAIL
LAKE_HOME = "47.3977420,8.5463888,488.0,0"


@pytest.fixture
def afloat10() -> Iterator[SitlProcess]:
    s = start_sitl("--home", LAKE_HOME, speedup=10)
    yield s
    stop_sitl(s)


def _speed(m) -> float:
    """Horizontal speed of a SIM_STATE (m/s)."""
    return math.hypot(m.vn, m.ve)


def test_mavproxy_rc_override_sails_turns_and_stops(afloat10, tmp_path):
    """Afloat in SAIL, MAVProxy's ``rc``: throttle is surge along the reported heading, yaw
    turns it clockwise, release stops the pumps; motion is the truth's (SIM_STATE)."""
    from tests.helpers.peers import MavProxy

    watch = connect(afloat10.tcp_url)
    hb = wait_for(watch, "HEARTBEAT", lambda m: m.get_srcSystem() == 1)
    assert hb.type == M.MAV_TYPE_SURFACE_BOAT and hb.custom_mode == 17 << 16  # SAIL
    assert command(watch, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_SIM_STATE,
                   100_000) == M.MAV_RESULT_ACCEPTED
    mp = MavProxy(afloat10.tcp_url, tmp_path)
    try:
        mp.wait_for("SAIL>")
        mark = mp.send("arm throttle")
        mp.wait_for("COMPONENT_ARM_DISARM: ACCEPTED", start=mark)
        start = _drive(watch, None, lambda m: True, "truth", kind="SIM_STATE")
        assert _speed(start) < 0.05  # afloat on a calm lake
        mp.send("rc 3 1800")  # throttle up: surge
        far = _drive(watch, None, lambda m: _metres(m, start) > 1.5, "rc 3 1800 sails",
                     kind="SIM_STATE")
        yaw = wait_for(watch, "ATTITUDE").yaw  # the reported heading
        assert _speed(far) > 0.15  # up to speed: the P-only surge loop (eq. 47) settles ~0.2
        assert abs(math.remainder(math.atan2(far.ve, far.vn) - yaw, math.tau)) < 0.4
        mp.send("rc 4 1900")  # yaw right: the heading turns clockwise
        yaw0 = wait_for(watch, "ATTITUDE").yaw
        wait_for(watch, "ATTITUDE", lambda m: math.remainder(m.yaw - yaw0, math.tau) > 0.8)
        mp.send("rc all 0")  # released: centred, the pumps stop
        _drive(watch, None, lambda m: _speed(m) < 0.1, "released stops", kind="SIM_STATE")
        while watch.recv_match(blocking=False) is not None:
            pass  # what queued while it sailed
        hb = wait_for(watch, "HEARTBEAT", lambda m: m.get_srcSystem() == 1)
        assert hb.custom_mode == 17 << 16 and hb.type == M.MAV_TYPE_SURFACE_BOAT
    finally:
        mp.close()


def test_mavsdk_manual_control_sails_turns_and_stops(afloat10):
    """Afloat in SAIL, MAVSDK's ``manual_control``: no ``start_position_control`` (POSCTL is
    our FLY: it would take off), the inputs alone steer SAIL (docs/manual.md); throttle
    is surge along the reported heading, yaw turns it, centred it stops (the truth's)."""
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.manual_control import ManualControl
    from mavsdk.plugins.telemetry import Telemetry

    from tests.helpers.peers import poll

    def metres(a, b) -> tuple[float, float]:
        """(north, east) from truth ``b`` to truth ``a`` (m)."""
        return ((a.latitude_deg - b.latitude_deg) * 111_319.5,
                (a.longitude_deg - b.longitude_deg) * 111_319.5 * math.cos(
                    math.radians(a.latitude_deg)))

    with mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(
            mavsdk.ComponentType.GROUND_STATION)) as m:
        m.add_any_connection(f"tcpout://127.0.0.1:{afloat10.tcp_port}")
        system = m.first_autopilot(15.0)
        assert system is not None
        telemetry, action, manual = Telemetry(system), Action(system), ManualControl(system)
        poll(telemetry.health_all_ok, bool, 10.0, "health_all_ok")
        telemetry.set_rate_ground_truth(10.0)
        watch = connect(afloat10.tcp_url)
        hb = wait_for(watch, "HEARTBEAT", lambda m: m.get_srcSystem() == 1)
        assert hb.type == M.MAV_TYPE_SURFACE_BOAT and hb.custom_mode == 17 << 16  # SAIL
        action.arm()

        def sail(z: float, r: float, pred, what: str):
            deadline, value = time.monotonic() + TIMEOUT_S, None
            while time.monotonic() < deadline:
                manual.set_manual_control_input(0.0, 0.0, z, r)
                value = telemetry.ground_truth(), telemetry.attitude_euler().yaw_deg
                if pred(*value):
                    return value
                time.sleep(0.05)
            raise AssertionError(f"{what}: {value}")

        start, _ = sail(0.5, 0.0, lambda t, y: True, "centred")
        assert not telemetry.in_air()
        far, yaw_deg = sail(1.0, 0.0, lambda t, y: math.hypot(*metres(t, start)) > 1.5,
                            "full throttle sails")
        dn, de = metres(far, start)
        assert abs(math.remainder(math.atan2(de, dn) - math.radians(yaw_deg), math.tau)) < 0.4
        sail(0.6, 1.0, lambda t, y: math.remainder(math.radians(y - yaw_deg), math.tau) > 0.8,
             "yaw right turns clockwise")
        # centred, the pumps stop: within a bound, a second of wall time (10 s of sim time
        # at 10x, fewer on a loaded machine) in which the truth moves < 0.2 m
        deadline, moved = time.monotonic() + TIMEOUT_S, math.inf
        while time.monotonic() < deadline:
            stop, _ = sail(0.5, 0.0, lambda t, y: True, "centred")
            t_end = time.monotonic() + 1.0
            while time.monotonic() < t_end:
                held, _ = sail(0.5, 0.0, lambda t, y: True, "centred")
            moved = math.hypot(*metres(held, stop))
            if moved < 0.2:
                break
        assert moved < 0.2, f"still moving {moved:.2f} m per second of wall time"
        assert not telemetry.in_air()
        while watch.recv_match(blocking=False) is not None:
            pass  # what queued while MAVSDK drove
        hb = wait_for(watch, "HEARTBEAT", lambda m: m.get_srcSystem() == 1)
        assert hb.custom_mode == 17 << 16 and hb.type == M.MAV_TYPE_SURFACE_BOAT  # still SAIL
