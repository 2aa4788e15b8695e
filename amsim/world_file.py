"""The world file (``docs/world.md``): what it may hold and its checks.

The types a world file describes (wind, current, waves, a height grid, water bodies) and
:class:`Reader`, which turns a parsed TOML/JSON mapping into them; every error names the
file and the key path (:class:`WorldError`). The queries on the result (``surface_at``,
the wind, current and waves at a time) are :class:`amsim.world.World`'s; ``load_world``
and ``default_world`` stay in :mod:`amsim.world`.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from amsim.geo import EvenOddRegion, Home

MAX_DISTANCE_M = 50_000.0  # a world feature farther than this from home is a mistake


class WorldError(ValueError):
    """A world file (or value) a user gave is wrong; the message names the file and key."""


# ---------------------------------------------------------------------------------- configs
@dataclass(frozen=True)
class WindConfig:
    """Mean wind and Dryden gusts (MIL-F-8785C, low altitude)."""

    speed_m_s: float = 0.0  # mean wind speed
    from_deg: float = 0.0  # direction it blows FROM, clockwise from north (meteorological)
    gust_sigma_m_s: float = 0.0  # horizontal gust intensity sigma_u = sigma_v
    gust_alt_m: float = 10.0  # height above ground the MIL-F-8785C scales are taken at

    @property
    def calm(self) -> bool:
        return self.speed_m_s == 0.0 and self.gust_sigma_m_s == 0.0


@dataclass(frozen=True)
class CurrentConfig:
    """A uniform water current."""

    speed_m_s: float = 0.0
    toward_deg: float = 0.0  # direction it flows TOWARD, clockwise from north (oceanographic)

    @property
    def ne_m_s(self) -> np.ndarray:
        """Current velocity ``[n, e]`` (m/s)."""
        a = math.radians(self.toward_deg)
        return np.array([self.speed_m_s * math.cos(a), self.speed_m_s * math.sin(a)])


@dataclass(frozen=True)
class WaveConfig:
    """Long-crested irregular waves from a JONSWAP spectrum (gamma = 1: Pierson–Moskowitz)."""

    significant_height_m: float = 0.0  # H_s = 4 sqrt(m0)
    peak_period_s: float = 2.0  # T_p
    from_deg: float = 0.0  # direction the waves come FROM, clockwise from north
    gamma: float = 3.3  # JONSWAP peak enhancement


@dataclass(frozen=True, eq=False)
class HeightGrid:
    """Ground heights on a regular north/east grid, bilinear between the nodes.

    ``heights_alt_m[i, j]`` (m AMSL) is at ``i * spacing_m`` north and ``j * spacing_m``
    east of the south-west corner: the first row is the southernmost, each row runs west
    to east.
    """

    sw_lat_deg: float
    sw_lon_deg: float
    spacing_m: float
    heights_alt_m: np.ndarray


@dataclass(frozen=True, eq=False)
class WaterBody:
    """A lake, pond or river stretch: one polygon with a flat surface.

    ``rings_lat_lon_deg[0]`` is the outer boundary, the others holes (islands: dry land);
    columns lat, lon (deg); each ring closed (first row = last row). ``rings_ne_m`` are the
    same rings in the local frame (columns n, e in m).
    """

    name: str
    rings_lat_lon_deg: tuple[np.ndarray, ...]
    level_alt_m: float  # water surface altitude AMSL
    rings_ne_m: tuple[np.ndarray, ...]
    current: CurrentConfig | None = None  # None: the world-wide current
    _region: EvenOddRegion = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_region", EvenOddRegion(self.rings_ne_m))

    def contains(self, n_m: float, e_m: float) -> bool:
        """Whether (n, e) is on this water (inside the outer ring, not in a hole)."""
        return self._region.contains(n_m, e_m)

    def contains_many(self, n_m: np.ndarray, e_m: np.ndarray) -> np.ndarray:
        """:meth:`contains` for arrays of points (even-odd rule over every ring)."""
        return self._region.contains_many(n_m, e_m)


@dataclass(frozen=True, eq=False)
class NoFlyArea:
    """An area the robot must not fly over (it may drive or sail through): one polygon.

    ``rings_lat_lon_deg`` and ``rings_ne_m`` as :class:`WaterBody`'s (holes may be flown).
    """

    name: str
    rings_lat_lon_deg: tuple[np.ndarray, ...]
    rings_ne_m: tuple[np.ndarray, ...]
    _region: EvenOddRegion = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_region", EvenOddRegion(self.rings_ne_m))

    def contains(self, n_m: float, e_m: float) -> bool:
        """Whether (n, e) is inside this area."""
        return self._region.contains(n_m, e_m)

    def contains_many(self, n_m: np.ndarray, e_m: np.ndarray) -> np.ndarray:
        """:meth:`contains` for arrays of points."""
        return self._region.contains_many(n_m, e_m)


# ---------------------------------------------------------------------------------- the schema
_TOP_KEYS = ("description", "ground", "water", "wind", "current", "waves", "no_fly")
_GROUND_KEYS = ("altitude_m", "grid")
_GRID_KEYS = ("sw_lat_deg", "sw_lon_deg", "spacing_m", "heights_alt_m")
_WATER_KEYS = ("name", "level_alt_m", "geometry", "geojson", "current")
_NO_FLY_KEYS = ("name", "geometry", "geojson")
_WIND_KEYS = ("speed_m_s", "from_deg", "gust_sigma_m_s", "gust_alt_m")
_CURRENT_KEYS = ("speed_m_s", "toward_deg")
_WAVE_KEYS = ("significant_height_m", "peak_period_s", "from_deg", "gamma")


class Reader:
    """Reads one file's mapping; every error names the file and the key path."""

    def __init__(self, source: str, origin: Home) -> None:
        self.source = source
        self.origin = origin

    def fail(self, where: str, problem: str) -> WorldError:
        return WorldError(f"{self.source}: {where}: {problem}")

    def table(self, value: Any, where: str, allowed: tuple[str, ...]) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(where, f"must be a table, got {value!r}")
        for key in value:
            if key not in allowed:
                raise self.fail(f"{where}.{key}" if where else key,
                                f"unknown key; allowed: {', '.join(allowed)}")
        return value

    def number(self, data: dict[str, Any], key: str, where: str, default: float | None,
               lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False) -> float:
        place = f"{where}.{key}" if where else key
        if key not in data:
            if default is None:
                raise self.fail(place, "missing")
            return default
        return self.value(data[key], place, lo, hi, lo_open)

    def value(self, v: Any, place: str, lo: float = -math.inf, hi: float = math.inf,
              lo_open: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(place, f"must be a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.fail(place, f"must be finite, got {v}")
        if v < lo or v > hi or (lo_open and v == lo):
            if lo_open:
                rng = f"> {lo:g}" + ("" if hi == math.inf else f" and <= {hi:g}")
            else:
                rng = f">= {lo:g}" if hi == math.inf else f"in {lo:g}..{hi:g}"
            raise self.fail(place, f"must be {rng}, got {v:g}")
        return v

    def text(self, data: dict[str, Any], key: str, where: str, default: str) -> str:
        v = data.get(key, default)
        if not isinstance(v, str) or not v.strip():
            raise self.fail(f"{where}.{key}", f"must be a non-empty string, got {v!r}")
        return v

    def check_near(self, lat: float, lon: float, place: str) -> tuple[float, float]:
        n, e, _ = self.origin.ned_from_lla(lat, lon, self.origin.alt_m)
        dist = math.hypot(n, e)
        if dist > MAX_DISTANCE_M:
            o = self.origin
            raise self.fail(place, f"is {dist / 1000.0:.0f} km from home ({o.lat_deg:.6f}, "
                            f"{o.lon_deg:.6f}), more than {MAX_DISTANCE_M / 1000.0:.0f} km: "
                            "lat/lon swapped (GeoJSON is [lon, lat]) or the wrong --home?")
        return n, e

    def top(self, data: Any) -> dict[str, Any]:
        """The top level but ``water``: the keyword arguments of :class:`amsim.world.World`
        (``ground_alt_m``, ``grid``, ``wind``, ``current``, ``waves``), checked in this order."""
        self.table(data, "", _TOP_KEYS)
        if "description" in data and not isinstance(data["description"], str):
            raise self.fail("description", "must be a string")
        ground = self.table(data.get("ground", {}), "ground", _GROUND_KEYS)
        ground_alt = self.number(ground, "altitude_m", "ground", self.origin.alt_m, -500.0, 9000.0)
        grid = self.grid(ground["grid"]) if "grid" in ground else None
        return {"ground_alt_m": ground_alt, "grid": grid, "wind": self.wind(data.get("wind", {})),
                "current": self.current(data.get("current", {}), "current"),
                "waves": self.waves(data.get("waves", {}))}

    # ---------------------------------------------------------------- sections
    def wind(self, data: Any) -> WindConfig:
        t = self.table(data, "wind", _WIND_KEYS)
        return WindConfig(
            speed_m_s=self.number(t, "speed_m_s", "wind", 0.0, 0.0, 100.0),
            from_deg=self.number(t, "from_deg", "wind", 0.0, -360.0, 360.0) % 360.0,
            gust_sigma_m_s=self.number(t, "gust_sigma_m_s", "wind", 0.0, 0.0, 30.0),
            gust_alt_m=self.number(t, "gust_alt_m", "wind", 10.0, 1.0, 300.0))

    def current(self, data: Any, where: str) -> CurrentConfig:
        t = self.table(data, where, _CURRENT_KEYS)
        return CurrentConfig(
            speed_m_s=self.number(t, "speed_m_s", where, 0.0, 0.0, 20.0),
            toward_deg=self.number(t, "toward_deg", where, 0.0, -360.0, 360.0) % 360.0)

    def waves(self, data: Any) -> WaveConfig:
        t = self.table(data, "waves", _WAVE_KEYS)
        return WaveConfig(
            significant_height_m=self.number(t, "significant_height_m", "waves", 0.0, 0.0, 10.0),
            peak_period_s=self.number(t, "peak_period_s", "waves", 2.0, 1.0, 30.0),
            from_deg=self.number(t, "from_deg", "waves", 0.0, -360.0, 360.0) % 360.0,
            gamma=self.number(t, "gamma", "waves", 3.3, 1.0, 10.0))

    def grid(self, data: Any) -> HeightGrid:
        where = "ground.grid"
        t = self.table(data, where, _GRID_KEYS)
        lat = self.number(t, "sw_lat_deg", where, None, -90.0, 90.0)
        lon = self.number(t, "sw_lon_deg", where, None, -180.0, 180.0)
        spacing = self.number(t, "spacing_m", where, None, 0.0, 10_000.0, lo_open=True)
        rows = t.get("heights_alt_m")
        place = f"{where}.heights_alt_m"
        if rows is None:
            raise self.fail(place, "missing")
        if not isinstance(rows, list) or len(rows) < 2 or not all(isinstance(r, list) for r in rows):
            raise self.fail(place, "must be a list of at least 2 rows (south first), each a list")
        cols = len(rows[0])
        heights = np.empty((len(rows), cols))
        for i, row in enumerate(rows):
            if len(row) != cols or cols < 2:
                raise self.fail(f"{place}[{i}]", f"has {len(row)} heights; every row needs the "
                                f"same number, at least 2 (row 0 has {cols})")
            for j, v in enumerate(row):
                heights[i, j] = self.value(v, f"{place}[{i}][{j}]", -500.0, 9000.0)
        self.check_near(lat, lon, f"{where} (south-west corner)")
        return HeightGrid(lat, lon, spacing, heights)

    def polygon_rings(self, coords: Any, place: str) -> tuple[np.ndarray, ...]:
        """GeoJSON Polygon coordinates → rings as (lat, lon) arrays, validated."""
        if not isinstance(coords, list) or not coords:
            raise self.fail(place, "a Polygon needs a list of rings (outer first, then holes)")
        rings = []
        for r, ring in enumerate(coords):
            rp = f"{place}[{r}]"
            if not isinstance(ring, list) or len(ring) < 4:
                n = len(ring) if isinstance(ring, list) else 0
                raise self.fail(rp, f"ring has {n} positions; needs at least 4 (closed: the last "
                                "repeats the first)")
            pts = np.empty((len(ring), 2))
            for k, pos in enumerate(ring):
                pp = f"{rp}[{k}]"
                if not isinstance(pos, list) or len(pos) not in (2, 3):
                    raise self.fail(pp, f"a position is [lon, lat], got {pos!r}")
                pts[k, 1] = self.value(pos[0], f"{pp} longitude", -180.0, 180.0)
                pts[k, 0] = self.value(pos[1], f"{pp} latitude", -90.0, 90.0)
            if not np.array_equal(pts[0], pts[-1]):
                raise self.fail(rp, "ring is not closed: the last position must repeat the first")
            for k, (lat, lon) in enumerate(pts):
                self.check_near(lat, lon, f"{rp}[{k}]")
            rings.append(pts)
        return tuple(rings)

    def geometry(self, geom: Any, place: str) -> list[tuple[np.ndarray, ...]]:
        """A GeoJSON Polygon or MultiPolygon → a list of polygons (tuples of rings)."""
        if not isinstance(geom, dict) or "type" not in geom or "coordinates" not in geom:
            raise self.fail(place, "must be a GeoJSON object with 'type' and 'coordinates'")
        kind, coords = geom["type"], geom["coordinates"]
        if kind == "Polygon":
            return [self.polygon_rings(coords, f"{place}.coordinates")]
        if kind == "MultiPolygon":
            if not isinstance(coords, list) or not coords:
                raise self.fail(f"{place}.coordinates", "a MultiPolygon needs a list of polygons")
            return [self.polygon_rings(c, f"{place}.coordinates[{i}]") for i, c in enumerate(coords)]
        raise self.fail(f"{place}.type", f"must be Polygon or MultiPolygon, got {kind!r}")

    def body(self, name: str, rings_ll: tuple[np.ndarray, ...], level_alt_m: float,
             current: CurrentConfig | None) -> WaterBody:
        rings_ne = []
        for ring in rings_ll:
            ne = np.array([self.origin.ned_from_lla(lat, lon, self.origin.alt_m)[:2]
                           for lat, lon in ring])
            rings_ne.append(ne)
        return WaterBody(name, rings_ll, level_alt_m, tuple(rings_ne), current)

    def rings_ne(self, rings_ll: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
        return tuple(np.array([self.origin.ned_from_lla(lat, lon, self.origin.alt_m)[:2]
                               for lat, lon in ring]) for ring in rings_ll)

    def no_fly(self, entries: Any, base_dir: Path) -> list[NoFlyArea]:
        """``[[no_fly]]``: each a ``geometry`` (GeoJSON Polygon or MultiPolygon) or a
        ``geojson`` FeatureCollection file; a MultiPolygon gives one area per polygon."""
        if isinstance(entries, dict):
            entries = [entries]
        if not isinstance(entries, list):
            raise self.fail("no_fly", "must be a list of tables ([[no_fly]] in TOML)")
        areas: list[NoFlyArea] = []
        for i, entry in enumerate(entries):
            where = f"no_fly[{i}]"
            t = self.table(entry, where, _NO_FLY_KEYS)
            name = self.text(t, "name", where, f"no_fly{i + 1}")
            if ("geometry" in t) == ("geojson" in t):
                raise self.fail(where, "needs exactly one of 'geometry' (a GeoJSON Polygon or "
                                "MultiPolygon) or 'geojson' (a file)")
            if "geometry" in t:
                polys = [(name, p) for p in self.geometry(t["geometry"], f"{where}.geometry")]
                reader = self
            else:
                reader, features = self.feature_collection(t["geojson"], where, base_dir)
                polys = [(reader.text(props, "name", f"features[{f}].properties", f"{name}#{f + 1}"), p)
                         for f, props, p in features]
            for k, (label, rings) in enumerate(polys):
                label = label if len(polys) == 1 else f"{label}#{k + 1}"
                areas.append(NoFlyArea(label, rings, reader.rings_ne(rings)))
        return areas

    def feature_collection(self, rel: Any, where: str, base_dir: Path
                           ) -> tuple[Reader, list[tuple[int, dict[str, Any], tuple[np.ndarray, ...]]]]:
        """A GeoJSON FeatureCollection file: its reader and (feature index, properties,
        rings) for every polygon."""
        if not isinstance(rel, str):
            raise self.fail(f"{where}.geojson", f"must be a file name, got {rel!r}")
        path = base_dir / rel
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise self.fail(f"{where}.geojson", f"cannot read {path}: {exc.strerror}") from None
        except json.JSONDecodeError as exc:
            raise WorldError(f"{path}: line {exc.lineno} column {exc.colno}: invalid JSON: "
                             f"{exc.msg}") from None
        sub = Reader(str(path), self.origin)
        if not isinstance(data, dict) or data.get("type") != "FeatureCollection" \
                or not isinstance(data.get("features"), list):
            raise sub.fail("type", "must be a GeoJSON FeatureCollection with a 'features' list")
        out = []
        for f, feat in enumerate(data["features"]):
            fw = f"features[{f}]"
            if not isinstance(feat, dict) or not isinstance(feat.get("geometry"), dict):
                raise sub.fail(fw, "must be a Feature with a geometry")
            props = feat.get("properties") or {}
            if not isinstance(props, dict):
                raise sub.fail(f"{fw}.properties", "must be an object")
            out.extend((f, props, rings) for rings in sub.geometry(feat["geometry"], f"{fw}.geometry"))
        return sub, out

    def water(self, entries: Any, base_dir: Path, default_level_alt_m: float) -> list[WaterBody]:
        if isinstance(entries, dict):
            entries = [entries]
        if not isinstance(entries, list):
            raise self.fail("water", "must be a list of tables ([[water]] in TOML)")
        bodies: list[WaterBody] = []
        for i, entry in enumerate(entries):
            where = f"water[{i}]"
            t = self.table(entry, where, _WATER_KEYS)
            name = self.text(t, "name", where, f"water{i + 1}")
            level = self.number(t, "level_alt_m", where, default_level_alt_m, -500.0, 9000.0)
            current = self.current(t["current"], f"{where}.current") if "current" in t else None
            if ("geometry" in t) == ("geojson" in t):
                raise self.fail(where, "needs exactly one of 'geometry' (a GeoJSON Polygon or "
                                "MultiPolygon) or 'geojson' (a file)")
            if "geometry" in t:
                polys = self.geometry(t["geometry"], f"{where}.geometry")
                for k, rings in enumerate(polys):
                    label = name if len(polys) == 1 else f"{name}#{k + 1}"
                    bodies.append(self.body(label, rings, level, current))
                continue
            bodies.extend(self.geojson_file(t["geojson"], where, base_dir, name, level, current))
        return bodies

    def geojson_file(self, rel: Any, where: str, base_dir: Path, name: str, level: float,
                     current: CurrentConfig | None) -> list[WaterBody]:
        sub, polygons = self.feature_collection(rel, where, base_dir)
        per_feature = Counter(f for f, _, _ in polygons)
        numbered: Counter[int] = Counter()
        bodies = []
        for f, props, rings in polygons:
            fw = f"features[{f}].properties"
            fname = sub.text(props, "name", fw, f"{name}#{f + 1}")
            flevel = sub.number(props, "level_alt_m", fw, level, -500.0, 9000.0)
            numbered[f] += 1
            label = fname if per_feature[f] == 1 else f"{fname}#{numbered[f]}"
            bodies.append(sub.body(label, rings, flevel, current))
        return bodies

def parse_file(path: Path) -> dict[str, Any]:
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise WorldError(f"{path}: a world file ends in .toml or .json, not {suffix or 'nothing'!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise WorldError(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise WorldError(f"{path}: not UTF-8 text") from None
    if suffix == ".toml":
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise WorldError(f"{path}: invalid TOML: {exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise WorldError(f"{path}: line {exc.lineno} column {exc.colno}: invalid JSON: {exc.msg}"
                         ) from None
    if not isinstance(data, dict):
        raise WorldError(f"{path}: line 1: the top level must be an object")
    return data
