"""The ``geoFence`` section of a QGC ``.plan``: polygons and circles, read and written.

The shapes are :mod:`amsim.geofence`'s (latitude/longitude), the same the vehicle decodes
from a FENCE mission. Polygons are written before circles, as QGC does.
"""

from __future__ import annotations

from typing import Any

from amsim.geofence import FenceCircle, FenceItem, FencePolygon
from amsim.mission_files import json_checks as js
from amsim.mission_files.model import MissionFileError

__all__ = ["GEOFENCE_VERSION", "SHAPE_VERSION", "format_geofence", "parse_geofence"]

GEOFENCE_VERSION = 2
SHAPE_VERSION = 1


def _shape_header(raw: Any, where: str, what: str) -> tuple[dict[str, Any], bool]:
    raw = js.obj(raw, where, f"the {what}")
    if "version" in raw:
        js.version(raw, SHAPE_VERSION, where, what)
    return raw, js.boolean(raw.get("inclusion", True), where, "inclusion")


def _polygon(raw: Any, where: str) -> FencePolygon:
    raw, inclusion = _shape_header(raw, where, "polygon")
    vertices = []
    for p, point in enumerate(js.array(raw.get("polygon"), where, "polygon")):
        point = js.array(point, where, f"vertex {p + 1}")
        if len(point) != 2:
            raise MissionFileError(f"{where}: vertex {p + 1} must be [lat, lon]")
        vertices.append(js.lat_lon(point, where, f"vertex {p + 1}"))
    if len(vertices) < 3:
        raise MissionFileError(f"{where}: needs at least 3 vertices, got {len(vertices)}")
    return FencePolygon(inclusion, tuple(vertices))


def _circle(raw: Any, where: str) -> FenceCircle:
    raw, inclusion = _shape_header(raw, where, "circle")
    circle = js.obj(raw.get("circle"), where, "circle")
    center = js.array(circle.get("center"), where, "circle.center")
    if len(center) != 2:
        raise MissionFileError(f"{where}: circle.center must be [lat, lon]")
    radius_m = js.number(circle.get("radius"), where, "circle.radius")
    if radius_m <= 0.0:
        raise MissionFileError(f"{where}: circle.radius must be > 0, got {radius_m:g}")
    return FenceCircle(inclusion, js.lat_lon(center, where, "centre"), radius_m)


def parse_geofence(root: dict[str, Any], name: str) -> tuple[FenceItem, ...]:
    """The shapes of a plan's ``geoFence`` (none when the section is absent or null)."""
    if root.get("geoFence") is None:
        return ()
    fence = js.obj(root["geoFence"], name, "geoFence")
    js.version(fence, GEOFENCE_VERSION, name, "geoFence")
    shapes: list[FenceItem] = []
    for k, raw in enumerate(js.array(fence.get("polygons", []), name, "geoFence.polygons")):
        shapes.append(_polygon(raw, f"{name}: geoFence polygon {k + 1}"))
    for k, raw in enumerate(js.array(fence.get("circles", []), name, "geoFence.circles")):
        shapes.append(_circle(raw, f"{name}: geoFence circle {k + 1}"))
    return tuple(shapes)


def format_geofence(fence: tuple[FenceItem, ...]) -> dict[str, Any]:
    """The ``geoFence`` section of ``fence``."""
    polygons = [{"inclusion": s.inclusion, "polygon": [[lat, lon] for lat, lon in s.vertices_deg],
                 "version": SHAPE_VERSION} for s in fence if isinstance(s, FencePolygon)]
    circles = [{"circle": {"center": list(s.center_deg), "radius": s.radius_m}, "inclusion": s.inclusion,
                "version": SHAPE_VERSION} for s in fence if isinstance(s, FenceCircle)]
    return {"circles": circles, "polygons": polygons, "version": GEOFENCE_VERSION}
