"""The geofence: the FENCE mission (MAVLink mission type 1) as shapes, in latitude/longitude
(what mission files and the ground station hold) and in the local frame (what the vehicle
tests its position against). The one decoder of fence items: the vehicle and the ground
station both read FENCE missions with :func:`fence_from_items`.

The MAVLink fence items (``MAV_CMD_NAV_FENCE_*``): a polygon is ``param1`` consecutive
vertices of the same command (5001 inclusion, 5002 exclusion); a circle is one item with
its radius in ``param1`` (5003 inclusion, 5004 exclusion); latitude/longitude in ``x``/``y``
(degE7). As in PX4 and ArduPilot, the vehicle must be inside *at least one* inclusion
shape (when there are any) and outside *every* exclusion shape. The altitude ceiling is
``LIM_ALT_MAX`` (Table 4: Z from 0 to -5 m) plus the margin ``FENCE_ALT_MARGIN``: the
controllers never aim above ``LIM_ALT_MAX``, so a breach of the ceiling means the vehicle
was carried there (wind, a bad estimate).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from amsim.geo import EvenOddRegion, Home
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import MissionItem

__all__ = [
    "CIRCLE_EXCLUSION",
    "CIRCLE_INCLUSION",
    "POLYGON_EXCLUSION",
    "POLYGON_INCLUSION",
    "FenceCircle",
    "FenceItem",
    "FencePolygon",
    "FenceShape",
    "Geofence",
    "fence_from_items",
    "fence_to_items",
]

POLYGON_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
POLYGON_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CIRCLE_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
CIRCLE_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
_RETURN_POINT = mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT
_FENCE = mavlink.MAV_MISSION_TYPE_FENCE


# --- Shapes in latitude/longitude -------------------------------------------------------------


def _check_lat_lon(lat_deg: float, lon_deg: float, what: str) -> None:
    if not (math.isfinite(lat_deg) and math.isfinite(lon_deg)):
        raise ValueError(f"{what}: latitude/longitude must be finite")
    if abs(lat_deg) > 90.0 or abs(lon_deg) > 180.0:
        raise ValueError(f"{what}: latitude {lat_deg} / longitude {lon_deg} out of range")


@dataclass(frozen=True)
class FencePolygon:
    """A geofence polygon.

    Parameters
    ----------
    inclusion : bool
        True: the vehicle must stay inside; False: it must stay outside.
    vertices_deg : tuple of (float, float)
        The vertices as (latitude deg, longitude deg), at least three, each once.
    """

    inclusion: bool
    vertices_deg: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        vertices = tuple((float(lat), float(lon)) for lat, lon in self.vertices_deg)
        if len(vertices) < 3:
            raise ValueError(f"fence polygon needs at least 3 vertices, got {len(vertices)}")
        for lat, lon in vertices:
            _check_lat_lon(lat, lon, "fence polygon vertex")
        object.__setattr__(self, "vertices_deg", vertices)
        object.__setattr__(self, "inclusion", bool(self.inclusion))

    def to_mission_items(self) -> tuple[MissionItem, ...]:
        """One ``NAV_FENCE_POLYGON_VERTEX_INCLUSION`` (5001) or ``_EXCLUSION`` (5002) item per
        vertex, frame GLOBAL, ``param1`` = vertex count (seq from 0)."""
        command = POLYGON_INCLUSION if self.inclusion else POLYGON_EXCLUSION
        count = float(len(self.vertices_deg))
        return tuple(MissionItem.from_params(command, mavlink.MAV_FRAME_GLOBAL,
                                             (count, 0.0, 0.0, 0.0, lat, lon, 0.0), mission_type=_FENCE)
                     for lat, lon in self.vertices_deg)


@dataclass(frozen=True)
class FenceCircle:
    """A geofence circle.

    Parameters
    ----------
    inclusion : bool
        True: the vehicle must stay inside; False: it must stay outside.
    center_deg : (float, float)
        Centre as (latitude deg, longitude deg).
    radius_m : float
        Radius in metres (> 0).
    """

    inclusion: bool
    center_deg: tuple[float, float]
    radius_m: float

    def __post_init__(self) -> None:
        lat, lon = (float(v) for v in self.center_deg)
        _check_lat_lon(lat, lon, "fence circle centre")
        radius_m = float(self.radius_m)
        if not (math.isfinite(radius_m) and radius_m > 0.0):
            raise ValueError(f"fence circle radius must be finite and > 0, got {radius_m}")
        object.__setattr__(self, "center_deg", (lat, lon))
        object.__setattr__(self, "radius_m", radius_m)
        object.__setattr__(self, "inclusion", bool(self.inclusion))

    def to_mission_items(self) -> tuple[MissionItem, ...]:
        """One ``NAV_FENCE_CIRCLE_INCLUSION`` (5003) or ``_EXCLUSION`` (5004) item, frame
        GLOBAL, ``param1`` = radius in metres."""
        command = CIRCLE_INCLUSION if self.inclusion else CIRCLE_EXCLUSION
        lat, lon = self.center_deg
        return (MissionItem.from_params(command, mavlink.MAV_FRAME_GLOBAL,
                                        (self.radius_m, 0.0, 0.0, 0.0, lat, lon, 0.0), mission_type=_FENCE),)


FenceItem = FencePolygon | FenceCircle


def fence_to_items(fence: Iterable[FenceItem]) -> tuple[MissionItem, ...]:
    """The FENCE mission of some shapes, in order, seq from 0; the first item current, as
    MAVSDK and QGC upload them."""
    items = [item for shape in fence for item in shape.to_mission_items()]
    return tuple(replace(item, seq=seq, current=int(seq == 0)) for seq, item in enumerate(items))


def _polygon_at(items: Sequence[MissionItem], i: int) -> FencePolygon:
    item = items[i]
    count_f = float(item.param1)
    if not (math.isfinite(count_f) and count_f.is_integer() and count_f >= 3):
        raise ValueError(f"fence item {i}: polygon vertex count {count_f} is not an integer >= 3")
    count = int(count_f)
    run = items[i:i + count]
    if len(run) < count or any(v.command != item.command or v.param1 != count_f for v in run):
        raise ValueError(f"fence item {i}: polygon of {count} vertices is not followed by "
                         f"{count} vertex items of the same kind")
    try:
        return FencePolygon(item.command == POLYGON_INCLUSION, tuple((v.lat_deg, v.lon_deg) for v in run))
    except ValueError as exc:
        raise ValueError(f"fence item {i}: {exc}") from None


def fence_from_items(items: Sequence[MissionItem]) -> tuple[FenceItem, ...]:
    """The shapes of a FENCE mission, in item order.

    A return point (``NAV_FENCE_RETURN_POINT``) is not a boundary and is skipped.

    Raises
    ------
    ValueError
        If the items do not make whole polygons and circles (another command, a vertex count
        not matching the run of vertices, bad coordinates or radius), naming the item.
    """
    shapes: list[FenceItem] = []
    i = 0
    while i < len(items):
        item = items[i]
        if item.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
            try:
                shapes.append(FenceCircle(item.command == CIRCLE_INCLUSION, (item.lat_deg, item.lon_deg),
                                          item.param1))
            except ValueError as exc:
                raise ValueError(f"fence item {i}: {exc}") from None
            i += 1
        elif item.command in (POLYGON_INCLUSION, POLYGON_EXCLUSION):
            polygon = _polygon_at(items, i)
            shapes.append(polygon)
            i += len(polygon.vertices_deg)
        elif item.command == _RETURN_POINT:
            i += 1
        else:
            raise ValueError(f"fence item {i}: command {item.command} is not a fence command")
    return tuple(shapes)


# --- Shapes in the local frame: the vehicle's breach test -----------------------------------------


@dataclass(frozen=True)
class FenceShape:
    """One fence shape in the local frame (metres from the origin)."""

    inclusion: bool
    polygon: EvenOddRegion | None = None  # None for a circle
    center_ne_m: tuple[float, float] = (0.0, 0.0)
    radius_m: float = 0.0

    def contains(self, n_m: float, e_m: float) -> bool:
        if self.polygon is None:
            cn, ce = self.center_ne_m
            return (n_m - cn) ** 2 + (e_m - ce) ** 2 <= self.radius_m ** 2
        return self.polygon.contains(n_m, e_m)


@dataclass(frozen=True)
class Geofence:
    """The fence shapes; empty means no horizontal fence."""

    shapes: tuple[FenceShape, ...] = ()

    @classmethod
    def from_items(cls, items: Sequence[MissionItem], origin: Home) -> Geofence:
        """Build from a validated FENCE mission (``validate_items`` checked the grouping)."""
        return cls.from_shapes(fence_from_items(items), origin)

    @classmethod
    def from_shapes(cls, fence: Iterable[FenceItem], origin: Home) -> Geofence:
        """The shapes in ``origin``'s local frame."""
        shapes: list[FenceShape] = []
        for shape in fence:
            if isinstance(shape, FencePolygon):
                ring = [origin.ned_from_lla(lat, lon, origin.alt_m)[:2] for lat, lon in shape.vertices_deg]
                closed = np.array([*ring, ring[0]], float)  # MAVLink lists each vertex once
                shapes.append(FenceShape(shape.inclusion, EvenOddRegion([closed])))
            else:
                n, e, _ = origin.ned_from_lla(*shape.center_deg, origin.alt_m)
                shapes.append(FenceShape(shape.inclusion, None, (n, e), shape.radius_m))
        return cls(tuple(shapes))

    def breach(self, n_m: float, e_m: float) -> str:
        """Why (n, e) breaks the fence ('' when it does not)."""
        if not self.shapes:
            return ""
        inclusions = [s for s in self.shapes if s.inclusion]
        if inclusions and not any(s.contains(n_m, e_m) for s in inclusions):
            return "outside the inclusion fence"
        for s in self.shapes:
            if not s.inclusion and s.contains(n_m, e_m):
                return "inside an exclusion fence"
        return ""
