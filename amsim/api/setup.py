"""What a :class:`~amsim.api.Simulation` is made of, from what a person gives: parameters
(a :class:`~amsim.params.Params`, a TOML file or overrides by MAVLink name), home (a
:class:`~amsim.geo.Home` or latitude, longitude, altitude), a world (a
:class:`~amsim.world.World` or a world file) for a seed, and a mission plan (a ``.plan`` or
WPL file, or a :class:`~amsim.mission_files.MissionPlan`) checked as the vehicle checks an
upload. Every problem is a :class:`~amsim.api.SimulationError` naming what is wrong.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from amsim import mission_files
from amsim.api.types import SimulationError
from amsim.geo import Home
from amsim.mavlink.dialect import enum_name, mavlink
from amsim.mavlink.mission_items import MissionItem, validate_items
from amsim.params import Params, ParamsError, load_toml, with_values
from amsim.world import World, WorldError, default_world, load_world

__all__ = ["CheckedPlan", "build_world", "check_plan", "check_seed", "finite", "resolve_home",
           "resolve_params"]

ParamsSource = Params | str | Path | Mapping[str, float] | None
WorldSource = World | str | Path | None
HomeSource = Home | Sequence[float] | None
PlanSource = mission_files.MissionPlan | str | Path


def resolve_params(params: ParamsSource) -> Params:
    """The parameters: the paper's (None), ``params`` itself, a TOML file's (``--params``
    format, over the paper's) or the paper's with MAVLink-named overrides (``{"NAV_SPEED":
    1.5}``), each value checked against its range as PARAM_SET checks it."""
    try:
        if params is None:
            return Params()
        if isinstance(params, Params):
            return params
        if isinstance(params, str | Path):
            return load_toml(params)
        if isinstance(params, Mapping):
            return with_values(Params(), dict(params))
    except ParamsError as exc:
        raise SimulationError(f"parameters: {exc}") from None
    raise SimulationError(f"parameters: expected Params, a TOML path or a mapping of names to "
                          f"values, got {type(params).__name__}")


def resolve_home(home: HomeSource, world: WorldSource = None) -> Home:
    """Home: ``home`` itself, ``(lat_deg, lon_deg, alt_m[, heading_deg])``, or (None) the
    given world's origin, else the default home (Zurich, as PX4's SITL)."""
    if home is None:
        return world.origin if isinstance(world, World) else Home()
    if isinstance(home, Home):
        values = (home.lat_deg, home.lon_deg, home.alt_m, home.heading_deg)
    else:
        try:
            values = tuple(float(v) for v in home)
        except (TypeError, ValueError):
            raise SimulationError(
                f"home: expected Home or (lat, lon, alt[, heading]), got {home!r}") from None
        if len(values) not in (3, 4):
            raise SimulationError(f"home: expected (lat, lon, alt[, heading]), got {len(values)} values")
    text = ",".join(repr(v) for v in (*values, 0.0)[:4])
    try:
        return Home.parse(text)  # the checks of --home
    except ValueError as exc:
        raise SimulationError(f"home: {str(exc).replace('--home ', '')}") from None


def check_seed(seed: int) -> int:
    """``seed`` if it is a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SimulationError(f"seed must be a non-negative integer, got {seed!r}")
    return seed


def build_world(world: WorldSource, home: Home, seed: int) -> World:
    """A new world for ``seed`` (its gusts and waves): the shipped default world (None), a
    world file's, or a copy of the given world (its origin must be ``home``) drawn anew
    with ``seed``. A new one each time: the disturbances added to it stay in this run."""
    try:
        if world is None:
            return default_world(home, seed)
        if isinstance(world, str | Path):
            return load_world(world, home, seed)
    except (WorldError, OSError) as exc:
        raise SimulationError(f"world: {exc}") from None
    if not isinstance(world, World):
        raise SimulationError(f"world: expected World or a world file, got {type(world).__name__}")
    o = world.origin
    if (o.lat_deg, o.lon_deg, o.alt_m) != (home.lat_deg, home.lon_deg, home.alt_m):
        raise SimulationError(f"world: its origin {world.origin} is not home {home}")
    return World(world.origin, ground_alt_m=world.ground_alt_m, grid=world.grid,
                 water_bodies=world.water_bodies, wind=world.wind, current=world.current,
                 waves=world.waves, seed=seed, name=world.name, note=world.note,
                 no_fly=world.no_fly)


@dataclass(frozen=True)
class CheckedPlan:
    """A plan's three lists, each as the vehicle accepts an upload (renumbered, checked)."""

    plan: mission_files.MissionPlan
    mission: tuple[MissionItem, ...]
    fence: tuple[MissionItem, ...]
    rally: tuple[MissionItem, ...]


def _checked(items: tuple[MissionItem, ...], mission_type: int, what: str) -> tuple[MissionItem, ...]:
    result, _, reason = validate_items(items, mission_type)
    if result != mavlink.MAV_MISSION_ACCEPTED:
        name = enum_name("MAV_MISSION_RESULT", result) or str(result)
        raise SimulationError(f"{what}: {reason} ({name})", reason=reason)
    return items


def check_plan(plan: PlanSource) -> CheckedPlan:
    """Read (a path: ``.plan`` or WPL by extension) and check a plan: mission, fence and
    rally points as the vehicle checks an upload (``validate_items``). The plan's planned
    home is not used: home is the simulation's."""
    if isinstance(plan, str | Path):
        try:
            plan = mission_files.load(plan)
        except mission_files.MissionFileError as exc:
            raise SimulationError(f"plan: {exc}") from None
    if not isinstance(plan, mission_files.MissionPlan):
        raise SimulationError(f"plan: expected a path or MissionPlan, got {type(plan).__name__}")
    return CheckedPlan(
        plan,
        _checked(plan.items, mavlink.MAV_MISSION_TYPE_MISSION, "mission"),
        _checked(plan.fence_mission_items(), mavlink.MAV_MISSION_TYPE_FENCE, "fence"),
        _checked(plan.rally_mission_items(), mavlink.MAV_MISSION_TYPE_RALLY, "rally points"))


def finite(value: float, what: str) -> float:
    """``value`` as a float if it is a finite number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SimulationError(f"{what}: {value!r} is not a number") from None
    if not math.isfinite(v):
        raise SimulationError(f"{what}: {v} is not finite")
    return v
