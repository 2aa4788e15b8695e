"""The live view's map, body marker, altitude axes, waypoint labels and event markers
(amgcs.view): real MAVLink messages folded into states, recorded to an .rrd, read back with
Rerun's API."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from amgcs import view as lv
from amgcs.view import ViewerOptions, open_viewer
from amgcs.view.events import EventKind, EventState, parse_event
from amsim import mission_files as mf
from amsim import viz_blueprint as vb
from amsim.mavlink.dialect import mavlink
from tests.helpers.live_feed import ALT0, HOME, LAT0, LON0, feed, lla, log_all
from tests.helpers.rrd_read import chunks_by_entity, static_rows, temporal_rows

_TEXTS = (  # (index of the message after which it is sent, severity, text)
    (100, mavlink.MAV_SEVERITY_INFO, "Manual: on"),
    (150, mavlink.MAV_SEVERITY_CRITICAL, "Failure: gps off"),
    (200, mavlink.MAV_SEVERITY_INFO, "Failure: motor 2 stuck"),
    (250, mavlink.MAV_SEVERITY_INFO, "plain news"),
    (300, mavlink.MAV_SEVERITY_INFO, "Failure: gps off cleared"),
    (350, mavlink.MAV_SEVERITY_WARNING, "Manual: lost"),
)


def _item(command: int, lat: float = math.nan, lon: float = math.nan, alt: float = math.nan,
          frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT) -> mf.MissionItem:
    return mf.MissionItem.from_params(command, frame, (0.0, 0.0, 0.0, math.nan, lat, lon, alt))


def _piled_plan() -> mf.MissionPlan:
    """Items that share places: two at a waypoint, a landing and an RTL at home."""
    lat, lon, _ = lla(20.0, 5.0, 0.0)
    return mf.MissionPlan(items=(
        _item(mavlink.MAV_CMD_NAV_TAKEOFF, alt=4.0, frame=mavlink.MAV_FRAME_MISSION),
        _item(mavlink.MAV_CMD_NAV_WAYPOINT, lat, lon, 4.0),
        _item(mavlink.MAV_CMD_NAV_LOITER_TIME, lat, lon, 4.0),
        mf.set_mode_item("DRIVE"),  # no place: no label
        _item(mavlink.MAV_CMD_NAV_LAND, LAT0, LON0, 0.0),
        _item(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, frame=mavlink.MAV_FRAME_MISSION),
    ), planned_home=(LAT0, LON0, ALT0))


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    messages = feed(1, 9.0)  # 3 s ground, 3 s air (3 m up), 3 s water
    for k, (at, severity, text) in enumerate(_TEXTS):
        messages.insert(at * 17 + k, {"_sysid": 1, "mavpackettype": "STATUSTEXT", "severity": severity,
                                      "text": text})
    path = tmp_path_factory.mktemp("map") / "live.rrd"
    viewer = open_viewer(ViewerOptions(save_path=path))
    viewer.log_mission(1, _piled_plan())
    log_all(viewer, messages)
    viewer.close()
    return path, chunks_by_entity(path), messages


def test_map_track_position_home_and_mission_in_lat_lon(recording):
    _, chunks, messages = recording
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    assert v.map == "map/vehicles/1"
    gpi = [m for m in messages if m["mavpackettype"] == "GLOBAL_POSITION_INT"]
    t, pos = temporal_rows(chunks[f"{v.map}/position"], "GeoPoints:positions")
    assert abs(len(t) - 9.0 / lv.TRAIL_DT_S) <= 3  # one per trail point
    fed = {m["time_boot_ms"] * 1_000_000: (m["lat"] / 1e7, m["lon"] / 1e7) for m in gpi}
    for ti, row in zip(t, pos, strict=True):
        np.testing.assert_allclose(row[0], fed[int(ti)], atol=1e-7)
    # the track: the trail's blocks, coloured by environment as the 3D trail
    _, strips = temporal_rows(chunks[v.map_track_block(0)], "GeoLineStrings:line_strings")
    _, colors = temporal_rows(chunks[v.map_track_block(0)], "GeoLineStrings:colors")
    _, colors_3d = temporal_rows(chunks[v.trail_block(0)], "LineStrips3D:colors")
    assert len(strips[-1]) == 3 and colors[-1] == colors_3d[-1]
    lats = [p[0] for s in strips[-1] for p in s]
    assert min(lats) == pytest.approx(LAT0, abs=1e-6) and max(lats) > LAT0 + 3e-5  # 5 m north
    home = static_rows(chunks[f"{v.map}/home"], "GeoPoints:positions")[-1]
    np.testing.assert_allclose(home, [[LAT0, LON0]])
    wp = static_rows(chunks[f"{v.map}/mission/waypoints"], "GeoPoints:positions")[-1]
    np.testing.assert_allclose(wp[1], lla(20.0, 5.0, 0.0)[:2], atol=1e-7)
    path = static_rows(chunks[f"{v.map}/mission/path"], "GeoLineStrings:line_strings")[-1][0]
    np.testing.assert_allclose(path[0], [LAT0, LON0], atol=1e-7)
    assert len(path) >= len(wp)


def test_blueprint_has_a_map_view_and_an_events_log(recording):
    path, _, _ = recording
    reader = RrdReader(path)
    views = set()
    for chunk in reader.stream(store=reader.blueprints()[-1]).to_chunks():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "ViewBlueprint:space_origin" in names and "ViewBlueprint:class_identifier" in names:
            views |= set(zip((c[0] for c in batch.column("ViewBlueprint:class_identifier").to_pylist()),
                             (o[0] for o in batch.column("ViewBlueprint:space_origin").to_pylist()),
                             strict=True))
    assert ("Map", "map") in views
    assert ("TextLog", "events") in views and ("TextLog", "log") in views
    assert ("3D", "world") in views


def test_body_marker_keeps_a_readable_size(recording):
    _, chunks, _ = recording
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    marker = f"{v.body}/marker"
    assert static_rows(chunks[marker], "Points3D:positions") == [[[0.0, 0.0, 0.0]]]
    assert static_rows(chunks[marker], "Points3D:radii") == [[-vb.BODY_MARKER_RADIUS_UI]]  # UI points
    assert static_rows(chunks[marker], "Points3D:labels") == [["1"]]


def test_altitude_amsl_and_above_home_on_separate_axes(recording):
    _, chunks, messages = recording
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    gpi = [m for m in messages if m["mavpackettype"] == "GLOBAL_POSITION_INT"]
    _, amsl = temporal_rows(chunks[v.group("altitude_amsl")], "Scalars:scalars")
    _, rel = temporal_rows(chunks[v.group("altitude_home")], "Scalars:scalars")
    assert "altitude" not in {g.name for g in vb.LIVE_SERIES}
    np.testing.assert_allclose([r[0] for r in amsl], [m["alt"] / 1000 for m in gpi])
    np.testing.assert_allclose([r[0] for r in rel], [m["relative_alt"] / 1000 for m in gpi])
    assert max(r[0] for r in rel) == pytest.approx(3.0) and min(r[0] for r in amsl) == pytest.approx(ALT0)
    assert static_rows(chunks[v.group("altitude_amsl")], "SeriesLines:names") == [["AMSL [m]"]]


def test_waypoint_labels_do_not_pile_up(recording):
    _, chunks, _ = recording
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    labels = static_rows(chunks[f"{v.mission}/waypoints"], "Points3D:labels")[-1]
    pts = static_rows(chunks[f"{v.mission}/waypoints"], "Points3D:positions")[-1]
    assert labels == ["0 TAKEOFF", "1 WP · 2 LOITER"]
    np.testing.assert_allclose(pts, [[0, 0, -4], [20, 5, -4]], atol=0.01)
    assert static_rows(chunks[v.home], "Points3D:labels") == [["home 1 · 4 LAND · 5 RTL"]]  # drawn once
    # MISSION_CURRENT still points at the item itself
    _, cur = temporal_rows(chunks[f"{v.mission}/current"], "Points3D:positions")
    np.testing.assert_allclose(cur[0][0], [0, 0, -4], atol=0.01)


def test_failures_and_manual_input_marked_on_the_timeline(recording):
    _, chunks, messages = recording
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    t, texts = temporal_rows(chunks[v.events], "TextLog:text")
    _, levels = temporal_rows(chunks[v.events], "TextLog:level")
    assert [x[0] for x in texts] == [x[2] for x in _TEXTS if x[2] != "plain news"]
    assert [x[0] for x in levels] == ["INFO", "CRITICAL", "ERROR", "INFO", "WARN"]
    # each at the vehicle's time when it was sent
    stamps = [m.get("time_boot_ms") for m in messages]
    sent = []
    for _, _, text in _TEXTS:
        if text != "plain news":
            k = next(i for i, m in enumerate(messages) if m.get("text") == text)
            sent.append(max(s for s in stamps[:k] if s is not None) * 1_000_000)
    assert list(t) == sent
    # the marker series: starts at (0, 0), then a step (old value, new value) per change
    ts, rows = temporal_rows(chunks[v.group("events")], "Scalars:scalars")
    assert rows == [[0, 0], [0, 0], [0, 1], [0, 1], [1, 1], [1, 1], [2, 1], [2, 1], [1, 1], [1, 1], [1, 0]]
    assert list(ts[1::2]) == sent
    # the plain log keeps every STATUSTEXT
    _, log = temporal_rows(chunks[v.log], "TextLog:text")
    assert sum(x[0] in {y[2] for y in _TEXTS} for x in log) == len(_TEXTS)


def test_parse_event_prefixes():
    assert parse_event("plain") is None
    e = parse_event("  FAILURE: GPS off  ")
    assert (e.kind, e.begins, e.subject) == (EventKind.FAILURE, True, "gps off")
    assert parse_event("Failure: gps off cleared").subject == "gps off"
    assert not parse_event("Failure: gps off recovered.").begins
    assert parse_event("Manual: RC in control") == parse_event("Manual: RC in control")
    assert parse_event("Manual: RC in control").begins and not parse_event("manual: off").begins
    state = EventState()
    assert not state.apply(parse_event("Failure: x cleared"))  # ends nothing
    assert state.apply(parse_event("Failure: x")) and state.values() == (1.0, 0.0)
    assert not state.apply(parse_event("Failure: x"))  # already active
    assert state.apply(parse_event("Manual: on")) and state.values() == (1.0, 1.0)


def test_the_vehicles_own_failure_and_manual_texts_mark_periods():
    """What the vehicle says (amsim.autopilot.failure_reactions, amsim.autopilot.manual) opens
    and closes the periods: the failed part names the failure, the manual texts begin and end."""
    state = EventState()
    for text, values in (("Failure: rotor A failed (off): cannot hold attitude", (1.0, 0.0)),
                         ("Failure: GPS failed (off): holding altitude, landing", (2.0, 0.0)),
                         ("Failure: rotor A cleared", (1.0, 0.0)),
                         ("Manual: sticks in control", (1.0, 1.0)),
                         ("Manual: input lost: no input for 2 s, sticks centred", (1.0, 0.0)),
                         ("Manual: input regained", (1.0, 1.0)),
                         ("Failure: GPS cleared", (0.0, 1.0))):
        state.apply(parse_event(text))
        assert state.values() == values, text


def test_map_without_a_home_from_local_position_only(tmp_path: Path):
    """LOCAL_POSITION_NED alone: the map track still follows once the frame is known."""
    msgs = feed(2, 1.0, skip=("GLOBAL_POSITION_INT",))
    path = tmp_path / "lpn.rrd"
    viewer = open_viewer(ViewerOptions(save_path=path))
    log_all(viewer, msgs)
    viewer.close()
    chunks = chunks_by_entity(path)
    v = vb.vehicle_entities(lv.vehicle_prefix(2))
    _, pos = temporal_rows(chunks[f"{v.map}/position"], "GeoPoints:positions")
    lpn = [m for m in msgs if m["mavpackettype"] == "LOCAL_POSITION_NED"]
    assert pos, "no map positions"
    want = HOME.lla_from_ned(lpn[-1]["x"], lpn[-1]["y"], lpn[-1]["z"])[:2]
    np.testing.assert_allclose(pos[-1][0], want, atol=2e-6)
