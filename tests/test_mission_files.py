"""Mission files: QGC .plan and QGC WPL 110 readers/writers (amsim.mission_files): round trips,
the shipped missions, items in words. Errors: test_mission_file_errors.py; pymavlink,
MAVProxy and MAVSDK reading our files: test_mission_file_interop.py."""

from __future__ import annotations

import dataclasses
import json
import math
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
    MissionItem,
    MissionPlan,
)
from tests.helpers.mission_samples import MISSIONS_DIR, NAN, SHIPPED, item_of, rich_plan


def to_ned(lat_deg: float, lon_deg: float) -> tuple[float, float]:
    return Home().ned_from_lla(lat_deg, lon_deg, DEFAULT_HOME[2])[:2]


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
        (item_of(178, 2, (1, -2.0, -1, 0, 0, 0, 0)), "Change speed: default"),
        (item_of(178, 2, (2, 0.8, -1, 0, 0, 0, 0)), "Change climb speed to 0.8 m/s"),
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
