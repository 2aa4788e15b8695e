"""docs/planner.md's figures: every shipped world and objective planned, flown headless by
amsim.api.Simulation, predicted against measured; the alternatives flown; planning time on
a 1 km x 1 km flat world.

    .venv/bin/python benchmarks/planner_figures.py
"""

from __future__ import annotations

import time
from pathlib import Path

from amgcs.planner.costs import cost_model, run_shore
from amgcs.planner.route import alternatives, mission_of, plan_route
from amsim.api import Params, Simulation
from amsim.geo import Home
from amsim.world import World, default_world, load_world

ROOT = Path(__file__).resolve().parents[1]
ROUTES = {"default": (0.0, 110.0), "breezy_lake.toml": (0.0, 110.0),
          "hills_ponds.toml": (50.0, 50.0), "no_fly_river.toml": (0.0, 120.0),
          "wide_river.toml": (0.0, 160.0)}
ALL = frozenset({"air", "ground", "water"})


def fly(world, route):
    sim = Simulation(world=world)
    sim.load_plan(mission_of(route, world))
    sim.arm()
    sim.start_mission()
    o = sim.run_mission(timeout_s=900)
    return o.result.name, o.elapsed_s, sum(leg.energy_wh for leg in o.legs)


def main() -> None:
    home, params = Home(), Params()
    flat = World(home)
    model = cost_model(params, flat)
    t0 = time.perf_counter()
    plan_route(flat, model, (0.0, 0.0), (707.0, 707.0), "energy")
    print(f"plan 1 km x 1 km (flat, 10 m cells): {time.perf_counter() - t0:.2f} s wall")
    shore_s, shore_wh = run_shore(params, model.weather, model)
    print(f"shore pair (enter + beach) beyond its metres: {shore_s:.2f} s, {shore_wh:.3f} Wh")
    print("| world | objective | legs | predicted s / Wh | flown s / Wh | air-only flown s / Wh "
          "| surface-only flown s / Wh |")
    print("|---|---|---|---|---|---|---|")
    for name, goal in ROUTES.items():
        world = (default_world(home) if name == "default"
                 else load_world(ROOT / "missions/worlds" / name, home))
        m = cost_model(params, world)
        for objective in ("energy", "time"):
            r = plan_route(world, m, (0.0, 0.0), goal, objective)
            _, ts, ew = fly(world, r)
            cells = []
            for alt in alternatives(world, m, (0.0, 0.0), goal, objective, ALL).values():
                if alt is None:
                    cells.append("—")
                    continue
                _, alt_s, alt_wh = fly(world, alt)
                cells.append(f"{alt_s:.1f} / {alt_wh:.2f}")
            legs = "-".join(lp.leg.environment for lp in r.legs)
            t = r.totals
            print(f"| {name} | {objective} | {legs} | {t['time_s']:.1f} / {t['energy_wh']:.2f} | "
                  f"{ts:.1f} / {ew:.2f} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
