"""``amgcs`` against real ``amsim run`` processes, as a user runs it (a subprocess): the
connection, modes and commands, parameters, watch and replay, and the pure parts. The
``mission`` and ``fly`` commands: test_amgcs_fly.py. (The ``ground`` and ``fresh``
vehicles: conftest.py.)"""

from __future__ import annotations

import json
import re
import select
import socket
import subprocess
import sys
import threading
import time

import pytest

from amgcs.flight import LegTracker
from amgcs.link import iter_tlog
from amgcs.telemetry import VehicleState, format_status, update
from amsim.geo import Home, distance_m
from amsim.mavlink.dialect import mavlink
from tests.helpers.amgcs_cli import SPEEDUP, amgcs, fails, ok, poll_state, state
from tests.helpers.sitl import ROOT, free_port, start_sitl, stop_sitl

PLAN = ROOT / "missions" / "ground_hop.plan"
WAYPOINTS = ROOT / "missions" / "ground_hop.waypoints"


# --------------------------------------------------------------------------- connection

def test_no_vehicle_is_a_one_line_no_heartbeat_error():
    port = free_port(socket.SOCK_DGRAM)
    line = fails(amgcs("--connect", f"udpin:127.0.0.1:{port}", "--timeout", "1", "status"))
    assert "no heartbeat" in line and str(port) in line


def test_bad_url_and_refused_tcp_are_one_line_errors():
    assert "bad connection URL" in fails(amgcs("--connect", "bogus", "status"))
    port = free_port()
    assert "cannot open" in fails(amgcs("--connect", f"tcp:127.0.0.1:{port}", "--timeout", "1", "status"))


def _holder(port: int) -> socket.socket:
    """A second ground station's socket on ``port``, bound as pymavlink's udpin binds it."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", port))
    return sock


def test_a_second_listener_on_the_udp_port_is_named():
    """Two ground stations on one UDP port take each other's datagrams. One that starts
    while another holds the port is warned at once, and its errors say why."""
    port = free_port(socket.SOCK_DGRAM)
    holder = _holder(port)
    try:
        result = amgcs("--connect", f"udpin:127.0.0.1:{port}", "--timeout", "1", "status")
    finally:
        holder.close()
    line = fails(result)
    assert "no heartbeat" in line and f"another program listens on UDP port {port}" in line, line
    assert "tcp:127.0.0.1:5760" in line and "mavproxy.py --out" in line
    assert f"warning: another program already listens on UDP 127.0.0.1:{port}" in result.stderr


def test_link_lost_to_a_second_listener_on_the_udp_port_says_so(ground):
    """``amgcs watch`` on the port the vehicle sends to; another program then binds the same
    port (as a second amgcs does) and gets the datagrams (on Linux the last socket bound gets
    them all): after 5 s of silence the error names the cause and what to use instead."""
    url = f"udpin:127.0.0.1:{ground.udp_port}"
    cmd = [sys.executable, "-m", "amgcs.cli", "--connect", url, "watch", "--interval", "0.2",
           "--duration", "120"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    holder = None
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            if "battery" in line:  # telemetry arrives
                break
        holder = _holder(ground.udp_port)
        _, err = proc.communicate(timeout=60)
    finally:
        if holder is not None:
            holder.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1 and "Traceback" not in err, err
    error = [line for line in err.splitlines() if line.startswith("Error: ")][-1]
    assert "link lost" in error and f"another program listens on UDP port {ground.udp_port}" in error, err


def test_udp_listeners_are_counted_from_the_kernel_table(tmp_path):
    from amgcs.link import shared_port

    if shared_port.listeners(1) is None:
        pytest.skip("no /proc/net/udp here")
    port = free_port(socket.SOCK_DGRAM)
    assert shared_port.listeners(port) == 0 and not shared_port.held_by_another("127.0.0.1", port)
    first = _holder(port)
    try:
        assert shared_port.listeners(port) == 1 and shared_port.held_by_another("127.0.0.1", port)
        assert shared_port.hint(f"udpin:127.0.0.1:{port}", ours=True) == ""  # that one is us
        with _holder(port):
            assert shared_port.listeners(port) == 2
            assert "another program listens" in shared_port.hint(f"udpin:127.0.0.1:{port}")
    finally:
        first.close()
    assert shared_port.listeners(port, tables=(str(tmp_path / "none"),)) is None
    assert shared_port.hint(f"tcp:127.0.0.1:{port}", maybe=True) == ""


def test_status_text_and_json_over_udp_and_tcp(ground):
    out = ok(amgcs("status", sitl=ground))
    for word in ("mode", "DRIVE", "environment", "ground", "armed", "disarmed", "battery", "GPS", "3D fix",
                 "mission"):
        assert word in out
    s = state(ground, tcp=True)
    assert s["sysid"] == 1 and s["mode"] == "DRIVE" and s["environment"] == "ground"
    assert s["armed"] is False
    assert abs(s["lat_deg"] - 47.397742) < 1e-4 and s["battery_v"] > 10 and s["gps_fix"] == "3D fix"


def test_sysid_picks_one_of_several_vehicles(ground):
    other = start_sitl("--out", f"udpout:127.0.0.1:{ground.udp_port}", speedup=SPEEDUP, sysid=2)
    try:
        assert state(ground, env=None)["sysid"] in (1, 2)
        two = json.loads(ok(amgcs("--sysid", "2", "status", "--json", sitl=ground)))
        assert two["sysid"] == 2 and set(two["systems"]) == {1, 2}
        one = json.loads(ok(amgcs("--sysid", "1", "status", "--json", sitl=ground)))
        assert one["sysid"] == 1
        port = f"udpin:127.0.0.1:{ground.udp_port}"
        line = fails(amgcs("--connect", port, "--sysid", "7", "--timeout", "2", "status"))
        assert "system 7" in line and "heard systems" in line
    finally:
        stop_sitl(other)


class DeafVehicle:
    """A MAVLink peer on real UDP that beats like a vehicle and answers nothing; it counts
    what it receives (to see how many times ``amgcs`` tries)."""

    def __init__(self) -> None:
        from amsim.mavlink.dialect import Codec

        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = free_port(socket.SOCK_DGRAM)  # where amgcs listens (udpin)
        self.counts: dict[str, int] = {}
        self._tx, self._rx = Codec(1, 1), Codec()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        beat = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GROUND_ROVER, 0, 0, 0, 3, 3)
        while not self._stop.is_set():
            self.sock.sendto(self._tx.encode(beat), ("127.0.0.1", self.port))
            ready, _, _ = select.select([self.sock], [], [], 0.05)
            if ready:
                for m in self._rx.parse(self.sock.recv(65535), datagram=True):
                    self.counts[m.get_type()] = self.counts.get(m.get_type(), 0) + 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.sock.close()


def test_help_states_the_retry_defaults_amgcs_uses(tmp_path):
    """``--help`` said 5 re-sends for missions and 4 for commands; the code made 10 and 6."""
    text = " ".join(ok(amgcs("--help")).split())
    found = re.search(r"\[default: (\d+) for missions, (\d+) for commands, (\d+) for a parameter\]", text)
    assert found, text
    missions, commands, params = (int(n) for n in found.groups())
    deaf = DeafVehicle()
    try:
        pre = ("--connect", f"udpin:127.0.0.1:{deaf.port}", "--retry-s", "0.02")
        assert f"after {commands + 1} tries" in fails(amgcs(*pre, "mode", "HOLD"))
        fails(amgcs(*pre, "mission", "upload", str(PLAN)))
        fails(amgcs(*pre, "param", "set", "NAV_TKO_ALT", "3"))
    finally:
        deaf.close()
    assert deaf.counts.get("COMMAND_LONG") == commands + 1, deaf.counts
    assert deaf.counts.get("MISSION_COUNT") == missions + 1, deaf.counts
    assert deaf.counts.get("PARAM_SET") == params + 1, deaf.counts


# --------------------------------------------------------------------------- modes and commands

def test_unknown_mode_lists_the_valid_names():
    line = fails(amgcs("--timeout", "1", "mode", "HOVER"))
    assert "unknown mode 'HOVER'" in line
    for name in ("FLY", "TAKEOFF", "HOLD", "AUTO", "RTL", "LAND", "DRIVE", "SAIL"):
        assert name in line


def test_refused_mode_carries_the_vehicle_reason(ground):
    line = fails(amgcs("mode", "sail", sitl=ground))
    assert "SAIL refused" in line and "DENIED" in line and "dry land" in line
    assert "DRIVE" in ok(amgcs("mode", "DRIVE", sitl=ground))


def test_mode_changes_from_separate_processes_each_take_effect(fresh):
    """``amgcs mode HOLD; amgcs mode DRIVE; amgcs mode HOLD`` in quick succession: three
    processes on the same UDP port, the third sending the first one's frames byte for byte.
    It printed "accepted" three times while the vehicle stayed in DRIVE."""
    for name in ("HOLD", "DRIVE", "HOLD"):
        assert f"mode {name}: accepted" in ok(amgcs("mode", name, sitl=fresh))
    assert state(fresh)["mode"] == "HOLD"


def test_arm_takeoff_goto_hold_land_rtl_disarm(fresh):
    # every step is a new amgcs process: on a loaded machine they take seconds each, minutes of
    # the vehicle's time at 20x, and 420 s of hovering reach the battery-low failsafe (RTL, then
    # "land" is refused on the ground: it failed so in CI); the flow, not the battery, is tested here
    for name in ("FS_BATT_LOW", "FS_BATT_CRIT"):
        assert ok(amgcs("param", "set", name, "0", sitl=fresh)).split() == [name, "0"]
    assert "armed" in ok(amgcs("arm", sitl=fresh))
    assert state(fresh)["armed"] is True
    ok(amgcs("takeoff", "3", sitl=fresh))
    s = poll_state(fresh, lambda s: s["environment"] == "air" and s["alt_rel_m"] > 2.0)
    assert s["environment"] == "air"
    line = fails(amgcs("disarm", sitl=fresh))
    assert "disarm refused" in line and "airborne" in line
    lat, lon, _ = Home().lla_from_ned(5.0, 0.0, 0.0)  # 5 m north of the default home
    ok(amgcs("goto", f"{lat:.7f}", f"{lon:.7f}", "3", sitl=fresh))
    s = poll_state(fresh, lambda s: distance_m(s["lat_deg"], s["lon_deg"], lat, lon) < 1.0)
    assert distance_m(s["lat_deg"], s["lon_deg"], lat, lon) < 1.0
    assert "HOLD" in ok(amgcs("hold", sitl=fresh))
    assert state(fresh)["mode"] == "HOLD"
    ok(amgcs("land", sitl=fresh))
    s = poll_state(fresh, lambda s: s["environment"] == "ground")
    assert s["environment"] == "ground" and s["mode"] == "DRIVE"
    ok(amgcs("rtl", sitl=fresh))
    poll_state(fresh, lambda s: s["mode"] == "HOLD")
    ok(amgcs("disarm", sitl=fresh))
    assert state(fresh)["armed"] is False


def test_a_refusal_reason_longer_than_one_statustext_arrives_whole(fresh):
    """The vehicle's text is 66 characters: it was cut at 50 ("... outside 0..5")."""
    ok(amgcs("arm", sitl=fresh))
    line = fails(amgcs("takeoff", "20", sitl=fresh))
    assert "Takeoff refused: takeoff altitude 20 m outside 0..5 m (LIM_ALT_MAX)" in line, line
    ok(amgcs("disarm", sitl=fresh))


def test_takeoff_disarmed_and_land_on_the_ground_are_refused(ground):
    line = fails(amgcs("takeoff", "3", sitl=ground))
    assert "takeoff to 3 m refused" in line and "disarmed" in line
    assert "land refused by the vehicle (DENIED)" in fails(amgcs("land", sitl=ground))


# --------------------------------------------------------------------------- params

def test_param_get_set_list_save_load(ground, tmp_path):
    assert ok(amgcs("param", "get", "NAV_TKO_ALT", sitl=ground)).split() == ["NAV_TKO_ALT", "2.5"]
    assert ok(amgcs("param", "set", "nav_tko_alt", "3.5", sitl=ground)).split() == ["NAV_TKO_ALT", "3.5"]
    assert json.loads(ok(amgcs("param", "get", "NAV_TKO_ALT", "--json", sitl=ground))) == {"NAV_TKO_ALT": 3.5}
    line = fails(amgcs("param", "set", "NAV_TKO_ALT", "1000", sitl=ground))
    assert "refused" in line and "kept 3.5" in line and "outside" in line
    assert "unknown parameter FOO_BAR" in fails(amgcs("param", "get", "FOO_BAR", sitl=ground))
    params = json.loads(ok(amgcs("param", "list", "--json", sitl=ground)))
    assert len(params) > 50 and params["NAV_TKO_ALT"] == 3.5
    assert "NAV_TKO_ALT" in ok(amgcs("param", "list", "tko", sitl=ground))
    saved = tmp_path / "vehicle.parm"
    ok(amgcs("param", "save", str(saved), sitl=ground))
    text = saved.read_text().replace("NAV_TKO_ALT 3.5", "NAV_TKO_ALT 2.5")
    saved.write_text(text)
    assert "set" in ok(amgcs("param", "load", str(saved), sitl=ground))
    assert ok(amgcs("param", "get", "NAV_TKO_ALT", sitl=ground)).split() == ["NAV_TKO_ALT", "2.5"]
    # the vehicle was started without --params: it says it has nowhere to save
    line = fails(amgcs("param", "save", sitl=ground))
    assert "FAILED" in line and "No --params file" in line


# --------------------------------------------------------------------------- watch, replay

def test_watch_for_a_while_records_a_tlog(ground, tmp_path):
    tlog = tmp_path / "watch.tlog"
    out = ok(amgcs("watch", "--duration", "1.5", "--interval", "0.5", "--tlog", str(tlog), sitl=ground))
    assert out.count("environment") >= 2
    assert sum(1 for _ in iter_tlog(tlog)) > 10


def test_watch_rerun_into_an_rrd(ground, tmp_path):
    pytest.importorskip("amgcs.view")
    rrd = tmp_path / "watch.rrd"
    ok(amgcs("watch", "--rerun", "--save", str(rrd), "--duration", "1", sitl=ground))
    assert rrd.stat().st_size > 0


def test_replay_of_a_missing_or_empty_tlog_is_an_error(tmp_path):
    pytest.importorskip("amgcs.view")
    assert "no such file" in fails(amgcs("replay", str(tmp_path / "none.tlog"), "--save",
                                         str(tmp_path / "x.rrd")))
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    assert "no MAVLink messages" in fails(amgcs("replay", str(empty), "--save", str(tmp_path / "x.rrd")))


def test_replay_into_an_rrd(ground, tmp_path):
    pytest.importorskip("amgcs.view")
    tlog = tmp_path / "w.tlog"
    ok(amgcs("watch", "--duration", "1", "--tlog", str(tlog), sitl=ground))
    rrd = tmp_path / "w.rrd"
    out = ok(amgcs("replay", str(tlog), "--save", str(rrd)))
    assert "replayed" in out and rrd.stat().st_size > 0
    from rerun.chunk import RrdReader

    paths = {c.entity_path for c in RrdReader(rrd).stream().to_chunks()}
    assert any(p.startswith("/world/water/lake") for p in paths), sorted(paths)  # default world
    bare = tmp_path / "bare.rrd"
    ok(amgcs("replay", str(tlog), "--save", str(bare), "--world", "none"))
    assert not any("/world/water" in c.entity_path for c in RrdReader(bare).stream().to_chunks())
    assert "missing.toml: cannot read" in fails(amgcs("replay", str(tlog), "--save", str(bare), "--world",
                                  str(tmp_path / "missing.toml")))


# --------------------------------------------------------------------------- pure parts

def _msg(cls, *args, sysid=1):
    from amsim.mavlink.dialect import roundtrip

    return roundtrip(cls(*args), sysid, 1)


def test_state_and_legs_from_messages():
    M = mavlink
    hb_ground = _msg(M.MAVLink_heartbeat_message, 10, 0, 128 | 1, 16 << 16, 4, 3)
    hb_air = _msg(M.MAVLink_heartbeat_message, 2, 0, 128 | 1, (4 << 16) | (4 << 24), 4, 3)
    s = update(VehicleState(), hb_ground)
    assert (s.mode, s.environment, s.armed, s.sysid) == ("DRIVE", "ground", True, 1)
    legs = LegTracker()
    cells = [4000] * 3 + [65535] * 7
    seq = [
        hb_ground,
        _msg(M.MAVLink_global_position_int_message, 1000, 473977420, 85455940, 488000, 0, 0, 0, 0, 0),
        _msg(M.MAVLink_battery_status_message, 0, 0, 0, 2500, cells, 100, 10, -1, 90),
        _msg(M.MAVLink_global_position_int_message, 2000, 473977510, 85455940, 488000, 0, 0, 0, 0, 0),
        hb_air,
        _msg(M.MAVLink_global_position_int_message, 3000, 473977600, 85455940, 491000, 0, 0, 0, 0, 0),
        _msg(M.MAVLink_battery_status_message, 0, 0, 0, 2500, cells, 1000, 20, -1, 89),
    ]
    states, st = [], VehicleState()
    for m in seq:
        st = update(st, m)
        states.append(st)
    started = [legs.feed(st, m.get_type()) for st, m in zip(states, seq, strict=True)]
    assert [leg.environment for leg in started if leg] == ["ground", "air"]
    one, two = legs.legs
    # 1e-6 degree of latitude apart (WGS-84 at 47.4 deg: 1.0006 m)
    assert abs(one.distance_m - 1.0006) < 1e-3 and one.duration_s == pytest.approx(1.0)
    assert abs(two.distance_m - 1.0006) < 1e-3
    assert two.energy_wh == pytest.approx(10 / 1000 * 12.0)
    for m in seq:
        s = update(s, m)
    assert s.mode == "AUTO" and s.battery_pct == 89 and s.battery_used_mah == 20
    assert any("AUTO" in line for line in format_status(s))


def test_connection_urls_as_pymavlink_spells_them():
    from amgcs.link import ConnectionFailed
    from amgcs.link.connection import check_url

    assert check_url("udpin:127.0.0.1:14550") == "udpin:127.0.0.1:14550"
    assert check_url("tcp:127.0.0.1:5760") == "tcp:127.0.0.1:5760"
    assert check_url("/dev/ttyUSB0,57600") == "/dev/ttyUSB0,57600"
    assert check_url("serial:/dev/ttyACM0:115200") == "/dev/ttyACM0,115200"
    assert check_url("serial:/dev/ttyACM0") == "/dev/ttyACM0"
    for bad in ("udpin:14550", "http://x", "tcp:host"):
        with pytest.raises(ConnectionFailed):
            check_url(bad)


def test_tlog_written_is_read_back(tmp_path):
    """A link records what it receives in pymavlink's format (link number 0 in the timestamp's
    low bits); pymavlink's reader gives it back, with the UNIX time of arrival."""
    from amgcs.link import Link
    from amsim.mavlink.dialect import Codec

    port = free_port(socket.SOCK_DGRAM)
    path = tmp_path / "t.tlog"
    link = Link(f"udpin:127.0.0.1:{port}", timeout_s=10.0, tlog=path)
    codec = Codec(1, 1)
    hb = mavlink.MAVLink_heartbeat_message(10, 0, 1, 16 << 16, 4, 3)
    stop = threading.Event()

    def vehicle() -> None:  # a vehicle sending its heartbeat until the link has heard it
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
            while not stop.wait(0.05):
                tx.sendto(codec.encode(hb), ("127.0.0.1", port))

    sender = threading.Thread(target=vehicle, daemon=True)
    t0 = time.time()
    sender.start()
    try:
        link.open()
        link.pump(0.3)
    finally:
        stop.set()
        sender.join()
        link.close()
    t1 = time.time()
    back = list(iter_tlog(path))
    assert len(back) == link.tlog.frames >= 1
    assert path.stat().st_size == len(back) * (8 + len(back[0].get_msgbuf()))
    assert {m.get_type() for m in back} == {"HEARTBEAT"}
    assert all(t0 - 0.01 <= m._timestamp <= t1 + 0.01 and m._link == 0 for m in back)
    assert back[0].custom_mode == 16 << 16 and back[0].get_srcSystem() == 1
