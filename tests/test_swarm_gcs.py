"""Watching a swarm from the ground (docs/swarms.md): ``amgcs status``/``watch`` over several
links, the fleet table, one Rerun entity tree per sysid. A real 10-vehicle ``amsim run``."""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest
from pymavlink import mavutil

from amgcs.telemetry import VehicleState
from amgcs.telemetry.fleet_table import COLUMNS, WIDTH, FleetRow, format_fleet
from tests.helpers.rrd_read import chunks_by_entity, static_rows
from tests.helpers.sitl import ROOT, free_port_block

mavutil.set_dialect("all")
M = mavutil.mavlink
N = 10


def _start_fleet(n: int, *options: str) -> tuple[subprocess.Popen, int]:
    """``amsim run --count n`` (and ``options``) once its last vehicle answers on TCP; the
    process and its first TCP port (vehicle i on + 10 i)."""
    tcp = free_port_block(n)
    udp = free_port_block(n, socket.SOCK_DGRAM)
    proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", "--count", str(n), "--tcp",
                             f"127.0.0.1:{tcp}", "--out", f"udpout:127.0.0.1:{udp}", "--speedup", "2",
                             "--state", "off", *options], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, cwd=ROOT)
    deadline = time.monotonic() + 120
    while True:
        try:
            with socket.create_connection(("127.0.0.1", tcp + 10 * (n - 1)), timeout=0.2) as c:
                c.settimeout(5)
                if c.recv(1):
                    return proc, tcp
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                raise RuntimeError(proc.communicate()[1]) from None
            time.sleep(0.1)


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="module")
def fleet10() -> Iterator[int]:
    """``amsim run --count 10``; its first TCP port (vehicle i on + 10 i)."""
    proc, tcp = _start_fleet(N)
    # vehicle 4 armed: one row differs from the others
    conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{tcp + 30}", source_system=250, source_component=190)
    try:
        conn.wait_heartbeat(timeout=10)
        conn.mav.command_long_send(4, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=10)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    finally:
        conn.close()
    yield tcp
    _stop(proc)


def _amgcs(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "amgcs.cli", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


def _columns(line: str) -> list[str]:
    """A row cut at the table's fixed column places."""
    out, at = [], 0
    for _, width, _ in COLUMNS:
        out.append(line[at:at + width].strip())
        at += width + 1
    return out


def test_status_of_a_10_vehicle_fleet_one_line_per_vehicle_in_fixed_columns(fleet10):
    r = _amgcs("--connect", f"tcp:127.0.0.1:{fleet10}", "status", "--count", str(N))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 2 + N
    assert all(len(line) <= WIDTH for line in lines)
    assert lines[0].startswith(f"fleet: {N} vehicles on {N} links, 1 armed, 0 silent")
    assert _columns(lines[1]) == [title for title, _, _ in COLUMNS]
    rows = [_columns(line) for line in lines[2:]]
    assert [row[0] for row in rows] == [str(i) for i in range(1, N + 1)]  # sorted, every vehicle
    assert [row[1] for row in rows] == [f"tcp:{fleet10 + 10 * i}" for i in range(N)]
    assert [row[4] for row in rows] == ["yes" if i == 3 else "no" for i in range(N)]
    assert all(row[2] in ("DRIVE", "SAIL") and row[3] in ("ground", "water") for row in rows)
    assert all(0 < int(row[5]) <= 100 for row in rows)  # battery %
    assert all(row[8].endswith(" s") for row in rows)  # heard within the last seconds


def test_status_json_of_repeated_connects_names_each_vehicle_and_link(fleet10):
    r = _amgcs("--connect", f"tcp:127.0.0.1:{fleet10 + 10}", "--connect", f"tcp:127.0.0.1:{fleet10 + 30}",
               "status", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert [(d["link"], d["sysid"], d["armed"]) for d in data] == [
        (f"tcp:127.0.0.1:{fleet10 + 10}", 2, False), (f"tcp:127.0.0.1:{fleet10 + 30}", 4, True)]


def test_watch_of_three_links_draws_one_entity_tree_per_sysid(fleet10, tmp_path):
    rrd = tmp_path / "fleet.rrd"
    links = [a for i in (0, 4, 9) for a in ("--connect", f"tcp:127.0.0.1:{fleet10 + 10 * i}")]
    r = _amgcs(*links, "watch", "--duration", "3", "--interval", "1", "--save", str(rrd), "--world", "none")
    assert r.returncode == 0, r.stderr
    tables = [block for block in r.stdout.split("\n\n") if block.startswith("fleet:")]
    assert tables and all(len(block.splitlines()) == 2 + 3 for block in tables)
    trees = {e.split("/")[2] for e in chunks_by_entity(rrd) if e.startswith("world/vehicles/")}
    assert trees == {"1", "5", "10"}


def test_watch_of_two_networks_draws_the_same_sysid_twice(tmp_path):
    """``--count 3 --network-size 2``: sysids 1, 2 in network 1 and 1 again in network 2; the
    view draws three vehicles, the second system 1 as ``1-link3``, and says so."""
    proc, tcp = _start_fleet(3, "--network-size", "2")
    try:
        rrd = tmp_path / "nets.rrd"
        r = _amgcs("--connect", f"tcp:127.0.0.1:{tcp}", "watch", "--count", "3", "--duration", "3",
                   "--interval", "1", "--save", str(rrd), "--world", "none",
                   "--tlog", str(tmp_path / "f.tlog"))
    finally:
        _stop(proc)
    assert r.returncode == 0, r.stderr
    # --tlog: a file per link, each holding its own vehicle only (two of them sysid 1)
    from amgcs.link import iter_tlog

    tlogs = [tmp_path / f"f-link{k}.tlog" for k in (1, 2, 3)]
    assert f"files, one per link: {tlogs[0]} … {tlogs[2]}" in r.stderr, r.stderr
    homes = []
    for path, sysid in zip(tlogs, (1, 2, 1), strict=True):
        msgs = [m for m in iter_tlog(path) if m.get_srcComponent() == 1]
        assert msgs and {m.get_srcSystem() for m in msgs} == {sysid}, path
        homes.append(next(m.longitude for m in msgs if m.get_type() == "HOME_POSITION"))
    assert len(set(homes)) == 3  # three vehicles
    assert f"view: system 1 on tcp:127.0.0.1:{tcp + 20} is drawn as 1-link3" in r.stderr, r.stderr
    trees = {e.split("/")[2] for e in chunks_by_entity(rrd) if e.startswith("world/vehicles/")}
    assert trees == {"1", "2", "1-link3"}
    # each tree is its own vehicle: the homes are 5 m apart east (instance 0, 1, 2)
    from amgcs.view import vehicle_prefix
    from amsim import viz_blueprint as vb

    chunks = chunks_by_entity(rrd)
    lon = {name: float(static_rows(chunks[f"{vb.vehicle_entities(vehicle_prefix(name)).map}/home"],
                                   "GeoPoints:positions")[-1][0][1]) for name in trees}
    east_m = {name: (value - lon["1"]) * 111_320.0 * math.cos(math.radians(47.397742))
              for name, value in lon.items()}
    assert east_m["2"] == pytest.approx(5.0, abs=0.1), east_m
    assert east_m["1-link3"] == pytest.approx(10.0, abs=0.1), east_m


def test_other_commands_refuse_several_links():
    r = _amgcs("--connect", "tcp:127.0.0.1:1", "--connect", "tcp:127.0.0.1:2", "arm")
    assert r.returncode == 1 and "only watch and status follow several" in r.stderr


def test_table_of_100_vehicles_fits_80_columns_and_a_terminal_height():
    rows = [FleetRow(f"tcp:{5760 + 10 * i}", VehicleState(sysid=i + 1, mode="AUTO", environment="air",
                                                         armed=True, battery_pct=87, mission_seq=12,
                                                         mission_total=34, alt_rel_m=120.5), 0.4)
            for i in range(100)]
    lines = format_fleet(rows)
    assert len(lines) == 102 and all(len(line) <= WIDTH for line in lines)
    assert _columns(lines[50])[6] == "12/34"
    cut = format_fleet(rows, max_lines=40)
    assert len(cut) == 40 and cut[-1].startswith("... and 63 more lines")
    silent = format_fleet([FleetRow("tcp:5760", VehicleState(sysid=1), 12.0)])
    assert _columns(silent[2])[8] == "silent 12s" and "1 silent" in silent[0]


def test_watch_goes_on_when_one_of_its_links_is_lost(fleet10):
    """A vehicle's process ends during ``watch``: its row stays (heard ever longer ago), a
    line names the lost link, the other links are watched to the end."""
    from tests.helpers.sitl import start_sitl, stop_sitl

    lone = start_sitl(speedup=2.0, sysid=42)
    proc = subprocess.Popen([sys.executable, "-m", "amgcs.cli", "--connect", f"tcp:127.0.0.1:{fleet10}",
                             "--connect", lone.tcp_url, "watch", "--duration", "8", "--interval", "0.5"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        text = ""
        while "fleet: 2 vehicles" not in text:
            line = proc.stdout.readline()
            assert line, proc.stderr.read()
            text += line
    finally:
        stop_sitl(lone)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    last = [b for b in out.split("\n\n") if b.startswith("fleet:")][-1].splitlines()
    assert last[-1] == f"lost 1 links: tcp:{lone.tcp_port}"
    rows = {line.split()[0]: line for line in last[2:-1]}
    assert set(rows) == {"1", "42"} and rows["1"].endswith(" s")
