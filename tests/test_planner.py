"""amgcs plan (issue 15, DESIGN §12): the search against exhaustive enumeration, the world's
no-fly key, the CLI's JSON and refusals, and a plan flown headless against its prediction."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import networkx as nx
import pytest
from click.testing import CliRunner

from amgcs.cli import main
from amgcs.planner import graph as gr
from amgcs.planner.costs import cost_model
from amgcs.planner.route import Infeasible, mission_of, plan_route
from amsim.api import Params, Simulation
from amsim.geo import Home
from amsim.world import WorldError, default_world, load_world

ROOT = Path(__file__).resolve().parents[1]
LAKE_EAST = "47.3977420,8.5469187"  # the default world's lake, east end


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One measured cost cache for the module (the runs take ~20 s once)."""
    mp = pytest.MonkeyPatch()
    mp.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("cache")))
    yield
    mp.undo()


def test_dijkstra_equals_exhaustive_search_on_small_graphs():
    for seed in range(20):
        g = nx.gnp_random_graph(7, 0.5, seed=seed, directed=True)
        for a, b in g.edges:
            g.edges[a, b]["energy"] = ((a * 7 + b * 3 + seed) % 11) + 0.5
        best = math.inf
        inner = [n for n in g.nodes if n not in (0, 6)]
        for k in range(len(inner) + 1):
            for mid in itertools.permutations(inner, k):
                p = (0, *mid, 6)
                if all(g.has_edge(u, v) for u, v in zip(p, p[1:], strict=False)):
                    best = min(best, gr.path_cost(g, list(p), "energy"))
        path = gr.search(g, 0, 6, "energy")
        if best == math.inf:
            assert path is None
        else:
            assert gr.path_cost(g, path, "energy") == pytest.approx(best)


def test_no_fly_key_is_read_and_queried(tmp_path):
    world = load_world(ROOT / "missions/worlds/no_fly_river.toml", Home())
    assert world.no_fly and world.in_no_fly(0.0, 60.0) is not None
    assert world.in_no_fly(0.0, 0.0) is None
    bad = tmp_path / "w.toml"
    bad.write_text('[[no_fly]]\nname = "x"\n')
    with pytest.raises(WorldError, match=r"no_fly\[0\]: needs exactly one of 'geometry'"):
        load_world(bad, Home())


def test_cli_json_shape_and_plan(cache, tmp_path):
    out = tmp_path / "r.plan"
    res = CliRunner().invoke(main, ["plan", "home", LAKE_EAST, "-o", str(out), "--json",
                                    "--objective", "time"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert set(data) == {"legs", "total", "air_only", "surface_only"}
    assert all(set(leg) == {"environment", "distance_m", "time_s", "energy_wh"} for leg in data["legs"])
    assert set(data["total"]) == {"distance_m", "time_s", "energy_wh"}
    assert data["total"]["time_s"] <= data["surface_only"]["time_s"]
    assert json.loads(out.read_text())["fileType"] == "Plan"


ISLAND = "47.3981917,8.5462563"  # hills_ponds.toml's island in the north pond
HILLS = str(ROOT / "missions/worlds/hills_ponds.toml")


@pytest.mark.parametrize(("args", "reason"), [
    (["home", "47.3978,8.5466", "--modes", "ground"], "the goal is on water, not in --modes"),
    (["home", ISLAND, "--world", HILLS, "--modes", "ground"], "unreachable without flight"),
    (["home", "47.3978,8.5466", "--battery-reserve", "99.5"], "battery: the route needs"),
    (["home", "nowhere"], "TO: expected LAT,LON or home"),
])
def test_cli_refuses_with_the_reason(cache, tmp_path, args, reason):
    res = CliRunner().invoke(main, ["plan", *args, "-o", str(tmp_path / "x.plan")])
    assert res.exit_code == 1
    assert reason in res.output and len(res.output.strip().splitlines()) == 1


def test_no_fly_river_bars_flight_over_it(cache):
    world = load_world(ROOT / "missions/worlds/no_fly_river.toml", Home())
    model = cost_model(Params(), world)
    with pytest.raises(Infeasible, match="no-fly area"):
        plan_route(world, model, (0.0, 0.0), (0.0, 120.0), "energy", frozenset({"air"}))
    route = plan_route(world, model, (0.0, 0.0), (0.0, 120.0), "energy")
    for lp in route.legs:
        if lp.leg.environment == "air":
            assert not any(world.in_no_fly(*p) for p in lp.leg.points_ne)


def test_time_plan_flown_matches_prediction(cache):
    world = default_world(Home())
    model = cost_model(Params(), world)
    route = plan_route(world, model, (0.0, 0.0), (0.0, 110.0), "time")
    sim = Simulation(world=world)
    sim.load_plan(mission_of(route, world))
    sim.arm()
    sim.start_mission()
    outcome = sim.run_mission(timeout_s=600)
    assert outcome.ok, outcome.reason
    energy = sum(leg.energy_wh for leg in outcome.legs)
    assert outcome.elapsed_s == pytest.approx(route.totals["time_s"], rel=0.15)
    assert energy == pytest.approx(route.totals["energy_wh"], rel=0.15)
