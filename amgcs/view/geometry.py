"""What the Rerun view draws, as numbers: a mission's points and planned path in the view's
NED frame, and triangles of a polygon (a lake's surface). No Rerun here.

Positions convert with the one geodesy, :class:`amsim.geo.Home` (the view's origin is a
``Home``): the same NED the vehicle and its world use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from amsim.geo import Home
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import LAT_LON_FRAMES, MissionItem
from amsim.mission_files import MissionPlan, item_label

__all__ = ["SAME_PLACE_M", "Marks", "MissionGeometry", "mission_geometry", "triangulate_polygon"]

#: Mission items closer than this (3D) are one mark with one label ("2 LAND · 4 RTL").
SAME_PLACE_M = 0.5

_AMSL_FRAMES = frozenset({mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT})


def triangulate_polygon(ring: np.ndarray) -> np.ndarray:
    """Triangles of a simple polygon by ear clipping.

    Parameters
    ----------
    ring
        ``(k, 2)`` vertices in order (either winding); a closing vertex equal to the
        first is ignored.

    Returns
    -------
    numpy.ndarray
        ``(k - 2, 3)`` vertex indices into ``ring`` (fewer for a degenerate ring).
    """
    pts = np.asarray(ring, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n > 1 and np.allclose(pts[0], pts[-1]):
        n -= 1
    if n < 3:
        return np.zeros((0, 3), dtype=np.uint32)
    p = pts[:n]
    area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    idx = list(range(n)) if area > 0 else list(range(n - 1, -1, -1))
    tris: list[tuple[int, int, int]] = []
    eps = 1e-12 * max(1.0, float(np.ptp(p, axis=0).max()) ** 2)
    while len(idx) > 3:
        k = _ear(p, idx, eps)
        if k is None:
            break  # no ear: self-intersecting or degenerate; keep what we have
        m = len(idx)
        tris.append((idx[k - 1], idx[k], idx[(k + 1) % m]))
        del idx[k]
    if len(idx) == 3:
        tris.append((idx[0], idx[1], idx[2]))
    return np.array(tris, dtype=np.uint32).reshape(-1, 3)


def _ear(p: np.ndarray, idx: list[int], eps: float) -> int | None:
    """The position in ``idx`` of a corner that is an ear (convex, no other vertex inside)."""
    m = len(idx)
    for k in range(m):
        i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % m]
        a, b, c = p[i0], p[i1], p[i2]
        cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if cross <= eps:
            continue  # reflex or flat corner
        others = np.array([j for j in idx if j not in (i0, i1, i2)], dtype=int)
        if len(others):
            q = p[others]
            d1 = (b[0] - a[0]) * (q[:, 1] - a[1]) - (b[1] - a[1]) * (q[:, 0] - a[0])
            d2 = (c[0] - b[0]) * (q[:, 1] - b[1]) - (c[1] - b[1]) * (q[:, 0] - b[0])
            d3 = (a[0] - c[0]) * (q[:, 1] - c[1]) - (a[1] - c[1]) * (q[:, 0] - c[0])
            if np.any((d1 >= -eps) & (d2 >= -eps) & (d3 >= -eps)):
                continue  # another vertex inside this ear
        return k
    return None


@dataclass(frozen=True)
class MissionGeometry:
    """A mission drawn in the view's NED frame: positioned items and the planned path."""

    seqs: tuple[int, ...]
    points: np.ndarray  # (k, 3) NED of the items with a place
    labels: tuple[str, ...]
    path: np.ndarray  # (m, 3) the planned path, from home

    def marks(self, home_ned: tuple[float, float, float] | None = None,
              same_place_m: float = SAME_PLACE_M) -> Marks:
        """The points to draw, one per place: items at one place share a point and a
        label (``"2 LAND · 4 RTL"``), so labels do not pile up; items at home (within
        ``same_place_m`` of ``home_ned``) are left to the home's label (:attr:`Marks.at_home`)."""
        points: list[np.ndarray] = []
        labels: list[list[str]] = []
        at_home: list[str] = []
        home = None if home_ned is None else np.asarray(home_ned, dtype=float)
        for p, label in zip(self.points, self.labels, strict=True):
            if home is not None and np.linalg.norm(p - home) < same_place_m:
                at_home.append(label)
                continue
            for k, q in enumerate(points):
                if np.linalg.norm(p - q) < same_place_m:
                    labels[k].append(label)
                    break
            else:
                points.append(p)
                labels.append([label])
        return Marks(np.array(points, dtype=float).reshape(-1, 3), tuple(" · ".join(x) for x in labels),
                     tuple(at_home))


@dataclass(frozen=True)
class Marks:
    """A mission's points as drawn: one per place, and the labels of the items at home."""

    points: np.ndarray  # (k, 3) NED
    labels: tuple[str, ...]
    at_home: tuple[str, ...]


class _Path:
    """The planned path as it is walked item by item."""

    def __init__(self, origin: Home, home_lla: tuple[float, float, float]) -> None:
        self.origin = origin
        self.base_alt_m = float(home_lla[2])
        self.home = np.array(origin.ned_from_lla(*home_lla))
        self.prev = self.home.copy()
        self.path: list[np.ndarray] = [self.home]

    def down_of(self, item: MissionItem, fallback: float) -> float:
        """The item's NED down: GLOBAL frames are AMSL; the others (relative, terrain, MISSION)
        above home."""
        if not math.isfinite(item.z):
            return fallback
        alt = item.z if item.frame in _AMSL_FRAMES else item.z + self.base_alt_m
        return self.origin.alt_m - alt

    def ground_down(self) -> float:
        return self.origin.alt_m - self.base_alt_m

    def point_of(self, item: MissionItem) -> np.ndarray | None:
        """Where the item puts the vehicle (None for an item without a place)."""
        c = item.command
        if item.frame in LAT_LON_FRAMES and (item.x, item.y) != (0, 0):
            n, e, _ = self.origin.ned_from_lla(item.lat_deg, item.lon_deg, self.base_alt_m)
            d = self.ground_down() if c == mavlink.MAV_CMD_NAV_LAND else self.down_of(item, self.prev[2])
            return np.array([n, e, d])
        if c == mavlink.MAV_CMD_NAV_TAKEOFF:
            return np.array([self.prev[0], self.prev[1], self.down_of(item, self.prev[2])])
        if c == mavlink.MAV_CMD_NAV_LAND:
            return np.array([self.prev[0], self.prev[1], self.ground_down()])
        if c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self.path.append(np.array([self.home[0], self.home[1], self.prev[2]]))
            return self.home.copy()
        return None


def mission_geometry(plan: MissionPlan, frame_origin: Home,
                     home_lla: tuple[float, float, float] | None = None) -> MissionGeometry:
    """Where the items of ``plan`` are, and the path the vehicle is planned to take.

    Items with a position (lat/lon frames, lat/lon set) are placed at it; ``NAV_TAKEOFF``
    without one climbs above the previous point; ``NAV_LAND`` without one descends to
    home's level below it; ``NAV_RETURN_TO_LAUNCH`` goes back to home and down. Relative
    altitudes (every frame but GLOBAL and GLOBAL_INT, which are AMSL) are above
    ``home_lla`` (else the plan's planned home, else the origin).

    Parameters
    ----------
    plan
        The mission.
    frame_origin
        The origin of the NED frame.
    home_lla
        The vehicle's home (lat deg, lon deg, alt m AMSL), if known.

    Returns
    -------
    MissionGeometry
    """
    home = home_lla or plan.planned_home or (frame_origin.lat_deg, frame_origin.lon_deg, frame_origin.alt_m)
    walk = _Path(frame_origin, home)
    seqs: list[int] = []
    points: list[np.ndarray] = []
    labels: list[str] = []
    for seq, item in enumerate(plan.items):
        pt = walk.point_of(item)
        if pt is None:
            continue
        seqs.append(seq)
        points.append(pt)
        labels.append(f"{seq} {item_label(item)}")
        walk.path.append(pt)
        walk.prev = pt
    return MissionGeometry(tuple(seqs), np.array(points, dtype=float).reshape(-1, 3), tuple(labels),
                           np.array(walk.path, dtype=float).reshape(-1, 3))
