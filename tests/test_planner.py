"""amgcs plan (issue 15, DESIGN §12): the search against exhaustive enumeration, the world's
no-fly key, the CLI's JSON and refusals. Plans flown headless against their prediction:
test_planner_flights.py (a file of its own, so that ``make test`` runs the two side by side)."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from click.testing import CliRunner

from amgcs.cli import main
from amgcs.planner import graph as gr
from amgcs.planner.costs import cost_model, run_shore
from amgcs.planner.route import Infeasible, plan_route
from amsim.api import Params
from amsim.geo import Home
from amsim.world import NoFlyArea, World, WorldError, load_world
from tests.helpers.planner_worlds import WORLDS, shipped_world

ROOT = Path(__file__).resolve().parents[1]
LAKE_EAST = "47.3977420,8.5469187"  # the default world's lake, east end


def _edge_graph(g: nx.DiGraph, weight: str = "energy") -> gr.EdgeGraph:
    src, dst = (np.array([e[k] for e in g.edges], dtype=int) for k in (0, 1))
    w = np.array([g.edges[e][weight] for e in g.edges], dtype=float)
    return gr.EdgeGraph(g.number_of_nodes(), src, dst, {weight: w})


def test_dijkstra_equals_exhaustive_search_on_small_graphs():
    for seed in range(20):
        g = nx.gnp_random_graph(7, 0.5, seed=seed, directed=True)
        for a, b in g.edges:
            g.edges[a, b]["energy"] = ((a * 7 + b * 3 + seed) % 11) + 0.5
        eg = _edge_graph(g)
        best = math.inf
        inner = [n for n in g.nodes if n not in (0, 6)]
        for k in range(len(inner) + 1):
            for mid in itertools.permutations(inner, k):
                p = (0, *mid, 6)
                if all(g.has_edge(u, v) for u, v in itertools.pairwise(p)):
                    best = min(best, gr.path_cost(eg, list(p), "energy"))
        path = gr.shortest_path(eg, 0, 6, "energy")
        if best == math.inf:
            assert path is None
        else:
            assert path[0] == 0 and path[-1] == 6
            assert gr.path_cost(eg, path, "energy") == pytest.approx(best)


@pytest.mark.parametrize("objective", ["energy", "time"])
def test_layered_graph_search_equals_networkx_on_a_world(cache, objective):
    """The vectorised graph searched by scipy costs what networkx's Dijkstra finds on the same
    edges (hills_ponds: ground, water, air, slopes and the island)."""
    world = shipped_world("hills_ponds.toml")
    model = cost_model(Params(), world)
    grid = gr.make_grid(world, (0.0, 0.0), (50.0, 50.0))
    g = gr.build_graph(grid, model, frozenset({"air", "ground", "water"}), objective)
    src, dst = ("ground", *grid.cell(0.0, 0.0)), ("ground", *grid.cell(50.0, 50.0))
    path = gr.search(g, src, dst, objective)
    ref = nx.DiGraph()
    w = g.edges.weights[objective]
    ref.add_weighted_edges_from(zip(g.edges.src.tolist(), g.edges.dst.tolist(), w.tolist(), strict=True))
    expect = nx.dijkstra_path_length(ref, g.index(src), g.index(dst))
    assert path[0] == src and path[-1] == dst
    assert gr.path_cost(g.edges, [g.index(n) for n in path], objective) == pytest.approx(expect)
    assert {n[0] for n in path} >= {"air"}  # the island is reached by air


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
HILLTOP = "{:.7f},{:.7f}".format(*Home().lla_from_ned(60.0, -60.0, 0.0)[:2])  # 8 m above home


@pytest.mark.parametrize(("args", "reason"), [
    (["home", "47.3978,8.5466", "--modes", "ground"], "the goal is on water, not in --modes"),
    (["home", ISLAND, "--world", HILLS, "--modes", "ground"], "unreachable without flight"),
    (["home", "47.3978,8.5466", "--battery-reserve", "99.5"], "battery: the route needs"),
    (["home", "nowhere"], "TO: expected LAT,LON or home"),
    (["home", HILLTOP, "--world", HILLS, "--modes", "air"],
     "the ceiling (3 m above home) is below the terrain"),
    (["home", LAKE_EAST, "--cruise-alt", "6"], "--cruise-alt: 6 m is above LIM_ALT_MAX (5 m)"),
])
def test_cli_refuses_with_the_reason(cache, tmp_path, args, reason):
    res = CliRunner().invoke(main, ["plan", *args, "-o", str(tmp_path / "x.plan")])
    assert res.exit_code == 1
    assert reason in res.output and len(res.output.strip().splitlines()) == 1


def _band(east_m: tuple[float, float], north_m: float) -> NoFlyArea:
    ne = np.array([[-north_m, east_m[0]], [-north_m, east_m[1]], [north_m, east_m[1]],
                   [north_m, east_m[0]], [-north_m, east_m[0]]])
    ll = np.array([Home().lla_from_ned(n, e, 0.0)[:2] for n, e in ne])
    return NoFlyArea("band", (ll,), (ne,))


def test_air_routes_keep_out_of_no_fly_areas(cache):
    world = load_world(ROOT / "missions/worlds/no_fly_river.toml", Home())
    model = cost_model(Params(), world)
    route = plan_route(world, model, (0.0, 0.0), (0.0, 120.0), "time", frozenset({"air"}))
    assert route.totals["distance_m"] > 600.0  # round the 600 m band, not over it
    for lp in route.legs:
        pts = np.asarray(lp.leg.points_ne)
        s = np.linspace(0.0, 1.0, 200)[:, None]
        for a, b in itertools.pairwise(pts):
            line = a + s * (b - a)
            assert not world.no_fly_many(line[:, 0], line[:, 1]).any()


def test_a_no_fly_band_too_long_to_fly_round_is_refused(cache):
    world = World(Home(), no_fly=(_band((40.0, 60.0), 5000.0),))
    model = cost_model(Params(), world)
    with pytest.raises(Infeasible, match="a no-fly area bars every route by air"):
        plan_route(world, model, (0.0, 0.0), (0.0, 100.0), "energy", frozenset({"air"}))
    assert plan_route(world, model, (0.0, 0.0), (0.0, 100.0), "energy").legs[0].leg.environment == "ground"


def test_every_shipped_world_has_a_route_here():
    shipped = {p.name for p in (ROOT / "missions/worlds").glob("*.toml")}
    assert shipped <= set(WORLDS)


def test_shore_crossings_cost_no_more_than_their_metres(cache):
    """Entering the water and beaching, measured: the robot carries its driving speed into
    the water, so the pair costs no more than the metres driven and sailed (the planner
    prices a shore crossing at its metres alone)."""
    model = cost_model(Params(), World(Home()))
    time_s, energy_wh = run_shore(Params(), model.weather, model)
    assert time_s < 1.0 and energy_wh < 0.1


def test_cruise_altitude_is_an_option(cache, tmp_path):
    out = tmp_path / "r.plan"
    res = CliRunner().invoke(main, ["plan", "home", LAKE_EAST, "-o", str(out), "--modes", "air",
                                    "--cruise-alt", "4"])
    assert res.exit_code == 0, res.output
    items = json.loads(out.read_text())["mission"]["items"]
    takeoff = [it for it in items if it["command"] == 22]
    assert takeoff and all(it["params"][6] == 4.0 for it in takeoff)
    assert "energy-optimal flying speed 5 m/s" in res.output and "air legs ask 5 m/s" in res.output
