"""The live Rerun view (amgcs.view): vehicles' states (from real MAVLink messages) in, a recording
read back with Rerun's API."""

from __future__ import annotations

import itertools
import math
import socket
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import Chunk, RrdReader

from amgcs import view as lv
from amgcs.telemetry import Fleet
from amgcs.view import ViewerError, ViewerOptions, open_viewer, server
from amsim import mission_files as mf
from amsim import viz_blueprint as vb
from amsim.mavlink.dialect import mavlink
from amsim.world import default_world
from tests.helpers.live_feed import ALT0, HOME, LAT0, LON0, STREAMED, FeedClock, feed, lla, log_all
from tests.helpers.rrd_read import chunks_by_entity, static_rows, temporal_rows

_chunks, _temporal, _static = chunks_by_entity, temporal_rows, static_rows


def _record(tmp_path: Path, messages: list[dict], mission: dict[int, mf.MissionPlan] | None = None,
            world=None) -> dict[str, list[Chunk]]:
    path = tmp_path / "live.rrd"
    clock = FeedClock()  # the feed played at real time, whatever this machine's speed
    viewer = open_viewer(ViewerOptions(save_path=path), wall_clock=clock)
    assert viewer.url is None
    for sysid, plan in (mission or {}).items():
        viewer.log_mission(sysid, plan)
    if world is not None:
        viewer.log_world(world)
    log_all(viewer, messages, clock=clock)
    viewer.close()
    viewer.close()  # twice is harmless
    return _chunks(path)


def _item(command: int, lat: float = math.nan, lon: float = math.nan, alt: float = math.nan,
          frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT) -> mf.MissionItem:
    return mf.MissionItem.from_params(command, frame, (0.0, 0.0, 0.0, math.nan, lat, lon, alt))


def _plan() -> mf.MissionPlan:
    lat, lon, _ = lla(10.0, 0.0, 0.0)
    return mf.MissionPlan(items=(
        _item(mavlink.MAV_CMD_NAV_TAKEOFF, alt=3.0, frame=mavlink.MAV_FRAME_MISSION),
        _item(mavlink.MAV_CMD_NAV_WAYPOINT, lat, lon, 3.0),
        _item(mavlink.MAV_CMD_NAV_LAND, frame=mavlink.MAV_FRAME_MISSION),
        mf.set_mode_item("DRIVE"),
        _item(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, frame=mavlink.MAV_FRAME_MISSION),
    ), planned_home=(LAT0, LON0, ALT0))


# ---------------------------------------------------------------------------------- recording


@pytest.fixture(scope="module")
def two_vehicles(tmp_path_factory):
    msgs1, msgs2 = feed(1, 12.0), feed(7, 6.0, t0_ms=3000)
    messages = [*msgs1[:17 * 50], *msgs2, *msgs1[17 * 50:]]
    messages.append({"_sysid": 1, "mavpackettype": "STATUSTEXT", "severity": 4, "text": "Battery low"})
    messages.append({"_sysid": 1, "mavpackettype": "MISSION_ITEM_REACHED", "seq": 1})
    messages.append({"_sysid": 200, "mavpackettype": "HEARTBEAT", "type": 6, "autopilot": 8,
                     "base_mode": 0, "custom_mode": 0})  # a GCS: no vehicle
    chunks = _record(tmp_path_factory.mktemp("live"), messages, mission={1: _plan()})
    return chunks, msgs1, msgs2


def test_entities_of_each_vehicle(two_vehicles):
    chunks, _, _ = two_vehicles
    for sysid in (1, 7):
        v = vb.vehicle_entities(lv.vehicle_prefix(sysid))
        assert v.world == f"world/vehicles/{sysid}"
        for path in (v.body, f"{v.body}/frame", f"{v.body}/arms", f"{v.body}/rotors", f"{v.body}/wheels",
                     f"{v.body}/pumps", v.trail_block(0), v.home, v.log):
            assert path in chunks, path
        for g in vb.LIVE_SERIES:  # one entity per panel, one Scalars instance per signal
            assert v.group(g.name) in chunks, (sysid, g.name)
            assert _static(chunks[v.group(g.name)], "SeriesLines:names") == [[s.label for s in g.series]]
            _, rows = _temporal(chunks[v.group(g.name)], "Scalars:scalars")
            assert rows and all(len(r) == len(g.series) for r in rows), g.name
    assert not any("vehicles/200" in e for e in chunks)
    assert _static(chunks["world"], "ViewCoordinates:xyz")


def test_rows_and_time_range_match_the_feed(two_vehicles):
    chunks, msgs1, msgs2 = two_vehicles
    for sysid, msgs in ((1, msgs1), (7, msgs2)):
        v = vb.vehicle_entities(lv.vehicle_prefix(sysid))
        count = defaultdict(int)
        for m in msgs:
            count[m["mavpackettype"]] += 1
        stamps = [m["time_boot_ms"] for m in msgs if "time_boot_ms" in m]
        span = (min(stamps) * 1_000_000, max(stamps) * 1_000_000)
        expected = {
            "position": count["GLOBAL_POSITION_INT"], "altitude_amsl": count["GLOBAL_POSITION_INT"],
            "altitude_home": count["GLOBAL_POSITION_INT"],
            "velocity": count["GLOBAL_POSITION_INT"], "attitude": count["ATTITUDE"],
            "rates": count["ATTITUDE"], "actuators": count["SERVO_OUTPUT_RAW"], "speed": count["VFR_HUD"],
        }
        for group, n in expected.items():
            t, _ = _temporal(chunks[v.group(group)], "Scalars:scalars")
            assert len(t) == n, (sysid, group)
            assert (t[0], t[-1]) == span, group
        _, act = _temporal(chunks[v.group("actuators")], "Scalars:scalars")
        np.testing.assert_allclose(act[-1], [0.1, 0.2, 0.3, 0.4, 0.0, 0.2, 0.7, 0.8])  # PWM 1100..1800
        # battery from BATTERY_STATUS once it is seen (SYS_STATUS only before the first one)
        t, batt = _temporal(chunks[v.group("battery")], "Scalars:scalars")
        assert count["BATTERY_STATUS"] <= len(t) <= count["BATTERY_STATUS"] + 1
        assert batt[-1] == [pytest.approx(12.1), pytest.approx(5.5), 80.0]
        # the pose: a row per position and per attitude sample, once a position is known
        # (the feed's first ATTITUDE comes before its first GLOBAL_POSITION_INT)
        t, _ = _temporal(chunks[v.body], "Transform3D:translation")
        assert len(t) == count["GLOBAL_POSITION_INT"] + count["ATTITUDE"] - 1
        assert (t[0], t[-1]) == span
        _, quats = _temporal(chunks[v.body], "Transform3D:quaternion")
        assert np.allclose(np.linalg.norm(np.array(quats).reshape(-1, 4), axis=1), 1.0, atol=1e-6)
        # every time in the recording for this vehicle is within the fed span
        for path, cs in chunks.items():
            if f"vehicles/{sysid}" in path and "/" + str(sysid) + "/" in path + "/":
                for c in cs:
                    if not c.is_static and vb.TIMELINE in c.to_record_batch().schema.names:
                        tt = c.to_record_batch().column(vb.TIMELINE).cast(pa.int64()).to_numpy()
                        assert span[0] <= tt.min() and tt.max() <= span[1], path


def test_positions_are_ned_from_home(two_vehicles):
    chunks, msgs1, _ = two_vehicles
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    gpi = [m for m in msgs1 if m["mavpackettype"] == "GLOBAL_POSITION_INT"]
    lpn = [m for m in msgs1 if m["mavpackettype"] == "LOCAL_POSITION_NED"]
    _, ned = _temporal(chunks[v.group("position")], "Scalars:scalars")
    np.testing.assert_allclose(np.array(ned), [[m["x"], m["y"], m["z"]] for m in lpn], atol=0.02)
    np.testing.assert_allclose([p[2] for p in ned], [m["z"] for m in lpn], atol=0.002)
    assert len(ned) == len(gpi)
    np.testing.assert_allclose(_static(chunks[v.home], "Points3D:positions")[0][0], [0, 0, 0], atol=1e-6)


def test_trail_coloured_by_environment(two_vehicles):
    chunks, _, _ = two_vehicles
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    t, strips = _temporal(chunks[v.trail_block(0)], "LineStrips3D:strips")
    _, colors = _temporal(chunks[v.trail_block(0)], "LineStrips3D:colors")
    assert len(t) >= 12 / lv.FLUSH_S * 0.8  # a row per flush
    final = strips[-1]
    assert len(final) == 3  # ground, air, water runs
    packed = [vb.ENVIRONMENT_COLORS[e] for e in ("ground", "air", "water")]
    as_int = [(r << 24) | (g << 16) | (b << 8) | 255 for r, g, b in packed]
    assert colors[-1] == as_int
    # runs join: each starts where the previous ended
    for a, b in itertools.pairwise(final):
        assert a[-1] == b[0]
    points = sum(len(s) for s in final) - 2
    assert abs(points - 12 / lv.TRAIL_DT_S) <= 3  # one point per TRAIL_DT_S


def test_log_has_events(two_vehicles):
    chunks, _, _ = two_vehicles
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    _, texts = _temporal(chunks[v.log], "TextLog:text")
    _, levels = _temporal(chunks[v.log], "TextLog:level")
    texts = [x[0] for x in texts]
    levels = [x[0] for x in levels]
    assert texts[:2] == ["environment ground", "mode DRIVE"]
    for want in ("mode DRIVE → AUTO", "armed", "environment ground → air", "environment air → water",
                 "Battery low", "reached mission item 1: Waypoint"):
        assert any(x.startswith(want) for x in texts), want
    assert levels[texts.index("Battery low")] == "WARN"


def test_mission_waypoints_and_path(two_vehicles):
    chunks, _, _ = two_vehicles
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    pts = _static(chunks[f"{v.mission}/waypoints"], "Points3D:positions")[-1]
    labels = _static(chunks[f"{v.mission}/waypoints"], "Points3D:labels")[-1]
    assert labels == ["0 TAKEOFF", "1 WP", "2 LAND"]  # 4 RTL is at home: the home's label says it
    np.testing.assert_allclose(pts, [[0, 0, -3], [10, 0, -3], [10, 0, 0]], atol=0.01)
    assert _static(chunks[v.home], "Points3D:labels")[-1] == ["home 1 · 4 RTL"]
    path = _static(chunks[f"{v.mission}/path"], "LineStrips3D:strips")[-1][0]
    np.testing.assert_allclose(path, [[0, 0, 0], [0, 0, -3], [10, 0, -3], [10, 0, 0], [0, 0, 0], [0, 0, 0]],
                               atol=0.01)
    t, cur = _temporal(chunks[f"{v.mission}/current"], "Points3D:positions")
    assert [c[0] for c in cur] == [pytest.approx(p, abs=0.01) for p in pts[:3]]
    assert len(t) == 3


def test_blueprint_has_every_vehicle(two_vehicles, tmp_path):
    path = tmp_path / "bp.rrd"
    viewer = open_viewer(ViewerOptions(save_path=path))
    log_all(viewer, feed(3, 0.2) + feed(4, 0.2))
    viewer.close()
    reader = RrdReader(path)
    layouts = []
    for store in reader.blueprints():  # one sent per new vehicle
        origins = set()
        for chunk in reader.stream(store=store).to_chunks():
            batch = chunk.to_record_batch()
            if "ViewBlueprint:space_origin" in batch.schema.names:
                origins |= {o[0] for o in batch.column("ViewBlueprint:space_origin").to_pylist()}
        layouts.append(origins)
    assert len(layouts) == 2
    assert {"world", "map", "log", "events"} | {f"plots/vehicles/{s}/{g.name}" for s in (3, 4)
                               for g in vb.LIVE_SERIES} in layouts


def test_fallback_sources_and_early_messages(tmp_path):
    msgs = feed(2, 2.0, skip=("ATTITUDE", "GLOBAL_POSITION_INT", "BATTERY_STATUS"))
    # a HEARTBEAT before any time_boot_ms: held and logged at the first time
    msgs = [m for m in msgs if m["mavpackettype"] == "HEARTBEAT"][:1] + msgs
    chunks = _record(tmp_path, msgs)
    v = vb.vehicle_entities(lv.vehicle_prefix(2))
    n = 100
    t, att = _temporal(chunks[v.group("attitude")], "Scalars:scalars")
    assert len(t) == n and att[0] == [0.0, 0.0, 0.0]  # from ATTITUDE_QUATERNION (identity)
    t, _ = _temporal(chunks[v.group("position")], "Scalars:scalars")
    assert len(t) == n  # from LOCAL_POSITION_NED
    t, batt = _temporal(chunks[v.group("battery")], "Scalars:scalars")
    assert len(t) == n and batt[0] == [12.0, 5.0, 90.0]  # from SYS_STATUS
    t, texts = _temporal(chunks[v.log], "TextLog:text")
    assert t[0] == 1000 * 1_000_000 and texts[0] == ["environment ground"]


def test_states_that_cannot_be_drawn_are_skipped(tmp_path):
    """A hostile NaN position is dropped, not drawn; a message that changed nothing (a second
    battery, another servo port, a gimbal's heartbeat) draws nothing again."""
    path = tmp_path / "bad.rrd"
    viewer = open_viewer(ViewerOptions(save_path=path))
    fleet = Fleet()
    log_all(viewer, [{"_sysid": 1, "mavpackettype": "LOCAL_POSITION_NED", "time_boot_ms": 5,
                      "x": math.nan, "y": 0.0, "z": 0.0, "vx": 0.0, "vy": 0.0, "vz": 0.0}], fleet)
    assert viewer.dropped == 1
    log_all(viewer, feed(1, 0.1), fleet)
    before = fleet.get(1)
    log_all(viewer, [{"_sysid": 1, "mavpackettype": "BATTERY_STATUS", "id": 1, "voltages": [3000] * 10,
                      "current_battery": 100, "battery_remaining": 10},
                     {"_sysid": 1, "mavpackettype": "SERVO_OUTPUT_RAW", "port": 1, "servo1_raw": 1900},
                     {"_sysid": 1, "mavpackettype": "HEARTBEAT", "type": mavlink.MAV_TYPE_GIMBAL,
                      "autopilot": mavlink.MAV_AUTOPILOT_INVALID}], fleet)
    after = fleet.get(1)
    assert after.updates == before.updates and after.environment == before.environment == "water"
    viewer.close()
    assert viewer.dropped == 1
    chunks = _chunks(path)
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    _, batt = _temporal(chunks[v.group("battery")], "Scalars:scalars")
    assert all(row[2] != 10.0 for row in batt)  # battery 1 is not the vehicle's
    _, act = _temporal(chunks[v.group("actuators")], "Scalars:scalars")
    assert len(act) == 5 and all(row[0] == pytest.approx(0.1) for row in act)  # port 0's, once each


def test_trail_blocks_keep_the_cost_linear(tmp_path):
    msgs = feed(1, 70.0, rate_hz=10.0, skip=tuple(k for k in STREAMED if k not in (
        "GLOBAL_POSITION_INT", "HEARTBEAT")))
    chunks = _record(tmp_path, msgs)
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    blocks = sorted(p for p in chunks if p.startswith(f"{v.trail}/"))
    assert blocks == [v.trail_block(i) for i in range(3)]  # 0-30, 30-60, 60-70 s
    ends = []
    for b in blocks:
        _, strips = _temporal(chunks[b], "LineStrips3D:strips")
        pts = [p for s in strips[-1] for p in s]
        assert len(pts) <= vb.TRAIL_BLOCK_S / lv.TRAIL_DT_S + 4
        ends.append((pts[0], pts[-1]))
    for (_, end), (start, _) in itertools.pairwise(ends):
        assert end == start  # blocks join


# ---------------------------------------------------------------------------------- world, geometry


def test_water_bodies_drawn_at_their_level(tmp_path):
    ring = np.array([lla(n, e, 0)[:2] for n, e in ((0, 0), (20, 0), (20, 20), (10, 5), (0, 20))])
    hole = np.array([lla(n, e, 0)[:2] for n, e in ((15, 2), (17, 2), (17, 4))])
    world = SimpleNamespace(water_bodies=(SimpleNamespace(name="lake one", rings_lat_lon_deg=(ring, hole),
                                                          level_alt_m=ALT0 - 0.5, rings_ne_m=()),))
    chunks = _record(tmp_path, feed(1, 0.2), world=world)
    tris = _static(chunks["world/water/lake_one"], "Mesh3D:triangle_indices")[0]
    verts = np.array(_static(chunks["world/water/lake_one"], "Mesh3D:vertex_positions")[0])
    assert len(tris) == 3  # 5 vertices (closed ring) -> 3 triangles
    np.testing.assert_allclose(verts[:, 2], 0.5, atol=1e-6)  # half a metre below home: down +0.5
    strips = _static(chunks["world/water/lake_one/outline"], "LineStrips3D:strips")[0]
    assert len(strips) == 2 and strips[0][0] == strips[0][-1]
    # a world without water bodies (before issue 4) draws nothing
    chunks = _record(tmp_path, feed(1, 0.2), world=SimpleNamespace(origin=HOME))
    assert not any(p.startswith("world/water") for p in chunks)


def test_default_world_lake(tmp_path):
    world = default_world(HOME)
    chunks = _record(tmp_path, feed(1, 0.2), world=world)
    for body in world.water_bodies:
        tris = _static(chunks[f"world/water/{body.name}"], "Mesh3D:triangle_indices")[0]
        outer = body.rings_ne_m[0]
        unique = len(outer) - (1 if np.allclose(outer[0], outer[-1]) else 0)
        assert len(tris) == unique - 2
        verts = np.array(_static(chunks[f"world/water/{body.name}"], "Mesh3D:vertex_positions")[0])
        np.testing.assert_allclose(verts[:, :2], outer, atol=0.05)  # same NED as the SITL's world


def test_triangulate_concave_polygon_covers_its_area():
    ring = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], dtype=float)  # an L, area 6
    for r in (ring, ring[::-1], np.vstack([ring, ring[:1]])):
        tris = lv.triangulate_polygon(r)
        assert len(tris) == 4
        a = r[tris]
        area = 0.5 * np.abs((a[:, 1, 0] - a[:, 0, 0]) * (a[:, 2, 1] - a[:, 0, 1])
                            - (a[:, 1, 1] - a[:, 0, 1]) * (a[:, 2, 0] - a[:, 0, 0]))
        assert area.sum() == pytest.approx(6.0)
    assert lv.triangulate_polygon(ring[:2]).shape == (0, 3)


def test_mission_geometry_amsl_and_relative():
    lat, lon, _ = lla(0.0, 10.0, 0.0)
    plan = mf.MissionPlan(items=(_item(mavlink.MAV_CMD_NAV_WAYPOINT, lat, lon, ALT0 + 7,
                                       frame=mavlink.MAV_FRAME_GLOBAL),
                                 _item(mavlink.MAV_CMD_NAV_WAYPOINT, lat, lon, 2.0)))
    g = lv.mission_geometry(plan, HOME, home_lla=(LAT0, LON0, ALT0 + 1))
    np.testing.assert_allclose(g.points, [[0, 10, -7], [0, 10, -3]], atol=0.01)
    assert g.seqs == (0, 1)


def test_mission_before_any_position_is_drawn_later(tmp_path):
    path = tmp_path / "m.rrd"
    viewer = open_viewer(ViewerOptions(save_path=path))
    viewer.log_mission(5, _plan())
    log_all(viewer, feed(5, 0.5))
    viewer.close()
    chunks = _chunks(path)
    assert "world/vehicles/5/mission/waypoints" in chunks


# ---------------------------------------------------------------------------------- options, errors


def test_bad_options_are_one_line_errors(tmp_path, monkeypatch):
    with pytest.raises(ViewerError, match="bad Rerun URL"):
        open_viewer(ViewerOptions(connect_url="http://localhost:9876"))
    with pytest.raises(ViewerError, match="directory"):
        open_viewer(ViewerOptions(save_path=tmp_path))
    with pytest.raises(ViewerError, match="port"):
        open_viewer(ViewerOptions(web=True, web_port=70000))
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(server.sys, "platform", "linux")
    with pytest.raises(ViewerError, match="no display"):
        open_viewer(ViewerOptions(spawn=True))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = s.getsockname()[1]
        with pytest.raises(ViewerError, match=f"port {busy} is already in use") as err:
            open_viewer(ViewerOptions(web=True, web_port=busy, grpc_port=0))
        assert "\n" not in str(err.value)


def test_connect_url_forms():
    assert lv.normalize_connect_url("9877") == "rerun+http://127.0.0.1:9877/proxy"
    assert lv.normalize_connect_url("host:1234") == "rerun+http://host:1234/proxy"
    assert lv.normalize_connect_url("rerun+http://h:1/proxy") == "rerun+http://h:1/proxy"
    for bad in ("rerun+http://h/proxy", "rerun+http://h:1/x", "ftp://h:1/proxy", "h:notaport"):
        with pytest.raises(ViewerError):
            lv.normalize_connect_url(bad)


def test_default_without_display_is_the_web_viewer(monkeypatch):
    monkeypatch.setattr(server, "has_display", lambda: False)
    viewer = open_viewer(ViewerOptions(web_port=0, grpc_port=0))
    try:
        assert viewer.url is not None and viewer.url.startswith("http://127.0.0.1:")
        assert "url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" in viewer.url
    finally:
        viewer.close()


def test_exit_without_close_completes_the_file_and_stops_the_server(tmp_path):
    script = (
        "import os, sys\n"
        "from amgcs.view import ViewerOptions, open_viewer\n"
        "from tests.helpers.live_feed import feed, log_all\n"
        "v = open_viewer(ViewerOptions(web=True, web_port=0, grpc_port=0, save_path=sys.argv[1]))\n"
        "log_all(v, feed(1, 1.0))\n"
        "print(v.url.split(':')[2].split('/')[0], flush=True)\n"
        "os._exit(0) if sys.argv[2] == 'kill' else sys.exit(0)\n"
    )
    for how in ("exit", "kill"):
        rrd = tmp_path / f"{how}.rrd"
        out = subprocess.run([sys.executable, "-c", script, str(rrd), how], capture_output=True, text=True,
                             timeout=120, cwd=Path(__file__).resolve().parent.parent, check=True)
        port = int(out.stdout.strip())
        deadline = time.monotonic() + 10
        while _listening(port) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _listening(port), f"web viewer server still up after {how}"
        if how == "exit":  # atexit closed the viewer: the file is complete
            assert "world/vehicles/1/body" in _chunks(rrd)


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


# ---------------------------------------------------------------------------------- many vehicles


def test_ten_vehicles_at_50_hz_each_get_their_tree(tmp_path):
    """10 vehicles x 17 message types x 50 Hz, interleaved: every vehicle its own entity tree
    and every sample in it. (How fast: ``make bench``, benchmarks/gcs.py's 10-vehicle line,
    against the issue's 8500 messages/s.)"""
    seconds = 2.0
    streams = [feed(sysid, seconds) for sysid in range(1, 11)]
    messages = [m for tick in zip(*streams, strict=True) for m in tick]
    path = tmp_path / "ten.rrd"
    viewer = open_viewer(ViewerOptions(save_path=path))
    fleet = log_all(viewer, messages)
    viewer.close()
    assert fleet.sysids == list(range(1, 11)) and viewer.sysids == list(range(1, 11))
    chunks = _chunks(path)
    per_vehicle = int(seconds * 50)
    for sysid in range(1, 11):
        v = vb.vehicle_entities(lv.vehicle_prefix(sysid))
        t, _ = _temporal(chunks[v.group("position")], "Scalars:scalars")
        assert len(t) == per_vehicle, sysid
