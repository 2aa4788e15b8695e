"""Swarms (docs/swarms.md): several MAVLink networks past 255 vehicles, several processes
(``--processes``, ``--instance-offset``), and the fleet's vehicle i = a lone vehicle."""

from __future__ import annotations

import itertools
import re
import signal
import socket
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from amsim.geo import Home
from amsim.sitl import Fleet, SitlConfig, instance_config
from amsim.supervisor import Share, shares
from amsim.swarm import Layout, instance_state_dir
from tests.helpers.sitl import ROOT, free_port_block

mavutil.set_dialect("all")
M = mavutil.mavlink


# ----------------------------------------------------------------------------- the layout
def test_layout_networks_sysids_ports_state_folders(tmp_path):
    base = SitlConfig(urls=["udpout:127.0.0.1:14550", "tcpin:127.0.0.1:5760"], state_dir=tmp_path,
                      seed=3)
    layout = Layout(1)
    assert layout.size == 255
    assert [layout.sysid_of(i) for i in (0, 254, 255, 599)] == [1, 255, 1, 90]
    assert [layout.network_of(i) for i in (0, 254, 255, 599)] == [0, 0, 1, 2]
    c = instance_config(base, 600 - 1)  # the last of --count 600: network 3, sysid 90
    assert c.system_id == 90 and c.network == 2 and c.instance == 599 and c.seed == 3 + 599
    assert c.urls == ["udpout:127.0.0.1:20540", "tcpin:127.0.0.1:11750"]
    assert c.state_dir == tmp_path / "network-3"
    assert instance_config(base, 254).state_dir == tmp_path  # network 1: the root, as before
    assert instance_state_dir(None, 2) is None
    # --sysid 250: a network holds sysids 250..255, then 250 again
    assert Layout(250).size == 6 and Layout(250).sysid_of(6) == 250
    with pytest.raises(ValueError, match="255"):
        Layout(250, network_size=7)
    with pytest.raises(ValueError, match="255"):
        Fleet(SitlConfig(urls=[], system_id=250, network_size=10), 2)
    lines = Layout(1, 4).describe(2, 4, ["tcpin:127.0.0.1:5760"])
    assert lines == ["network 1: vehicles 3..4, sysids 3..4, ports +10 per vehicle: "
                     "tcpin:127.0.0.1:5780 .. tcpin:127.0.0.1:5790",
                     "network 2: vehicles 5..6, sysids 1..2, ports +10 per vehicle: "
                     "tcpin:127.0.0.1:5800 .. tcpin:127.0.0.1:5810"]


def test_shares_cover_the_swarm_contiguously():
    assert shares(5, 2) == [Share(0, 3), Share(3, 2)]
    assert shares(2, 4) == [Share(0, 1), Share(1, 1)]
    parts = shares(1000, 3)
    assert sum(p.count for p in parts) == 1000
    assert all(a.offset + a.count == b.offset for a, b in itertools.pairwise(parts))


# ----------------------------------------------------------------------------- real processes
def _start(*args: str, ready_tcp: int) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    deadline = time.monotonic() + 120.0
    while True:
        try:
            with socket.create_connection(("127.0.0.1", ready_tcp), timeout=0.2) as conn:
                conn.settimeout(5.0)
                if conn.recv(1):
                    return proc
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                raise RuntimeError(f"amsim did not start: {proc.communicate()[1]}") from None
            time.sleep(0.1)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _heartbeat_sysid(url: str, timeout_s: float = 30.0) -> int:
    conn = mavutil.mavlink_connection(url, source_system=250, source_component=190)
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if m is not None and m.get_srcComponent() == 1:
                return m.get_srcSystem()
        raise AssertionError(f"no heartbeat on {url}")
    finally:
        conn.close()


def test_count_spanning_two_networks_vehicles_of_network_2_answer_with_their_sysids(tmp_path):
    tcp, udp = free_port_block(6), free_port_block(6, socket.SOCK_DGRAM)
    proc = _start("--count", "6", "--network-size", "4", "--tcp", f"127.0.0.1:{tcp}",
                  "--out", f"udpout:127.0.0.1:{udp}", "--speedup", "5", "--state", str(tmp_path),
                  ready_tcp=tcp + 50)
    try:
        # network 2: vehicles 5 and 6 are sysids 1 and 2 again, on ports + 40 and + 50
        assert _heartbeat_sysid(f"tcp:127.0.0.1:{tcp + 40}") == 1
        assert _heartbeat_sysid(f"tcp:127.0.0.1:{tcp + 50}") == 2
        assert _heartbeat_sysid(f"udpin:127.0.0.1:{udp + 50}") == 2
        assert _heartbeat_sysid(f"tcp:127.0.0.1:{tcp + 30}") == 4  # network 1's last
        # a command to network 2's sysid 1 arms that vehicle only
        conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{tcp + 40}", source_system=250,
                                          source_component=190)
        try:
            conn.wait_heartbeat(timeout=10)
            conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=10)
            assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        finally:
            conn.close()
    finally:
        _stop(proc)
    out = proc.stdout.read()
    assert "network 2: vehicles 5..6, sysids 1..2" in out
    assert (tmp_path / "network-2" / "sysid-1").is_dir() and (tmp_path / "sysid-1").is_dir()


def test_two_processes_of_two_vehicles_four_heartbeats_and_sigterm_stops_all(tmp_path):
    tcp, udp = free_port_block(4), free_port_block(4, socket.SOCK_DGRAM)
    proc = _start("--count", "4", "--processes", "2", "--tcp", f"127.0.0.1:{tcp}",
                  "--out", f"udpout:127.0.0.1:{udp}", "--speedup", "5", "--state", "off",
                  ready_tcp=tcp + 30)
    try:
        assert [_heartbeat_sysid(f"tcp:127.0.0.1:{tcp + 10 * i}") for i in range(4)] == [1, 2, 3, 4]
        assert _heartbeat_sysid(f"udpin:127.0.0.1:{udp + 30}") == 4
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 0
    finally:
        _stop(proc)
    out = proc.stdout.read()
    pids = [int(p) for p in re.findall(r"process \d \(pid (\d+)\)", out)]
    assert len(pids) == 2, out
    assert "vehicles 1..2 (--instance-offset 0 --count 2)" in out
    assert "vehicles 3..4 (--instance-offset 2 --count 2)" in out
    assert out.count("amsim: stopped: 2 vehicles") == 2  # each child stopped cleanly
    for i in range(4):  # nobody serves the ports any more
        with pytest.raises(OSError), socket.create_connection(("127.0.0.1", tcp + 10 * i), timeout=1):
            pass


def _two_children() -> tuple[int, subprocess.Popen, list[int]]:
    """``--count 2 --processes 2`` once both answer: the first TCP port, the supervisor and
    the children's pids (as the supervisor prints them)."""
    tcp = free_port_block(2)
    proc = _start("--count", "2", "--processes", "2", "--tcp", f"127.0.0.1:{tcp}", "--out",
                  f"udpout:127.0.0.1:{free_port_block(2, socket.SOCK_DGRAM)}", "--speedup", "5",
                  "--state", "off", ready_tcp=tcp + 10)
    deadline = time.monotonic() + 30
    pids: list[int] = []
    text = ""
    while len(pids) < 2 and time.monotonic() < deadline:
        text += proc.stdout.readline()
        pids = [int(p) for p in re.findall(r"process \d \(pid (\d+)\)", text)]
    if len(pids) != 2:
        _stop(proc)
    assert len(pids) == 2, text
    return tcp, proc, pids


def test_a_child_that_dies_stops_the_others_and_the_supervisor_fails():
    tcp, proc, pids = _two_children()
    try:
        import os
        os.kill(pids[1], signal.SIGKILL)
        assert proc.wait(timeout=30) == 1
        err = proc.stderr.read()
        assert f"process 2 (pid {pids[1]}) was killed by signal 9: stopping the others" in err
    finally:
        _stop(proc)
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", tcp), timeout=1):
        pass


def _gone(pid: int) -> bool:
    """The process ``pid`` has ended (no such process, or a zombie nobody reaped yet)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def test_a_supervisor_killed_outright_takes_its_children_with_it():
    """SIGKILL leaves nothing to forward: the children stop on their parent-death signal
    (they were left running, holding their ports)."""
    tcp, proc, pids = _two_children()
    try:
        proc.kill()
        proc.wait(timeout=30)
        deadline = time.monotonic() + 30  # a guard, not a speed claim
        while not all(_gone(pid) for pid in pids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert all(_gone(pid) for pid in pids), pids
    finally:
        _stop(proc)
    for port in (tcp, tcp + 10):
        with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=1):
            pass


def test_instance_offset_alone_is_vehicle_i_of_the_swarm():
    tcp = free_port_block(3)
    proc = _start("--instance-offset", "2", "--tcp", f"127.0.0.1:{tcp}", "--out",
                  f"udpout:127.0.0.1:{free_port_block(3, socket.SOCK_DGRAM)}", "--speedup", "5",
                  "--state", "off", ready_tcp=tcp + 20)
    try:
        assert _heartbeat_sysid(f"tcp:127.0.0.1:{tcp + 20}") == 3
    finally:
        _stop(proc)
    assert "1 vehicles (3..3 of the swarm)" in proc.stdout.read()


@pytest.mark.parametrize("processes", ["1", "2"])
def test_a_swarm_past_the_last_port_is_one_line_and_exit_1(processes):
    """A user's ports that cannot be (vehicle 765 of 1000 on 60000 + 10 i): one line and exit
    1, before any child starts (it was a traceback) and, in one process, before any vehicle is
    built (it built 554 and stopped at the 555th's port)."""
    r = subprocess.run([sys.executable, "-m", "amsim.cli", "run", "--processes", processes, "--count",
                        "1000", "--tcp", "127.0.0.1:60000", "--state", "off", "--speedup", "0"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 1, r
    assert "Traceback" not in r.stderr
    assert "vehicle 765 would need port 67640 (> 65535)" in r.stderr.strip().splitlines()[-1]


def test_home_of_instance_round_trips_through_its_printed_text():
    base = Home()
    h = instance_config(SitlConfig(urls=[], home=base), 2).home
    text = f"{h.lat_deg!r},{h.lon_deg!r},{h.alt_m!r},{h.heading_deg!r}"
    assert Home.parse(text) == h


# ----------------------------------------------------------------------------- fleet = lone vehicle
WALL_CLOCK_MESSAGES = {"SYSTEM_TIME"}  # time_unix_usec: the host's clock, not sim time


def _receivers(base: int, count: int) -> list[socket.socket]:
    socks = []
    for i in range(count):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        s.bind(("127.0.0.1", base + 10 * i))
        s.setblocking(False)
        socks.append(s)
    return socks


def _payloads(sock: socket.socket) -> list[tuple[str, bytes]]:
    """Every message in the socket's buffer (the sender has ended): type and payload bytes."""
    from amsim.mavlink.dialect import Codec

    codec = Codec()
    out = []
    while True:
        try:
            data = sock.recv(65535)
        except BlockingIOError:
            break
        out += [(m.get_type(), bytes(m.get_payload()), m.get_srcSystem())
                for m in codec.parse(data, datagram=True)]
    sock.close()
    return out


def _run_to_end(*args: str) -> str:
    r = subprocess.run([sys.executable, "-m", "amsim.cli", "run", "--speedup", "0", "--tcp", "off",
                        "--state", "off", *args], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_fleet_vehicle_3_sends_bit_for_bit_what_a_lone_vehicle_with_its_seed_home_sysid_sends():
    """``--count 3 --seed 5``'s third vehicle (sysid 3, seed 7, home 10 m east) and a lone
    ``amsim run --sysid 3 --seed 7 --home <that home>``: the same messages, byte for byte,
    over 8 s of sim time (the sensors' noise makes every sample differ from the one before,
    and vehicle 2, on seed 6 and its own home, differs)."""
    fleet_base, lone_base = free_port_block(3, socket.SOCK_DGRAM), free_port_block(1, socket.SOCK_DGRAM)
    fleet_rx, lone_rx = _receivers(fleet_base, 3), _receivers(lone_base, 1)
    out = _run_to_end("--count", "3", "--seed", "5", "--duration", "8", "--out",
                      f"udpout:127.0.0.1:{fleet_base}")
    home = instance_config(SitlConfig(urls=[], home=Home.parse("47.397742,8.545594,488.0,0")), 2).home
    text = f"{home.lat_deg!r},{home.lon_deg!r},{home.alt_m!r},{home.heading_deg!r}"
    _run_to_end("--sysid", "3", "--seed", "7", "--home", text, "--duration", "8", "--out",
                f"udpout:127.0.0.1:{lone_base}")
    got = [_payloads(s) for s in fleet_rx]
    lone = _payloads(lone_rx[0])
    fleet3 = [m for m in got[2] if m[0] not in WALL_CLOCK_MESSAGES]
    lone = [m for m in lone if m[0] not in WALL_CLOCK_MESSAGES]
    assert len(lone) > 8 * 100  # the whole default telemetry of 8 s
    assert {m[2] for m in fleet3} == {m[2] for m in lone} == {3}
    assert fleet3 == lone
    assert {"GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE", "HEARTBEAT"} <= {m[0] for m in lone}
    positions = [p for k, p, _ in lone if k == "LOCAL_POSITION_NED"]
    assert len(set(positions)) > len(positions) // 2  # not a vehicle whose telemetry stands still
    second = [p for k, p, _ in got[1] if k == "LOCAL_POSITION_NED"]
    assert len(second) == len(positions) and second != positions
    assert "seed 5" in out


def test_fleet_vehicle_3_flying_a_mission_is_the_lone_vehicle_of_its_configuration():
    """In flight too (the mission started in process at t = 0, so no wall clock enters):
    the fleet's third vehicle and a lone Sitl of ``instance_config(config, 2)`` end in the
    same truth and estimate, bit for bit, after 8 s of a mission."""
    from amsim import mission_files
    from amsim.sitl import Sitl

    items = mission_files.load(ROOT / "missions" / "ground_hop.plan").items
    cfg = SitlConfig(urls=[], speedup=0.0, seed=2, duration_s=8.0)
    fleet = Fleet(cfg, 3)
    lone = Sitl(instance_config(cfg, 2))
    for s in (fleet.units[2], lone):
        s.vehicle.set_mission(items)
        assert s.vehicle.arm().ok and s.vehicle.start_mission().ok
    fleet.run()
    lone.run()
    v, w = fleet.units[2].vehicle, lone.vehicle
    assert v.x.tobytes() + v.nav.estimate.tobytes() == w.x.tobytes() + w.nav.estimate.tobytes()
    assert v.x[2] < -1.0  # it did take off
