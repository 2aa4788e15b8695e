"""Mission files: QGC .plan and QGC WPL 110 readers/writers (amsim.mission_files)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from amsim import mission_files as mf
from amsim.geo import Home
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import LAT_LON_FRAMES
from amsim.mavlink.modes import Mode
from amsim.mission_files import (
    DEFAULT_HOME,
    FenceCircle,
    FencePolygon,
    MissionFileError,
    MissionItem,
    MissionPlan,
)

MISSIONS_DIR = Path(__file__).resolve().parent.parent / "missions"
SHIPPED = ("paper_fly", "paper_drive", "paper_sail", "ground_hop")
NAN = math.nan


def need_external(reason: str) -> None:
    """Skip for a missing external tool -- but fail in CI, where everything must run."""
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI is set: external tools must be present)")
    pytest.skip(reason)


def same_float(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def f32(value: float) -> float:
    """The value as a MAVLink float field (float32) holds it."""
    if math.isnan(value):
        return NAN
    return struct.unpack("<f", struct.pack("<f", value))[0]


def int_e7(value: float) -> int:
    """MAVSDK's degE7 conversion: round half away from zero."""
    scaled = value * 1e7
    return int(math.copysign(math.floor(abs(scaled) + 0.5), scaled))


def to_ned(lat_deg: float, lon_deg: float) -> tuple[float, float]:
    return Home().ned_from_lla(lat_deg, lon_deg, DEFAULT_HOME[2])[:2]


def item_of(command: int, frame: int, params, autocontinue: bool = True,
            current: bool = False) -> MissionItem:
    """An item as files hold it (the seven parameters, latitude/longitude in degrees)."""
    return MissionItem.from_params(command, frame, params, autocontinue=autocontinue, current=current)


# --- A plan using every kind of item, fence and rally ----------------------------------------


def rich_plan() -> MissionPlan:
    lat0, lon0, _ = DEFAULT_HOME
    wp_lat, wp_lon, _ = Home().lla_from_ned(2.0, 2.0, 0.0)
    items = (
        item_of(22, 3, (0, 0, 0, NAN, lat0, lon0, 5.0), True, True),
        item_of(16, 3, (0, 0.5, 0, NAN, wp_lat, wp_lon, 5.0)),
        item_of(19, 3, (10, 0, 0, NAN, wp_lat, wp_lon, 5.0)),
        item_of(178, 2, (1, 1.0, -1, 0, 0, 0, 0)),
        item_of(177, 2, (1, 3, 0, 0, 0, 0, 0)),
        item_of(93, 2, (5, -1, -1, -1, 0, 0, 0)),
        item_of(21, 3, (0, 0, 0, NAN, wp_lat, wp_lon, 0.0)),
        mf.set_mode_item("DRIVE"),
        item_of(16, 0, (0, 0.5, 0, NAN, lat0, lon0, 488.0), False),
        item_of(20, 2, (0, 0, 0, 0, 0, 0, 0)),
    )
    fence = (
        FencePolygon(True, ((47.3970, 8.5450), (47.3985, 8.5450), (47.3985, 8.5465))),
        FencePolygon(False, ((47.3977, 8.5455), (47.3978, 8.5455), (47.3978, 8.5456), (47.3977, 8.5456))),
        FenceCircle(True, (lat0, lon0), 150.0),
        FenceCircle(False, (47.3980, 8.5460), 5.5),
    )
    rally = (
        item_of(5100, 3, (0, 0, 0, 0, 47.3979, 8.5457, 10.0), True, True),
        item_of(5100, 3, (0, 0, 0, 0, 47.3975, 8.5452, 12.5), True, False),
    )
    return MissionPlan(items, fence, rally, DEFAULT_HOME, 1.5, 2.5)


# --- Hypothesis strategies ---------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
param = st.one_of(finite, st.just(NAN))
lat_st = st.floats(-90.0, 90.0)
lon_st = st.floats(-180.0, 180.0)
int32 = st.integers(-(2**31), 2**31 - 1)


@st.composite
def plan_items(draw, max_size: int = 12) -> tuple[MissionItem, ...]:
    count = draw(st.integers(0, max_size))
    items = []
    for index in range(count):
        command = draw(
            st.one_of(st.sampled_from([16, 17, 19, 20, 21, 22, 93, 176, 177, 178]), st.integers(0, 65535))
        )
        frame = draw(st.one_of(st.sampled_from([0, 2, 3, 5, 6, 10, 11]), st.integers(0, 255)))
        p = [draw(param) for _ in range(4)]
        if frame in LAT_LON_FRAMES:
            x = draw(st.one_of(lat_st, st.just(NAN)))
            y = draw(st.one_of(lon_st, st.just(NAN)))
        else:  # what MISSION_ITEM_INT carries: int32 (metres * 1e4 in local frames)
            scale = 1.0 if frame == mavlink.MAV_FRAME_MISSION else 1e4
            x, y = (draw(st.one_of(int32.map(lambda v, k=scale: v / k), st.just(NAN))) for _ in range(2))
        z = draw(param)
        if command == mavlink.MAV_CMD_DO_JUMP:
            p[0] = float(draw(st.integers(0, count - 1)))
        items.append(item_of(command, frame, (*p, x, y, z), draw(st.booleans()), index == 0))
    return tuple(items)


@st.composite
def fences(draw) -> tuple[mf.FenceItem, ...]:
    vertex = st.tuples(lat_st, lon_st)
    polygons = draw(
        st.lists(
            st.builds(FencePolygon, st.booleans(), st.lists(vertex, min_size=3, max_size=6).map(tuple)),
            max_size=3,
        )
    )
    circles = draw(
        st.lists(
            st.builds(FenceCircle, st.booleans(), vertex, st.floats(0.01, 1e6)),
            max_size=3,
        )
    )
    return (*polygons, *circles)


@st.composite
def plans(draw) -> MissionPlan:
    rally_points = draw(st.lists(st.tuples(lat_st, lon_st, finite), max_size=4))
    rally = tuple(
        item_of(5100, 3, (0, 0, 0, 0, lat, lon, alt), True, k == 0)
        for k, (lat, lon, alt) in enumerate(rally_points)
    )
    return MissionPlan(
        items=draw(plan_items()),
        fence=draw(fences()),
        rally=rally,
        planned_home=draw(st.tuples(lat_st, lon_st, finite)),
        cruise_speed_m_s=draw(st.floats(0.0, 100.0)),
        hover_speed_m_s=draw(st.floats(0.0, 100.0)),
    )


# --- Round trips ---------------------------------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(plans())
def test_plan_round_trip_preserves_everything(plan: MissionPlan) -> None:
    assert mf.parse_plan(mf.format_plan(plan)) == plan


@settings(max_examples=150, deadline=None)
@given(plan_items())
def test_wpl_round_trip_preserves_items(items: tuple[MissionItem, ...]) -> None:
    plan = MissionPlan(items=items)
    assert mf.parse_wpl(mf.format_wpl(plan)) == plan


@settings(max_examples=100, deadline=None)
@given(plans())
def test_plan_to_wpl_to_plan_preserves_items(plan: MissionPlan) -> None:
    from_plan = mf.parse_plan(mf.format_plan(plan))
    via_wpl = mf.parse_wpl(mf.format_wpl(MissionPlan(items=from_plan.items)))
    assert via_wpl.items == plan.items
    rebuilt = MissionPlan(
        via_wpl.items, plan.fence, plan.rally, plan.planned_home, plan.cruise_speed_m_s, plan.hover_speed_m_s
    )
    assert mf.parse_plan(mf.format_plan(rebuilt)) == plan


def test_plan_fence_is_the_vehicles_fence_mission() -> None:
    """The shapes go up as amsim.geofence encodes them (tests/test_vocabulary.py has the rest)."""
    plan = rich_plan()
    items = plan.fence_mission_items()
    assert [i.command for i in items] == [5001] * 3 + [5002] * 4 + [5003, 5004]
    assert [i.seq for i in items] == list(range(len(items))) and items[0].current == 1
    assert {i.mission_type for i in items} == {mavlink.MAV_MISSION_TYPE_FENCE}
    from amsim.geofence import fence_from_items

    assert fence_from_items(items) == plan.fence


def test_rich_plan_files_round_trip(tmp_path: Path) -> None:
    plan = rich_plan()
    mf.save(plan, tmp_path / "rich.plan")
    assert mf.load(tmp_path / "rich.plan") == plan
    items_only = MissionPlan(items=plan.items)
    for suffix in mf.WPL_SUFFIXES:
        mf.save(items_only, tmp_path / f"rich{suffix}")
        assert mf.load(tmp_path / f"rich{suffix}") == items_only
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["rich.plan", *(f"rich{s}" for s in mf.WPL_SUFFIXES)]
    ), "save must leave no temporary files"


def test_plan_file_is_written_as_qgc_writes_it() -> None:
    root = json.loads(mf.format_plan(rich_plan()))
    assert root["fileType"] == "Plan"
    assert root["version"] == 1
    assert root["groundStation"] == "QGroundControl"
    mission = root["mission"]
    assert mission["version"] == 2
    assert mission["firmwareType"] == 0
    assert mission["vehicleType"] == 2
    assert (mission["cruiseSpeed"], mission["hoverSpeed"]) == (1.5, 2.5)
    assert mission["plannedHomePosition"] == list(DEFAULT_HOME)
    for index, item in enumerate(mission["items"]):
        assert set(item) == {"autoContinue", "command", "doJumpId", "frame", "params", "type"}
        assert item["type"] == "SimpleItem"
        assert item["doJumpId"] == index + 1
        assert len(item["params"]) == 7
    first = mission["items"][0]
    assert first["params"][3] is None  # NaN yaw is null
    jump = next(i for i in mission["items"] if i["command"] == 177)
    assert jump["params"][0] == 2  # doJumpId of seq 1
    fence = root["geoFence"]
    assert fence["version"] == 2
    assert fence["polygons"][0] == {
        "inclusion": True,
        "polygon": [[47.397, 8.545], [47.3985, 8.545], [47.3985, 8.5465]],
        "version": 1,
    }
    assert fence["circles"][0] == {
        "circle": {"center": [DEFAULT_HOME[0], DEFAULT_HOME[1]], "radius": 150.0},
        "inclusion": True,
        "version": 1,
    }
    assert root["rallyPoints"] == {"points": [[47.3979, 8.5457, 10.0], [47.3975, 8.5452, 12.5]], "version": 2}


def test_plan_without_home_is_written_with_default_home() -> None:
    root = json.loads(mf.format_plan(MissionPlan()))
    assert root["mission"]["plannedHomePosition"] == list(DEFAULT_HOME)
    assert root["mission"]["items"] == []


def test_plan_reader_marks_first_item_current_and_maps_do_jump() -> None:
    text = json.dumps(
        {
            "fileType": "Plan",
            "version": 1,
            "groundStation": "QGroundControl",
            "mission": {
                "version": 2,
                "firmwareType": 12,
                "vehicleType": 2,
                "plannedHomePosition": [47.0, 8.0, 400],
                "items": [
                    {
                        "type": "SimpleItem",
                        "command": 22,
                        "frame": 3,
                        "autoContinue": True,
                        "doJumpId": 7,
                        "params": [0, 0, 0, None, 47.0, 8.0, 5],
                    },
                    {
                        "type": "SimpleItem",
                        "command": 16,
                        "frame": 3,
                        "autoContinue": True,
                        "doJumpId": 9,
                        "params": [0, 0, 0, None, 47.001, 8.0, 5],
                    },
                    {
                        "type": "SimpleItem",
                        "command": 177,
                        "frame": 2,
                        "autoContinue": True,
                        "doJumpId": 10,
                        "params": [9, 2, 0, 0, 0, 0, 0],
                    },
                ],
            },
        }
    )
    plan = mf.parse_plan(text, "x.plan")
    assert [i.current for i in plan.items] == [True, False, False]
    assert plan.items[2].param1 == 1.0  # doJumpId 9 is seq 1
    assert plan.fence == () and plan.rally == ()  # sections are optional on read
    assert plan.planned_home == (47.0, 8.0, 400.0)
    assert (plan.cruise_speed_m_s, plan.hover_speed_m_s) == (
        mf.DEFAULT_CRUISE_SPEED_M_S,
        mf.DEFAULT_HOVER_SPEED_M_S,
    )
    assert math.isnan(plan.items[0].param4)


def test_wpl_reader_accepts_any_whitespace_comments_crlf_and_bom(tmp_path: Path) -> None:
    text = (
        "\ufeffQGC WPL 110\r\n"
        "# a comment\r\n"
        "0 1 3 22 0 0 0 nan 47.397742 8.545594 2 1\r\n"
        "\r\n"
        "1\t0  3 16 0 0.5 0 NaN   47.3977600 8.5456205 2.0 0\r\n"
    )
    path = tmp_path / "ws.waypoints"
    path.write_bytes(text.encode("utf-8"))
    plan = mf.load(path)
    assert plan.items == MissionPlan(items=(
        item_of(22, 3, (0, 0, 0, NAN, 47.397742, 8.545594, 2), True, True),
        item_of(16, 3, (0, 0.5, 0, NAN, 47.39776, 8.5456205, 2), False, False),
    )).items
    assert plan.planned_home is None


def test_wpl_writer_is_tab_separated_without_home_line() -> None:
    text = mf.format_wpl(MissionPlan(items=rich_plan().items))
    lines = text.splitlines()
    assert lines[0] == "QGC WPL 110"
    assert text.endswith("\n")
    for index, line in enumerate(lines[1:]):
        fields = line.split("\t")
        assert len(fields) == 12
        assert fields[0] == str(index)
    assert lines[1].split("\t")[3] == "22"  # line 0 is the takeoff, not a home position


# --- Shipped missions ----------------------------------------------------------------------------

# name -> [(command, frame, north_m, east_m, alt_m)] (north/east None: no position)
EXPECTED_SHIPPED = {
    "paper_fly": [(22, 3, 0.0, 0.0, 2.0), (16, 3, 2.0, 2.0, 2.0), (21, 3, 2.0, 2.0, 0.0)],
    "paper_drive": [(176, 2, None, None, 0.0), (16, 3, 8.0, 8.0, 0.0)],
    "paper_sail": [(16, 3, 5.0, 5.0, 0.0)],
    "ground_hop": [
        (22, 3, 0.0, 0.0, 3.0),
        (16, 3, 6.0, 0.0, 3.0),
        (16, 3, 6.0, 6.0, 3.0),
        (21, 3, 6.0, 6.0, 0.0),
        (16, 3, 0.0, 0.0, 0.0),
    ],
}


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_pair_loads_and_is_equal(name: str) -> None:
    plan = mf.load(MISSIONS_DIR / f"{name}.plan")
    wpl = mf.load(MISSIONS_DIR / f"{name}.waypoints")
    assert plan.items == wpl.items
    assert plan.planned_home == DEFAULT_HOME
    assert plan.fence == () and plan.rally == ()
    assert [i.current for i in plan.items] == [k == 0 for k in range(len(plan.items))]
    for line in (MISSIONS_DIR / f"{name}.waypoints").read_text().splitlines()[1:]:
        assert len(line.split("\t")) == 12, "shipped WPL must be tab-separated"


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_mission_content(name: str) -> None:
    plan = mf.load(MISSIONS_DIR / f"{name}.plan")
    expected = EXPECTED_SHIPPED[name]
    assert len(plan.items) == len(expected)
    for item, (command, frame, north_m, east_m, alt_m) in zip(plan.items, expected, strict=True):
        assert (item.command, item.frame) == (command, frame)
        assert item.z == alt_m
        assert item.autocontinue
        if north_m is not None:
            n, e = to_ned(item.lat_deg, item.lon_deg)
            assert n == pytest.approx(north_m, abs=0.02)
            assert e == pytest.approx(east_m, abs=0.02)
    if name == "paper_drive":
        assert plan.items[0] == dataclasses.replace(mf.set_mode_item("DRIVE"), current=1)
        assert plan.items[0].params[:3] == (1.0, 16.0, 0.0)
        assert mf.describe_item(plan.items[0]) == "Set mode DRIVE"


def test_missions_readme_documents_conventions() -> None:
    text = (MISSIONS_DIR / "README.md").read_text()
    for name in SHIPPED:
        assert f"{name}.plan" in text and f"{name}.waypoints" in text
    assert "seq 0" in text and "GLOBAL_RELATIVE_ALT" in text and "DO_SET_MODE" in text


# --- Errors ---------------------------------------------------------------------------------------

GOOD_LINE = "0\t1\t3\t22\t0\t0\t0\tnan\t47.397742\t8.545594\t2\t1"


def wpl(*lines: str) -> str:
    return "\n".join(("QGC WPL 110", *lines)) + "\n"


def plan_json(items: list | None = None, **top) -> str:
    root = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": 0,
            "vehicleType": 2,
            "cruiseSpeed": 1,
            "hoverSpeed": 1,
            "plannedHomePosition": [47.39, 8.54, 488],
            "items": items if items is not None else [],
        },
        "geoFence": {"version": 2, "polygons": [], "circles": []},
        "rallyPoints": {"version": 2, "points": []},
    }
    root.update(top)
    return json.dumps(root)


def simple(**changes) -> dict:
    item = {
        "type": "SimpleItem",
        "command": 16,
        "frame": 3,
        "autoContinue": True,
        "doJumpId": 1,
        "params": [0, 0, 0, None, 47.39, 8.54, 2],
    }
    item.update(changes)
    return item


SEVEN_GOOD = [GOOD_LINE.replace("0\t1", f"{k}\t0", 1) if k else GOOD_LINE for k in range(5)]

WPL_ERRORS = [
    ("", "flight.waypoints: empty file"),
    ("  \n\n", "flight.waypoints: empty file"),
    ("QGC WPL 100\n", "flight.waypoints:1: expected header 'QGC WPL 110', got 'QGC WPL 100'"),
    ('{"fileType": "Plan"}\n', "this looks like a .plan JSON file"),
    (wpl(*SEVEN_GOOD, "5\t0\t3\t16\t0\t0\t0\t0\t47.39"), "flight.waypoints:7: expected 12 fields, got 9"),
    (wpl("0 1 3 22 0 0 0 0 47.3 8.5 2 1 9"), "flight.waypoints:2: expected 12 fields, got 13"),
    (wpl("x 1 3 22 0 0 0 0 47.3 8.5 2 1"), "flight.waypoints:2: INDEX 'x' is not an integer"),
    (wpl("1 1 3 22 0 0 0 0 47.3 8.5 2 1"), "flight.waypoints:2: expected INDEX 0, got 1"),
    (wpl("0 2 3 22 0 0 0 0 47.3 8.5 2 1"), "flight.waypoints:2: CURRENT 2 out of range 0..1"),
    (wpl("0 1 3.0 22 0 0 0 0 47.3 8.5 2 1"), "flight.waypoints:2: FRAME '3.0' is not an integer"),
    (wpl("0 1 3 70000 0 0 0 0 47.3 8.5 2 1"), "flight.waypoints:2: COMMAND 70000 out of range"),
    (wpl("0 1 3 22 inf 0 0 0 47.3 8.5 2 1"), "flight.waypoints:2: P1 'inf' is not a finite number"),
    (wpl("0 1 3 22 0 0 0 0 47.3 8.5 -Infinity 1"), "flight.waypoints:2: ALT '-Infinity' is not a finite"),
    (wpl("0 1 3 22 0 0 0 0 47.3 8.5 1_000 1"), "flight.waypoints:2: ALT '1_000' is not a finite"),
    (wpl("0 1 3 22 0 0 0 0 147.3 8.5 2 1"), "flight.waypoints:2: LAT 147.3 out of range"),
    (wpl("0 1 3 22 0 0 0 0 47.3 188.5 2 1"), "flight.waypoints:2: LON 188.5 out of range"),
    (wpl("0 1 3 22 0 0 0 0 47.3 8.5 2 yes"), "flight.waypoints:2: AUTOCONTINUE 'yes' is not an integer"),
    (
        wpl(GOOD_LINE, "", "# note", "2\t0\t3\t16\t0\t0\t0\t0\t47.3\t8.5\t2\t1"),
        "flight.waypoints:5: expected INDEX 1",
    ),
]


@pytest.mark.parametrize(("text", "message"), WPL_ERRORS)
def test_wpl_errors_name_file_and_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "flight.waypoints"
    path.write_text(text)
    with pytest.raises(MissionFileError) as excinfo:
        mf.load(path)
    assert str(excinfo.value).startswith(str(tmp_path / "flight.waypoints"))
    assert message in str(excinfo.value)


PLAN_ERRORS = [
    ("", "survey.plan: empty file"),
    ("{", "survey.plan:1: invalid JSON"),
    ("QGC WPL 110\n", "this looks like a QGC WPL file"),
    ("[1, 2]", "survey.plan: the top level must be a JSON object, got an array"),
    (plan_json(fileType="Mission"), 'survey.plan: fileType is "Mission", expected "Plan"'),
    (plan_json(version=2), "survey.plan: unsupported plan version 2 (expected 1)"),
    (json.dumps({"fileType": "Plan", "version": 1}), "survey.plan: no mission section"),
    (
        json.dumps({"fileType": "Plan", "version": 1, "mission": {"version": 1, "items": []}}),
        "survey.plan: unsupported mission version 1 (expected 2)",
    ),
    (plan_json(geoFence={"version": 1, "polygons": [], "circles": []}), "unsupported geoFence version 1"),
    (plan_json(rallyPoints={"version": 1, "points": []}), "unsupported rallyPoints version 1"),
    (
        plan_json(rallyPoints={"version": 2, "points": [[1, 2]]}),
        "survey.plan: rally point 1: must be [lat, lon, alt]",
    ),
    (
        plan_json(
            geoFence={
                "version": 2,
                "polygons": [{"version": 1, "inclusion": True, "polygon": [[1, 2], [1, 3]]}],
            }
        ),
        "survey.plan: geoFence polygon 1: needs at least 3 vertices, got 2",
    ),
    (
        plan_json(
            geoFence={
                "version": 2,
                "circles": [{"version": 1, "inclusion": True, "circle": {"center": [1, 2], "radius": -5}}],
            }
        ),
        "survey.plan: geoFence circle 1: circle.radius must be > 0",
    ),
    (
        plan_json([simple(), simple(), {"type": "ComplexItem", "complexItemType": "survey", "version": 5}]),
        "survey.plan: item 3: ComplexItem 'survey' is not supported",
    ),
    (plan_json([{"type": "Waypoint"}]), 'survey.plan: item 1: unknown item type "Waypoint"'),
    (plan_json(["x"]), "survey.plan: item 1: the item must be a JSON object, got a string"),
    (plan_json([simple(params=[0, 0, 0])]), "survey.plan: item 1: params must hold 7 values, got 3"),
    (
        plan_json([simple(params=[0, "a", 0, 0, 0, 0, 0])]),
        "survey.plan: item 1: params[1] must be a number or null",
    ),
    (
        plan_json([simple(), simple(command=True)]),
        "survey.plan: item 2: command must be an integer, got true",
    ),
    (plan_json([simple(frame=3.5)]), "survey.plan: item 1: frame must be an integer, got 3.5"),
    (plan_json([simple(autoContinue="yes")]), "survey.plan: item 1: autoContinue must be true or false"),
    (
        plan_json([{k: v for k, v in simple().items() if k != "command"}]),
        "survey.plan: item 1: SimpleItem has no 'command'",
    ),
    (
        plan_json([simple(params=[0, 0, 0, 0, 95.0, 8.5, 2])]),
        "survey.plan: item 1: params[4] (latitude) 95.0 out of range",
    ),
    (
        plan_json([simple(), simple(command=177, frame=2, params=[42, 1, 0, 0, 0, 0, 0])]),
        "survey.plan: item 2: DO_JUMP to doJumpId 42, which no item has",
    ),
    (
        plan_json([simple(params=[0, 0, 0, 0, 47.3, 8.5, "BIG"])]).replace('"BIG"', "1e999"),
        "survey.plan: item 1: params[6] must be finite",
    ),
    (
        plan_json([simple(params=[0, 0, 0, 0, 47.3, 8.5, 10**400])]),
        "survey.plan: item 1: params[6] must be a number",
    ),
    (plan_json([simple()]).replace("null", "NaN"), "survey.plan: non-finite number NaN is not valid"),
    (plan_json([simple()]).replace("null", "-Infinity"), "survey.plan: non-finite number -Infinity"),
    ("[" * 100000 + "]" * 100000, "survey.plan"),
]


@pytest.mark.parametrize(("text", "message"), PLAN_ERRORS)
def test_plan_errors_name_file_and_item(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "survey.plan"
    path.write_text(text)
    with pytest.raises(MissionFileError) as excinfo:
        mf.load(path)
    assert str(excinfo.value).startswith(str(tmp_path))
    assert message in str(excinfo.value)


def test_fence_shape_version_is_optional_but_checked() -> None:
    polygon = {"inclusion": False, "polygon": [[1, 2], [1, 3], [2, 3]]}
    plan = mf.parse_plan(plan_json(geoFence={"version": 2, "polygons": [polygon]}), "f.plan")
    assert plan.fence == (FencePolygon(False, ((1.0, 2.0), (1.0, 3.0), (2.0, 3.0))),)
    bad = plan_json(geoFence={"version": 2, "polygons": [{**polygon, "version": 3}]})
    with pytest.raises(MissionFileError, match=r"f\.plan: geoFence polygon 1: unsupported polygon version 3"):
        mf.parse_plan(bad, "f.plan")


def test_file_level_errors(tmp_path: Path) -> None:
    with pytest.raises(MissionFileError, match=r"nothing\.kml: unknown mission file extension '\.kml'"):
        mf.load(tmp_path / "nothing.kml")
    with pytest.raises(MissionFileError, match=r"missing\.plan: cannot read: No such file"):
        mf.load(tmp_path / "missing.plan")
    binary = tmp_path / "binary.waypoints"
    binary.write_bytes(b"QGC WPL 110\n\xff\xfe\x00")
    with pytest.raises(MissionFileError, match=r"binary\.waypoints: not UTF-8 text"):
        mf.load(binary)
    with pytest.raises(MissionFileError, match=r"out\.plan: cannot write"):
        mf.save(MissionPlan(), tmp_path / "no-such-dir" / "out.plan")
    with pytest.raises(MissionFileError, match="unknown mission file extension"):
        mf.save(MissionPlan(), tmp_path / "out.json")


def test_save_errors(tmp_path: Path) -> None:
    with pytest.raises(MissionFileError, match=r"fenced\.waypoints: a QGC WPL file holds mission items only"):
        mf.save(rich_plan(), tmp_path / "fenced.waypoints")
    bad_param = MissionPlan(items=(item_of(16, 3, (0, 0, 0, 0, 47.0, 8.0, math.inf)),))
    with pytest.raises(MissionFileError, match=r"inf\.plan: item 1: params\[6\] is inf"):
        mf.save(bad_param, tmp_path / "inf.plan")
    with pytest.raises(MissionFileError, match=r"inf\.txt: item 0: ALT is inf"):
        mf.save(bad_param, tmp_path / "inf.txt")
    bad_jump = MissionPlan(items=(item_of(177, 2, (5, 1, 0, 0, 0, 0, 0)),))
    with pytest.raises(
        MissionFileError, match=r"jump\.plan: item 1: DO_JUMP to item 5, which does not exist"
    ):
        mf.save(bad_jump, tmp_path / "jump.plan")
    bad_rally = MissionPlan(rally=(item_of(16, 0, (0, 0, 0, 0, 47.0, 8.0, 1.0)),))
    with pytest.raises(MissionFileError, match=r"rally\.plan: rally point 1: a \.plan stores rally points"):
        mf.save(bad_rally, tmp_path / "rally.plan")
    assert list(tmp_path.iterdir()) == []


def test_item_and_shape_validation() -> None:
    with pytest.raises(ValueError, match="7 params"):
        item_of(16, 3, (0, 0, 0))
    assert item_of(16, 3, (0, 0, 0, NAN, 1, 2, 3)) == item_of(16, 3, (0, 0, 0, NAN, 1, 2, 3))
    assert item_of(16, 3, (0, 0, 0, NAN, 1, 2, 3)) != item_of(16, 3, (0, 0, 0, 0, 1, 2, 3))
    assert len({item_of(16, 3, (NAN,) * 7), item_of(16, 3, (NAN,) * 7)}) == 1
    with pytest.raises(ValueError):
        FencePolygon(True, ((1.0, 2.0), (1.0, 3.0)))
    with pytest.raises(ValueError):
        FenceCircle(True, (1.0, 2.0), 0.0)


def test_a_value_mission_item_int_cannot_carry_is_refused_with_its_place(tmp_path: Path) -> None:
    """x/y go up as MISSION_ITEM_INT's int32: a file value beyond it is refused, not cut."""
    with pytest.raises(MissionFileError, match=r"big\.plan: item 1: x = 1e\+300 does not fit"):
        mf.parse_plan(plan_json([simple(frame=2, params=[0, 0, 0, 0, 1e300, 0, 0])]), "big.plan")
    with pytest.raises(MissionFileError, match=r"big\.waypoints:2: y = 1e\+06 does not fit"):
        mf.parse_wpl(wpl("0 1 1 16 0 0 0 0 0 1000000 2 1"), "big.waypoints")  # local frame: 1e4 per m


# --- In words ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("item", "words"),
    [
        (item_of(22, 3, (0, 0, 0, NAN, 47.397742, 8.545594, 5)), "Take off to 5.0 m"),
        (
            item_of(16, 3, (0, 0.5, 0, NAN, 47.397742, 8.545594, 5)),
            "Waypoint 47.397742, 8.545594 at 5.0 m (rel), hold 0 s, accept 0.5 m",
        ),
        (
            item_of(16, 0, (2, 1, 0, NAN, 47.397742, 8.545594, 490)),
            "Waypoint 47.397742, 8.545594 at 490.0 m (AMSL), hold 2 s, accept 1 m",
        ),
        (item_of(21, 3, (0, 0, 0, NAN, 0, 0, 0)), "Land"),
        (item_of(21, 3, (0, 0, 0, NAN, 47.5, 8.5, 0)), "Land at 47.500000, 8.500000"),
        (mf.set_mode_item("DRIVE"), "Set mode DRIVE"),
        (item_of(176, 2, (1, 4, 4, 0, 0, 0, 0)), "Set mode AUTO"),
        (item_of(176, 2, (1, float(17 << 16), 0, 0, 0, 0, 0)), "Set mode SAIL"),
        (item_of(176, 2, (1, float(4 << 16 | 6 << 24), 0, 0, 0, 0, 0)), "Set mode LAND"),
        (item_of(176, 2, (1, 9, 9, 0, 0, 0, 0)), "Set mode main 9 sub 9"),
        (item_of(178, 2, (1, 1.0, -1, 0, 0, 0, 0)), "Change speed to 1.0 m/s"),
        (item_of(177, 2, (2, 3, 0, 0, 0, 0, 0)), "Jump to item 2, 3 times"),
        (item_of(177, 2, (0, 1, 0, 0, 0, 0, 0)), "Jump to item 0, 1 time"),
        (item_of(177, 2, (0, -1, 0, 0, 0, 0, 0)), "Jump to item 0, forever"),
        (item_of(19, 3, (10, 0, 0, NAN, 0, 0, 5)), "Loiter 10 s"),
        (item_of(93, 2, (5, -1, -1, -1, 0, 0, 0)), "Delay 5 s"),
        (item_of(20, 2, (0,) * 7), "Return to launch"),
        (
            item_of(5100, 3, (0, 0, 0, 0, 47.3979, 8.5457, 10)),
            "Rally point 47.397900, 8.545700 at 10.0 m (rel)",
        ),
        (
            item_of(5003, 0, (150, 0, 0, 0, 47.3979, 8.5457, 0)),
            "Fence inclusion circle 47.397900, 8.545700, radius 150 m",
        ),
        (item_of(206, 2, (1, 0, 0, 0, 0, 0, 0)), "Command 206 (frame 2; 1, 0, 0, 0, 0, 0, 0)"),
    ],
)
def test_describe_item(item: MissionItem, words: str) -> None:
    assert mf.describe_item(item) == words


@pytest.mark.parametrize("mode", list(Mode), ids=lambda m: m.name)
def test_set_mode_items_decode_to_their_mode(mode: Mode) -> None:
    item = mf.set_mode_item(mode.name.lower())
    assert item == mf.set_mode_item(mode)
    assert item.params[:3] == (1.0, float(mode.main), float(mode.sub))
    assert Mode.from_do_set_mode(item.param2, item.param3) is mode  # as the vehicle reads it
    assert mf.describe_item(item) == f"Set mode {mode.name}"
    as_custom = dataclasses.replace(item, param2=float(mode.custom_mode), param3=0.0)
    assert mf.describe_item(as_custom) == f"Set mode {mode.name}"


def test_unknown_mode_name() -> None:
    with pytest.raises(KeyError, match="unknown mode 'warp'"):
        mf.set_mode_item("warp")


# --- pymavlink / MAVProxy ------------------------------------------------------------------------


def _wpl_paths(tmp_path: Path) -> list[Path]:
    rich = tmp_path / "rich.waypoints"
    mf.save(MissionPlan(items=rich_plan().items), rich)
    return [*(MISSIONS_DIR / f"{name}.waypoints" for name in SHIPPED), rich]


def test_pymavlink_wploader_reads_our_wpl_files(tmp_path: Path) -> None:
    try:
        from pymavlink import mavwp
    except ImportError:
        need_external("pymavlink is not installed")
    for path in _wpl_paths(tmp_path):
        ours = mf.load(path).items
        loader = mavwp.MAVWPLoader()
        assert loader.load(str(path)) == len(ours), path.name
        for seq, item in enumerate(ours):
            wp = loader.wp(seq)
            assert (wp.seq, wp.frame, wp.command) == (seq, item.frame, item.command), path.name
            assert (bool(wp.current), bool(wp.autocontinue)) == (item.current, item.autocontinue)
            theirs = (wp.param1, wp.param2, wp.param3, wp.param4, wp.x, wp.y, wp.z)
            assert all(same_float(a, b) for a, b in zip(theirs, item.params, strict=True)), path.name


def test_pymavlink_written_wpl_reads_back(tmp_path: Path) -> None:
    """A file MAVProxy saves (``wp save``) loads here with the same items."""
    try:
        from pymavlink import mavwp
    except ImportError:
        need_external("pymavlink is not installed")
    source = MISSIONS_DIR / "ground_hop.waypoints"
    loader = mavwp.MAVWPLoader()
    loader.load(str(source))
    out = tmp_path / "saved.waypoints"
    loader.save(str(out))
    saved = mf.load(out).items
    ours = mf.load(source).items
    assert len(saved) == len(ours)
    for a, b in zip(saved, ours, strict=True):
        assert (a.command, a.frame, a.current, a.autocontinue) == (
            b.command,
            b.frame,
            b.current,
            b.autocontinue,
        )
        # pymavlink writes %f (6 decimals)
        assert all(same_float(x, y) or abs(x - y) < 1e-6 for x, y in zip(a.params, b.params, strict=True))


# --- MAVSDK ----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mission_raw():
    """MAVSDK's mission_raw plugin on an in-process system (no network, no vehicle).

    The ``mavsdk`` 4.x package runs the C++ core through ctypes. Its plugins need a
    System, which appears on the first HEARTBEAT: we open a ``raw://`` connection and
    hand it one HEARTBEAT from system 1 / component 1. The importers are offline.
    """
    try:
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw import MissionRaw
        from pymavlink.dialects.v20 import common as mavlink2
    except ImportError as exc:
        need_external(f"mavsdk (4.x) is not installed: {exc}")
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection("raw://")
        mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        heartbeat = mav.heartbeat_encode(
            mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_GENERIC, 1, 0, mavlink2.MAV_STATE_STANDBY
        )
        system = None
        for _ in range(5):
            sdk.pass_received_raw_bytes(heartbeat.pack(mav))
            system = sdk.first_autopilot(1.0)
            if system is not None:
                break
        if system is None:
            need_external("MAVSDK did not discover the in-process system")
        yield MissionRaw(system)
    finally:
        sdk.destroy()


def _mavsdk_expected(item: MissionItem, seq: int) -> dict:
    """What MAVSDK's importer makes of one of our items (MISSION_ITEM_INT fields)."""
    px, py = item.params[4:6]
    if item.frame == mavlink.MAV_FRAME_MISSION:
        x, y = (0 if math.isnan(v) else int(f32(v)) for v in (px, py))
    else:
        x, y = (0 if math.isnan(v) else int_e7(v) for v in (px, py))
    param1 = item.param1
    if item.command == mavlink.MAV_CMD_DO_JUMP:
        param1 += 1  # MAVSDK copies the file's param1, which is the target's doJumpId
    return {
        "seq": seq,
        "frame": item.frame,
        "command": item.command,
        "autocontinue": int(item.autocontinue),
        "params": tuple(f32(p) for p in (param1, item.param2, item.param3, item.param4, item.z)),
        "x": x,
        "y": y,
    }


def _mavsdk_got(item) -> dict:
    return {
        "seq": item.seq,
        "frame": item.frame,
        "command": item.command,
        "autocontinue": item.autocontinue,
        "params": (item.param1, item.param2, item.param3, item.param4, item.z),
        "x": item.x,
        "y": item.y,
    }


def _same_record(got: dict, expected: dict) -> bool:
    return all(
        all(same_float(a, b) for a, b in zip(got[k], expected[k], strict=True))
        if k == "params"
        else got[k] == expected[k]
        for k in expected
    )


def _plan_paths(tmp_path: Path) -> list[Path]:
    rich = tmp_path / "rich.plan"
    mf.save(rich_plan(), rich)
    return [*(MISSIONS_DIR / f"{name}.plan" for name in SHIPPED), rich]


def test_mavsdk_imports_our_plan_files(mission_raw, tmp_path: Path) -> None:
    for path in _plan_paths(tmp_path):
        plan = mf.load(path)
        data = mission_raw.import_qgroundcontrol_mission(str(path))
        assert len(data.mission_items) == len(plan.items), path.name
        for seq, (got, ours) in enumerate(zip(data.mission_items, plan.items, strict=True)):
            assert _same_record(_mavsdk_got(got), _mavsdk_expected(ours, seq)), (path.name, seq, str(got))
            assert bool(got.current) == (seq == 0)
        fence = plan.fence_mission_items()
        assert len(data.geofence_items) == len(fence), path.name
        for got, ours in zip(data.geofence_items, fence, strict=True):
            assert (got.command, got.frame, got.mission_type) == (ours.command, ours.frame, 1)
            assert (got.x, got.y) == (int_e7(ours.lat_deg), int_e7(ours.lon_deg))
            assert got.param1 == f32(ours.param1)
            assert bool(got.current) == bool(ours.current)
        assert len(data.rally_items) == len(plan.rally), path.name
        for got, ours in zip(data.rally_items, plan.rally, strict=True):
            assert (got.command, got.frame, got.mission_type) == (5100, 3, 2)
            assert (got.x, got.y, got.z) == (int_e7(ours.lat_deg), int_e7(ours.lon_deg), f32(ours.z))


def test_mavsdk_imports_our_wpl_files_keeping_line_zero(mission_raw, tmp_path: Path) -> None:
    """MAVSDK's Mission Planner importer keeps line 0 as an item for a non-ArduPilot vehicle."""
    for path in _wpl_paths(tmp_path):
        items = mf.load(path).items
        data = mission_raw.import_mission_planner_mission(str(path))
        assert len(data.mission_items) == len(items), path.name
        for seq, (got, ours) in enumerate(zip(data.mission_items, items, strict=True)):
            expected = _mavsdk_expected(ours, seq)
            if ours.command == mavlink.MAV_CMD_DO_JUMP:
                expected["params"] = (f32(ours.param1), *expected["params"][1:])  # WPL: seq as is
            assert _same_record(_mavsdk_got(got), expected), (path.name, seq, str(got))


# --- Bad input never escapes as anything but MissionFileError ------------------------------------

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=8) | st.dictionaries(st.text(max_size=8), children, max_size=6)
    ),
    max_leaves=40,
)


def _mutated_plan(draw_value, path: tuple[str, ...]) -> str:
    root = json.loads(plan_json([simple(), simple(command=177, frame=2, params=[1, 1, 0, 0, 0, 0, 0])]))
    node = root
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = draw_value
    return json.dumps(root)


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(
        [
            ("mission",),
            ("mission", "items"),
            ("mission", "plannedHomePosition"),
            ("mission", "cruiseSpeed"),
            ("geoFence",),
            ("geoFence", "polygons"),
            ("geoFence", "circles"),
            ("rallyPoints",),
            ("rallyPoints", "points"),
            ("version",),
        ]
    ),
    json_values,
)
def test_plan_reader_only_raises_mission_file_error(path: tuple[str, ...], value) -> None:
    try:
        mf.parse_plan(_mutated_plan(value, path), "fuzz.plan")
    except MissionFileError as exc:
        assert str(exc).startswith("fuzz.plan")


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet="0123456789 .\t\n-+eEnaif#QGCWPL", max_size=200))
def test_wpl_reader_only_raises_mission_file_error(body: str) -> None:
    for text in (body, f"QGC WPL 110\n{body}"):
        try:
            mf.parse_wpl(text, "fuzz.waypoints")
        except MissionFileError as exc:
            assert str(exc).startswith("fuzz.waypoints")
