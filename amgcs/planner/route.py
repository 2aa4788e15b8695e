"""A route from start to goal: the search, its legs with predictions, the alternatives, the
reasons a route is refused, and the mission that flies it."""

from __future__ import annotations

import math
from dataclasses import dataclass

from amgcs.planner import graph as gr
from amgcs.planner.costs import CRUISE_ALT_M, CostModel
from amgcs.planner.plan_file import PlannedLeg
from amsim.battery import CAPACITY_AH
from amsim.mavlink.dialect import mavlink
from amsim.mission_files import MissionItem, MissionPlan
from amsim.world import World

__all__ = ["NOMINAL_V", "Infeasible", "LegPlan", "Route", "mission_of", "plan_route", "planned_legs"]

NOMINAL_V = 11.4  # the pack's mean voltage over its discharge curve (amsim.battery)
WATER_RADIUS_M = 1.0
GROUND_RADIUS_M = 1.0
SURFACE = frozenset({"ground", "water"})


class Infeasible(ValueError):  # noqa: N818 (a verdict, not a fault)
    """No route; the message says why (battery, island, no-fly area, ceiling)."""


@dataclass(frozen=True)
class LegPlan:
    leg: gr.Leg
    time_s: float
    energy_wh: float
    battery_left_pct: float

    def to_dict(self) -> dict:
        return {"environment": self.leg.environment, "distance_m": self.leg.distance_m,
                "time_s": self.time_s, "energy_wh": self.energy_wh}


@dataclass(frozen=True)
class Route:
    legs: tuple[LegPlan, ...]
    cruise_alt_m: float = CRUISE_ALT_M  # the air legs' altitude above home

    @property
    def totals(self) -> dict:
        return {"distance_m": sum(x.leg.distance_m for x in self.legs),
                "time_s": sum(x.time_s for x in self.legs),
                "energy_wh": sum(x.energy_wh for x in self.legs)}


def capacity_wh() -> float:
    return CAPACITY_AH * NOMINAL_V


def _predict(legs: list[gr.Leg], world: World, model: CostModel) -> Route:
    out, used = [], 0.0
    for leg in legs:
        t, e = gr.leg_cost(leg, model)
        if leg.environment == "air":
            for p in (leg.points_ne[0], leg.points_ne[-1]):
                dt, de = model.hop_end(gr.surface_of(world, p))
                t, e = t + dt, e + de
        used += e
        out.append(LegPlan(leg, t, e, max(0.0, 100.0 * (1.0 - used / capacity_wh()))))
    return Route(tuple(out), model.cruise_alt_m)


def _solve(world: World, model: CostModel, start, goal, objective: str, modes: frozenset[str],
           spacing_m: float | None) -> Route | None:
    grid = gr.make_grid(world, start, goal, spacing_m, model.cruise_alt_m)
    s_cell, g_cell = grid.cell(*start), grid.cell(*goal)
    g = gr.build_graph(grid, model, modes, objective, ends=(s_cell, g_cell))
    src = (gr.surface_of(world, start), *s_cell)
    dst = (gr.surface_of(world, goal), *g_cell)
    path = gr.search(g, src, dst, objective)
    if path is None:
        return None
    legs = [gr.simplify(leg, world, grid) for leg in gr.legs_of(path, grid, model, objective, start, goal)]
    speeds = {env: gr.cruise_speed(model, env, objective) for env in ("air", "ground", "water")}
    legs = gr.recut(legs, world, speeds)
    return _predict(legs, world, model)


def _why(world: World, model: CostModel, start, goal, objective: str, modes: frozenset[str],
         spacing_m: float | None) -> str:
    """Why there is no route: what lifting one restriction would change."""
    for p, what in ((start, "start"), (goal, "goal")):
        if "air" not in modes and gr.surface_of(world, p) not in modes:
            return f"the {what} is on {gr.surface_of(world, p)}, not in --modes"
    if "air" not in modes and _solve(world, model, start, goal, objective, modes | {"air"}, spacing_m):
        return ("unreachable without flight (an island or water between): allow air "
                "(--modes)")
    bare = World(world.origin, ground_alt_m=world.ground_alt_m, grid=world.grid,
                 water_bodies=world.water_bodies)
    if world.no_fly and "air" in modes and _solve(bare, model, start, goal, objective, modes, spacing_m):
        return "a no-fly area bars every route by air"
    if "air" in modes:
        flat = World(world.origin, ground_alt_m=world.ground_alt_m, water_bodies=world.water_bodies)
        if _solve(flat, model, start, goal, objective, modes, spacing_m):
            return f"the ceiling ({model.cruise_alt_m:g} m above home) is below the terrain"
    return "no route within --modes"


def plan_route(world: World, model: CostModel, start: tuple[float, float], goal: tuple[float, float],
               objective: str = "energy", modes: frozenset[str] = frozenset({"air", "ground", "water"}),
               reserve_pct: float = 20.0, spacing_m: float | None = None,
               alts: dict[str, Route | None] | None = None) -> Route:
    """The best route by ``objective``; raises :class:`Infeasible` with the reason.

    The grid's best path, straightened, is compared with the air-only and surface-only
    routes (``alts``, from :func:`alternatives` when not given) as predicted: the grid's
    discretisation may rank a near tie the wrong way, the straightened legs do not.
    """
    route = _solve(world, model, start, goal, objective, modes, spacing_m)
    if route is None:
        raise Infeasible(_why(world, model, start, goal, objective, modes, spacing_m))
    key = "time_s" if objective == "time" else "energy_wh"
    if alts is None:
        alts = alternatives(world, model, start, goal, objective, modes, spacing_m)
    for alt in alts.values():
        if alt is not None and alt.totals[key] < route.totals[key]:
            route = alt
    usable = capacity_wh() * (1.0 - reserve_pct / 100.0)
    need = route.totals["energy_wh"]
    if need > usable:
        raise Infeasible(f"battery: the route needs {need:.1f} Wh, {usable:.1f} Wh usable above "
                         f"the {reserve_pct:g} % reserve")
    return route


def alternatives(world: World, model: CostModel, start, goal, objective: str, modes: frozenset[str],
                 spacing_m: float | None = None) -> dict[str, Route | None]:
    """The air-only and the surface-only routes (None where impossible or not allowed)."""
    out: dict[str, Route | None] = {}
    for name, only in (("air_only", frozenset({"air"})), ("surface_only", SURFACE)):
        allowed = only & modes
        out[name] = _solve(world, model, start, goal, objective, allowed, spacing_m) if allowed else None
    return out


# ---------------------------------------------------------------------------------- mission
def _at(world: World, cmd: int, p: tuple[float, float], alt: float, radius: float = 0.0) -> MissionItem:
    lat, lon, _ = world.origin.lla_from_ned(p[0], p[1], 0.0)
    return MissionItem.from_params(cmd, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                   (0.0, radius, 0.0, math.nan, round(lat, 7), round(lon, 7), alt))


def _speed(v: float) -> MissionItem:
    return MissionItem.from_params(mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_FRAME_MISSION,
                                   (1.0, v, -1.0, 0.0, 0.0, 0.0, 0.0))


def _thinned(leg: gr.Leg) -> gr.Leg:
    """Without points closer than a metre to the one before (a shore cut next to a corner);
    the last point stays."""
    pts = [leg.points_ne[0]]
    for p in leg.points_ne[1:]:
        if math.dist(p, pts[-1]) >= 1.0:
            pts.append(p)
    if len(pts) > 1 and pts[-1] != leg.points_ne[-1]:
        pts[-1] = leg.points_ne[-1]
    elif len(pts) == 1:
        pts.append(leg.points_ne[-1])
    return gr.Leg(leg.environment, tuple(pts), leg.speed_m_s)


def mission_of(route: Route, world: World) -> MissionPlan:
    """The route as ordinary items: per leg DO_CHANGE_SPEED, then for air NAV_TAKEOFF,
    waypoints at the cruise altitude and NAV_LAND; for ground and water NAV_WAYPOINTs (the
    vehicle crosses shorelines itself, NAV_SHORE = 1)."""
    items: list[MissionItem] = []
    for lp in route.legs:
        leg = _thinned(lp.leg)
        items.append(_speed(leg.speed_m_s))
        if leg.environment == "air":
            items.append(_at(world, mavlink.MAV_CMD_NAV_TAKEOFF, leg.points_ne[0], route.cruise_alt_m))
            items.extend(_at(world, mavlink.MAV_CMD_NAV_WAYPOINT, p, route.cruise_alt_m)
                         for p in leg.points_ne[1:])
            items.append(_at(world, mavlink.MAV_CMD_NAV_LAND, leg.points_ne[-1], 0.0))
        else:
            radius = WATER_RADIUS_M if leg.environment == "water" else GROUND_RADIUS_M
            items.extend(_at(world, mavlink.MAV_CMD_NAV_WAYPOINT, p, 0.0, radius)
                         for p in leg.points_ne[1:])
    o = world.origin
    return MissionPlan(items=tuple(items), planned_home=(o.lat_deg, o.lon_deg, o.alt_m))


def planned_legs(route: Route, world: World) -> tuple[PlannedLeg, ...]:
    """The route's legs for the ``.plan`` (:mod:`.plan_file`): lat/lon and height above home
    (an air leg climbs from its surface point to the cruise altitude and lands at its last)."""
    out = []
    for lp in route.legs:
        pts = [(*world.origin.lla_from_ned(n, e, 0.0)[:2], 0.0) for n, e in lp.leg.points_ne]
        if lp.leg.environment == "air":
            pts = [pts[0], *((a, b, route.cruise_alt_m) for a, b, _ in pts), pts[-1]]
        out.append(PlannedLeg(lp.leg.environment, tuple(pts), lp.leg.distance_m, lp.time_s, lp.energy_wh,
                              lp.battery_left_pct, lp.leg.speed_m_s))
    return tuple(out)
