"""Many vehicles (``amsim run --count N``) and lockstep determinism across speed-ups.

Determinism: the same mission, world, seed and parameters give the same trajectory at any
``--speedup``. Over a real link a command arrives at a sim time that depends on the wall
clock (when the GCS sent it, how far the loop had got), so two runs driven by a GCS differ
by when the mission started, not by the simulation. The tests below therefore start the
mission deterministically, in process, before sim time advances (mission stored, armed and
AUTO at t = 0), then run the real loop (``Sitl.run``: pacing against the wall clock, waits
on the sockets) and read the telemetry as a GCS does, from a UDP socket. LOCAL_POSITION_NED
and GLOBAL_POSITION_INT must be identical at every ``time_boot_ms``, and the final truth and
estimate identical bit for bit.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time

import pytest
from pymavlink import mavutil

from amsim import mission_files as mission_files
from amsim.geo import Home
from amsim.mavlink.dialect import Codec
from amsim.mavlink.links import UDP_RECEIVE_BUFFER_BYTES
from amsim.mavlink.mission_items import MissionItem
from amsim.sitl import Fleet, Sitl, SitlConfig, instance_config, instance_url
from tests.helpers.sitl import ROOT, free_port_block

mavutil.set_dialect("all")
M = mavutil.mavlink
PLAN = ROOT / "missions" / "ground_hop.plan"


def _mission(path) -> tuple[MissionItem, ...]:
    return mission_files.load(path).items


class _Receiver:
    """A GCS-side UDP socket drained by a thread; positions by time_boot_ms.

    Nothing is lost on loopback: a datagram is in this socket's buffer when the vehicle's
    ``sendto`` returns, the buffer holds a whole run (30 s of sim time: ~900 datagrams,
    ~1.1 MB in kernel accounting; the default 208 KiB held a few seconds, and at speed-up 0
    in the same process a drain thread starved of CPU fell behind that and lost what came
    next), and :meth:`close` reads the buffer to the end instead of for a fixed time.
    """

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECEIVE_BUFFER_BYTES)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.codec = Codec()
        self.positions: dict[tuple[str, int], tuple] = {}
        self.stop = False
        self.thread = threading.Thread(target=self._drain, daemon=True)
        self.thread.start()

    def _drain(self) -> None:
        while True:
            try:
                data = self.sock.recv(65535)
            except TimeoutError:
                if self.stop:
                    return  # the sender is done and the buffer empty
                continue
            except OSError:
                return
            self._take(data)

    def _take(self, data: bytes) -> None:
        for m in self.codec.parse(data, datagram=True):
            kind = m.get_type()
            if kind == "LOCAL_POSITION_NED":
                self.positions[(kind, m.time_boot_ms)] = (m.x, m.y, m.z, m.vx, m.vy, m.vz)
            elif kind == "GLOBAL_POSITION_INT":
                self.positions[(kind, m.time_boot_ms)] = (m.lat, m.lon, m.alt, m.relative_alt,
                                                          m.vx, m.vy, m.vz, m.hdg)

    def close(self) -> dict:
        """Once the sender has stopped: everything it sent that arrived."""
        self.stop = True  # the thread reads on until the buffer is empty
        self.thread.join()
        self.sock.close()
        return self.positions


def _run_mission(speedup: float, duration_s: float, seed: int = 4) -> tuple[dict, bytes]:
    rx = _Receiver()
    sitl = Sitl(SitlConfig(urls=[f"udpout:127.0.0.1:{rx.port}"], speedup=speedup, seed=seed,
                           duration_s=duration_s))
    v = sitl.vehicle
    v.set_mission(_mission(PLAN))
    assert v.arm().ok and v.start_mission().ok  # at t = 0, before the loop runs
    sitl.run()  # paced at speedup > 0 (how closely: make bench, "pacing")
    positions = rx.close()
    return positions, v.x.tobytes() + v.nav.estimate.tobytes()


def test_same_mission_and_seed_give_the_same_trajectory_at_speedup_0_and_10():
    duration_s = 30.0  # takeoff, both waypoints at 3 m, part of the landing
    fast, state_fast = _run_mission(0.0, duration_s)
    paced, state_paced = _run_mission(10.0, duration_s)
    local = sorted(t for kind, t in fast if kind == "LOCAL_POSITION_NED")
    assert len(local) > 0.9 * duration_s * 25  # 25 Hz of sim time, nearly all received
    common = fast.keys() & paced.keys()
    assert len(common) > 0.9 * len(fast)  # (UDP on loopback: a datagram may be lost)
    assert all(fast[k] == paced[k] for k in common)
    assert state_fast == state_paced
    # the mission did move the vehicle: the comparison is not of a vehicle at rest
    alts = [fast[k][2] for k in fast if k[0] == "LOCAL_POSITION_NED"]
    assert min(alts) < -2.0


def test_a_different_seed_gives_a_different_trajectory():
    a, _ = _run_mission(0.0, 5.0, seed=4)
    b, _ = _run_mission(0.0, 5.0, seed=5)
    common = a.keys() & b.keys()
    assert any(a[k] != b[k] for k in common)


def test_instance_layout_ports_sysids_homes_seeds():
    base = SitlConfig(urls=["udpout:127.0.0.1:14550", "tcpin:127.0.0.1:5760", "udpin:0.0.0.0:0"],
                      system_id=3, home=Home(47.0, 8.0, 400.0, 90.0), seed=7)
    c = instance_config(base, 2)
    assert c.urls == ["udpout:127.0.0.1:14570", "tcpin:127.0.0.1:5780", "udpin:0.0.0.0:0"]
    assert c.system_id == 5 and c.seed == 9
    n, e, d = base.home.ned_from_lla(c.home.lat_deg, c.home.lon_deg, c.home.alt_m)
    assert abs(n) < 1e-6 and e == pytest.approx(10.0, abs=1e-6) and d == 0.0
    assert c.home.heading_deg == 90.0
    assert instance_config(base, 0) == base
    assert instance_url("tcpin:127.0.0.1:5760", 1) == "tcpin:127.0.0.1:5770"
    with pytest.raises(ValueError, match="255"):  # past sysid 255: a network of its own (test_swarm)
        Fleet(SitlConfig(urls=[], system_id=250, network_size=10), 10)


def test_fleet_vehicles_are_independent_and_the_first_is_the_single_vehicle():
    """One loop, three vehicles: vehicle 1 (sysid 1, seed s, home) flies exactly as a lone
    Sitl with that configuration does; the others are on their own seeds and homes."""
    cfg = SitlConfig(urls=[], speedup=0.0, seed=2, duration_s=8.0)
    fleet = Fleet(cfg, 3)
    lone = Sitl(cfg)
    for s in (fleet.units[0], lone):
        s.vehicle.set_mission(_mission(PLAN))
        assert s.vehicle.arm().ok and s.vehicle.start_mission().ok
    fleet.run()
    lone.run()
    assert fleet.units[0].vehicle.x.tobytes() == lone.vehicle.x.tobytes()
    assert [u.vehicle.time_s for u in fleet.units] == [lone.vehicle.time_s] * 3
    assert [u.vehicle.armed for u in fleet.units] == [True, False, False]
    assert [u.mav.system_id for u in fleet.units] == [1, 2, 3]
    # vehicles 2 and 3 rest 5 and 10 m east of home, in their own frames at their origin
    assert all(abs(u.vehicle.x[0]) < 1e-9 and abs(u.vehicle.x[1]) < 1e-9 for u in fleet.units[1:])


# ----------------------------------------------------------------------------- a real process
def _free_base(count: int, kind: int) -> int:
    return free_port_block(count, kind)


def _heartbeat(conn, timeout: float = 30.0, pred=lambda m: True):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if m is not None and m.get_srcComponent() == 1 and pred(m):
            return m
    raise AssertionError("no matching heartbeat")


@pytest.fixture
def fleet3(tmp_path):
    tcp, udp = _free_base(3, socket.SOCK_STREAM), _free_base(3, socket.SOCK_DGRAM)
    proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", "--count", "3",
                             "--tcp", f"127.0.0.1:{tcp}", "--out", f"udpout:127.0.0.1:{udp}",
                             "--speedup", "5", "--state", str(tmp_path / "state")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    deadline = time.monotonic() + 60.0
    while True:
        try:
            with socket.create_connection(("127.0.0.1", tcp + 20), timeout=0.2):
                break
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                raise RuntimeError(f"amsim --count 3 did not start: {proc.stderr.read()}") from None
            time.sleep(0.1)
    yield proc, tcp, udp
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_count_3_three_vehicles_on_their_own_ports_arming_one_arms_only_it(fleet3):
    proc, tcp, udp = fleet3
    conns = [mavutil.mavlink_connection(f"tcp:127.0.0.1:{tcp + 10 * i}", source_system=250,
                                        source_component=190) for i in range(3)]
    try:
        for i, conn in enumerate(conns):  # each port: its own vehicle only
            hb = _heartbeat(conn)
            assert hb.get_srcSystem() == i + 1
            assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        # and the UDP telemetry of vehicle 3 goes to its own port
        udp3 = mavutil.mavlink_connection(f"udpin:127.0.0.1:{udp + 20}", source_system=250)
        try:
            assert _heartbeat(udp3).get_srcSystem() == 3
        finally:
            udp3.close()
        conns[1].mav.command_long_send(2, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        _heartbeat(conns[1], pred=lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        for i in (0, 2):
            for _ in range(2):  # two fresh heartbeats after the arming
                hb = _heartbeat(conns[i])
            assert hb.get_srcSystem() == i + 1 and not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        # amgcs on vehicle 2's port, asking for sysid 2
        result = subprocess.run([sys.executable, "-m", "amgcs.cli", "--sysid", "2", "--connect",
                                 f"tcp:127.0.0.1:{tcp + 10}", "status", "--json"],
                                capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert result.returncode == 0, result.stderr
        status = json.loads(result.stdout)
        assert status["systems"] == [2] and status["sysid"] == 2
        assert status["armed"] is True
    finally:
        for conn in conns:
            conn.close()
    assert proc.poll() is None
