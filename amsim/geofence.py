"""The geofence: the FENCE mission (MAVLink mission type 1) as shapes in the local frame,
and the test of a position against them.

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

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amsim.geo import EvenOddRegion, Home
from amsim.mavlink.mission_items import MissionItem

POLYGON_INCLUSION, POLYGON_EXCLUSION, CIRCLE_INCLUSION, CIRCLE_EXCLUSION = 5001, 5002, 5003, 5004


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
        shapes: list[FenceShape] = []
        i = 0
        while i < len(items):
            it = items[i]
            if it.command in (POLYGON_INCLUSION, POLYGON_EXCLUSION):
                count = max(int(it.param1), 1)
                ring = [origin.ned_from_lla(v.x / 1e7, v.y / 1e7, origin.alt_m)[:2]
                        for v in items[i:i + count]]
                closed = np.array([*ring, ring[0]], float)  # MAVLink lists each vertex once
                shapes.append(FenceShape(it.command == POLYGON_INCLUSION, EvenOddRegion([closed])))
                i += count
            elif it.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
                n, e, _ = origin.ned_from_lla(it.x / 1e7, it.y / 1e7, origin.alt_m)
                shapes.append(FenceShape(it.command == CIRCLE_INCLUSION, None, (n, e),
                                         float(it.param1)))
                i += 1
            else:  # return point (5000) and anything else: not a boundary
                i += 1
        return cls(tuple(shapes))

    def breach(self, n_m: float, e_m: float) -> str:
        """Why (n, e) breaks the fence ('' when it does not)."""
        inclusions = [s for s in self.shapes if s.inclusion]
        if inclusions and not any(s.contains(n_m, e_m) for s in inclusions):
            return "outside the inclusion fence"
        for s in self.shapes:
            if not s.inclusion and s.contains(n_m, e_m):
                return "inside an exclusion fence"
        return ""
