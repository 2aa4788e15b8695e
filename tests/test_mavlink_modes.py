"""Modes: encodings, DO_SET_MODE forms, standard-mode messages, MAVProxy map."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from amsim.mavlink.dialect import mavlink, roundtrip
from amsim.mavlink.modes import (
    Mode,
    available_modes_messages,
    available_modes_monitor_message,
    current_mode_message,
    install_mavproxy_mode_map,
    mavproxy_mode_map,
    shipped_mode_map_path,
)

M = mavlink

TABLE = {
    "FLY": (3, 0, 1),
    "TAKEOFF": (4, 2, 8),
    "HOLD": (4, 3, 0),
    "AUTO": (4, 4, 6),
    "RTL": (4, 5, 5),
    "LAND": (4, 6, 7),
    "DRIVE": (16, 0, 0),
    "SAIL": (17, 0, 0),
}


def test_design_table():
    assert [m.name for m in Mode] == list(TABLE)
    for mode in Mode:
        main, sub, std = TABLE[mode.name]
        assert (mode.main, mode.sub, mode.standard_mode) == (main, sub, std)
        assert mode.custom_mode == main << 16 | sub << 24
        assert mode.display_name == mode.name


@pytest.mark.parametrize("mode", list(Mode))
def test_round_trips(mode):
    assert Mode.from_custom_mode(mode.custom_mode) is mode
    assert Mode.from_do_set_mode(mode.main, mode.sub) is mode
    # pymavlink / MAVProxy: whole custom_mode in param2, through a float32 COMMAND_LONG
    cmd = roundtrip(
        M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, mode.custom_mode, 0, 0, 0, 0, 0)
    )
    assert Mode.from_do_set_mode(cmd.param2, cmd.param3) is mode
    if mode.standard_mode:
        assert Mode.from_standard_mode(mode.standard_mode) is mode
    assert Mode.from_name(mode.name.lower()) is mode


def test_mavsdk_start_mission_form_and_unknowns():
    assert Mode.from_do_set_mode(4, 4) is Mode.AUTO  # MAVSDK mission_raw.start_mission()
    assert Mode.from_do_set_mode(16, float("nan")) is Mode.DRIVE
    assert Mode.from_do_set_mode(4, 0) is None
    assert Mode.from_do_set_mode(99, 0) is None
    assert Mode.from_do_set_mode(float("nan"), 0) is None
    assert Mode.from_do_set_mode(3.5, 0) is None
    assert Mode.from_custom_mode(0) is None
    assert Mode.from_standard_mode(0) is None
    assert Mode.from_standard_mode(2) is None  # ORBIT: not offered


def test_available_modes_messages():
    msgs = [roundtrip(m, 1, 1) for m in available_modes_messages()]
    assert [m.get_type() for m in msgs] == ["AVAILABLE_MODES"] * 8
    assert [m.mode_index for m in msgs] == list(range(1, 9))
    assert {m.number_modes for m in msgs} == {8}
    assert [m.mode_name for m in msgs] == list(TABLE)
    assert [m.custom_mode for m in msgs] == [mode.custom_mode for mode in Mode]
    assert [m.standard_mode for m in msgs] == [v[2] for v in TABLE.values()]
    (one,) = available_modes_messages(5)
    assert roundtrip(one).mode_name == "RTL"
    assert available_modes_messages(9) == []


def test_current_mode_and_monitor():
    m = roundtrip(current_mode_message(Mode.DRIVE, intended=Mode.SAIL))
    assert (m.standard_mode, m.custom_mode, m.intended_custom_mode) == (
        0,
        Mode.DRIVE.custom_mode,
        Mode.SAIL.custom_mode,
    )
    m = roundtrip(current_mode_message(Mode.AUTO))
    assert m.standard_mode == M.MAV_STANDARD_MODE_MISSION
    assert m.intended_custom_mode == Mode.AUTO.custom_mode
    assert roundtrip(available_modes_monitor_message(257)).seq == 1


def test_shipped_map_matches_enum():
    shipped = json.loads(shipped_mode_map_path().read_text())
    assert shipped == mavproxy_mode_map()
    assert set(shipped) == {"2", "10", "11"}
    assert all(len(v) == 8 for v in shipped.values())


def test_install_merges_existing_file(tmp_path):
    path = tmp_path / ".pymavlink" / "custom_mode_map.json"
    path.parent.mkdir()
    path.write_text(json.dumps({"1": {"0": "MANUAL"}, "2": {"7": "OTHER"}}))
    assert install_mavproxy_mode_map(tmp_path) == path
    data = json.loads(path.read_text())
    assert data["1"] == {"0": "MANUAL"}
    assert data["2"]["7"] == "OTHER" and data["2"][str(Mode.FLY.custom_mode)] == "FLY"
    assert data["11"][str(Mode.SAIL.custom_mode)] == "SAIL"


def test_install_refuses_broken_file(tmp_path):
    path = tmp_path / ".pymavlink" / "custom_mode_map.json"
    path.parent.mkdir()
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        install_mavproxy_mode_map(tmp_path)
    assert path.read_text() == "{not json"


def test_pymavlink_reads_installed_map(tmp_path):
    """pymavlink's mavutil names our modes from the installed file (read at import)."""
    install_mavproxy_mode_map(tmp_path)
    code = (
        "from pymavlink import mavutil\n"
        "from pymavlink.dialects.v20 import common as m\n"
        "for t in (2, 10, 11):\n"
        f"    hb = m.MAVLink_heartbeat_message(t, 0, 1, {Mode.AUTO.custom_mode}, 0, 3)\n"
        "    print(mavutil.mode_string_v10(hb), mavutil.mode_mapping_byname(t)['SAIL'])\n"
    )
    env = {**os.environ, "HOME": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, timeout=60
    ).stdout.split()
    assert out == ["AUTO", str(Mode.SAIL.custom_mode)] * 3
    assert Path(tmp_path, ".pymavlink", "custom_mode_map.json").exists()
