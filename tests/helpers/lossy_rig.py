"""``amsim run`` behind a :class:`~tests.helpers.lossy_proxy.LossyProxy` (:func:`start_rig`):
the vehicle's only ground link goes through the proxy; a second ``udpout`` link goes
straight (losslessly) to a :class:`Monitor` socket, which sees everything the vehicle sent.
Also the random valid missions the lossy tests upload (:func:`make_mission`)."""

from __future__ import annotations

import dataclasses
import random
import socket
import struct
import subprocess
import sys

from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import MissionItem
from tests.helpers.gcs import Gcs
from tests.helpers.lossy_proxy import Impairment, LossyProxy
from tests.helpers.sitl import ROOT

M = mavlink
LAT, LON = 473977420, 85455940  # degE7, the default home
RESEND_S = 0.01  # the test GCS's re-send timer (wall); loopback answers come in ~1 ms
ITEMS = 200
LOSS = 0.20


def lossy(loss: float = LOSS) -> Impairment:
    """The test link: ``loss`` lost, 5 % repeated, 10 % delayed up to 20 ms, 5 % reordered."""
    return Impairment(drop=loss, duplicate=0.05, delay=0.10, delay_s=(0.001, 0.02), reorder=0.05)


class Monitor:
    """A lossless listener on the vehicle's second udpout link."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self._rx = M.MAVLink(None)
        self._rx.robust_parsing = True
        self.port = self.sock.getsockname()[1]

    def messages(self) -> list:
        out = []
        while True:
            try:
                data = self.sock.recv(65535)
            except (BlockingIOError, InterruptedError, ConnectionRefusedError):
                return out
            out.extend(m for m in self._rx.parse_buffer(data) or [] if m.get_type() != "BAD_DATA")

    def close(self) -> None:
        self.sock.close()


@dataclasses.dataclass
class Rig:
    proxy: LossyProxy
    monitor: Monitor
    proc: subprocess.Popen

    def gcs(self, sysid: int = 255) -> Gcs:
        g = Gcs.udp(self.proxy.gcs_port, sysid, resend_s=RESEND_S)
        # any datagram makes the proxy forward to this GCS; a non-GCS heartbeat type, so the
        # vehicle's GCS-lost failsafe stays out of the way
        for _ in range(100):
            g.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_ONBOARD_CONTROLLER, 8, 0, 0, 0, 3))
            if g.wait(lambda m: m.get_type() == "HEARTBEAT", 0.5) is not None:
                return g
        raise AssertionError("no heartbeat through the proxy")


def start_rig(speedup: float = 1.0, seed: int = 0, loss: float = LOSS) -> Rig:
    """``amsim run`` whose only links are the proxy (lossy) and the monitor (lossless)."""
    proxy = LossyProxy(lossy(loss), lossy(loss), seed=seed).start()
    monitor = Monitor()
    cmd = [sys.executable, "-m", "amsim.cli", "run", "--tcp", "off",
           "--out", f"udpout:127.0.0.1:{proxy.vehicle_port}",
           "--out", f"udpout:127.0.0.1:{monitor.port}", "--speedup", str(speedup), "--state", "off"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    if not proxy.wait_for_vehicle(60.0):
        proc.kill()
        proxy.stop()
        raise RuntimeError(f"amsim sent nothing: {proc.stderr.read() if proc.poll() is not None else ''}")
    return Rig(proxy, monitor, proc)


def stop_rig(rig: Rig) -> None:
    rig.proc.terminate()
    try:
        rig.proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        rig.proc.kill()
    rig.proxy.stop()
    rig.monitor.close()


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def make_mission(seed: int, n: int = ITEMS) -> list[MissionItem]:
    """A valid mission of ``n`` items, every field exact in float32 (so it compares equal)."""
    rng = random.Random(seed)
    items = [MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, z=3.0)]
    while len(items) < n - 1:
        i = len(items)
        kind = rng.random()
        if kind < 0.6:
            items.append(MissionItem(i, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                                     param1=f32(rng.uniform(0, 5)), x=LAT + rng.randint(-5000, 5000),
                                     y=LON + rng.randint(-5000, 5000), z=f32(rng.uniform(1, 5))))
        elif kind < 0.7:
            items.append(MissionItem(i, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, param1=1,
                                     param2=f32(rng.uniform(0.5, 3))))
        elif kind < 0.8:
            items.append(MissionItem(i, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_LOITER_TIME,
                                     param1=f32(rng.uniform(0, 3)), x=LAT + rng.randint(-900, 900),
                                     y=LON, z=3.0))
        elif kind < 0.9:
            items.append(MissionItem(i, M.MAV_FRAME_MISSION, M.MAV_CMD_NAV_DELAY,
                                     param1=float(rng.randint(0, 3))))
        elif i > 1:
            target = rng.randrange(1, i)
            items.append(MissionItem(i, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP, param1=target,
                                     param2=float(rng.randint(0, 2))))
    items.append(MissionItem(n - 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_LAND, z=0.0))
    return items
