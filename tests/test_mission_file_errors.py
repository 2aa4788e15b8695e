"""Mission files that are wrong: every error names the file and the line or item, and bad
input never escapes as anything but MissionFileError (amsim.mission_files)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from amsim import mission_files as mf
from amsim.mission_files import (
    FenceCircle,
    FencePolygon,
    MissionFileError,
    MissionPlan,
)
from tests.helpers.mission_samples import NAN, item_of, rich_plan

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
