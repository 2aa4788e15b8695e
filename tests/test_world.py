"""The world: world files, surface queries, validation, and the disturbance models."""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from amsim.geo import Home
from amsim.params import Params
from amsim.sitl import Sitl, SitlConfig
from amsim.world import (
    SurfaceKind,
    World,
    WorldError,
    default_world,
    default_world_path,
    dryden_low_altitude,
    load_world,
)
from tests.helpers.sitl import ROOT, free_port

HOME = Home()
P = Params()
WORLDS = ROOT / "missions" / "worlds"
BREEZY = WORLDS / "breezy_lake.toml"
HILLS = WORLDS / "hills_ponds.toml"


def lonlat(n_m: float, e_m: float) -> list[float]:
    lat, lon, _ = HOME.lla_from_ned(n_m, e_m, 0.0)
    return [lon, lat]


def square(n0: float, e0: float, n1: float, e1: float) -> list[list[float]]:
    """A closed counter-clockwise GeoJSON ring over the local rectangle."""
    return [lonlat(n0, e0), lonlat(n0, e1), lonlat(n1, e1), lonlat(n1, e0), lonlat(n0, e0)]


def base_world() -> dict:
    """A small valid world as a mapping (written as JSON by the tests)."""
    return {
        "ground": {"altitude_m": 488.0},
        "wind": {"speed_m_s": 2.0, "from_deg": 0.0},
        "water": [{"name": "pool", "geometry": {"type": "Polygon",
                                                 "coordinates": [square(10, 10, 20, 20)]}}],
    }


def write_json(tmp_path: Path, data: dict, name: str = "w.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


# ---------------------------------------------------------------------------- shipped worlds
@pytest.mark.parametrize("path", [default_world_path(), *sorted(WORLDS.glob("*.toml")),
                                  *sorted(WORLDS.glob("*.json"))],
                         ids=lambda p: p.name)
def test_every_shipped_world_loads(path: Path) -> None:
    world = load_world(path, HOME)
    assert world.water_bodies
    assert world.describe().startswith(f"world {path.name}: ")
    assert world.surface_at(0.0, 0.0) == (SurfaceKind.GROUND, pytest.approx(0.0, abs=1e-3))


def test_default_world_is_the_documented_lake() -> None:
    world = default_world(HOME)
    assert world.describe() == "world default_world.toml: 1 water body (lake), flat ground, calm"
    (lake,) = world.water_bodies
    assert lake.name == "lake" and lake.level_alt_m == 488.0
    outer = lake.rings_ne_m[0]
    assert len(lake.rings_ne_m) == 1 and len(outer) - 1 >= 12
    assert outer[:, 0].min() == pytest.approx(-30.0, abs=0.02)
    assert outer[:, 0].max() == pytest.approx(30.0, abs=0.02)
    assert outer[:, 1].min() == pytest.approx(20.0, abs=0.02)
    assert outer[:, 1].max() == pytest.approx(100.0, abs=0.02)
    assert world.ground_alt_m == 488.0
    assert world.surface_at(0.0, 60.0) == (SurfaceKind.WATER, 0.0)
    assert world.surface_at(0.0, 19.5)[0] is SurfaceKind.GROUND
    assert world.surface_at(0.0, 20.5)[0] is SurfaceKind.WATER
    assert world.surface_at(29.5, 60.0)[0] is SurfaceKind.WATER
    assert world.surface_at(30.5, 60.0)[0] is SurfaceKind.GROUND
    assert world.surface_at(0.0, 100.5)[0] is SurfaceKind.GROUND
    assert np.all(world.wind_ned(12.3) == 0.0) and np.all(world.water_disturbance(12.3, params=P) == 0.0)


def test_default_world_far_from_its_lake_is_flat() -> None:
    world = default_world(Home(-33.86, 151.2, 5.0, 0.0))
    assert world.water_bodies == ()
    assert world.surface_at(0.0, 60.0) == (SurfaceKind.GROUND, 0.0)
    assert "no water" in world.describe() and "--world" in world.describe()


def test_rings_keep_lat_lon_and_local_metres() -> None:
    (lake,) = load_world(default_world_path(), HOME).water_bodies
    ring_ll, ring_ne = lake.rings_lat_lon_deg[0], lake.rings_ne_m[0]
    assert ring_ll.shape == ring_ne.shape and np.array_equal(ring_ll[0], ring_ll[-1])
    for (lat, lon), (n, e) in zip(ring_ll, ring_ne, strict=True):
        assert HOME.ned_from_lla(lat, lon, 488.0)[:2] == pytest.approx((n, e), abs=1e-9)


# ---------------------------------------------------------------------------- surface
def test_island_is_dry_land_and_ponds_have_their_levels() -> None:
    world = load_world(HILLS, HOME)
    assert [b.name for b in world.water_bodies] == ["north_pond", "south_pond"]
    assert world.surface_at(50.0, 50.0)[0] is SurfaceKind.GROUND  # the island
    assert world.water_at(50.0, 50.0) is None
    assert world.surface_at(50.0, 65.0) == (SurfaceKind.WATER, 0.0)
    assert world.water_at(50.0, 65.0).name == "north_pond"
    assert world.surface_at(50.0, 80.0)[0] is SurfaceKind.GROUND
    kind, d = world.surface_at(-50.0, -20.0)
    assert kind is SurfaceKind.WATER and d == pytest.approx(0.5)  # 487.5 m: below home
    assert world.water_at(-50.0, -20.0).name == "south_pond"
    # the hill: 8 m up at 60 m north, 60 m west (a grid node)
    assert world.surface_at(60.0, -60.0) == (SurfaceKind.GROUND, pytest.approx(-8.0, abs=0.01))


def test_connected_across_shore_island_and_a_narrow_strip(tmp_path: Path) -> None:
    lake = default_world(HOME)
    assert lake.connected((0.0, 0.0), (0.0, 10.0))
    assert not lake.connected((0.0, 0.0), (0.0, 60.0))
    assert lake.connected((0.0, 30.0), (0.0, 90.0))
    assert not lake.connected((0.0, 30.0), (50.0, 60.0))
    assert lake.connected((3.0, 4.0), (3.0, 4.0))
    hills = load_world(HILLS, HOME)
    assert not hills.connected((50.0, 30.0), (50.0, 70.0))  # across the island
    assert hills.connected((30.0, 50.0), (30.0, 60.0))
    # two pools 0.6 m apart: the land between must be seen (sampled at <= 0.5 m)
    data = base_world()
    data["water"] = [{"name": "a", "geometry": {"type": "Polygon",
                                                "coordinates": [square(0, 10, 10, 20)]}},
                     {"name": "b", "geometry": {"type": "Polygon",
                                                "coordinates": [square(0, 20.6, 10, 30)]}}]
    strip = load_world(write_json(tmp_path, data), HOME)
    assert strip.surface_at(5.0, 20.3)[0] is SurfaceKind.GROUND
    assert not strip.connected((5.0, 11.0), (5.0, 29.0))
    assert strip.connected((5.0, 11.0), (5.0, 19.0))


def test_point_in_polygon_matches_the_rectangle(tmp_path: Path) -> None:
    world = load_world(write_json(tmp_path, base_world()), HOME)
    rng = np.random.default_rng(7)
    pts = rng.uniform(5.0, 25.0, size=(2000, 2))
    ring = world.water_bodies[0].rings_ne_m[0]
    n_lo, n_hi, e_lo, e_hi = ring[:, 0].min(), ring[:, 0].max(), ring[:, 1].min(), ring[:, 1].max()
    margin = 1e-6  # points on the edge may go either way
    for n, e in pts:
        if min(abs(n - n_lo), abs(n - n_hi), abs(e - e_lo), abs(e - e_hi)) < margin:
            continue
        inside = bool(n_lo < n < n_hi and e_lo < e < e_hi)
        assert (world.water_at(n, e) is not None) is inside, (n, e)


def test_height_grid_is_bilinear_inside_and_flat_outside(tmp_path: Path) -> None:
    sw_lat, sw_lon, _ = HOME.lla_from_ned(-10.0, -20.0, 0.0)
    data = {"ground": {"altitude_m": 480.0,
                       "grid": {"sw_lat_deg": sw_lat, "sw_lon_deg": sw_lon, "spacing_m": 10.0,
                                "heights_alt_m": [[490.0, 492.0, 494.0], [500.0, 502.0, 510.0]]}}}
    world = load_world(write_json(tmp_path, data), HOME)
    g = world.ground_height_alt_m
    assert g(-10.0, -20.0) == pytest.approx(490.0, abs=1e-6)  # south-west node
    assert g(-10.0, 0.0) == pytest.approx(494.0, abs=1e-6)  # south row, third column
    assert g(0.0, -20.0) == pytest.approx(500.0, abs=1e-6)  # north row
    assert g(0.0, 0.0) == pytest.approx(510.0, abs=1e-6)  # north-east node
    assert g(-5.0, -15.0) == pytest.approx((490 + 492 + 500 + 502) / 4, abs=1e-6)
    assert g(-5.0, -5.0) == pytest.approx((492 + 494 + 502 + 510) / 4, abs=1e-6)
    assert g(-7.5, -20.0) == pytest.approx(490 + 0.25 * 10, abs=1e-6)
    assert g(5.0, 0.0) == 480.0 and g(-10.0, 10.0) == 480.0  # outside: the flat base
    assert world.surface_at(0.0, 0.0) == (SurfaceKind.GROUND, pytest.approx(488.0 - 510.0))
    assert "height grid 2x3 at 10 m" in world.describe()


# ---------------------------------------------------------------------------- validation
def _set(data: dict, path: tuple, value: object) -> dict:
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


FAR = [[47.397742, 8.545594], [47.3978, 8.545594], [47.3978, 8.5457], [47.397742, 8.545594]]

BAD_JSON = {
    "ring_too_short": (("water", 0, "geometry", "coordinates", 0),
                       [lonlat(10, 10), lonlat(10, 20), lonlat(10, 10)],
                       ["water[0].geometry.coordinates[0]", "at least 4"]),
    "ring_not_closed": (("water", 0, "geometry", "coordinates", 0),
                        [lonlat(10, 10), lonlat(10, 20), lonlat(20, 20), lonlat(20, 10)],
                        ["water[0].geometry.coordinates[0]", "not closed"]),
    "latitude_out_of_range": (("water", 0, "geometry", "coordinates", 0, 1), [8.5, 95.0],
                              ["water[0].geometry.coordinates[0][1] latitude", "-90..90"]),
    "lat_lon_swapped": (("water", 0, "geometry", "coordinates", 0), FAR,
                        ["water[0].geometry.coordinates[0][0]", "km from home", "swapped"]),
    "negative_sigma": (("wind", "gust_sigma_m_s"), -1.0, ["wind.gust_sigma_m_s", "got -1"]),
    "unknown_key": (("wind", "speeed_m_s"), 3.0,
                    ["wind.speeed_m_s", "unknown key", "speed_m_s, from_deg, gust_sigma_m_s"]),
    "unknown_top_key": (("lakes",), [], ["lakes", "unknown key", "ground, water, wind"]),
    "not_a_number": (("ground", "altitude_m"), "488", ["ground.altitude_m", "must be a number"]),
    "bool_is_not_a_number": (("wind", "speed_m_s"), True, ["wind.speed_m_s", "must be a number"]),
    "line_string": (("water", 0, "geometry", "type"), "LineString",
                    ["water[0].geometry.type", "Polygon or MultiPolygon"]),
    "both_geometry_and_file": (("water", 0, "geojson"), "x.geojson",
                               ["water[0]", "exactly one of 'geometry'"]),
    "ragged_grid": (("ground", "grid"),
                    {"sw_lat_deg": 47.397, "sw_lon_deg": 8.545, "spacing_m": 5.0,
                     "heights_alt_m": [[488.0, 489.0], [488.0]]},
                    ["ground.grid.heights_alt_m[1]", "same number"]),
    "zero_spacing": (("ground", "grid"),
                     {"sw_lat_deg": 47.397, "sw_lon_deg": 8.545, "spacing_m": 0.0,
                      "heights_alt_m": [[488.0, 489.0], [488.0, 488.0]]},
                     ["ground.grid.spacing_m", "> 0"]),
    "short_wave_period": (("waves",), {"significant_height_m": 0.1, "peak_period_s": 0.5},
                          ["waves.peak_period_s", "1..30"]),
    "missing_geojson_file": (("water", 0), {"geojson": "nowhere.geojson"},
                             ["water[0].geojson", "cannot read", "nowhere.geojson"]),
}


@pytest.mark.parametrize("case", sorted(BAD_JSON))
def test_validation_error_names_the_place(tmp_path: Path, case: str) -> None:
    path, value, words = BAD_JSON[case]
    file = write_json(tmp_path, _set(base_world(), path, value), name=f"{case}.json")
    with pytest.raises(WorldError) as info:
        load_world(file, HOME)
    msg = str(info.value)
    assert msg.startswith(f"{file}: ") and "\n" not in msg
    for word in words:
        assert word in msg, (word, msg)


BAD_TEXT = {
    "toml_syntax.toml": ("[wind]\nspeed_m_s = 3\nfrom_deg = = 270\n", ["invalid TOML", "line 3"]),
    "json_syntax.json": ('{\n  "wind": {"speed_m_s": 3,}\n}\n', ["invalid JSON", "line 2"]),
    "nan.toml": ("[wind]\nspeed_m_s = nan\n", ["wind.speed_m_s", "finite"]),
    "world.yaml": ("wind: {}\n", ["ends in .toml or .json"]),
    "geojson_ref.toml": ('[[water]]\ngeojson = "ponds.geojson"\n', ["ponds.geojson", "line 1",
                                                                      "invalid JSON"]),
    "not_feature_collection.toml": ('[[water]]\ngeojson = "fc.geojson"\n',
                                    ["fc.geojson", "FeatureCollection"]),
}


@pytest.mark.parametrize("name", sorted(BAD_TEXT))
def test_file_errors_name_the_file_and_line(tmp_path: Path, name: str) -> None:
    text, words = BAD_TEXT[name]
    (tmp_path / "ponds.geojson").write_text("{oops", encoding="utf-8")
    (tmp_path / "fc.geojson").write_text('{"type": "Feature"}', encoding="utf-8")
    file = tmp_path / name
    file.write_text(text, encoding="utf-8")
    with pytest.raises(WorldError) as info:
        load_world(file, HOME)
    msg = str(info.value)
    assert "\n" not in msg
    for word in words:
        assert word in msg, (word, msg)


def test_missing_world_file(tmp_path: Path) -> None:
    with pytest.raises(WorldError, match=r"nope\.toml: cannot read"):
        load_world(tmp_path / "nope.toml", HOME)


def test_toml_and_json_give_the_same_world(tmp_path: Path) -> None:
    data = tomllib.loads(BREEZY.read_text(encoding="utf-8"))
    as_json = write_json(tmp_path, data, name="breezy_lake.json")
    a, b = load_world(BREEZY, HOME, seed=3), load_world(as_json, HOME, seed=3)
    assert a.describe() == b.describe().replace(".json", ".toml")
    for wa, wb in zip(a.water_bodies, b.water_bodies, strict=True):
        assert wa.name == wb.name and wa.level_alt_m == wb.level_alt_m
        for ra, rb in zip(wa.rings_ne_m, wb.rings_ne_m, strict=True):
            assert np.array_equal(ra, rb)
    for t in (0.0, 1.5, 77.7):
        assert np.array_equal(a.wind_ned(t), b.wind_ned(t))
        assert np.array_equal(a.water_disturbance(t, params=P), b.water_disturbance(t, params=P))


def test_multipolygon_and_geojson_features(tmp_path: Path) -> None:
    data = base_world()
    data["water"] = [
        {"name": "twins", "level_alt_m": 487.0,
         "geometry": {"type": "MultiPolygon", "coordinates": [[square(0, 0, 5, 5)],
                                                              [square(20, 0, 25, 5)]]}},
        {"geojson": "more.geojson", "level_alt_m": 486.0},
    ]
    fc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "west"},
         "geometry": {"type": "Polygon", "coordinates": [square(0, -30, 5, -25)]}},
        {"type": "Feature", "properties": {"level_alt_m": 490.0},
         "geometry": {"type": "Polygon", "coordinates": [square(0, 30, 5, 35)]}}]}
    (tmp_path / "more.geojson").write_text(json.dumps(fc), encoding="utf-8")
    world = load_world(write_json(tmp_path, data), HOME)
    assert [b.name for b in world.water_bodies] == ["twins#1", "twins#2", "west", "water2#2"]
    assert [b.level_alt_m for b in world.water_bodies] == [487.0, 487.0, 486.0, 490.0]
    assert world.surface_at(22.0, 2.0) == (SurfaceKind.WATER, pytest.approx(1.0))
    assert world.surface_at(2.0, 32.0) == (SurfaceKind.WATER, pytest.approx(-2.0))


# ---------------------------------------------------------------------------- disturbances
def test_disturbances_are_pure_functions_of_time_and_seed() -> None:
    times = [0.0, 10.02, 3.3, 1e4, 10.02, 0.0, 523.14]
    a = load_world(BREEZY, HOME, seed=1)
    forward = [a.wind_ned(t) for t in times]
    backward = [a.wind_ned(t) for t in reversed(times)][::-1]
    b = load_world(BREEZY, HOME, seed=1)
    fresh = [b.wind_ned(t) for t in times]
    for x, y, z in zip(forward, backward, fresh, strict=True):
        assert np.array_equal(x, y) and np.array_equal(x, z)
    assert np.array_equal(forward[1], forward[4]) and np.array_equal(forward[0], forward[5])
    for t in times:
        assert np.array_equal(a.water_disturbance(t, 0.4, params=P), b.water_disturbance(t, 0.4, params=P))
    c = load_world(BREEZY, HOME, seed=2)
    assert not np.allclose(a.wind_ned(10.02), c.wind_ned(10.02))
    assert not np.allclose(a.water_disturbance(10.02, params=P), c.water_disturbance(10.02, params=P))
    assert a.seed == 1 and "seed 1" in a.describe()


def test_the_hull_s_wind_and_waves_together_are_the_same_bits_as_apart() -> None:
    """A sailing period takes the gusts and the waves in one pair of compiled calls
    (World._wind_wave_floats): the floats of wind_ned and wave_acceleration_ne_m_s2, also in
    a world that went through pickle (its scratch buffer's views are made again)."""
    import pickle

    a = load_world(BREEZY, HOME, seed=4)
    b = pickle.loads(pickle.dumps(a))
    assert a._hull_fast and b._hull_fast  # gusts and waves both vary in this world
    for world in (a, b):
        for t in (0.0, 0.02, 10.02, 3.3, 1e4, 523.14):
            w, acc = world.wind_ned(t), world.wave_acceleration_ne_m_s2(t)
            assert world._wind_wave_floats(t) == (float(w[0]), float(w[1]), float(acc[0]),
                                                  float(acc[1]))
            assert np.array_equal(world.water_disturbance(t, 0.4, 3.0, 4.0, params=P),
                                  np.array(world.hull_floats(t, 0.4, 3.0, 4.0, P)))


def _windy(tmp_path: Path, wind: dict, waves: dict | None = None, seed: int = 0) -> World:
    data = base_world()
    data["wind"] = wind
    if waves:
        data["waves"] = waves
    return load_world(write_json(tmp_path, data), HOME, seed=seed)


@pytest.mark.parametrize("seed", [0, 5])
def test_gust_statistics_follow_the_dryden_intensities(tmp_path: Path, seed: int) -> None:
    world = _windy(tmp_path, {"speed_m_s": 5.0, "from_deg": 270.0, "gust_sigma_m_s": 1.5,
                              "gust_alt_m": 10.0}, seed=seed)
    t = np.arange(0.0, 20000.0, 0.2)
    w = world.wind_ned_series(t)
    assert np.array_equal(w[123], world.wind_ned(t[123]))
    # from the west: it blows toward the east
    assert w.mean(axis=0) == pytest.approx([0.0, 5.0, 0.0], abs=0.15)
    _, sigma_w, _, _ = dryden_low_altitude(1.5, 10.0)
    assert sigma_w < 1.5
    assert w[:, 1].std() == pytest.approx(1.5, rel=0.1)  # along the wind
    assert w[:, 0].std() == pytest.approx(1.5, rel=0.1)  # across it
    assert w[:, 2].std() == pytest.approx(sigma_w, rel=0.1)


def test_mean_wind_direction_is_where_it_blows_from(tmp_path: Path) -> None:
    north = _windy(tmp_path, {"speed_m_s": 3.0, "from_deg": 0.0})
    assert north.wind_ned(7.0) == pytest.approx([-3.0, 0.0, 0.0])
    south_west = _windy(tmp_path, {"speed_m_s": 2.0, "from_deg": 225.0})
    assert south_west.wind_ned(0.0) == pytest.approx([math.sqrt(2), math.sqrt(2), 0.0])


def test_current_flows_toward_its_direction_and_per_water_body(tmp_path: Path) -> None:
    data = base_world()
    data["wind"] = {}
    data["current"] = {"speed_m_s": 0.2, "toward_deg": 90.0}
    data["water"].append({"name": "river", "current": {"speed_m_s": 0.5, "toward_deg": 180.0},
                          "geometry": {"type": "Polygon", "coordinates": [square(-20, 0, -10, 50)]}})
    world = load_world(write_json(tmp_path, data), HOME)
    assert world.water_disturbance(3.0, params=P) == pytest.approx([0.0, 0.2, 0.0, 0.0, 0.0], abs=1e-12)
    assert world.water_disturbance(3.0, 1.0, 15.0, 15.0, params=P)[:2] == pytest.approx([0.0, 0.2], abs=1e-12)
    assert (world.water_disturbance(3.0, 1.0, -15.0, 25.0, params=P)[:2]
            == pytest.approx([-0.5, 0.0], abs=1e-12))
    assert "current 0.2 m/s toward 90° (per water body)" in world.describe()


def test_wind_pushes_the_hull_in_its_body_frame(tmp_path: Path) -> None:
    world = _windy(tmp_path, {"speed_m_s": 4.0, "from_deg": 270.0})
    force = 0.5 * P.air.rho_air_kg_m3 * P.water.wind_drag_area_m2 * 16.0
    assert world.water_disturbance(0.0, params=P) == pytest.approx([0, 0, 0, force, 0], abs=1e-12)
    # heading east: the wind from behind pushes it forward
    assert (world.water_disturbance(0.0, math.pi / 2, params=P)
            == pytest.approx([0, 0, force, 0, 0], abs=1e-12))


def test_waves_have_the_significant_height_and_push_along_their_travel(tmp_path: Path) -> None:
    world = _windy(tmp_path, {}, {"significant_height_m": 0.2, "peak_period_s": 2.0,
                                  "from_deg": 180.0}, seed=4)
    t = np.arange(0.0, 3000.0, 0.05)
    eta = np.array([world.wave_elevation_m(x) for x in t[::5]])
    assert 4.0 * eta.std() == pytest.approx(0.2, rel=0.1)
    tau = np.array([world.water_disturbance(x, params=P) for x in t[:4000]])
    assert np.all(tau[:, :2] == 0.0) and np.all(tau[:, 4] == 0.0)
    assert np.all(tau[:, 3] == pytest.approx(0.0, abs=1e-9))  # from the south: only along n
    accel = np.array([world.wave_acceleration_ne_m_s2(x)[0] for x in t[:4000]])
    assert tau[:, 2] == pytest.approx((P.air.mass_kg - P.water.X_udot_kg) * accel)
    assert 0.3 < tau[:, 2].std() < 30.0 and abs(tau[:, 2].mean()) < 0.2 * tau[:, 2].std()


def test_calm_world_is_calm() -> None:
    world = World.flat(HOME)
    assert world.describe() == "world flat: no water, flat ground, calm"
    assert np.all(world.wind_ned(5.0) == 0.0) and np.all(world.water_disturbance(5.0, 1.0, params=P) == 0.0)


# ---------------------------------------------------------------------------- the SITL
def test_sitl_uses_the_world_file() -> None:
    port = free_port(socket.SOCK_DGRAM)
    sitl = Sitl(SitlConfig(urls=[f"udpout:127.0.0.1:{port}"], world_path=HILLS, seed=9,
                           duration_s=0.1, speedup=0.0))
    try:
        assert sitl.vehicle.world.seed == 9
        assert [b.name for b in sitl.vehicle.world.water_bodies] == ["north_pond", "south_pond"]
    finally:
        sitl.links.close()
    default = Sitl(SitlConfig(urls=[f"udpout:127.0.0.1:{port}"]))
    try:
        assert [b.name for b in default.vehicle.world.water_bodies] == ["lake"]
    finally:
        default.links.close()


def _amsim_run(*args: str) -> subprocess.CompletedProcess:
    port = free_port(socket.SOCK_DGRAM)
    cmd = [sys.executable, "-m", "amsim.cli", "run", "--duration", "1", "--speedup", "0",
           "--tcp", "off", "--out", f"udpout:127.0.0.1:{port}", "--state", "off", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)


def test_run_with_a_bad_world_file_exits_with_one_line(tmp_path: Path) -> None:
    bad = write_json(tmp_path, _set(base_world(), ("wind", "gust_sigma_m_s"), -2.0), "bad.json")
    proc = _amsim_run("--world", str(bad))
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ")
    assert "bad.json: wind.gust_sigma_m_s" in lines[0]
    assert "amsim: stopped" not in proc.stdout


def test_run_with_the_breezy_lake_starts_and_stops() -> None:
    proc = _amsim_run("--world", str(BREEZY.relative_to(ROOT)), "--seed", "2")
    assert proc.returncode == 0, proc.stderr
    assert "amsim: world breezy_lake.toml: 1 water body (lake), flat ground, wind 4 m/s" in proc.stdout
    assert "seed 2" in proc.stdout and "amsim: stopped" in proc.stdout


def test_the_spectra_are_the_c_librarys_on_every_cpu():
    """The gusts' frequency bins and the waves' spectrum, element by element as scalar C
    library calls compute them: NumPy's array exp and pow are chosen by the CPU (with AVX-512
    they differed from the C library's in the last bit for ~5 % of inputs, and the breezy
    golden trace parted at 0 s on such a machine)."""
    from amsim.world import geomspace, jonswap

    edges = geomspace(0.013, 41.0, 81)
    step = (math.log10(41.0) - math.log10(0.013)) / 80
    want = [0.013] + [math.pow(10.0, math.log10(0.013) + i * step) for i in range(1, 80)] + [41.0]
    assert np.allclose(edges, want, rtol=1e-15, atol=0.0)  # linspace's own rounding aside
    y = np.linspace(math.log10(0.013), math.log10(41.0), 81)
    assert edges[1:-1].tolist() == [math.pow(10.0, v) for v in y[1:-1]]
    omega = np.linspace(0.3, 3.0, 97)
    hs, tp, gamma = 0.4, 4.0, 3.3
    wp = 2.0 * math.pi / tp
    for w, s in zip(omega.tolist(), jonswap(omega, hs, tp, gamma).tolist(), strict=True):
        pm = (5.0 / 16.0) * hs ** 2 * wp ** 4 * math.pow(w, -5.0) * math.exp(-1.25 * math.pow(w / wp, -4.0))
        sig = 0.07 if w <= wp else 0.09
        peak = math.pow(gamma, math.exp(-0.5 * ((w - wp) / (sig * wp)) ** 2))
        assert s == (1.0 - 0.287 * math.log(gamma)) * pm * peak
