"""What a metre and a transition cost, measured on the vehicle's own models.

Each figure comes from short headless runs of :class:`amsim.api.Simulation` (the same
``Vehicle`` that ``amsim run`` serves), two lengths per environment, cruise speed and heading,
fitted as ``cost(L) = fixed + per_metre * L``:

* air: a hop (NAV_TAKEOFF to the cruise altitude, NAV_WAYPOINT, NAV_LAND) from the ground,
  so ``fixed`` is a takeoff from and a landing on the ground; one more hop on water gives
  the takeoff from and landing on water;
* ground: a drive from rest, on flat ground (the battery model has no slope term);
* water: a sail from rest on a lake that covers the run.

The runs take the world's mean wind (no gusts: their mean is zero) and current; where they
matter the runs go north, east, south and west, and ``per_metre(theta) = a + b cos theta +
c sin theta + d cos 2 theta`` through the four. Results are cached per parameter set
under ``$XDG_CACHE_HOME/amsim/`` (else
``~/.cache/amsim/``), keyed by a hash of the parameters, the weather and :data:`VERSION`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from amgcs.planner.plan_file import CRUISE_ALT_M
from amsim.api import Params, Simulation
from amsim.geo import Home
from amsim.mavlink.dialect import mavlink
from amsim.mission_files import MissionItem, MissionPlan
from amsim.params import flatten
from amsim.world import CurrentConfig, WaterBody, WindConfig, World

__all__ = ["ENVIRONMENTS", "VERSION", "CostModel", "Linear", "Weather", "cache_dir", "cost_model",
           "measure"]

VERSION = 5  # bump when the runs change: the cache key includes it
ENVIRONMENTS = ("air", "ground", "water")
LENGTHS_M = {"air": (10.0, 50.0), "ground": (10.0, 30.0), "water": (5.0, 15.0)}
# air: measured up to 5 m/s, the measuring vehicle's NAV_FLY_SPD_MAX raised to the speed if need be
# (a plan asks only up to the planned vehicle's NAV_FLY_SPD_MAX, the fastest DO_CHANGE_SPEED sets)
SPEEDS_M_S = {"air": (1.0, 1.5, 2.0, 3.0, 4.0, 5.0), "ground": (1.0, 2.0), "water": (2.0,)}
WATER_RADIUS_M = 1.0  # acceptance radius on water (as the shipped missions)
SHORE_STRIP_E_M = (10.0, 30.0)  # the shore run's strip of water, east of home
SHORE_AFTER_M = 15.0  # driven on after beaching
REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
# The runs fly with the data-sheet sensors and estimator (seed 0), as the flights they predict:
# at 5 m/s a perfect-sensor run underpriced sailing and the settling at a waypoint after a fast
# leg (wide_river's mix flew +20 % over its prediction; +11 % with these).
PERFECT_SENSORS = False


@dataclass(frozen=True)
class Linear:
    """``fixed + per_m * L`` for time (s) and energy (Wh)."""

    fixed_time_s: float
    fixed_energy_wh: float
    time_s_per_m: float
    energy_wh_per_m: float


@dataclass(frozen=True)
class Weather:
    """The world's mean wind and current (what the runs take into account)."""

    wind_speed_m_s: float = 0.0
    wind_from_deg: float = 0.0
    current_speed_m_s: float = 0.0
    current_toward_deg: float = 0.0

    @classmethod
    def of(cls, world: World) -> Weather:
        return cls(world.wind.speed_m_s, world.wind.from_deg, world.current.speed_m_s,
                   world.current.toward_deg)

    def depends_on_heading(self, env: str) -> bool:
        """Whether the environment's costs depend on the heading (wind in the air; wind
        and current on water; nothing on the ground)."""
        if env == "air":
            return self.wind_speed_m_s > 0
        return env == "water" and (self.wind_speed_m_s > 0 or self.current_speed_m_s > 0)


@dataclass(frozen=True)
class CostModel:
    """Measured costs: ``runs[env][speed]`` the :class:`Linear` fits heading north, east,
    south and west (one entry where the heading does not matter), ``water_hop_fixed`` the
    air hop's fixed cost from and onto water (time s, energy Wh)."""

    weather: Weather
    runs: dict[str, dict[float, tuple[Linear, ...]]]
    water_hop_fixed: tuple[float, float]
    #: the planned vehicle's NAV_FLY_SPD_MAX (at least NAV_FLY_SPD): the fastest an air leg may
    #: ask (DO_CHANGE_SPEED sets the speed up to it)
    fly_speed_max_m_s: float = 5.0
    #: the air legs' altitude above home, the runs' too
    cruise_alt_m: float = CRUISE_ALT_M
    #: per flying speed, what a waypoint in a straight air leg adds (time s, energy Wh): the
    #: vehicle slows for each waypoint it reaches (acceptance radius NAV_WP_RADIUS)
    air_waypoint: dict[float, tuple[float, float]] = dataclasses.field(default_factory=dict)

    def speeds(self, env: str) -> tuple[float, ...]:
        """The cruise speeds a plan may ask (air: up to :attr:`fly_speed_max_m_s`)."""
        out = tuple(sorted(self.runs[env]))
        if env == "air":
            out = tuple(v for v in out if v <= self.fly_speed_max_m_s + 1e-9) or out[:1]
        return out

    def air_speed_table(self, heading_deg: float = 0.0) -> list[tuple[float, float, float]]:
        """Every measured flying speed: (speed m/s, s/m, Wh/m) on ``heading_deg``."""
        return [(v, *self.per_metre("air", v, heading_deg)) for v in sorted(self.runs["air"])]

    def energy_optimal_fly_speed(self) -> float:
        """The measured flying speed of least energy per metre (averaged over headings),
        whatever NAV_FLY_SPD_MAX allows: the slowest of those within 0.5 % of the least."""
        table = [(v, float(np.mean([self.per_metre("air", v, h)[1] for h in (0.0, 90.0, 180.0, 270.0)])))
                 for v in sorted(self.runs["air"])]
        least = min(e for _, e in table)
        return next(v for v, e in table if e <= least * 1.005)

    def per_metre(self, env: str, speed: float, heading_deg: float) -> tuple[float, float]:
        """(time s/m, energy Wh/m) at cruise ``speed`` on ``heading_deg`` (from north)."""
        lins = self.runs[env][speed]
        if len(lins) == 1:
            return lins[0].time_s_per_m, lins[0].energy_wh_per_m
        th = math.radians(heading_deg)
        out = []
        for f in ("time_s_per_m", "energy_wh_per_m"):
            n, e, s, w = (getattr(x, f) for x in lins)
            # f(theta) = a + b cos theta + c sin theta + d cos 2 theta through the four runs
            a, b, c, d = (n + e + s + w) / 4.0, (n - s) / 2.0, (e - w) / 2.0, (n + s - e - w) / 4.0
            out.append(max(1e-6, a + b * math.cos(th) + c * math.sin(th) + d * math.cos(2 * th)))
        return out[0], out[1]

    def fixed(self, env: str, speed: float) -> tuple[float, float]:
        """A leg's fixed (time s, energy Wh): for air a takeoff from and landing on ground."""
        lin = self.runs[env][speed]
        return (float(np.mean([x.fixed_time_s for x in lin])),
                float(np.mean([x.fixed_energy_wh for x in lin])))

    def hop_end(self, surface: str) -> tuple[float, float]:
        """Half an air hop's fixed cost: one takeoff from, or one landing on, ``surface``."""
        if surface == "water":
            return self.water_hop_fixed[0] / 2.0, self.water_hop_fixed[1] / 2.0
        t, e = self.fixed("air", max(self.speeds("air")))
        return t / 2.0, e / 2.0

    def to_json(self) -> dict:
        return {"weather": dataclasses.asdict(self.weather),
                "runs": {env: {str(v): [dataclasses.asdict(x) for x in lins]
                               for v, lins in by.items()} for env, by in self.runs.items()},
                "water_hop_fixed": list(self.water_hop_fixed), "fly_speed_max_m_s": self.fly_speed_max_m_s,
                "cruise_alt_m": self.cruise_alt_m,
                "air_waypoint": {str(v): list(x) for v, x in self.air_waypoint.items()}}

    @classmethod
    def from_json(cls, data: dict) -> CostModel:
        runs = {env: {float(v): tuple(Linear(**x) for x in lins) for v, lins in by.items()}
                for env, by in data["runs"].items()}
        return cls(Weather(**data["weather"]), runs, tuple(data["water_hop_fixed"]),
                   float(data["fly_speed_max_m_s"]), float(data["cruise_alt_m"]),
                   {float(v): (float(x[0]), float(x[1])) for v, x in data["air_waypoint"].items()})


# ---------------------------------------------------------------------------------- runs
def _item(sim: Simulation, cmd: int, n: float, e: float, alt: float, radius: float = 0.0) -> MissionItem:
    lat, lon, _ = sim.home.lla_from_ned(n, e, 0.0)
    return MissionItem.from_params(cmd, REL, (0.0, radius, 0.0, math.nan, lat, lon, alt))


def _speed_item(speed: float) -> MissionItem:
    return MissionItem.from_params(mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_FRAME_MISSION,
                                   (1.0, speed, -1.0, 0.0, 0.0, 0.0, 0.0))


def _world(weather: Weather, wet: bool, strip_e_m: tuple[float, float] | None = None) -> World:
    home = Home()
    bodies: tuple[WaterBody, ...] = ()
    if wet:
        r = 200.0
        e0, e1 = strip_e_m or (-r, r)
        ne = np.array([[-r, e0], [-r, e1], [r, e1], [r, e0], [-r, e0]])
        ll = np.array([home.lla_from_ned(n, e, 0.0)[:2] for n, e in ne])
        bodies = (WaterBody("measure", (ll,), home.alt_m, (ne,)),)
    return World(home, water_bodies=bodies,
                 wind=WindConfig(weather.wind_speed_m_s, weather.wind_from_deg),
                 current=CurrentConfig(weather.current_speed_m_s, weather.current_toward_deg))


def _flying_at(params: Params, speed: float) -> Params:
    """``params`` whose DO_CHANGE_SPEED may set ``speed`` (NAV_FLY_SPD_MAX at least
    ``speed``: the measuring vehicle may fly faster than the planned one may be asked)."""
    if params.nav.fly_speed_limit_m_s >= speed:
        return params
    return dataclasses.replace(params, nav=dataclasses.replace(params.nav, fly_speed_max_m_s=speed))


def run_once(params: Params, weather: Weather, env: str, speed: float, length_m: float,
             heading_deg: float, wet: bool, cruise_alt_m: float = CRUISE_ALT_M, via: bool = False
             ) -> tuple[float, float]:
    """One measured run: (time s, energy Wh) from the start to the end of the mission;
    ``via``: an air hop with one more waypoint half way."""
    if env == "air":
        params = _flying_at(params, speed)
    sim = Simulation(params, _world(weather, wet), perfect_sensors=PERFECT_SENSORS)
    a = math.radians(heading_deg)
    n, e = length_m * math.cos(a), length_m * math.sin(a)
    if env == "air":
        mid = (_item(sim, mavlink.MAV_CMD_NAV_WAYPOINT, n / 2, e / 2, cruise_alt_m),) if via else ()
        items = (_speed_item(speed), _item(sim, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, cruise_alt_m), *mid,
                 _item(sim, mavlink.MAV_CMD_NAV_WAYPOINT, n, e, cruise_alt_m),
                 _item(sim, mavlink.MAV_CMD_NAV_LAND, n, e, 0.0))
    else:
        radius = WATER_RADIUS_M if env == "water" else 0.0
        items = (_speed_item(speed), _item(sim, mavlink.MAV_CMD_NAV_WAYPOINT, n, e, 0.0, radius))
    sim.load_plan(MissionPlan(items=items))
    sim.arm()
    sim.start_mission()
    outcome = sim.run_mission(timeout_s=600.0)
    if not outcome.ok:
        raise RuntimeError(f"cost run {env} {speed} m/s {length_m} m: {outcome.result.name} "
                           f"{outcome.reason}")
    return outcome.elapsed_s, sum(leg.energy_wh for leg in outcome.legs)


def run_shore(params: Params, weather: Weather, model: CostModel) -> tuple[float, float]:
    """A drive east across a :data:`SHORE_STRIP_E_M` strip of water (entering the water, then
    beaching): what the two crossings cost beyond the metres driven and sailed (time s,
    energy Wh), both at the fastest cruise speed."""
    sim = Simulation(params, _world(weather, True, SHORE_STRIP_E_M), perfect_sensors=True)
    e_end = SHORE_STRIP_E_M[1] + SHORE_AFTER_M
    v_g, v_w = max(model.runs["ground"]), max(model.runs["water"])
    items = (_speed_item(v_g), _item(sim, mavlink.MAV_CMD_NAV_WAYPOINT, 0.0, e_end, 0.0))
    sim.load_plan(MissionPlan(items=items))
    sim.arm()
    sim.start_mission()
    outcome = sim.run_mission(timeout_s=600.0)
    if not outcome.ok:
        raise RuntimeError(f"shore run: {outcome.result.name} {outcome.reason}")
    energy = sum(leg.energy_wh for leg in outcome.legs)
    dry = e_end - (SHORE_STRIP_E_M[1] - SHORE_STRIP_E_M[0])
    wet = SHORE_STRIP_E_M[1] - SHORE_STRIP_E_M[0]
    tg, eg = model.per_metre("ground", v_g, 90.0)
    tw, ew = model.per_metre("water", v_w, 90.0)
    return outcome.elapsed_s - tg * dry - tw * wet, energy - eg * dry - ew * wet


def _fit(run: Callable[..., tuple[float, float]], env: str, speed: float, heading: float,
         cruise_alt_m: float) -> Linear:
    l1, l2 = LENGTHS_M[env]
    wet = env == "water"
    t1, e1 = run(env, speed, l1, heading, wet, cruise_alt_m)
    t2, e2 = run(env, speed, l2, heading, wet, cruise_alt_m)
    dt, de = (t2 - t1) / (l2 - l1), (e2 - e1) / (l2 - l1)
    return Linear(t1 - dt * l1, e1 - de * l1, dt, de)


def measure(params: Params, weather: Weather, cruise_alt_m: float = CRUISE_ALT_M) -> CostModel:
    """Run every measurement (a few seconds of wall time per environment and heading).
    A run asked twice (the long air hop at heading 0 is also the waypoint cost's base) is
    simulated once: runs are deterministic."""
    done: dict[tuple, tuple[float, float]] = {}

    def run(*args: Any, via: bool = False) -> tuple[float, float]:
        key = (*args, via)
        if key not in done:
            done[key] = run_once(params, weather, *args, via=via)
        return done[key]

    runs: dict[str, dict[float, tuple[Linear, ...]]] = {}
    for env in ENVIRONMENTS:
        runs[env] = {}
        for v in SPEEDS_M_S[env]:
            headings = (0.0, 90.0, 180.0, 270.0) if weather.depends_on_heading(env) else (0.0,)
            runs[env][v] = tuple(_fit(run, env, v, h, cruise_alt_m) for h in headings)
    length = LENGTHS_M["air"][1]
    waypoint = {}
    for v in SPEEDS_M_S["air"]:
        t0, e0 = run("air", v, length, 0.0, False, cruise_alt_m)
        t1, e1 = run("air", v, length, 0.0, False, cruise_alt_m, via=True)
        waypoint[v] = (max(0.0, t1 - t0), max(0.0, e1 - e0))
    base = CostModel(weather, runs, (0.0, 0.0), params.nav.fly_speed_limit_m_s, cruise_alt_m, waypoint)
    top = max(base.speeds("air"))
    per_t, per_e = base.per_metre("air", top, 90.0)
    length = LENGTHS_M["air"][1]  # long enough to reach the top speed: a landing from it
    t, e = run("air", top, length, 90.0, True, cruise_alt_m)
    return dataclasses.replace(base, water_hop_fixed=(t - per_t * length, e - per_e * length))


# ---------------------------------------------------------------------------------- cache
def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/amsim/`` (else ``~/.cache/amsim/``)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "amsim"


def cache_key(params: Params, weather: Weather, cruise_alt_m: float = CRUISE_ALT_M) -> str:
    text = json.dumps({"version": VERSION, "params": flatten(params), "cruise_alt_m": cruise_alt_m,
                       "weather": dataclasses.asdict(weather)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def cost_model(params: Params, world: World, cruise_alt_m: float = CRUISE_ALT_M) -> CostModel:
    """The measured costs for ``params`` in ``world``'s weather with air legs at
    ``cruise_alt_m`` above home, from the cache when there."""
    weather = Weather.of(world)
    path = cache_dir() / f"planner-costs-{cache_key(params, weather, cruise_alt_m)}.json"
    try:
        return CostModel.from_json(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, KeyError, TypeError):
        pass
    model = measure(params, weather, cruise_alt_m)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")  # two planners measuring at once each write their own
    tmp.write_text(json.dumps(model.to_json(), indent=1), encoding="utf-8")
    os.replace(tmp, path)
    return model
