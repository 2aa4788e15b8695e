"""Mission items in words (``amgcs mission show``, the Rerun view's log and labels).

``DO_SET_MODE`` reads as the vehicle reads it (:meth:`amsim.mavlink.modes.Mode.from_do_set_mode`:
param2 = main mode and param3 = sub mode, or param2 = the whole ``custom_mode`` when >= 65536,
as MAVProxy sends it).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import LAT_LON_FRAMES, MissionItem
from amsim.mavlink.modes import Mode

__all__ = ["describe_item", "item_label"]

M = mavlink


def _g(value: float) -> str:
    return f"{value:g}"


_FRAME_TAGS = {
    M.MAV_FRAME_GLOBAL_RELATIVE_ALT: "rel", M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: "rel",
    M.MAV_FRAME_GLOBAL: "AMSL", M.MAV_FRAME_GLOBAL_INT: "AMSL",
    M.MAV_FRAME_GLOBAL_TERRAIN_ALT: "terrain", M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: "terrain",
}


def _has_position(item: MissionItem) -> bool:
    return item.frame in LAT_LON_FRAMES and (item.x, item.y) != (0, 0)


def _lat_lon(item: MissionItem) -> str:
    return f"{item.lat_deg:.6f}, {item.lon_deg:.6f}"


def _position(item: MissionItem) -> str:
    if item.frame in LAT_LON_FRAMES:
        where = _lat_lon(item)
    else:
        x, y = item.params[4:6]
        where = f"x {_g(x)}, y {_g(y)}"
    if math.isnan(item.z):
        return where
    return f"{where} at {item.z:.1f} m ({_FRAME_TAGS.get(item.frame, f'frame {item.frame}')})"


def _mode(item: MissionItem) -> str:
    p2, p3 = item.param2, item.param3
    if not (math.isfinite(p2) and p2.is_integer() and p2 >= 0):
        return f"Set mode (param2 {_g(p2)})"
    mode = Mode.from_do_set_mode(p2, p3)
    if mode is not None:
        return f"Set mode {mode.name}"
    if p2 >= 65536:
        main, sub = (int(p2) >> 16) & 0xFF, int(p2) >> 24
    else:
        main, sub = int(p2), int(p3) if math.isfinite(p3) and p3.is_integer() else 0
    return f"Set mode main {main} sub {sub}"


def _waypoint(item: MissionItem) -> str:
    text = f"Waypoint {_position(item)}"
    if not math.isnan(item.param1):
        text += f", hold {_g(item.param1)} s"
    if not math.isnan(item.param2):
        text += f", accept {_g(item.param2)} m"
    return text


def _loiter_time(item: MissionItem) -> str:
    text = f"Loiter {_g(item.param1)} s"
    return f"{text} at {_position(item)}" if _has_position(item) else text


def _delay(item: MissionItem) -> str:
    if math.isfinite(item.param1) and item.param1 >= 0:
        return f"Delay {_g(item.param1)} s"
    h, m, s = (int(v) if math.isfinite(v) else 0 for v in (item.param2, item.param3, item.param4))
    return f"Delay until {h:02d}:{m:02d}:{s:02d} UTC"


def _change_speed(item: MissionItem) -> str:
    what = {2.0: "climb speed", 3.0: "descent speed"}.get(item.param1, "speed")
    if item.param2 == -1.0:
        return f"Change {what}: no change"
    if item.param2 in (-2.0, 0.0):
        return f"Change {what}: default"
    return f"Change {what} to {item.param2:.1f} m/s"


def _jump(item: MissionItem) -> str:
    p1, p2 = item.param1, item.param2
    target = int(p1) if math.isfinite(p1) else p1
    if math.isfinite(p2) and p2 < 0:
        return f"Jump to item {target}, forever"
    repeats = int(p2) if math.isfinite(p2) else p2
    return f"Jump to item {target}, {repeats} time{'' if repeats == 1 else 's'}"


def _fence_vertex(kind: str) -> Callable[[MissionItem], str]:
    return lambda item: f"Fence {kind} polygon vertex {_lat_lon(item)} (of {_g(item.param1)})"


def _fence_circle(kind: str) -> Callable[[MissionItem], str]:
    return lambda item: f"Fence {kind} circle {_lat_lon(item)}, radius {_g(item.param1)} m"


_DESCRIBE: dict[int, Callable[[MissionItem], str]] = {
    M.MAV_CMD_NAV_TAKEOFF: lambda item: f"Take off to {item.z:.1f} m",
    M.MAV_CMD_NAV_WAYPOINT: _waypoint,
    M.MAV_CMD_NAV_LAND: lambda item: f"Land at {_lat_lon(item)}" if _has_position(item) else "Land",
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda item: "Return to launch",
    M.MAV_CMD_NAV_LOITER_TIME: _loiter_time,
    M.MAV_CMD_NAV_LOITER_UNLIM: lambda item: (f"Loiter forever at {_position(item)}" if _has_position(item)
                                              else "Loiter forever"),
    M.MAV_CMD_NAV_LOITER_TURNS: lambda item: f"Loiter {_g(item.param1)} turns",
    M.MAV_CMD_NAV_DELAY: _delay,
    M.MAV_CMD_DO_SET_MODE: _mode,
    M.MAV_CMD_DO_CHANGE_SPEED: _change_speed,
    M.MAV_CMD_DO_JUMP: _jump,
    M.MAV_CMD_NAV_RALLY_POINT: lambda item: f"Rally point {_position(item)}",
    M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: _fence_vertex("inclusion"),
    M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: _fence_vertex("exclusion"),
    M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: _fence_circle("inclusion"),
    M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: _fence_circle("exclusion"),
}


def describe_item(item: MissionItem) -> str:
    """Describe a mission item in words, for a table.

    Parameters
    ----------
    item : MissionItem
        The item.

    Returns
    -------
    str
        E.g. ``"Take off to 5.0 m"``, ``"Waypoint 47.397742, 8.545594 at 5.0 m (rel),
        hold 0 s, accept 0.5 m"``, ``"Set mode DRIVE"``, ``"Jump to item 2, 3 times"``.
    """
    describe = _DESCRIBE.get(item.command)
    if describe is not None:
        return describe(item)
    params = ", ".join(_g(p) for p in item.params)
    return f"Command {item.command} (frame {item.frame}; {params})"


_LABELS = {M.MAV_CMD_NAV_WAYPOINT: "WP", M.MAV_CMD_NAV_TAKEOFF: "TAKEOFF", M.MAV_CMD_NAV_LAND: "LAND",
           M.MAV_CMD_NAV_RETURN_TO_LAUNCH: "RTL", M.MAV_CMD_NAV_LOITER_TIME: "LOITER",
           M.MAV_CMD_NAV_LOITER_UNLIM: "LOITER", M.MAV_CMD_NAV_LOITER_TURNS: "LOITER"}


def item_label(item: MissionItem) -> str:
    """A short name of the item's command for a map label: ``WP``, ``TAKEOFF``, ``LAND``, ``RTL``,
    ``LOITER``, else its number."""
    return _LABELS.get(item.command, str(item.command))
