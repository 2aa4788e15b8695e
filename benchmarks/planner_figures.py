"""docs/planner.md's figures: planning time on a 1 km x 1 km flat world (CPU and wall, with
the load average), the flying speed table (Wh/m against speed), every shipped world and
objective planned, flown headless by amsim.api.Simulation, predicted against measured, the
alternatives flown (the paper's parameters: air legs ask up to NAV_FLY_SPD_MAX, 5 m/s, the
energy-optimal speed); the same for a vehicle whose NAV_FLY_SPD_MAX is 2 m/s (as the planner
asked before DO_CHANGE_SPEED could raise the speed).

    .venv/bin/python benchmarks/planner_figures.py [--quick | --default-only]

``--quick``: the planning time and the speed table only (no flights); ``--default-only``: the
flights of the paper's parameters only.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

from amgcs.planner import graph as gr
from amgcs.planner.costs import cost_model, run_shore
from amgcs.planner.route import alternatives, mission_of, plan_route
from amsim.api import Params, Simulation
from amsim.geo import Home
from amsim.params import with_values
from amsim.world import World, default_world, load_world

ROOT = Path(__file__).resolve().parents[1]
ROUTES = {"default": (0.0, 110.0), "breezy_lake.toml": (0.0, 110.0),
          "hills_ponds.toml": (50.0, 50.0), "no_fly_river.toml": (0.0, 120.0),
          "wide_river.toml": (0.0, 160.0)}
ALL = frozenset({"air", "ground", "water"})
REPEATS = 5


def fly(world, route, params):
    sim = Simulation(params, world=world)
    sim.load_plan(mission_of(route, world))
    sim.arm()
    sim.start_mission()
    o = sim.run_mission(timeout_s=900)
    return o.result.name, o.elapsed_s, sum(leg.energy_wh for leg in o.legs)


def _timed(fn) -> tuple[float, float]:
    c0, w0 = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - c0, time.perf_counter() - w0


def planning_time(params: Params) -> None:
    flat = World(Home())
    model = cost_model(params, flat)
    start, goal = (0.0, 0.0), (707.0, 707.0)  # 1 km apart: the grid spans 1.5 km with its margin
    grid = gr.make_grid(flat, start, goal)
    g = gr.build_graph(grid, model, ALL, "energy")
    print(f"grid {grid.shape[0]} x {grid.shape[1]} cells at {grid.spacing_m:g} m, {g.edges.src.size} edges")
    for label, fn in (
            ("one search (all environments)",
             lambda: plan_route(flat, model, start, goal, "energy", alts={})),
            ("with the air-only and surface-only alternatives (as amgcs plan)",
             lambda: plan_route(flat, model, start, goal, "energy"))):
        cpu, wall = zip(*(_timed(fn) for _ in range(REPEATS)), strict=True)
        load = os.getloadavg()[0]
        print(f"plan 1 km x 1 km, {label}: CPU median {statistics.median(cpu):.2f} s "
              f"(min {min(cpu):.2f}), wall median {statistics.median(wall):.2f} s, "
              f"load average {load:.1f}")


def speed_table(params: Params) -> None:
    model = cost_model(params, World(Home()))
    print("| flying speed m/s | time s/m | energy Wh/m | waypoint adds s / Wh |")
    print("|---|---|---|---|")
    for v, t, e in model.air_speed_table():
        wt, we = model.air_waypoint[v]
        print(f"| {v:g} | {t:.3f} | {e:.4f} | {wt:.2f} / {we:.3f} |")
    for env in ("ground", "water"):
        for v in sorted(model.runs[env]):
            t, e = model.per_metre(env, v, 0.0)
            print(f"| {env} {v:g} | {t:.3f} | {e:.4f} | |")
    print(f"energy-optimal flying speed: {model.energy_optimal_fly_speed():g} m/s; air fixed at 2 m/s "
          f"{model.fixed('air', 2.0)}, at 5 m/s {model.fixed('air', 5.0)}")
    shore_s, shore_wh = run_shore(params, model.weather, model)
    print(f"shore pair (enter + beach) beyond its metres: {shore_s:.2f} s, {shore_wh:.3f} Wh")


def flights(params: Params, label: str) -> None:
    home = Home()
    print(f"\n{label}")
    print("| world | objective | legs | predicted s / Wh | flown s / Wh | error s / Wh "
          "| air-only flown s / Wh | surface-only flown s / Wh |")
    print("|---|---|---|---|---|---|---|---|")
    for name, goal in ROUTES.items():
        world = (default_world(home) if name == "default"
                 else load_world(ROOT / "missions/worlds" / name, home))
        m = cost_model(params, world)
        for objective in ("energy", "time"):
            r = plan_route(world, m, (0.0, 0.0), goal, objective)
            res, ts, ew = fly(world, r, params)
            cells = []
            for alt in alternatives(world, m, (0.0, 0.0), goal, objective, ALL).values():
                if alt is None:
                    cells.append("—")
                    continue
                res, alt_s, alt_wh = fly(world, alt, params)
                cells.append(f"{alt_s:.1f} / {alt_wh:.2f}" + ("" if res == "COMPLETE" else f" {res}"))
            legs = "-".join(lp.leg.environment for lp in r.legs) + ("" if res == "COMPLETE" else f" {res}")
            t = r.totals
            err = (f"{100 * (ts / t['time_s'] - 1):+.1f} % / {100 * (ew / t['energy_wh'] - 1):+.1f} %")
            print(f"| {name} | {objective} | {legs} | {t['time_s']:.1f} / {t['energy_wh']:.2f} | "
                  f"{ts:.1f} / {ew:.2f} | {err} | {cells[0]} | {cells[1]} |", flush=True)


def main() -> None:
    params = Params()
    planning_time(params)
    speed_table(params)
    if "--quick" in sys.argv[1:]:
        return
    flights(params, "the paper's parameters (NAV_FLY_SPD_MAX 5 m/s: air legs ask up to 5 m/s)")
    if "--default-only" not in sys.argv[1:]:
        flights(with_values(params, {"NAV_FLY_SPD_MAX": 2.0}), "NAV_FLY_SPD_MAX 2 m/s (as before)")


if __name__ == "__main__":
    main()
