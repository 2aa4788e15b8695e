"""The shipped worlds the planner tests plan across, and a plan flown headless."""

from __future__ import annotations

from amgcs.planner.route import Route, mission_of
from amsim.api import Params, Simulation
from amsim.geo import Home
from amsim.world import World, default_world, load_world
from tests.helpers.sitl import ROOT

#: every shipped world with a short route across it (north, east m from home)
WORLDS = {
    "default": (None, (0.0, 110.0)),  # across the lake
    "breezy_lake.toml": ("breezy_lake.toml", (0.0, 110.0)),  # the same in wind and current
    "hills_ponds.toml": ("hills_ponds.toml", (50.0, 50.0)),  # onto the pond's island
    "no_fly_river.toml": ("no_fly_river.toml", (0.0, 120.0)),  # over a river that is barred
    "wide_river.toml": ("wide_river.toml", (0.0, 160.0)),  # where mixing wins
}


def shipped_world(name: str) -> World:
    """The world of :data:`WORLDS` ``name`` at the default home."""
    file, _ = WORLDS[name]
    return default_world(Home()) if file is None else load_world(ROOT / "missions/worlds" / file, Home())


def fly(world: World, route: Route, params: Params | None = None) -> tuple[float, float]:
    """``route`` flown headless in ``world``: (elapsed s, energy Wh)."""
    sim = Simulation(params, world=world)
    sim.load_plan(mission_of(route, world))
    sim.arm()
    sim.start_mission()
    outcome = sim.run_mission(timeout_s=900)
    assert outcome.ok, (outcome.result, outcome.reason)
    return outcome.elapsed_s, sum(leg.energy_wh for leg in outcome.legs)
