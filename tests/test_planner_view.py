"""A plan in the Rerun view (issue 15): ``amgcs plan --save`` and ``amgcs fly`` of the planner's
``.plan`` draw its legs coloured by environment, read back with Rerun's own API; the legs the
planner records in the ``.plan`` keep it loadable."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from amgcs.cli import main
from amgcs.planner.plan_file import PLAN_KEY, read_legs
from amsim import viz_blueprint as vb
from amsim.geo import Home
from amsim.mission_files import load
from tests.helpers.amgcs_cli import amgcs, ok
from tests.helpers.rrd_read import chunks_by_entity, static_rows
from tests.helpers.sitl import ROOT, start_sitl, stop_sitl

WIDE = str(ROOT / "missions/worlds/wide_river.toml")
GOAL = "{:.7f},{:.7f}".format(*Home().lla_from_ned(0.0, 160.0, 0.0)[:2])  # over the wide river
LAKE_EAST = "47.3977420,8.5469187"  # the default world's lake, east end


def _rgb(packed: int) -> tuple[int, int, int]:
    """Rerun's colour (0xRRGGBBAA) as RGB."""
    r, g, b, _ = struct.pack(">I", packed)
    return r, g, b


def _plan(tmp_path: Path, *args: str) -> Path:
    out = tmp_path / "route.plan"
    res = CliRunner().invoke(main, ["plan", *args, "-o", str(out)])
    assert res.exit_code == 0, res.output
    return out


def _legs_drawn(chunks, n: int) -> list[tuple[tuple[int, int, int], tuple[int, int, int]]]:
    """Per leg the colours of its 3D strip and its map strip."""
    return [(_rgb(static_rows(chunks[f"world/plan/legs/{k}"], "LineStrips3D:colors")[-1][0]),
             _rgb(static_rows(chunks[f"map/plan/legs/{k}"], "GeoLineStrings:colors")[-1][0]))
            for k in range(1, n + 1)]


def test_plan_records_its_legs_and_stays_an_ordinary_plan(cache, tmp_path):
    path = _plan(tmp_path, "home", GOAL, "--world", WIDE)
    root = json.loads(path.read_text())
    assert root["fileType"] == "Plan" and root[PLAN_KEY]["objective"] == "energy"
    legs = read_legs(path)
    assert [x.environment for x in legs] == ["air", "water", "ground"]
    assert legs[0].points_lla[0][:2] == pytest.approx((Home().lat_deg, Home().lon_deg))
    assert legs[0].points_lla[1][2] == 3.0 and legs[0].points_lla[-1][2] == 0.0  # climbs, lands
    plan = load(path)  # amsim's reader (and so amgcs fly and the Python API) takes it whole
    assert len(plan.items) > 4
    res = CliRunner().invoke(main, ["mission", "validate", str(path)])
    assert res.exit_code == 0, res.output
    assert read_legs(ROOT / "missions" / "ground_hop.plan") == ()  # another .plan: no legs


def test_plan_save_draws_the_legs_coloured_by_environment(cache, tmp_path):
    rrd = tmp_path / "plan.rrd"
    path = _plan(tmp_path, "home", GOAL, "--world", WIDE, "--save", str(rrd))
    legs = read_legs(path)
    chunks = chunks_by_entity(rrd)
    drawn = _legs_drawn(chunks, len(legs))
    assert drawn == [(vb.ENVIRONMENT_COLORS[x.environment],) * 2 for x in legs]
    assert len({c for c, _ in drawn}) == 3  # air, ground and water all differ
    assert f"world/plan/legs/{len(legs) + 1}" not in chunks
    for k, leg in enumerate(legs, 1):
        strip = static_rows(chunks[f"map/plan/legs/{k}"], "GeoLineStrings:line_strings")[-1][0]
        assert np.allclose(strip, [p[:2] for p in leg.points_lla])
        ned = static_rows(chunks[f"world/plan/legs/{k}"], "LineStrips3D:strips")[-1][0]
        assert [-p[2] for p in ned] == pytest.approx([p[2] for p in leg.points_lla])
    table = static_rows(chunks["plan/legs"], "TextDocument:text")[-1][0]
    rows = [r for r in table.splitlines() if r.startswith("| ") and r[2].isdigit()]
    assert [r.split("|")[2].strip() for r in rows] == [x.environment for x in legs]
    assert "world/water/river" in chunks  # the world drawn under the plan


def test_fly_of_a_planned_plan_draws_its_legs(cache, tmp_path):
    """``amgcs fly route.plan --save``: the planner's legs in the flight's recording, beside
    the vehicle's own trail."""
    path = _plan(tmp_path, "home", LAKE_EAST, "--modes", "ground,air", "--objective", "time")
    legs = read_legs(path)
    sitl = start_sitl(speedup=20.0)
    try:
        rrd = tmp_path / "flight.rrd"
        out = ok(amgcs("fly", str(path), "--save", str(rrd), sitl=sitl, timeout_s=300.0))
    finally:
        stop_sitl(sitl)
    assert "mission complete" in out
    chunks = chunks_by_entity(rrd)
    assert _legs_drawn(chunks, len(legs)) == [(vb.ENVIRONMENT_COLORS[x.environment],) * 2 for x in legs]
    assert any(k.startswith("world/vehicles/1/trail/") for k in chunks)


def test_watch_with_a_plan_draws_its_legs(cache, tmp_path):
    """``amgcs watch --save FILE.rrd --plan route.plan``: the legs beside the live vehicle."""
    path = _plan(tmp_path, "home", GOAL, "--world", WIDE)
    legs = read_legs(path)
    sitl = start_sitl("--world", WIDE, speedup=20.0)
    try:
        rrd = tmp_path / "watch.rrd"
        ok(amgcs("watch", "--save", str(rrd), "--plan", str(path), "--world", WIDE, "--duration", "2",
                 sitl=sitl))
    finally:
        stop_sitl(sitl)
    chunks = chunks_by_entity(rrd)
    assert _legs_drawn(chunks, len(legs)) == [(vb.ENVIRONMENT_COLORS[x.environment],) * 2 for x in legs]
    assert "world/vehicles/1/body" in chunks
