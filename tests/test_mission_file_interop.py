"""Our mission files read by others: pymavlink's (MAVProxy's) WPL loader and MAVSDK's
plan import (amsim.mission_files)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from amsim import mission_files as mf
from amsim.mavlink.dialect import mavlink
from amsim.mission_files import (
    MissionItem,
    MissionPlan,
)
from tests.helpers.mission_samples import MISSIONS_DIR, SHIPPED, f32, rich_plan, same_float
from tests.helpers.sitl import need_external


def int_e7(value: float) -> int:
    """MAVSDK's degE7 conversion: round half away from zero."""
    scaled = value * 1e7
    return int(math.copysign(math.floor(abs(scaled) + 0.5), scaled))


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
