"""The vocabulary the vehicle and the ground station share (amsim's geo, geofence,
mavlink.modes, mavlink.mission_items, mavlink.dialect): one of each, agreeing with itself
and with pymavlink."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from amsim.actuators import Environment
from amsim.geo import Home, distance_m, radii_m
from amsim.geofence import (
    FenceCircle,
    FencePolygon,
    Geofence,
    fence_from_items,
    fence_to_items,
)
from amsim.mavlink.dialect import ARM_FORCE_MAGIC, MAV_RESULT_CANCELLED, enum_name, mavlink, roundtrip
from amsim.mavlink.mission_items import LAT_LON_FRAMES, MissionItem
from amsim.mavlink.modes import (
    ENVIRONMENT_OF_MAV_TYPE,
    MAV_TYPE_OF_ENVIRONMENT,
    MAVPROXY_MAV_TYPES,
    environment_of_mav_type,
    mav_type_of_environment,
)

HOME = Home()


# --- pymavlink's enums by value ------------------------------------------------------------------


def test_enum_names_are_pymavlinks_without_their_prefix():
    assert enum_name("MAV_RESULT", mavlink.MAV_RESULT_DENIED) == "DENIED"
    assert enum_name("MAV_MISSION_RESULT", mavlink.MAV_MISSION_OPERATION_CANCELLED) == "OPERATION_CANCELLED"
    assert enum_name("MAV_MISSION_RESULT", mavlink.MAV_MISSION_INVALID_PARAM5_X) == "INVALID_PARAM5_X"
    assert enum_name("MAV_CMD", mavlink.MAV_CMD_NAV_WAYPOINT) == "NAV_WAYPOINT"
    assert enum_name("MAV_FRAME", mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT) == "GLOBAL_RELATIVE_ALT"
    assert enum_name("MAV_MISSION_TYPE", mavlink.MAV_MISSION_TYPE_ALL) == "ALL"
    assert enum_name("MISSION_STATE", mavlink.MISSION_STATE_NOT_STARTED) == "NOT_STARTED"
    # what pymavlink lacks, and what is not there at all
    assert enum_name("MAV_RESULT", MAV_RESULT_CANCELLED) == "CANCELLED"
    assert enum_name("MAV_RESULT", 200) is None
    assert enum_name("MAV_RESULT", mavlink.MAV_RESULT_ENUM_END) is None
    assert enum_name("NO_SUCH_ENUM", 1) is None
    assert ARM_FORCE_MAGIC == 21196  # ArduPilot's and PX4's, in both directions


# --- the one HEARTBEAT -> environment map --------------------------------------------------------


def test_environment_and_mav_type_both_ways():
    assert dict(MAV_TYPE_OF_ENVIRONMENT) == {"air": mavlink.MAV_TYPE_QUADROTOR,
                                             "ground": mavlink.MAV_TYPE_GROUND_ROVER,
                                             "water": mavlink.MAV_TYPE_SURFACE_BOAT}
    for env in Environment:  # the vehicle's enum, by name
        mav_type = mav_type_of_environment(env)
        assert environment_of_mav_type(mav_type) == env.name.lower()
        assert ENVIRONMENT_OF_MAV_TYPE[mav_type] == env.name.lower()
    assert environment_of_mav_type(mavlink.MAV_TYPE_GCS) is None
    assert set(MAVPROXY_MAV_TYPES) == set(ENVIRONMENT_OF_MAV_TYPE)
    with pytest.raises(KeyError):
        mav_type_of_environment("space")


# --- the one geodesy -------------------------------------------------------------------------------


def test_distance_is_homes_flat_earth():
    for n, e in ((10.0, 0.0), (0.0, 10.0), (-300.0, 400.0)):
        lat, lon, _ = HOME.lla_from_ned(n, e, 0.0)
        assert distance_m(HOME.lat_deg, HOME.lon_deg, lat, lon) == pytest.approx(math.hypot(n, e), rel=2e-4)
    # symmetric, zero at a point, and the radii are Home's
    assert distance_m(47.0, 8.0, 47.001, 8.002) == distance_m(47.001, 8.002, 47.0, 8.0)
    assert distance_m(47.0, 8.0, 47.0, 8.0) == 0.0
    assert radii_m(HOME.lat_deg) == HOME._radii()
    # WGS-84: a degree of latitude is longer at the pole than at the equator
    assert radii_m(89.0)[0] > radii_m(0.0)[0]


def test_many_points_at_once_as_one_by_one():
    rng = np.random.default_rng(1)
    ll = np.column_stack([HOME.lat_deg + rng.uniform(-0.01, 0.01, 50),
                          HOME.lon_deg + rng.uniform(-0.01, 0.01, 50)])
    one = np.array([HOME.ned_from_lla(lat, lon, HOME.alt_m)[:2] for lat, lon in ll])
    np.testing.assert_allclose(HOME.ne_from_lat_lon(ll), one, rtol=0, atol=1e-9)


# --- the one mission item type ----------------------------------------------------------------------

lat_e7 = st.integers(-900_000_000, 900_000_000)
lon_e7 = st.integers(-1_800_000_000, 1_800_000_000)
param = st.one_of(st.floats(allow_nan=False, allow_infinity=False, width=32), st.just(math.nan))


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(sorted(LAT_LON_FRAMES)), lat_e7, lon_e7, st.lists(param, min_size=5, max_size=5))
def test_item_params_round_trip_and_the_wire(frame, x, y, floats):
    p1, p2, p3, p4, z = floats
    item = MissionItem(3, frame, mavlink.MAV_CMD_NAV_WAYPOINT, 1, 0, p1, p2, p3, p4, x, y, z)
    again = MissionItem.from_params(item.command, frame, item.params, current=True, autocontinue=False, seq=3)
    assert again == item and hash(again) == hash(item)  # NaN parameters equal each other
    assert item.params[4] == item.lat_deg == x / 1e7
    assert MissionItem.from_message(roundtrip(item.to_mission_item_int())) == item


def test_item_from_params_unset_and_out_of_range():
    unset = MissionItem.from_params(mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                    (0, 0, 0, math.nan, math.nan, math.nan, 0.0))
    assert (unset.x, unset.y) == (0, 0)  # as MAVSDK's importer sends an unset position
    local = MissionItem.from_params(mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_FRAME_LOCAL_NED,
                                    (0, 0, 0, 0, 1.5, -2.25, 3.0))
    assert (local.x, local.y) == (15000, -22500) and local.params[4:6] == (1.5, -2.25)
    with pytest.raises(ValueError, match="does not fit"):
        MissionItem.from_params(mavlink.MAV_CMD_DO_JUMP, mavlink.MAV_FRAME_MISSION, (1, 1, 0, 0, 1e300, 0, 0))
    with pytest.raises(ValueError, match="7 params"):
        MissionItem.from_params(mavlink.MAV_CMD_DO_JUMP, mavlink.MAV_FRAME_MISSION, (1, 1))
    assert MissionItem(0, 2, 93, param1=math.nan) != MissionItem(0, 2, 93, param1=0.0)


# --- the one fence decoder -------------------------------------------------------------------------

vertex = st.tuples(lat_e7.map(lambda v: v / 1e7), lon_e7.map(lambda v: v / 1e7))
shapes = st.lists(
    st.one_of(st.builds(FencePolygon, st.booleans(), st.lists(vertex, min_size=3, max_size=6).map(tuple)),
              st.builds(FenceCircle, st.booleans(), vertex, st.floats(0.01, 1e6))),
    max_size=5)


@settings(max_examples=150, deadline=None)
@given(shapes)
def test_fence_items_round_trip(fence):
    items = fence_to_items(fence)
    assert fence_from_items(items) == tuple(fence)
    assert [it.seq for it in items] == list(range(len(items)))
    assert [it.current for it in items] == [int(k == 0) for k in range(len(items))]
    assert {it.mission_type for it in items} <= {mavlink.MAV_MISSION_TYPE_FENCE}


def test_fence_encoding_and_the_vehicles_shapes():
    polygon = FencePolygon(False, ((47.3980, 8.5460), (47.3981, 8.5460), (47.3981, 8.5461),
                                   (47.3980, 8.5461)))
    circle = FenceCircle(True, (HOME.lat_deg, HOME.lon_deg), 100.0)
    items = fence_to_items((polygon, circle))
    assert [i.command for i in items] == [mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION] * 4 + [
        mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION]
    assert all(i.frame == mavlink.MAV_FRAME_GLOBAL for i in items)
    assert [i.param1 for i in items] == [4.0] * 4 + [100.0]
    assert [(i.lat_deg, i.lon_deg) for i in items] == [*polygon.vertices_deg, circle.center_deg]
    # the vehicle's breach test reads the same items
    n, e, _ = HOME.ned_from_lla(47.39805, 8.54605, HOME.alt_m)
    for fence in (Geofence.from_items(items, HOME), Geofence.from_shapes((polygon, circle), HOME)):
        assert fence.breach(0.0, 0.0) == ""
        assert fence.breach(150.0, 0.0) == "outside the inclusion fence"
        assert fence.breach(n, e) == "inside an exclusion fence"
    # a return point is not a boundary
    ret = MissionItem(5, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT, x=473977420,
                      y=85455940, mission_type=mavlink.MAV_MISSION_TYPE_FENCE)
    assert fence_from_items((*items, ret)) == (polygon, circle)


def _fence_item(command, param1, x=473977420, y=85455940):
    return MissionItem(0, mavlink.MAV_FRAME_GLOBAL, command, param1=param1, x=x, y=y,
                       mission_type=mavlink.MAV_MISSION_TYPE_FENCE)


@pytest.mark.parametrize(("items", "message"), [
    ((_fence_item(5001, 3),), "polygon of 3 vertices"),
    ((_fence_item(5001, 2.5),), "not an integer >= 3"),
    ((_fence_item(16, 0),), "not a fence command"),
    ((_fence_item(5003, 0),), "radius"),
    ((_fence_item(5003, 5, x=950_000_000),), "out of range"),
])
def test_fence_from_bad_items(items, message):
    with pytest.raises(ValueError, match=message):
        fence_from_items(items)


# --- who may import what ------------------------------------------------------------------------

ALLOWED_FROM_AMSIM = {"amsim.mavlink.dialect", "amsim.mavlink.modes", "amsim.mavlink.mission_items",
                      "amsim.geofence", "amsim.geo", "amsim.mavlink.signing", "amsim.world",
                      "amsim.viz_blueprint", "amsim.params", "amsim.legs", "amsim.mission_files",
                      "amsim.api", "amsim.battery"}  # the planner's cost runs and pack size


def _allowed(name: str) -> bool:
    """A vocabulary module, or a module of the mission files package."""
    return name in ALLOWED_FROM_AMSIM or name.startswith("amsim.mission_files.")


def _imports(path):
    import ast

    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield from ((f"{node.module}.{a.name}" if node.module == "amsim" else node.module)
                        for a in node.names)


def test_amgcs_imports_only_the_shared_vocabulary_of_amsim_and_pymavlink_in_one_place():
    """docs/architecture.md: amgcs reads amsim's vocabulary modules only, and pymavlink in
    amgcs/link/mav.py only; amsim never imports amgcs."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    for path in sorted((root / "amgcs").rglob("*.py")):
        for name in _imports(path):
            if name.startswith("amsim"):
                assert _allowed(name), (path.name, name)
            if name.startswith("pymavlink"):
                assert path == root / "amgcs" / "link" / "mav.py", (path, name)
    for path in sorted((root / "amsim").rglob("*.py")):
        assert not any(name.startswith("amgcs") for name in _imports(path)), path
