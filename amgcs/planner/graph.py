"""The planner's graph and search: a grid over the world, one layer per environment.

Cells of ``spacing_m`` cover the box around start and goal (with a margin, grown over the
lakes and no-fly areas it touches). A cell's centre is ground or water
(:meth:`amsim.world.World.surface_at`); each cell has a surface node (``"ground"`` or
``"water"``) and, where flight is allowed (no neighbour in a no-fly area, the terrain below
the cruise altitude's clearance), an ``"air"`` node. Edges join the 8 neighbours of a
layer (ground ones within the slope limit; ground to water across a shore, half the length
priced in each), and a surface node to the air node above it (a takeoff) and back (a
landing). Each edge carries ``time`` (s) and ``energy`` (Wh) from :mod:`.costs`; the graph is
built as numpy edge arrays, a direction at a time, and searched with
``scipy.sparse.csgraph.dijkstra`` (predecessors) on the objective. The 8-neighbour grid makes a path at most
``1 / cos(22.5 deg) = 1.082`` times the straight one (the discretisation bound);
:func:`simplify` then pulls each leg straight where the world allows.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from amgcs.planner.costs import CRUISE_ALT_M, CostModel
from amsim.world import SurfaceKind, World

__all__ = ["MAX_SLOPE", "EdgeGraph", "Grid", "LayeredGraph", "Leg", "build_graph", "leg_cost", "path_cost",
           "search", "shortest_path", "simplify"]

MAX_SLOPE = 0.25  # rise over run the rover is allowed to drive (planner assumption)
MARGIN_M = 3.0  # a straightened leg keeps this far from another environment or a no-fly area
# ... and an air leg AIR_MARGIN_M, or this many seconds of its speed if more, from a no-fly area
# or the terrain: with the data-sheet GPS the robot cut a corner 5.7 m off a no-fly area into it
# at 2 m/s (wide_river's air-only route) and at 5 m/s
AIR_MARGIN_M, AIR_MARGIN_S = 6.0, 1.5
LAND_MARGIN_M = 3.0  # takeoffs and landings (but at the start and goal) keep this far from a shore
CLEARANCE_M = 1.0  # terrain must stay this far under the cruise altitude
RECUT_STEP_M = 0.25  # legs are cut at shorelines found to this step
MAX_GROW_M = 500.0  # how far the grid grows round a lake or no-fly area
STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


@dataclass(frozen=True)
class Leg:
    """One environment's stretch: ``points_ne`` from its first point to its last (m)."""

    environment: str
    points_ne: tuple[tuple[float, float], ...]
    speed_m_s: float

    @property
    def distance_m(self) -> float:
        p = np.asarray(self.points_ne)
        return float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0


@dataclass(frozen=True)
class Grid:
    """Cell centres ``n0 + i * spacing``, ``e0 + j * spacing``; surface kind per cell."""

    n0_m: float
    e0_m: float
    spacing_m: float
    shape: tuple[int, int]
    wet: np.ndarray  # (rows, cols) bool
    ground_d_m: np.ndarray  # surface height, NED down
    flyable: np.ndarray  # (rows, cols) bool
    barred: np.ndarray  # in a no-fly area
    too_high: np.ndarray  # terrain above the ceiling
    shore: np.ndarray  # dry cells next to water: no driving from one to another (the rover
    # cuts corners: a path along the shore would dip into the water)
    cruise_alt_m: float = CRUISE_ALT_M  # the air layer's altitude above home

    def ne(self, i: int, j: int) -> tuple[float, float]:
        return self.n0_m + i * self.spacing_m, self.e0_m + j * self.spacing_m

    def cell(self, n: float, e: float) -> tuple[int, int]:
        i = round((n - self.n0_m) / self.spacing_m)
        j = round((e - self.e0_m) / self.spacing_m)
        return min(max(i, 0), self.shape[0] - 1), min(max(j, 0), self.shape[1] - 1)


def make_grid(world: World, start: tuple[float, float], goal: tuple[float, float],
              spacing_m: float | None = None, cruise_alt_m: float = CRUISE_ALT_M) -> Grid:
    """The grid over start, goal and a margin of a quarter of their distance (at least 30 m)."""
    dist = math.hypot(goal[0] - start[0], goal[1] - start[1])
    margin = max(30.0, 0.25 * dist)
    lo = np.minimum(start, goal) - margin
    hi = np.maximum(start, goal) + margin
    lo, hi = _around_features(world, lo, hi)
    span = float(np.max(hi - lo))
    h = spacing_m or min(10.0, max(2.0, span / 60.0))
    rows, cols = math.ceil((hi[0] - lo[0]) / h) + 1, math.ceil((hi[1] - lo[1]) / h) + 1
    n = lo[0] + h * np.arange(rows)[:, None] + 0.0 * np.arange(cols)[None, :]
    e = lo[1] + h * np.arange(cols)[None, :] + 0.0 * np.arange(rows)[:, None]
    wet = world.is_water_many(n.ravel(), e.ravel()).reshape(n.shape)
    barred = world.no_fly_many(n.ravel(), e.ravel()).reshape(n.shape)
    d = np.array([[world.surface_at(a, b)[1] for a, b in zip(rn, re, strict=True)]
                  for rn, re in zip(n, e, strict=True)])
    too_high = -d > cruise_alt_m - CLEARANCE_M
    near, keep_off = wet.copy(), barred.copy()
    for di, dj in STEPS:  # a cell's neighbours (np.roll wraps, harmless at the box's edge)
        near |= np.roll(np.roll(wet, di, axis=0), dj, axis=1)
        keep_off |= np.roll(np.roll(barred, di, axis=0), dj, axis=1)
    return Grid(float(lo[0]), float(lo[1]), h, (rows, cols), wet, d, ~keep_off & ~too_high,
                barred, too_high, near & ~wet, cruise_alt_m)


def _around_features(world: World, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grow the box over every water body and no-fly area it touches (so a route may go
    round them), plus :data:`MARGIN_M` and a cell, at most :data:`MAX_GROW_M` each way."""
    lo0, hi0 = lo.copy(), hi.copy()
    for feature in (*world.water_bodies, *world.no_fly):
        ring = feature.rings_ne_m[0]
        f_lo, f_hi = ring.min(axis=0), ring.max(axis=0)
        if (f_lo <= hi0).all() and (f_hi >= lo0).all():
            lo = np.minimum(lo, f_lo - 2 * MARGIN_M)
            hi = np.maximum(hi, f_hi + 2 * MARGIN_M)
    return np.maximum(lo, lo0 - MAX_GROW_M), np.minimum(hi, hi0 + MAX_GROW_M)


def cruise_speed(model: CostModel, env: str, objective: str) -> float:
    """The cruise speed that minimises the objective per metre (heading north: in wind the
    choice is per leg by :func:`leg_cost`'s caller)."""
    key = 0 if objective == "time" else 1
    return min(model.speeds(env), key=lambda v: model.per_metre(env, v, 0.0)[key])


def _cost(model: CostModel, env: str, speed: float, a: tuple[float, float], b: tuple[float, float]
          ) -> tuple[float, float]:
    dn, de = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dn, de)
    if length == 0.0:
        return 0.0, 0.0
    t, e = model.per_metre(env, speed, math.degrees(math.atan2(de, dn)))
    return t * length, e * length


@dataclass(frozen=True)
class LayeredGraph:
    """The layered grid graph: cell ``(i, j)``'s surface node is ``i * cols + j`` (its layer
    ``"ground"`` or ``"water"`` by the cell's kind), its air node ``rows * cols`` more."""

    shape: tuple[int, int]
    wet: np.ndarray
    edges: EdgeGraph

    def index(self, node: tuple[str, int, int]) -> int:
        """The node's number, -1 for a surface layer the cell does not have."""
        layer, i, j = node
        rows, cols = self.shape
        if not (0 <= i < rows and 0 <= j < cols):
            return -1
        c = i * cols + j
        if layer == "air":
            return rows * cols + c
        return c if (layer == "water") == bool(self.wet[i, j]) else -1

    def node(self, k: int) -> tuple[str, int, int]:
        rows, cols = self.shape
        air, c = divmod(k, rows * cols)
        i, j = divmod(c, cols)
        return ("air" if air else ("water" if self.wet[i, j] else "ground")), i, j


def build_graph(grid: Grid, model: CostModel, modes: frozenset[str], objective: str,
                ends: tuple[tuple[int, int], tuple[int, int]] | None = None) -> LayeredGraph:
    """The layered graph as edge arrays, built per neighbour direction with numpy; ``ends``
    (start and goal cells) keep their takeoff and landing edges even when only ``air`` is
    allowed on the surface (the air-only alternative)."""
    speeds = {env: cruise_speed(model, env, objective) for env in ("air", "ground", "water")}
    rows, cols = grid.shape
    n_cells = rows * cols
    cell = np.arange(n_cells).reshape(rows, cols)
    surface_ok = np.where(grid.wet, "water" in modes, "ground" in modes)
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    for di, dj in STEPS:
        length = grid.spacing_m * math.hypot(di, dj)
        heading = math.degrees(math.atan2(dj, di))
        pm = {env: model.per_metre(env, speeds[env], heading) for env in speeds}
        i0, i1 = max(0, -di), rows - max(0, di)
        j0, j1 = max(0, -dj), cols - max(0, dj)
        src = (slice(i0, i1), slice(j0, j1))
        dst = (slice(i0 + di, i1 + di), slice(j0 + dj, j1 + dj))
        mask = surface_ok[src] & surface_ok[dst] & _driveable_many(grid, src, dst, length)
        # half the length priced on each cell's surface (a shore crossing: half in each)
        t_cell = np.where(grid.wet, pm["water"][0], pm["ground"][0]) * (length / 2)
        e_cell = np.where(grid.wet, pm["water"][1], pm["ground"][1]) * (length / 2)
        parts.append((cell[src][mask], cell[dst][mask], (t_cell[src] + t_cell[dst])[mask],
                      (e_cell[src] + e_cell[dst])[mask]))
        if "air" in modes:
            mask = grid.flyable[src] & grid.flyable[dst]
            k = int(mask.sum())
            parts.append((n_cells + cell[src][mask], n_cells + cell[dst][mask],
                          np.full(k, length * pm["air"][0]), np.full(k, length * pm["air"][1])))
    if "air" in modes:
        parts.extend(_vertical(grid, model, surface_ok, ends))
    src_a, dst_a, t_a, e_a = (np.concatenate([p[k] for p in parts]) for k in range(4))
    edges = EdgeGraph(2 * n_cells, src_a, dst_a, {"time": t_a, "energy": e_a})
    return LayeredGraph(grid.shape, grid.wet, edges)


def _vertical(grid: Grid, model: CostModel, surface_ok: np.ndarray,
              ends: tuple[tuple[int, int], tuple[int, int]] | None
              ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Takeoff and landing edges between a cell's surface node and its air node."""
    rows, cols = grid.shape
    allowed = surface_ok & ~_near_other_surface(grid, LAND_MARGIN_M)
    for i, j in ends or ():
        allowed[i, j] = True
    allowed &= grid.flyable
    out = []
    for wet in (False, True):
        c = np.flatnonzero((allowed & (grid.wet == wet)).ravel())
        t, e = model.hop_end("water" if wet else "ground")
        tt, ee = np.full(c.size, t), np.full(c.size, e)
        out.append((c, rows * cols + c, tt, ee))
        out.append((rows * cols + c, c, tt, ee))
    return out


def _near_other_surface(grid: Grid, radius_m: float) -> np.ndarray:
    """Cells within ``radius_m`` (Chebyshev, in whole cells, at least one) of a cell of the
    other surface kind: no takeoff or landing there (the estimate's error would land a robot
    aiming next to a shore on the other side of it)."""
    k = max(1, math.ceil(radius_m / grid.spacing_m))
    wet, dry = grid.wet.copy(), ~grid.wet
    for _ in range(k):  # grow each kind a cell at a time (np.roll wraps: harmless at the edge)
        wet = wet | np.logical_or.reduce([np.roll(np.roll(wet, di, 0), dj, 1) for di, dj in STEPS])
        dry = dry | np.logical_or.reduce([np.roll(np.roll(dry, di, 0), dj, 1) for di, dj in STEPS])
    return np.where(grid.wet, dry, wet)


def _driveable_many(grid: Grid, src: tuple[slice, slice], dst: tuple[slice, slice], run_m: float
                    ) -> np.ndarray:
    wet = grid.wet[src] | grid.wet[dst]
    shore = grid.shore[src] & grid.shore[dst]
    slope = np.abs(grid.ground_d_m[dst] - grid.ground_d_m[src]) / run_m
    return wet | (~shore & (slope <= MAX_SLOPE))


@dataclass(frozen=True)
class EdgeGraph:
    """A directed graph as edge arrays: node ``src[k]`` to ``dst[k]`` costs ``weights[w][k]``
    (``"time"`` s, ``"energy"`` Wh); nodes are ``0 .. n_nodes - 1``."""

    n_nodes: int
    src: np.ndarray
    dst: np.ndarray
    weights: dict[str, np.ndarray]

    def matrix(self, objective: str) -> csr_matrix:
        """The objective's weights as a sparse adjacency matrix (no parallel edges here)."""
        return csr_matrix((self.weights[objective], (self.src, self.dst)),
                          shape=(self.n_nodes, self.n_nodes))


def shortest_path(g: EdgeGraph, source: int, target: int, objective: str) -> list[int] | None:
    """Dijkstra (``scipy.sparse.csgraph.dijkstra`` with predecessors) on ``objective``;
    None: no path."""
    if not (0 <= source < g.n_nodes and 0 <= target < g.n_nodes):
        return None
    dist, pred = dijkstra(g.matrix(objective), directed=True, indices=source,
                          return_predecessors=True)
    if not math.isfinite(dist[target]):
        return None
    path = [target]
    while path[-1] != source:
        path.append(int(pred[path[-1]]))
    return path[::-1]


def path_cost(g: EdgeGraph, path: list[int], objective: str) -> float:
    """The sum of ``objective`` along ``path`` (its edges must exist)."""
    m = g.matrix(objective)
    return float(sum(m[a, b] for a, b in itertools.pairwise(path)))


def search(g: LayeredGraph, source: tuple, target: tuple, objective: str) -> list[tuple] | None:
    """The cheapest node path by ``objective`` (``"time"`` or ``"energy"``), as
    ``(layer, i, j)`` nodes; None: no path."""
    a, b = g.index(source), g.index(target)
    if a < 0 or b < 0:
        return None
    path = shortest_path(g.edges, a, b, objective)
    return None if path is None else [g.node(k) for k in path]


def legs_of(path: list[tuple], grid: Grid, model: CostModel, objective: str,
            start: tuple[float, float], goal: tuple[float, float]) -> list[Leg]:
    """Cut the node path into legs at each change of layer (air versus surface); the first
    and last points are the exact start and goal."""
    legs: list[tuple[str, list[tuple[float, float]]]] = []
    for layer, i, j in path:
        env = "air" if layer == "air" else "surface"
        p = grid.ne(i, j)
        if legs and legs[-1][0] == env:
            legs[-1][1].append(p)
        else:
            legs.append((env, [legs[-1][1][-1]] if legs else [p]))
            if legs[-1][1][-1] != p:
                legs[-1][1].append(p)
    legs[0][1][0] = start
    legs[-1][1][-1] = goal
    out = []
    for env, pts in legs:
        if env == "surface":
            out.extend(_split_surface(pts, grid, model, objective))
        elif len(pts) > 1:
            out.append(Leg("air", tuple(pts), cruise_speed(model, "air", objective)))
    return [leg for leg in out if leg.distance_m > 0 or leg.environment == "air"]


def _split_surface(pts: list[tuple[float, float]], grid: Grid, model: CostModel, objective: str
                   ) -> list[Leg]:
    """A surface stretch as ground and water legs (cut where the cell kind changes)."""
    out: list[tuple[str, list[tuple[float, float]]]] = []
    for p in pts:
        i, j = grid.cell(*p)
        env = "water" if grid.wet[i, j] else "ground"
        if out and out[-1][0] == env:
            out[-1][1].append(p)
        else:
            out.append((env, [out[-1][1][-1]] if out else []))
            out[-1][1].append(p)
    return [Leg(env, tuple(p), cruise_speed(model, env, objective)) for env, p in out if len(p) > 1]


def simplify(leg: Leg, world: World, grid: Grid) -> Leg:
    """Pull a leg straight: drop every point whose neighbours see each other (the same
    surface all along for ground and water; no no-fly area and terrain under the ceiling for
    air), greedily from the first point."""
    pts = list(leg.points_ne)
    out = [pts[0]]
    k = 0
    while k < len(pts) - 1:
        nxt = k + 1
        for m in range(len(pts) - 1, k + 1, -1):
            if _clear(leg.environment, pts[k], pts[m], world, grid, _margin_m(leg)):
                nxt = m
                break
        out.append(pts[nxt])
        k = nxt
    return Leg(leg.environment, tuple(out), leg.speed_m_s)


def _margin_m(leg: Leg) -> float:
    """How far a straightened leg keeps off what it must not touch (m)."""
    if leg.environment != "air":
        return MARGIN_M
    return max(AIR_MARGIN_M, AIR_MARGIN_S * leg.speed_m_s)


def _clear(env: str, a: tuple[float, float], b: tuple[float, float], world: World, grid: Grid,
           margin_m: float = MARGIN_M) -> bool:
    """Whether the straight segment and its sides (``margin_m`` either way: the vehicle cuts
    corners) stay in one environment."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    if length == 0.0:
        return True
    s = np.linspace(0.0, 1.0, max(2, math.ceil(length / 0.5) + 1))
    side = np.array([-(b[1] - a[1]), b[0] - a[0]]) / length
    n = np.concatenate([a[0] + s * (b[0] - a[0]) + k * margin_m * side[0] for k in (0, -1, 1)])
    e = np.concatenate([a[1] + s * (b[1] - a[1]) + k * margin_m * side[1] for k in (0, -1, 1)])
    if env == "air":
        if world.no_fly_many(n, e).any():
            return False
        d = np.array([world.surface_at(x, y)[1] for x, y in zip(n, e, strict=True)])
        return bool((-d <= grid.cruise_alt_m - CLEARANCE_M).all())
    wet = world.is_water_many(n, e)
    if env == "water":
        return bool(wet.all())
    if wet.any():
        return False
    d = np.array([world.surface_at(x, y)[1] for x, y in zip(n, e, strict=True)])
    step = length / (len(s) - 1)
    return bool((np.abs(np.diff(d[:len(s)])) <= MAX_SLOPE * step + 1e-9).all())


def recut(legs: list[Leg], world: World, speeds: dict[str, float]) -> list[Leg]:
    """Merge neighbouring surface legs and cut them again where the straight segments
    actually cross a shoreline (sampled every :data:`RECUT_STEP_M`), so each leg is priced by
    the surface it is on."""
    out: list[Leg] = []
    for leg in legs:
        if leg.environment == "air":
            out.append(leg)
            continue
        pts = list(leg.points_ne)
        if out and out[-1].environment != "air":
            pts = [*_pop_surface(out), *pts[1:]]
        out.extend(_cut_at_shores(pts, world, speeds))
    return out


def _pop_surface(out: list[Leg]) -> list[tuple[float, float]]:
    """The points of the trailing surface legs (removed from ``out``), in order."""
    pts: list[tuple[float, float]] = []
    while out and out[-1].environment != "air":
        leg = out.pop()
        pts = [*leg.points_ne, *pts[1:]] if pts else list(leg.points_ne)
    return pts


def _cut_at_shores(pts: list[tuple[float, float]], world: World, speeds: dict[str, float]) -> list[Leg]:
    legs: list[tuple[str, list[tuple[float, float]]]] = []
    for a, b in itertools.pairwise(pts):
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        k = max(2, math.ceil(length / RECUT_STEP_M) + 1)
        s = np.linspace(0.0, 1.0, k)
        n, e = a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])
        wet = world.is_water_many(n, e)
        for m in range(k):
            env = "water" if wet[m] else "ground"
            p = (float(n[m]), float(e[m]))
            if not legs:
                legs.append((env, [p]))
            elif legs[-1][0] != env:  # the shoreline, to RECUT_STEP_M: the new leg starts here
                if legs[-1][1][-1] != p:
                    legs[-1][1].append(p)
                legs.append((env, [p]))
            elif m == k - 1 and legs[-1][1][-1] != p:
                legs[-1][1].append(p)
    return [Leg(env, tuple(p), speeds[env]) for env, p in legs if len(p) > 1]


def leg_cost(leg: Leg, model: CostModel) -> tuple[float, float]:
    """Predicted (time s, energy Wh) of a leg as flown: per metre along each segment, plus
    the fixed part (an air leg's takeoff and landing, from and onto what is below)."""
    t = e = 0.0
    for a, b in zip(leg.points_ne, leg.points_ne[1:], strict=False):
        dt, de = _cost(model, leg.environment, leg.speed_m_s, a, b)
        t, e = t + dt, e + de
    if leg.environment == "air":
        wt, we = model.air_waypoint.get(leg.speed_m_s, (0.0, 0.0))
        turns = max(0, len(leg.points_ne) - 2)  # the waypoints between its ends
        return t + turns * wt, e + turns * we
    ft, fe = model.fixed(leg.environment, leg.speed_m_s)
    return t + max(ft, 0.0), e + max(fe, 0.0)


def surface_of(world: World, p: tuple[float, float]) -> str:
    return "water" if world.surface_at(*p)[0] is SurfaceKind.WATER else "ground"
