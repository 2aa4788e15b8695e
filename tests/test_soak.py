"""Endurance (issue 6): a looping mission at high speed-up with the full default telemetry
stream; memory stays flat, sim time never runs ahead of the speed-up (and, in ``make
soak``, keeps up with it), the vehicle side drops nothing. ``make soak`` runs an hour of
sim time (``-m soak``); the suite runs the short version (``AMSIM_SOAK_SIM_S`` sets the long one's length)."""

from __future__ import annotations

import os
import re
import socket
import time
from pathlib import Path

import pytest
from pymavlink import mavwp

from amsim.mavlink.dialect import Codec
from tests.helpers.mav import M, command, connect, upload_mission
from tests.helpers.sitl import ROOT, start_sitl, stop_sitl

SPEEDUP = 50.0
STREAMED = {"HEARTBEAT", "SYS_STATUS", "ATTITUDE", "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT",
            "GPS_RAW_INT", "LOCAL_POSITION_NED", "VFR_HUD", "EXTENDED_SYS_STATE", "BATTERY_STATUS",
            "HOME_POSITION", "MISSION_CURRENT", "SERVO_OUTPUT_RAW", "SCALED_IMU", "SCALED_PRESSURE",
            "SYSTEM_TIME", "CURRENT_MODE"}


def _rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError("no VmRSS")


def _looping_mission() -> list:
    loader = mavwp.MAVWPLoader()
    loader.load(str(ROOT / "missions" / "ground_hop.waypoints"))
    items = [loader.wp(i) for i in range(loader.count())]
    jump = M.MAVLink_mission_item_message(1, 1, len(items), M.MAV_FRAME_MISSION,
                                          M.MAV_CMD_DO_JUMP, 0, 1, 0, -1, 0, 0, 0, 0, 0)
    return [*items, jump]


def _soak(sim_s: float, keep_pace: bool) -> dict[str, float]:
    sitl = start_sitl(speedup=SPEEDUP)
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    rx.bind(("127.0.0.1", sitl.udp_port))
    rx.settimeout(0.5)
    try:
        conn = connect(sitl.tcp_url)
        assert upload_mission(conn, _looping_mission()) == M.MAV_MISSION_ACCEPTED
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert command(conn, M.MAV_CMD_MISSION_START, 0, 0) == M.MAV_RESULT_ACCEPTED
        conn.close()  # telemetry from here on: the UDP stream only
        codec = Codec(0, 0)
        seen: set[str] = set()
        loops = 0
        boot_ms = first_boot_ms = 0
        first_wall = rss_start = 0.0
        while boot_ms < sim_s * 1000:
            try:
                data = rx.recv(65536)
            except TimeoutError:
                assert sitl.proc.poll() is None, "amsim stopped"
                continue
            for m in codec.parse(data, datagram=True):
                kind = m.get_type()
                seen.add(kind)
                if kind == "SYSTEM_TIME":
                    boot_ms = m.time_boot_ms
                    if not first_boot_ms and boot_ms > 60_000:  # warmed up: a minute flown
                        first_boot_ms, first_wall = boot_ms, time.monotonic()
                        rss_start = _rss_kib(sitl.proc.pid)
                elif kind == "MISSION_ITEM_REACHED" and m.seq == 0:
                    loops += 1
        wall_s = time.monotonic() - first_wall
        rss_end = _rss_kib(sitl.proc.pid)
    finally:
        rx.close()
        stop_sitl(sitl)
    out = sitl.proc.stdout.read()
    summary = re.search(r"dropped (\d+) UDP datagrams, (\d+) TCP bytes", out)
    assert summary, out
    figures = {"rss_start_kib": rss_start, "rss_end_kib": rss_end, "loops": loops,
               "speedup": (boot_ms - first_boot_ms) / 1000.0 / wall_s,
               "dropped_udp": int(summary[1]), "dropped_tcp": int(summary[2])}
    print(f"soak {sim_s:.0f} s sim: {figures}")
    assert seen >= STREAMED, STREAMED - seen
    assert loops >= sim_s / 120.0, figures  # ground_hop takes about a minute
    assert figures["dropped_udp"] == 0 and figures["dropped_tcp"] == 0, figures
    assert rss_end <= rss_start * 1.05 + 4096, figures  # flat: at most 5 % + 4 MiB
    # Pacing never runs ahead of the speed-up, however busy the machine (load only slows it).
    assert figures["speedup"] <= 1.05 * SPEEDUP, figures
    if keep_pace:  # keeping up is a wall-clock figure: only in `make soak` on a quiet machine
        assert figures["speedup"] >= 0.9 * SPEEDUP, figures
    return figures


def test_soak_short():
    _soak(600.0, keep_pace=False)


@pytest.mark.soak
def test_soak_hour():
    _soak(float(os.environ.get("AMSIM_SOAK_SIM_S", "3600")), keep_pace=True)
