"""``amgcs mission`` and ``amgcs fly`` against real ``amsim run`` processes, as a user runs
them (a subprocess). (The ``ground`` and ``fresh`` vehicles: conftest.py.)"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from collections.abc import Iterator

import pytest

from amgcs.link import iter_tlog
from amsim.mission_files import load
from tests.helpers.amgcs_cli import amgcs, fails, ok
from tests.helpers.sitl import ROOT, SitlProcess, start_sitl, stop_sitl

PLAN = ROOT / "missions" / "ground_hop.plan"
WAYPOINTS = ROOT / "missions" / "ground_hop.waypoints"


# --------------------------------------------------------------------------- missions

@pytest.mark.parametrize("source", [PLAN, WAYPOINTS])
def test_mission_upload_then_download_gives_the_same_items(ground, tmp_path, source):
    out = ok(amgcs("mission", "upload", str(source), sitl=ground))
    assert "uploaded 5 items" in out
    for name in ("back.plan", "back.waypoints"):
        target = tmp_path / name
        ok(amgcs("mission", "download", "-o", str(target), sitl=ground, tcp=True))
        original, back = load(source).items, load(target).items
        assert len(back) == len(original)
        for a, b in zip(original, back, strict=True):
            assert (a.command, a.frame, a.autocontinue) == (b.command, b.frame, b.autocontinue)
            for u, v in zip(a.params, b.params, strict=True):
                assert (math.isnan(u) and math.isnan(v)) or abs(u - v) < 1e-6
    data = json.loads(ok(amgcs("mission", "download", "--json", sitl=ground)))
    assert [i["command"] for i in data["items"]] == [22, 16, 16, 21, 16]
    assert "Take off to 3.0 m" in ok(amgcs("mission", "download", sitl=ground))


def test_plan_without_items_is_refused_and_the_mission_stays(ground, tmp_path):
    """A .plan whose mission has no "items" key validated as "0 items: OK" and its upload
    cleared the vehicle's mission."""
    ok(amgcs("mission", "upload", str(PLAN), sitl=ground))
    bad = tmp_path / "no_items.plan"
    bad.write_text(json.dumps({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
                               "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2,
                                           "cruiseSpeed": 15, "hoverSpeed": 5,
                                           "plannedHomePosition": [47.397742, 8.545594, 488]},
                               "geoFence": {"version": 2, "polygons": [], "circles": []},
                               "rallyPoints": {"version": 2, "points": []}}))
    for command in (("mission", "validate"), ("mission", "upload"), ("fly",)):
        result = amgcs(*command, str(bad), sitl=ground)
        line = fails(result)
        assert str(bad) in line and '"items"' in line, line
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert len(json.loads(ok(amgcs("mission", "download", "--json", sitl=ground)))["items"]) == 5


def test_mission_clear(ground):
    ok(amgcs("mission", "upload", str(PLAN), sitl=ground))
    assert "cleared" in ok(amgcs("mission", "clear", sitl=ground))
    assert json.loads(ok(amgcs("mission", "download", "--json", sitl=ground)))["items"] == []


def test_rejected_upload_names_the_item_and_the_reason(ground, tmp_path):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n"
                   "0\t1\t3\t22\t0\t0\t0\tnan\t47.397742\t8.545594\t3\t1\n"
                   "1\t0\t3\t82\t0\t0\t0\tnan\t47.3977959\t8.545594\t3\t1\n")
    line = fails(amgcs("mission", "upload", str(bad), sitl=ground))
    assert "rejected" in line and "item 1" in line and "UNSUPPORTED" in line


def test_validate_names_the_line_and_item(tmp_path):
    assert "5 items" in ok(amgcs("mission", "validate", str(PLAN)))
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n# comment\n"
                   "0\t1\t3\t22\t0\t0\t0\tnan\t47.397742\t8.545594\t3\t1\n\n"
                   "1\t0\t3\t82\t0\t0\t0\tnan\t47.3977959\t8.545594\t3\t1\n"
                   "2\t0\t2\t177\t7\t1\t0\t0\t0\t0\t0\t1\n")
    result = amgcs("mission", "validate", str(bad))
    line = fails(result)
    assert f"{bad}:5: seq 1: command 82 unsupported" in result.stderr
    assert f"{bad}:6: seq 2: DO_JUMP to missing item" in result.stderr
    assert "and 1 more" in line
    data = json.loads(amgcs("mission", "validate", "--json", str(bad)).stdout)
    assert data["ok"] is False and len(data["problems"]) == 2
    plan = json.loads(PLAN.read_text())
    plan["mission"]["items"][2]["frame"] = 1  # local NED: not for a waypoint of this vehicle
    bad_plan = tmp_path / "bad.plan"
    bad_plan.write_text(json.dumps(plan))
    assert "item 3 (seq 2): frame 1 unsupported" in fails(amgcs("mission", "validate", str(bad_plan)))


def test_bad_files_are_one_line_errors(tmp_path, ground):
    broken = tmp_path / "broken.waypoints"
    broken.write_text("QGC WPL 110\n0\t1\t3\t22\t0\n")
    assert f"{broken}:2: expected 12 fields" in fails(amgcs("mission", "validate", str(broken)))
    assert f"{broken}:2" in fails(amgcs("mission", "upload", str(broken), sitl=ground))
    assert "no such file" in fails(amgcs("mission", "show", str(tmp_path / "none.plan"))).lower()
    assert "unknown mission file extension" in fails(amgcs("mission", "show", str(tmp_path / "x.doc")))
    bad_json = tmp_path / "bad.plan"
    bad_json.write_text("{")
    assert str(bad_json) in fails(amgcs("fly", str(bad_json)))


def test_show_is_a_table_in_words():
    out = ok(amgcs("mission", "show", str(PLAN)))
    assert "Take off to 3.0 m" in out and "Land at" in out and "planned home" in out
    data = json.loads(ok(amgcs("mission", "show", "--json", str(WAYPOINTS))))
    assert len(data["items"]) == 5 and data["items"][0]["description"] == "Take off to 3.0 m"


# --------------------------------------------------------------------------- fly

def test_fly_ground_hop_completes_with_a_leg_summary_and_a_tlog(fresh, tmp_path):
    tlog = tmp_path / "flight.tlog"
    out = ok(amgcs("fly", str(PLAN), "--tlog", str(tlog), sitl=fresh))
    assert "mission complete" in out
    legs = [line for line in out.splitlines() if line.startswith("leg ")]
    assert any(": air (" in line for line in legs) and any(": ground (" in line for line in legs)
    table = out[out.index("environment  duration s"):]
    rows = [line.split() for line in table.splitlines()[1:]]
    envs = [r[1] for r in rows if r[0].isdigit()]
    assert "air" in envs and envs[-1] == "ground"
    total = rows[-1]
    assert total[0] == "all" and float(total[2]) > 5.0 and float(total[3]) > 0.0
    # the tlog reads back (pymavlink's format) and holds the flight
    kinds = {m.get_type() for m in iter_tlog(tlog)}
    assert {"HEARTBEAT", "GLOBAL_POSITION_INT", "MISSION_CURRENT", "STATUSTEXT"} <= kinds
    dump = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavlogdump", "--types", "HEARTBEAT",
                           str(tlog)], capture_output=True, text=True, timeout=60)
    if dump.returncode == 0:
        assert "HEARTBEAT" in dump.stdout


def test_fly_headline_mission_shows_the_vehicle_texts_whole():
    """Every environment (missions/fly_sail_drive.plan): ``fly`` echoes the vehicle's texts,
    the touchdown text (over 50 characters, sent in two STATUSTEXT chunks) whole; the end
    comes from the mission state, not from the words "Mission complete"."""
    sitl = start_sitl(speedup=50.0)
    try:
        out = ok(amgcs("fly", str(ROOT / "missions" / "fly_sail_drive.plan"), sitl=sitl))
    finally:
        stop_sitl(sitl)
    assert "mission complete" in out
    touchdown = [line for line in out.splitlines() if "Touchdown on water" in line]
    assert len(touchdown) == 1, out
    assert re.search(r"Touchdown on water at \d+\.\d\d m/s \(impact \d+\.\d\d J\), now SAIL$",
                     touchdown[0]), touchdown
    assert any(line.endswith("Shoreline: beached, driving") for line in out.splitlines())


def test_fly_json_summary_into_an_rrd(fresh, tmp_path):
    pytest.importorskip("amgcs.view")
    rrd = tmp_path / "flight.rrd"
    data = json.loads(ok(amgcs("fly", str(PLAN), "--json", "--save", str(rrd), sitl=fresh)))
    assert data["completed"] is True and data["failure"] is None
    assert [leg["environment"] for leg in data["legs"]][-1] == "ground"
    assert sum(leg["energy_wh"] for leg in data["legs"]) > 0
    assert rrd.stat().st_size > 0


def test_fly_at_full_speed_into_an_rrd_as_make_demo_does(tmp_path):
    """``amsim run --speedup 0`` outpaces the ground: messages get dropped, the flight still ends.
    A COMMAND_ACK is dropped like any datagram (about 150x real time here: the ground reads
    some 40 % of what is sent, less on a loaded machine), so the commands get the re-sends
    docs/amgcs.md advises at that speed (``--retries 20``; 7 tries lost all three in CI)."""
    pytest.importorskip("amgcs.view")
    sitl = start_sitl(speedup=0)
    try:
        rrd = tmp_path / "demo.rrd"
        out = ok(amgcs("--timeout", "30", "--retries", "20", "fly", str(PLAN), "--save", str(rrd),
                       sitl=sitl))
        assert "mission complete" in out and rrd.stat().st_size > 0
    finally:
        stop_sitl(sitl)


@pytest.fixture
def slow() -> Iterator[SitlProcess]:
    """A vehicle slow enough for a second ground station to step in during a flight."""
    s = start_sitl(speedup=2.0)
    yield s
    stop_sitl(s)


def test_fly_fails_when_the_vehicle_is_disarmed_in_flight(slow):
    fresh = slow
    url = f"udpin:127.0.0.1:{fresh.udp_port}"
    cmd = [sys.executable, "-m", "amgcs.cli", "--connect", url, "fly", str(PLAN)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            if ": air (" in line:
                break
        ok(amgcs("disarm", "--force", sitl=fresh, tcp=True))
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1 and "Traceback" not in err
    assert "disarmed" in err and "before the mission completed" in err
    assert "mission NOT complete" in out


def test_fly_fails_when_the_vehicle_times_out(fresh):
    line = fails(amgcs("fly", str(PLAN), "--timeout", "2", sitl=fresh))
    assert "not complete after 2 s" in line


def test_fly_unsupported_item_is_refused_before_connecting(tmp_path):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t3\t82\t0\t0\t0\tnan\t47.397742\t8.545594\t3\t1\n")
    assert "command 82 unsupported" in fails(amgcs("--timeout", "1", "fly", str(bad)))


