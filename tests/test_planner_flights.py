"""amgcs plan's routes flown headless against their prediction (issue 15, DESIGN §12): every
shipped world by energy and by time, the mixed route against flying round and sailing across,
and the energy-optimal flying speed. (The search and the CLI: test_planner.py; the two files
run side by side under ``make test``.)"""

from __future__ import annotations

import pytest

from amgcs.planner.costs import cost_model
from amgcs.planner.route import alternatives, mission_of, plan_route
from amsim.api import Params
from amsim.geo import Home
from amsim.params import with_values
from amsim.world import default_world
from tests.helpers.planner_worlds import WORLDS, fly, shipped_world


@pytest.mark.parametrize("objective", ["energy", "time"])
@pytest.mark.parametrize("name", sorted(WORLDS))
def test_plan_flown_matches_prediction(cache, name, objective):
    world = shipped_world(name)
    route = plan_route(world, cost_model(Params(), world), (0.0, 0.0), WORLDS[name][1], objective)
    time_s, energy_wh = fly(world, route)
    assert time_s == pytest.approx(route.totals["time_s"], rel=0.15)
    assert energy_wh == pytest.approx(route.totals["energy_wh"], rel=0.15)


def test_energy_plan_beats_air_only_and_surface_only_in_flight(cache):
    """wide_river.toml: flying most of the river, sailing the rest under the no-fly bank and
    driving on is strictly cheaper, flown, than flying round or sailing across."""
    world = shipped_world("wide_river.toml")
    model = cost_model(Params(), world)
    goal = WORLDS["wide_river.toml"][1]
    route = plan_route(world, model, (0.0, 0.0), goal, "energy")
    assert {lp.leg.environment for lp in route.legs} == {"ground", "air", "water"}
    alts = alternatives(world, model, (0.0, 0.0), goal, "energy", frozenset({"air", "ground", "water"}))
    _, mixed = fly(world, route)
    flown = {k: fly(world, r)[1] for k, r in alts.items()}
    assert mixed < 0.95 * min(flown.values()), (mixed, flown)


def test_the_energy_optimal_flying_speed_is_measured_and_asked_up_to_nav_fly_spd_max(cache):
    """Hover power dominates: energy per metre falls with speed up to the fastest measured
    (5 m/s); the default vehicle (NAV_FLY_SPD 2, NAV_FLY_SPD_MAX 5) is asked 5 m/s
    (DO_CHANGE_SPEED before its air leg), flies it and matches the prediction; one with
    NAV_FLY_SPD_MAX 2 is asked 2 m/s."""
    world = default_world(Home())
    model = cost_model(Params(), world)
    per_m = [e for _, _, e in model.air_speed_table()]
    assert per_m == sorted(per_m, reverse=True) and model.energy_optimal_fly_speed() == 5.0
    assert max(model.speeds("air")) == 5.0
    slow = with_values(Params(), {"NAV_FLY_SPD_MAX": 2.0})
    assert max(cost_model(slow, world).speeds("air")) == 2.0
    # across the lake flying and driving are a near tie (docs/planner.md): the flight is asked
    route = plan_route(world, model, (0.0, 0.0), (0.0, 110.0), "energy", modes=frozenset({"air"}))
    assert [(lp.leg.environment, lp.leg.speed_m_s) for lp in route.legs] == [("air", 5.0)]
    speeds = [it.param2 for it in mission_of(route, world).items if it.command == 178]
    assert speeds == [5.0]
    time_s, energy_wh = fly(world, route, Params())
    assert time_s == pytest.approx(route.totals["time_s"], rel=0.15)
    assert energy_wh == pytest.approx(route.totals["energy_wh"], rel=0.15)
