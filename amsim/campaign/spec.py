"""A campaign's spec (a TOML file, ``docs/campaigns.md``) and its deterministic expansion into runs.

A spec names a mission file, one or more worlds, a range of seeds, fixed parameters, sweeps
(a grid of values, and/or seeded random samples over ranges) and a sim-time limit per run.
A swept or fixed key is either a parameter's MAVLink name (``SAIL_KP_PSI``, ``AIR_MASS``),
a world value as ``SECTION.KEY`` of the world file (``wind.speed_m_s``, ``current.speed_m_s``,
``waves.significant_height_m``) or ``perfect_sensors`` (0 or 1: the data-sheet sensors or none).

:func:`expand` turns a spec into its runs, always in the same order: world, grid point,
random sample, seed (the seed innermost). Run ``i`` is the same run on any machine.
Every problem is a :class:`SpecError` whose one line names the key.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from amsim.campaign.failures import (
    FailureError,
    FailureSpec,
    check_failure_value,
    is_failure_key,
    parse_failures,
)
from amsim.geo import Home
from amsim.params import ParamsError, check_value, info

__all__ = ["KINDS", "STEP_TESTS", "WORLD_KEYS", "CampaignSpec", "Run", "SpecError", "expand", "is_param_key",
           "is_world_key", "load_spec", "parse_spec"]

#: the world values a spec may set or sweep (``SECTION.KEY`` of the world file, docs/world.md)
WORLD_KEYS = (
    "wind.speed_m_s", "wind.from_deg", "wind.gust_sigma_m_s", "wind.gust_alt_m",
    "current.speed_m_s", "current.toward_deg",
    "waves.significant_height_m", "waves.peak_period_s", "waves.from_deg", "waves.gamma",
)
SENSORS_KEY = "perfect_sensors"
DEFAULT_WORLD = "default"
_TOP_KEYS = ("campaign", "params", "grid", "random", "failures")
_CAMPAIGN_KEYS = ("name", "kind", "test", "mission", "world", "worlds", "seeds", "time_limit_s",
                  "perfect_sensors", "home")
#: what a campaign runs: a mission file, or one of Table 5's point-to-point steps (amsim.paper)
KINDS = ("mission", "step")
#: the step tests (``amsim.paper.RUN_NAMES``) and their length of record (s, Table 5's runs)
STEP_TESTS = {"fly": 12.0, "drive": 12.0, "sail": 40.0}
#: a step is the controller's own (Table 5): the guidance's caps lifted unless the spec sets them
STEP_PARAMS = {"fly": (("NAV_WP_RADIUS", 0.05), ("NAV_FLY_SPD", 20.0), ("NAV_CLIMB_SPD", 10.0)),
               "drive": (("NAV_WP_RADIUS", 0.05),), "sail": (("NAV_WP_RADIUS", 0.05),)}
#: a step's start when the spec gives no home: the default world's (the lake's centre to sail;
#: heading 180 deg to drive, the paper's start)
STEP_HOMES = {"fly": "47.397742,8.545594,488.0,0.0", "drive": "47.397742,8.545594,488.0,180.0",
              "sail": "47.397742,8.5463888,488.0,0.0"}
_RANDOM_KEYS = ("samples", "seed", "ranges")
MAX_RUNS = 1_000_000


class SpecError(ValueError):
    """A spec is wrong; the message is one line naming the file and key."""


@dataclass(frozen=True)
class CampaignSpec:
    """A checked spec.

    Attributes
    ----------
    name : str
    source : Path
        The spec file (paths in it are relative to its folder).
    mission : Path
        The mission plan (``.plan`` or WPL).
    worlds : tuple of str
        World files (absolute), or ``"default"`` for the shipped default world.
    seeds : tuple of int
    time_limit_s : float
        Sim time each run may take.
    fixed : tuple of (key, value)
        Values every run has (parameters, world values, ``perfect_sensors``).
    grid : tuple of (key, tuple of values)
        Swept on a grid (every combination).
    random_ranges : tuple of (key, (lo, hi))
        Sampled uniformly, ``random_samples`` times, from ``random_seed``.
    random_samples, random_seed : int
    home : str or None
    failures : tuple of FailureSpec
    kind : str
        ``"mission"`` (the mission file to its end) or ``"step"`` (Table 5's step ``test``).
    test : str or None
    """

    name: str
    source: Path
    mission: Path | None
    worlds: tuple[str, ...]
    seeds: tuple[int, ...]
    time_limit_s: float
    fixed: tuple[tuple[str, float], ...] = ()
    grid: tuple[tuple[str, tuple[float, ...]], ...] = ()
    random_ranges: tuple[tuple[str, tuple[float, float]], ...] = ()
    random_samples: int = 0
    random_seed: int = 0
    home: str | None = None  #: ``LAT,LON,ALT_M,HEADING_DEG`` (``amsim run --home``); None: its default
    failures: tuple[FailureSpec, ...] = ()  #: ``[[failures]]``, injected through the API
    kind: str = "mission"  #: "mission" or "step" (:data:`KINDS`)
    test: str | None = None  #: the step test (:data:`STEP_TESTS`) of a step campaign

    @property
    def swept_keys(self) -> tuple[str, ...]:
        """Every key whose value changes from run to run (grid first, then random)."""
        return tuple(k for k, _ in self.grid) + tuple(k for k, _ in self.random_ranges)

    @property
    def run_count(self) -> int:
        points = math.prod(len(v) for _, v in self.grid)
        return len(self.worlds) * points * max(1, self.random_samples) * len(self.seeds)


@dataclass(frozen=True)
class Run:
    """One run of a campaign: its id, world, seed and every value set for it (fixed and swept)."""

    run: int
    world: str
    seed: int
    values: tuple[tuple[str, float], ...]

    def value_map(self) -> dict[str, float]:
        return dict(self.values)


def _fail(where: str, problem: str) -> SpecError:
    return SpecError(f"{where}: {problem}")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(where, f"expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise _fail(where, f"{v} is not finite")
    return v


def is_world_key(key: str) -> bool:
    """A world value ``SECTION.KEY`` (not a failure's ``failures.N.FIELD``)."""
    return "." in key and not is_failure_key(key)


def is_param_key(key: str) -> bool:
    """A parameter's MAVLink name (not a world value, a failure's value or the sensors' switch)."""
    return "." not in key and key != SENSORS_KEY


def check_key_value(key: str, value: Any, where: str, failures: tuple[FailureSpec, ...] = ()) -> float:
    """``value`` as a float if ``key`` is known and the value fits it."""
    v = _number(value, where)
    if is_failure_key(key):
        try:
            return check_failure_value(key, v, failures, where)
        except FailureError as exc:
            raise SpecError(str(exc)) from None
    if key == SENSORS_KEY:
        if v not in (0.0, 1.0):
            raise _fail(where, f"{SENSORS_KEY} is 0 (data-sheet sensors) or 1 (perfect), got {value!r}")
        return v
    if is_world_key(key):
        if key not in WORLD_KEYS:
            raise _fail(where, f"unknown world value {key!r}; known: {', '.join(WORLD_KEYS)}")
        return v
    try:
        info(key)
    except KeyError:
        raise _fail(where, f"unknown parameter {key!r} (a MAVLink name, a world value "
                           f"SECTION.KEY or {SENSORS_KEY})") from None
    try:
        return check_value(key, v)
    except ParamsError as exc:
        raise _fail(where, str(exc)) from None


def _table(data: Any, where: str, allowed: tuple[str, ...] | None = None) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise _fail(where, f"expected a table, got {type(data).__name__}")
    if allowed is not None:
        for key in data:
            if key not in allowed:
                raise _fail(f"{where}.{key}" if where else key,
                            f"unknown key; known: {', '.join(allowed)}")
    return data


def _seeds(value: Any, where: str) -> tuple[int, ...]:
    """``seeds = [first, stop]`` (a range, stop excluded), ``{first, count}`` or an int count."""
    if isinstance(value, dict):
        _table(value, where, ("first", "count"))
        first, count = value.get("first", 0), value.get("count")
        if count is None:
            raise _fail(f"{where}.count", "missing")
    elif isinstance(value, list) and len(value) == 2:
        first, stop = value
        count = stop - first if all(isinstance(v, int) and not isinstance(v, bool) for v in value) else None
    elif isinstance(value, int) and not isinstance(value, bool):
        first, count = 0, value
    else:
        raise _fail(where, f"expected [first, stop], {{first = F, count = N}} or a count, got {value!r}")
    for v, label in ((first, "first seed"), (count, "count")):
        if isinstance(v, bool) or not isinstance(v, int):
            raise _fail(where, f"{label} must be a whole number, got {v!r}")
    if first < 0 or count < 1:
        raise _fail(where, f"needs first >= 0 and at least one seed, got first {first}, count {count}")
    return tuple(range(first, first + count))


def _path(value: Any, where: str, base: Path) -> Path:
    if not isinstance(value, str) or not value:
        raise _fail(where, f"expected a file name, got {value!r}")
    path = (base / value).resolve()
    if not path.is_file():
        raise _fail(where, f"no such file: {value} (paths are relative to the spec's folder)")
    return path


def _worlds(camp: dict[str, Any], base: Path) -> tuple[str, ...]:
    if "world" in camp and "worlds" in camp:
        raise _fail("campaign.worlds", "give world or worlds, not both")
    raw = camp.get("worlds", [camp.get("world", DEFAULT_WORLD)])
    where = "campaign.worlds" if "worlds" in camp else "campaign.world"
    if not isinstance(raw, list) or not raw:
        raise _fail(where, f"expected a list of world files, got {raw!r}")
    return tuple(DEFAULT_WORLD if w == DEFAULT_WORLD else str(_path(w, where, base)) for w in raw)


def _home(value: Any) -> str | None:
    """``home = [lat, lon, alt_m(, heading_deg)]`` as ``amsim run --home``'s text, checked as it is."""
    if value is None:
        return None
    if not isinstance(value, list) or len(value) not in (3, 4):
        raise _fail("campaign.home", f"expected [lat_deg, lon_deg, alt_m(, heading_deg)], got {value!r}")
    text = ",".join(repr(_number(v, "campaign.home")) for v in (*value, 0.0)[:4])
    try:
        Home.parse(text)
    except ValueError as exc:
        raise _fail("campaign.home", str(exc).replace("--home ", "")) from None
    return text


def _grid(data: Any, failures: tuple[FailureSpec, ...]) -> tuple[tuple[str, tuple[float, ...]], ...]:
    out = []
    for key, values in _table(data, "grid").items():
        where = f"grid.{key}"
        if not isinstance(values, list) or not values:
            raise _fail(where, f"expected a non-empty list of values, got {values!r}")
        out.append((key, tuple(check_key_value(key, v, where, failures) for v in values)))
    return tuple(out)


def _random(data: Any, failures: tuple[FailureSpec, ...]
            ) -> tuple[tuple[tuple[str, tuple[float, float]], ...], int, int]:
    rnd = _table(data, "random", _RANDOM_KEYS)
    samples, seed = rnd.get("samples"), rnd.get("seed", 0)
    for v, key in ((samples, "samples"), (seed, "seed")):
        if isinstance(v, bool) or not isinstance(v, int) or v < (1 if key == "samples" else 0):
            raise _fail(f"random.{key}", f"expected a whole number >= {1 if key == 'samples' else 0}, "
                                         f"got {v!r}")
    ranges = []
    for key, pair in _table(rnd.get("ranges", {}), "random.ranges").items():
        where = f"random.ranges.{key}"
        if not isinstance(pair, list) or len(pair) != 2:
            raise _fail(where, f"expected [low, high], got {pair!r}")
        lo, hi = (check_key_value(key, v, where, failures) for v in pair)
        if key == SENSORS_KEY or not lo < hi:
            raise _fail(where, f"expected low < high (and a continuous value), got {pair!r}")
        ranges.append((key, (lo, hi)))
    if not ranges:
        raise _fail("random.ranges", "missing: which values to sample")
    return tuple(ranges), samples, seed


def _swept_names(data: Mapping[str, Any]) -> tuple[str, ...]:
    """The keys named in ``[grid]`` and ``[random.ranges]`` (before their values are checked)."""
    grid = data.get("grid", {})
    rnd = data.get("random", {})
    ranges = rnd.get("ranges", {}) if isinstance(rnd, dict) else {}
    return tuple(grid if isinstance(grid, dict) else ()) + tuple(ranges if isinstance(ranges, dict) else ())


def _kind(camp: dict[str, Any]) -> tuple[str, str | None]:
    kind = camp.get("kind", "mission")
    if kind not in KINDS:
        raise _fail("campaign.kind", f"expected one of {', '.join(KINDS)}, got {kind!r}")
    if kind == "mission":
        if "test" in camp:
            raise _fail("campaign.test", 'a step test needs kind = "step"')
        if "mission" not in camp:
            raise _fail("campaign.mission", "missing: the mission plan to run")
        return kind, None
    test = camp.get("test")
    if test not in STEP_TESTS:
        raise _fail("campaign.test", f"expected one of {', '.join(STEP_TESTS)} (Table 5's steps), "
                                     f"got {test!r}")
    if "mission" in camp:
        raise _fail("campaign.mission", "a step campaign runs Table 5's step, not a mission file")
    return kind, test


def _fixed(data: Mapping[str, Any], camp: dict[str, Any], failures: tuple[FailureSpec, ...],
           test: str | None) -> list[tuple[str, float]]:
    fixed = [(k, check_key_value(k, v, f"params.{k}", failures))
             for k, v in _table(data.get("params", {}), "params").items()]
    if "perfect_sensors" in camp:
        if not isinstance(camp["perfect_sensors"], bool):
            raise _fail("campaign.perfect_sensors",
                        f"expected true or false, got {camp['perfect_sensors']!r}")
        fixed.append((SENSORS_KEY, float(camp["perfect_sensors"])))
    if test is not None:
        swept = _swept_names(data)
        fixed += [(k, v) for k, v in STEP_PARAMS[test] if k not in dict(fixed) and k not in swept]
    return fixed


def parse_spec(data: Mapping[str, Any], source: Path) -> CampaignSpec:
    """A :class:`CampaignSpec` from a parsed TOML mapping; paths relative to ``source``'s folder."""
    _table(dict(data), "", _TOP_KEYS)
    camp = _table(data.get("campaign", {}), "campaign", _CAMPAIGN_KEYS)
    base = source.parent
    kind, test = _kind(camp)
    name = camp.get("name", source.stem)
    if not isinstance(name, str):
        raise _fail("campaign.name", f"expected a string, got {name!r}")
    limit = _number(camp.get("time_limit_s", STEP_TESTS.get(test or "", 1800.0)), "campaign.time_limit_s")
    if not 0.0 < limit <= 86400.0:
        raise _fail("campaign.time_limit_s", f"expected 0 < limit <= 86400 s of sim time, got {limit:g}")
    try:
        failures, fail_fixed = parse_failures(data.get("failures", []), _swept_names(data))
    except FailureError as exc:
        raise SpecError(str(exc)) from None
    if failures and kind == "step" and any(f.trigger == "at_item" for f in failures):
        raise _fail("failures", "a step has no mission items: use at_s")
    fixed = _fixed(data, camp, failures, test) + fail_fixed
    grid = _grid(data.get("grid", {}), failures)
    ranges, samples, rseed = _random(data["random"], failures) if "random" in data else ((), 0, 0)
    swept = [k for k, _ in grid] + [k for k, _ in ranges]
    for key in swept:
        if swept.count(key) > 1 or key in dict(fixed):
            raise _fail(key, "set in more than one of params, grid and random (or the failure)")
    home = _home(camp.get("home")) if "home" in camp or test is None else STEP_HOMES[test]
    spec = CampaignSpec(name=name, source=source,
                        mission=None if test else _path(camp["mission"], "campaign.mission", base),
                        worlds=_worlds(camp, base), seeds=_seeds(camp.get("seeds", 1), "campaign.seeds"),
                        time_limit_s=limit, fixed=tuple(fixed), grid=grid, random_ranges=ranges,
                        random_samples=samples, random_seed=rseed, home=home,
                        failures=failures, kind=kind, test=test)
    if spec.run_count > MAX_RUNS:
        raise _fail("campaign.seeds", f"{spec.run_count} runs is more than {MAX_RUNS}")
    return spec


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and check a spec file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SpecError(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: invalid TOML: {exc}") from None
    try:
        return parse_spec(data, path.resolve())
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None


def _samples(spec: CampaignSpec) -> list[tuple[tuple[str, float], ...]]:
    """The random samples, drawn once from ``random.seed`` (the same on every machine)."""
    if not spec.random_ranges:
        return [()]
    rng = np.random.default_rng(spec.random_seed)
    lo = np.array([r[0] for _, r in spec.random_ranges])
    hi = np.array([r[1] for _, r in spec.random_ranges])
    draws = rng.uniform(lo, hi, size=(spec.random_samples, len(lo)))
    keys = [k for k, _ in spec.random_ranges]
    return [tuple((k, float(v)) for k, v in zip(keys, row, strict=True)) for row in draws]


def expand(spec: CampaignSpec, limit: int | None = None) -> list[Run]:
    """Every run of ``spec`` in order (world, grid point, sample, seed), or only the first ``limit``."""
    keys = [k for k, _ in spec.grid]
    points = [tuple(zip(keys, combo, strict=True))
              for combo in itertools.product(*(v for _, v in spec.grid))]
    samples = _samples(spec)
    runs: list[Run] = []
    combos = itertools.product(spec.worlds, points, samples, spec.seeds)
    for i, (world, point, sample, seed) in enumerate(combos):
        if limit is not None and i >= limit:
            break
        runs.append(Run(i, world, seed, (*spec.fixed, *point, *sample)))
    return runs
