"""Mission files: QGroundControl ``.plan`` JSON and ``QGC WPL 110`` text.

Both formats are read and written so that QGroundControl, MAVProxy (``wp load``,
through pymavlink's ``mavwp.MAVWPLoader``) and MAVSDK
(``mission_raw.import_qgroundcontrol_mission``) accept our files, and so that files
written by those tools load here.

Conventions
-----------
* **No home item.** The amsim vehicle keeps no home position in its mission: item
  (seq) 0 is the first real item (DESIGN.md §3). MAVProxy's ``wp load`` uploads every
  line of a WPL file, line 0 included, to a non-ArduPilot vehicle, so in *our* WPL files
  line (index) 0 is the first mission item -- a ``NAV_TAKEOFF`` for example -- and not
  the home position that ArduPilot and Mission Planner put there. The home of a
  ``.plan`` file is its ``plannedHomePosition``, kept apart from the items, as QGC does.
  QGroundControl itself reads line 0 of a ``QGC WPL 110`` file as the planned home
  (``MissionController::_loadTextMissionFile``), so in QGC open the ``.plan``, not the WPL
  file. MAVSDK's ``import_mission_planner_mission`` keeps line 0 as an item for a
  non-ArduPilot vehicle.
* **Frames.** Positions are in ``MAV_FRAME_GLOBAL_RELATIVE_ALT`` (3), metres above home,
  as QGC sends them; ``DO_*`` commands without a position use ``MAV_FRAME_MISSION`` (2).
* **Items as MAVLink sees them.** :class:`PlanItem` holds one MISSION_ITEM: command,
  frame, the seven parameters (``param1``-``param4``, x/lat, y/lon, z/alt; NaN for
  "unset", written as ``null`` in JSON and ``nan`` in WPL), autocontinue and current.
  A ``DO_JUMP`` item's ``param1`` is the seq of its target.
* **.plan specifics** (QGC's own rules). Every SimpleItem gets ``doJumpId`` = its
  position + 1 (the first item is 1, QGC's planned home being 0), and a ``DO_JUMP``'s
  ``param1`` in the file is the ``doJumpId`` of its target; the reader maps it back to
  the seq. (MAVSDK's importer copies ``param1`` as it is, so a mission with ``DO_JUMP``
  imported through MAVSDK jumps one item later than QGC would make it.) A ``.plan`` has
  no "current" flag: on reading, the first item is current, as MAVSDK marks it.
  Polygons are written before circles. A plan without ``planned_home`` is written with
  :data:`DEFAULT_HOME`. Complex items (survey, corridor scan, ...) are refused.
* **WPL specifics.** Tab-separated on write, any whitespace on read; lines starting
  with ``#`` and blank lines are skipped. A WPL file holds mission items only: no
  planned home, speeds, fence or rally points.
* **DO_SET_MODE.** ``param1`` = 1 (``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED``), ``param2`` =
  main mode, ``param3`` = sub mode, in the PX4 layout the vehicle uses
  (``custom_mode = main << 16 | sub << 24``; see :data:`MODES`). A ``param2`` of 65536
  or more is read as the whole ``custom_mode``, as MAVProxy sends it.

Errors a user can cause (bad files, unwritable paths) raise :class:`MissionFileError`
whose message names the file, the line (WPL) or item (``.plan``, counted from 1 in the
``items`` array) and what is wrong, e.g. ``flight.waypoints:7: expected 12 fields, got 9``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import re
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "CMD_DO_CHANGE_SPEED",
    "CMD_DO_JUMP",
    "CMD_DO_SET_MODE",
    "CMD_NAV_DELAY",
    "CMD_NAV_FENCE_CIRCLE_EXCLUSION",
    "CMD_NAV_FENCE_CIRCLE_INCLUSION",
    "CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION",
    "CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION",
    "CMD_NAV_LAND",
    "CMD_NAV_LOITER_TIME",
    "CMD_NAV_LOITER_UNLIM",
    "CMD_NAV_RALLY_POINT",
    "CMD_NAV_RETURN_TO_LAUNCH",
    "CMD_NAV_TAKEOFF",
    "CMD_NAV_WAYPOINT",
    "DEFAULT_CRUISE_SPEED_M_S",
    "DEFAULT_HOME",
    "DEFAULT_HOVER_SPEED_M_S",
    "FRAME_GLOBAL",
    "FRAME_GLOBAL_INT",
    "FRAME_GLOBAL_RELATIVE_ALT",
    "FRAME_GLOBAL_RELATIVE_ALT_INT",
    "FRAME_MISSION",
    "GLOBAL_FRAMES",
    "METRES_PER_DEG_LAT",
    "MODES",
    "PLAN_SUFFIXES",
    "WPL_HEADER",
    "WPL_SUFFIXES",
    "FenceCircle",
    "FenceItem",
    "FencePolygon",
    "MissionFileError",
    "MissionPlan",
    "PlanItem",
    "custom_mode_for",
    "describe_item",
    "fence_from_mission_items",
    "fence_to_mission_items",
    "format_plan",
    "format_wpl",
    "load",
    "mode_name_for",
    "ned_to_global",
    "parse_plan",
    "parse_wpl",
    "save",
    "set_mode_item",
]

# --- MAVLink numbers used here (common.xml) -------------------------------------------

CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_UNLIM = 17
CMD_NAV_LOITER_TURNS = 18
CMD_NAV_LOITER_TIME = 19
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_NAV_DELAY = 93
CMD_DO_SET_MODE = 176
CMD_DO_JUMP = 177
CMD_DO_CHANGE_SPEED = 178
CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
CMD_NAV_FENCE_CIRCLE_INCLUSION = 5003
CMD_NAV_FENCE_CIRCLE_EXCLUSION = 5004
CMD_NAV_RALLY_POINT = 5100

FRAME_GLOBAL = 0
FRAME_LOCAL_NED = 1
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT = 10
FRAME_GLOBAL_TERRAIN_ALT_INT = 11

#: Frames whose x/y are latitude/longitude in degrees.
GLOBAL_FRAMES: frozenset[int] = frozenset(
    {
        FRAME_GLOBAL,
        FRAME_GLOBAL_RELATIVE_ALT,
        FRAME_GLOBAL_INT,
        FRAME_GLOBAL_RELATIVE_ALT_INT,
        FRAME_GLOBAL_TERRAIN_ALT,
        FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_AUTOPILOT_GENERIC = 0
MAV_TYPE_QUADROTOR = 2

#: The vehicle's modes as (name, main, sub); ``custom_mode = main << 16 | sub << 24``.
MODES: tuple[tuple[str, int, int], ...] = (
    ("FLY", 3, 0),
    ("TAKEOFF", 4, 2),
    ("HOLD", 4, 3),
    ("AUTO", 4, 4),
    ("RTL", 4, 5),
    ("LAND", 4, 6),
    ("DRIVE", 16, 0),
    ("SAIL", 17, 0),
)

#: Default home (Zurich, as PX4's SITL): latitude deg, longitude deg, altitude m AMSL.
DEFAULT_HOME: tuple[float, float, float] = (47.397742, 8.545594, 488.0)
#: Metres per degree of latitude (a degree of longitude is this times cos(latitude)).
METRES_PER_DEG_LAT = 111319.49
DEFAULT_CRUISE_SPEED_M_S = 1.0
DEFAULT_HOVER_SPEED_M_S = 1.0

PLAN_FILE_VERSION = 1
PLAN_MISSION_VERSION = 2
PLAN_GEOFENCE_VERSION = 2
PLAN_RALLY_VERSION = 2
PLAN_FENCE_SHAPE_VERSION = 1
WPL_HEADER = "QGC WPL 110"
PLAN_SUFFIXES: tuple[str, ...] = (".plan",)
WPL_SUFFIXES: tuple[str, ...] = (".waypoints", ".txt", ".mission")

_WPL_FIELDS = (
    "INDEX",
    "CURRENT",
    "FRAME",
    "COMMAND",
    "P1",
    "P2",
    "P3",
    "P4",
    "LAT",
    "LON",
    "ALT",
    "AUTOCONTINUE",
)
_INT_RE = re.compile(r"[+-]?[0-9]+")
_FLOAT_RE = re.compile(
    r"[+-]?(?:[0-9]+\.?[0-9]*(?:[eE][+-]?[0-9]+)?|\.[0-9]+(?:[eE][+-]?[0-9]+)?|nan)",
    re.IGNORECASE,
)
_MAX_COMMAND = 65535
_MAX_FRAME = 255


class MissionFileError(ValueError):
    """A mission file (or a plan to be saved) is not acceptable.

    The message names the file, the line or item, and what is wrong.
    """


# --- Items --------------------------------------------------------------------------------


def _same_float(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


@dataclass(frozen=True, eq=False)
class PlanItem:
    """One mission item, as MISSION_ITEM(_INT) carries it.

    Parameters
    ----------
    command : int
        ``MAV_CMD`` number.
    frame : int
        ``MAV_FRAME`` number.
    params : tuple of 7 float
        ``param1``-``param4``, x (latitude deg in global frames), y (longitude deg),
        z (altitude m). NaN means "unset" (``null`` in a ``.plan``).
    autocontinue : bool
        Continue to the next item when this one completes.
    current : bool
        The item the vehicle starts from.

    Notes
    -----
    Equality treats NaN parameters as equal to each other.
    """

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]
    autocontinue: bool = True
    current: bool = False

    def __post_init__(self) -> None:
        params = tuple(float(p) for p in self.params)
        if len(params) != 7:
            raise ValueError(f"PlanItem needs 7 params, got {len(params)}")
        object.__setattr__(self, "params", params)
        object.__setattr__(self, "command", int(self.command))
        object.__setattr__(self, "frame", int(self.frame))
        object.__setattr__(self, "autocontinue", bool(self.autocontinue))
        object.__setattr__(self, "current", bool(self.current))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PlanItem):
            return NotImplemented
        return (self.command, self.frame, self.autocontinue, self.current) == (
            other.command,
            other.frame,
            other.autocontinue,
            other.current,
        ) and all(_same_float(a, b) for a, b in zip(self.params, other.params, strict=True))

    def __hash__(self) -> int:
        params = tuple(None if math.isnan(p) else p for p in self.params)
        return hash((self.command, self.frame, params, self.autocontinue, self.current))

    @property
    def param1(self) -> float:
        """First parameter."""
        return self.params[0]

    @property
    def param2(self) -> float:
        """Second parameter."""
        return self.params[1]

    @property
    def param3(self) -> float:
        """Third parameter."""
        return self.params[2]

    @property
    def param4(self) -> float:
        """Fourth parameter."""
        return self.params[3]

    @property
    def x(self) -> float:
        """x: latitude in degrees for global frames."""
        return self.params[4]

    @property
    def y(self) -> float:
        """y: longitude in degrees for global frames."""
        return self.params[5]

    @property
    def z(self) -> float:
        """z: altitude in metres."""
        return self.params[6]

    def replace(self, **changes: Any) -> PlanItem:
        """Return a copy with some fields changed.

        Parameters
        ----------
        **changes
            Field names and their new values.

        Returns
        -------
        PlanItem
            The changed copy.
        """
        return dataclasses.replace(self, **changes)


# --- Fence --------------------------------------------------------------------------------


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
        The vertices as (latitude deg, longitude deg), at least three.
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

    def to_mission_items(self) -> tuple[PlanItem, ...]:
        """Return the FENCE mission items of this polygon.

        Returns
        -------
        tuple of PlanItem
            One ``NAV_FENCE_POLYGON_VERTEX_INCLUSION`` (5001) or ``_EXCLUSION`` (5002)
            item per vertex, frame GLOBAL, ``param1`` = vertex count.
        """
        command = (
            CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            if self.inclusion
            else CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        )
        count = float(len(self.vertices_deg))
        return tuple(
            PlanItem(command, FRAME_GLOBAL, (count, 0.0, 0.0, 0.0, lat, lon, 0.0), True, False)
            for lat, lon in self.vertices_deg
        )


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

    def to_mission_items(self) -> tuple[PlanItem, ...]:
        """Return the FENCE mission item of this circle.

        Returns
        -------
        tuple of PlanItem
            One ``NAV_FENCE_CIRCLE_INCLUSION`` (5003) or ``_EXCLUSION`` (5004) item,
            frame GLOBAL, ``param1`` = radius in metres.
        """
        command = CMD_NAV_FENCE_CIRCLE_INCLUSION if self.inclusion else CMD_NAV_FENCE_CIRCLE_EXCLUSION
        lat, lon = self.center_deg
        return (PlanItem(command, FRAME_GLOBAL, (self.radius_m, 0.0, 0.0, 0.0, lat, lon, 0.0)),)


FenceItem = FencePolygon | FenceCircle


def fence_to_mission_items(fence: Iterable[FenceItem]) -> tuple[PlanItem, ...]:
    """Turn fence shapes into the items of a FENCE mission (MAV_MISSION_TYPE_FENCE).

    Parameters
    ----------
    fence : iterable of FencePolygon or FenceCircle
        The shapes, in upload order.

    Returns
    -------
    tuple of PlanItem
        The items; the first one is marked current, as MAVSDK and QGC upload them.
    """
    items = [item for shape in fence for item in shape.to_mission_items()]
    if items:
        items[0] = items[0].replace(current=True)
    return tuple(items)


def fence_from_mission_items(items: Sequence[PlanItem]) -> tuple[FenceItem, ...]:
    """Turn the items of a FENCE mission back into shapes.

    Parameters
    ----------
    items : sequence of PlanItem
        FENCE mission items (5001-5004) with lat/lon in x/y.

    Returns
    -------
    tuple of FencePolygon or FenceCircle
        The shapes, in item order.

    Raises
    ------
    ValueError
        If the items do not make whole polygons and circles (wrong command, vertex
        count not matching the run of vertices, bad coordinates or radius).
    """
    shapes: list[FenceItem] = []
    i = 0
    while i < len(items):
        item = items[i]
        if item.command in (CMD_NAV_FENCE_CIRCLE_INCLUSION, CMD_NAV_FENCE_CIRCLE_EXCLUSION):
            try:
                shapes.append(
                    FenceCircle(item.command == CMD_NAV_FENCE_CIRCLE_INCLUSION, (item.x, item.y), item.param1)
                )
            except ValueError as exc:
                raise ValueError(f"fence item {i}: {exc}") from None
            i += 1
        elif item.command in (
            CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        ):
            count_f = item.param1
            if not (math.isfinite(count_f) and count_f.is_integer() and count_f >= 3):
                raise ValueError(f"fence item {i}: polygon vertex count {count_f} is not an integer >= 3")
            count = int(count_f)
            run = items[i : i + count]
            if len(run) < count or any(v.command != item.command or v.param1 != count_f for v in run):
                raise ValueError(
                    f"fence item {i}: polygon of {count} vertices is not followed by "
                    f"{count} vertex items of the same kind"
                )
            try:
                shapes.append(
                    FencePolygon(
                        item.command == CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                        tuple((v.x, v.y) for v in run),
                    )
                )
            except ValueError as exc:
                raise ValueError(f"fence item {i}: {exc}") from None
            i += count
        else:
            raise ValueError(f"fence item {i}: command {item.command} is not a fence command")
    return tuple(shapes)


# --- Plan ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class MissionPlan:
    """A mission with its geofence, rally points and planning metadata.

    Parameters
    ----------
    items : tuple of PlanItem
        Mission items; seq 0 is the first real item (no home item).
    fence : tuple of FencePolygon or FenceCircle
        Geofence shapes.
    rally : tuple of PlanItem
        Rally points: ``NAV_RALLY_POINT`` (5100) items, frame GLOBAL_RELATIVE_ALT,
        lat/lon/alt in x/y/z.
    planned_home : (float, float, float) or None
        Planned home as (latitude deg, longitude deg, altitude m AMSL).
    cruise_speed_m_s : float
        Planned cruise (surface) speed.
    hover_speed_m_s : float
        Planned hover (flying) speed.
    """

    items: tuple[PlanItem, ...] = ()
    fence: tuple[FenceItem, ...] = ()
    rally: tuple[PlanItem, ...] = ()
    planned_home: tuple[float, float, float] | None = None
    cruise_speed_m_s: float = DEFAULT_CRUISE_SPEED_M_S
    hover_speed_m_s: float = DEFAULT_HOVER_SPEED_M_S

    def __post_init__(self) -> None:
        object.__setattr__(self, "items", tuple(self.items))
        object.__setattr__(self, "fence", tuple(self.fence))
        object.__setattr__(self, "rally", tuple(self.rally))
        if self.planned_home is not None:
            home = tuple(float(v) for v in self.planned_home)
            if len(home) != 3:
                raise ValueError(f"planned_home needs (lat, lon, alt), got {len(home)} values")
            object.__setattr__(self, "planned_home", home)
        object.__setattr__(self, "cruise_speed_m_s", float(self.cruise_speed_m_s))
        object.__setattr__(self, "hover_speed_m_s", float(self.hover_speed_m_s))

    def fence_mission_items(self) -> tuple[PlanItem, ...]:
        """Return the geofence as FENCE mission items (see :func:`fence_to_mission_items`).

        Returns
        -------
        tuple of PlanItem
            The FENCE mission.
        """
        return fence_to_mission_items(self.fence)

    def rally_mission_items(self) -> tuple[PlanItem, ...]:
        """Return the rally points as a RALLY mission (first item current).

        Returns
        -------
        tuple of PlanItem
            The RALLY mission.
        """
        return tuple(item.replace(current=(i == 0)) for i, item in enumerate(self.rally))


def ned_to_global(
    north_m: float,
    east_m: float,
    home_lat_deg: float = DEFAULT_HOME[0],
    home_lon_deg: float = DEFAULT_HOME[1],
) -> tuple[float, float]:
    """Convert a local NED offset from home into latitude/longitude.

    Uses the flat-earth approximation of the product: :data:`METRES_PER_DEG_LAT` metres
    per degree of latitude and that times cos(home latitude) per degree of longitude.

    Parameters
    ----------
    north_m, east_m : float
        Offset from home in metres.
    home_lat_deg, home_lon_deg : float
        Home position in degrees.

    Returns
    -------
    (float, float)
        (latitude deg, longitude deg).
    """
    lat_deg = home_lat_deg + north_m / METRES_PER_DEG_LAT
    lon_deg = home_lon_deg + east_m / (METRES_PER_DEG_LAT * math.cos(math.radians(home_lat_deg)))
    return lat_deg, lon_deg


def custom_mode_for(name: str) -> int:
    """Return the ``custom_mode`` of a mode name (``main << 16 | sub << 24``).

    Parameters
    ----------
    name : str
        Mode name from :data:`MODES` (case-insensitive).

    Returns
    -------
    int
        The custom mode.

    Raises
    ------
    KeyError
        If the name is not a mode of the vehicle.
    """
    for mode, main, sub in MODES:
        if mode == name.upper():
            return main << 16 | sub << 24
    raise KeyError(f"unknown mode {name!r}; known: {', '.join(m for m, _, _ in MODES)}")


def mode_name_for(main: int, sub: int) -> str | None:
    """Return the name of a (main, sub) mode, or None if the vehicle has no such mode.

    Parameters
    ----------
    main, sub : int
        PX4-layout main and sub mode.

    Returns
    -------
    str or None
        The mode name.
    """
    for mode, m, s in MODES:
        if (m, s) == (main, sub):
            return mode
    return None


def set_mode_item(name: str) -> PlanItem:
    """Return a ``DO_SET_MODE`` mission item switching to a mode.

    Parameters
    ----------
    name : str
        Mode name from :data:`MODES` (case-insensitive).

    Returns
    -------
    PlanItem
        ``DO_SET_MODE`` with param1 = 1 (custom mode), param2 = main, param3 = sub,
        frame MISSION.

    Raises
    ------
    KeyError
        If the name is not a mode of the vehicle.
    """
    custom = custom_mode_for(name)
    main, sub = (custom >> 16) & 0xFF, custom >> 24
    return PlanItem(
        CMD_DO_SET_MODE,
        FRAME_MISSION,
        (float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub), 0.0, 0.0, 0.0, 0.0),
    )


# --- QGC .plan ----------------------------------------------------------------------------


def _is_number(value: Any) -> bool:
    """A JSON number that fits a float (booleans and huge integers are not)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        float(value)
    except OverflowError:
        return False
    return True


def _number(value: Any, where: str, what: str, *, null_ok: bool = False) -> float:
    """A finite JSON number (or null -> NaN when allowed)."""
    if value is None and null_ok:
        return math.nan
    if not _is_number(value):
        expected = "a number or null" if null_ok else "a number"
        raise MissionFileError(f"{where}: {what} must be {expected}, got {json.dumps(value)}")
    number = float(value)
    if not math.isfinite(number):
        raise MissionFileError(f"{where}: {what} must be finite, got {value}")
    return number


def _integer(value: Any, where: str, what: str, lo: int, hi: int) -> int:
    if not _is_number(value) or not float(value).is_integer():
        raise MissionFileError(f"{where}: {what} must be an integer, got {json.dumps(value)}")
    number = int(value)
    if not lo <= number <= hi:
        raise MissionFileError(f"{where}: {what} {number} out of range {lo}..{hi}")
    return number


def _boolean(value: Any, where: str, what: str) -> bool:
    if isinstance(value, bool):
        return value
    if _is_number(value) and value in (0, 1):
        return bool(value)
    raise MissionFileError(f"{where}: {what} must be true or false, got {json.dumps(value)}")


def _object(value: Any, where: str, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise MissionFileError(f"{where}: {what} must be a JSON object, got {_json_kind(value)}")
    return value


def _array(value: Any, where: str, what: str) -> list[Any]:
    if not isinstance(value, list):
        raise MissionFileError(f"{where}: {what} must be a JSON array, got {_json_kind(value)}")
    return value


def _json_kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    return "an object"


def _version(section: dict[str, Any], expected: int, where: str, what: str) -> None:
    if "version" not in section:
        raise MissionFileError(f"{where}: {what} has no version (expected {expected})")
    version = section["version"]
    if not _is_number(version) or version != expected:
        raise MissionFileError(
            f"{where}: unsupported {what} version {json.dumps(version)} (expected {expected})"
        )


def _lat_lon(values: list[Any], where: str, what: str) -> tuple[float, float]:
    lat = _number(values[0], where, f"{what} latitude")
    lon = _number(values[1], where, f"{what} longitude")
    if abs(lat) > 90.0 or abs(lon) > 180.0:
        raise MissionFileError(f"{where}: {what} latitude {lat} / longitude {lon} out of range")
    return lat, lon


def _check_item_position(frame: int, params: Sequence[float], where: str, what: tuple[str, str]) -> None:
    """Latitude/longitude of a global-frame item must be within range (NaN allowed)."""
    if frame not in GLOBAL_FRAMES:
        return
    lat, lon = params[4], params[5]
    if math.isfinite(lat) and abs(lat) > 90.0:
        raise MissionFileError(f"{where}: {what[0]} {lat} out of range -90..90")
    if math.isfinite(lon) and abs(lon) > 180.0:
        raise MissionFileError(f"{where}: {what[1]} {lon} out of range -180..180")


def _parse_simple_item(raw: dict[str, Any], where: str) -> tuple[PlanItem, int | None]:
    for key in ("command", "frame", "params", "autoContinue"):
        if key not in raw:
            raise MissionFileError(f"{where}: SimpleItem has no {key!r}")
    command = _integer(raw["command"], where, "command", 0, _MAX_COMMAND)
    frame = _integer(raw["frame"], where, "frame", 0, _MAX_FRAME)
    params_raw = _array(raw["params"], where, "params")
    if len(params_raw) != 7:
        raise MissionFileError(f"{where}: params must hold 7 values, got {len(params_raw)}")
    params = tuple(_number(v, where, f"params[{k}]", null_ok=True) for k, v in enumerate(params_raw))
    _check_item_position(frame, params, where, ("params[4] (latitude)", "params[5] (longitude)"))
    autocontinue = _boolean(raw["autoContinue"], where, "autoContinue")
    jump_id = None
    if raw.get("doJumpId") is not None:
        jump_id = _integer(raw["doJumpId"], where, "doJumpId", -(2**31), 2**31 - 1)
    return PlanItem(command, frame, params, autocontinue, False), jump_id


def _parse_mission_items(mission: dict[str, Any], name: str) -> tuple[PlanItem, ...]:
    if "items" not in mission:
        # QGC always writes it ("items": [] for no mission): a file without it is not a plan
        # of no items, and uploading it would clear the vehicle's mission
        raise MissionFileError(f'{name}: mission has no "items" key (an empty mission is "items": [])')
    raw_items = _array(mission["items"], name, "mission.items")
    parsed: list[PlanItem] = []
    jump_ids: dict[int, int] = {}
    for index, raw in enumerate(raw_items):
        where = f"{name}: item {index + 1}"
        raw = _object(raw, where, "the item")
        kind = raw.get("type")
        if kind == "ComplexItem":
            complex_type = raw.get("complexItemType", "?")
            raise MissionFileError(
                f"{where}: ComplexItem {complex_type!r} is not supported "
                "(convert it to simple waypoints in QGC first)"
            )
        if kind != "SimpleItem":
            raise MissionFileError(f"{where}: unknown item type {json.dumps(kind)}")
        item, jump_id = _parse_simple_item(raw, where)
        if jump_id is not None and jump_id >= 0:
            jump_ids.setdefault(jump_id, index)
        parsed.append(item)

    items: list[PlanItem] = []
    for index, item in enumerate(parsed):
        if item.command == CMD_DO_JUMP:
            target = item.param1
            if not (math.isfinite(target) and target.is_integer()) or int(target) not in jump_ids:
                raise MissionFileError(
                    f"{name}: item {index + 1}: DO_JUMP to doJumpId {target:g}, which no item has"
                )
            params = (float(jump_ids[int(target)]), *item.params[1:])
            item = item.replace(params=params)
        items.append(item.replace(current=(index == 0)))
    return tuple(items)


def _parse_geofence(root: dict[str, Any], name: str) -> tuple[FenceItem, ...]:
    if root.get("geoFence") is None:
        return ()
    fence = _object(root["geoFence"], name, "geoFence")
    _version(fence, PLAN_GEOFENCE_VERSION, name, "geoFence")
    shapes: list[FenceItem] = []
    for k, raw in enumerate(_array(fence.get("polygons", []), name, "geoFence.polygons")):
        where = f"{name}: geoFence polygon {k + 1}"
        raw = _object(raw, where, "the polygon")
        if "version" in raw:
            _version(raw, PLAN_FENCE_SHAPE_VERSION, where, "polygon")
        inclusion = _boolean(raw.get("inclusion", True), where, "inclusion")
        points = _array(raw.get("polygon"), where, "polygon")
        vertices = []
        for p, point in enumerate(points):
            point = _array(point, where, f"vertex {p + 1}")
            if len(point) != 2:
                raise MissionFileError(f"{where}: vertex {p + 1} must be [lat, lon]")
            vertices.append(_lat_lon(point, where, f"vertex {p + 1}"))
        if len(vertices) < 3:
            raise MissionFileError(f"{where}: needs at least 3 vertices, got {len(vertices)}")
        shapes.append(FencePolygon(inclusion, tuple(vertices)))
    for k, raw in enumerate(_array(fence.get("circles", []), name, "geoFence.circles")):
        where = f"{name}: geoFence circle {k + 1}"
        raw = _object(raw, where, "the circle")
        if "version" in raw:
            _version(raw, PLAN_FENCE_SHAPE_VERSION, where, "circle")
        inclusion = _boolean(raw.get("inclusion", True), where, "inclusion")
        circle = _object(raw.get("circle"), where, "circle")
        center = _array(circle.get("center"), where, "circle.center")
        if len(center) != 2:
            raise MissionFileError(f"{where}: circle.center must be [lat, lon]")
        radius_m = _number(circle.get("radius"), where, "circle.radius")
        if radius_m <= 0.0:
            raise MissionFileError(f"{where}: circle.radius must be > 0, got {radius_m:g}")
        shapes.append(FenceCircle(inclusion, _lat_lon(center, where, "centre"), radius_m))
    return tuple(shapes)


def _parse_rally(root: dict[str, Any], name: str) -> tuple[PlanItem, ...]:
    if root.get("rallyPoints") is None:
        return ()
    rally = _object(root["rallyPoints"], name, "rallyPoints")
    _version(rally, PLAN_RALLY_VERSION, name, "rallyPoints")
    points = []
    for k, raw in enumerate(_array(rally.get("points", []), name, "rallyPoints.points")):
        where = f"{name}: rally point {k + 1}"
        raw = _array(raw, where, "the point")
        if len(raw) != 3:
            raise MissionFileError(f"{where}: must be [lat, lon, alt], got {len(raw)} values")
        lat, lon = _lat_lon(raw, where, "point")
        alt_m = _number(raw[2], where, "altitude")
        points.append(
            PlanItem(
                CMD_NAV_RALLY_POINT,
                FRAME_GLOBAL_RELATIVE_ALT,
                (0.0, 0.0, 0.0, 0.0, lat, lon, alt_m),
                True,
                k == 0,
            )
        )
    return tuple(points)


def _reject_constant(name: str):
    def reject(token: str) -> float:
        raise MissionFileError(f"{name}: non-finite number {token} is not valid in a .plan (write null)")

    return reject


def parse_plan(text: str, name: str = "<plan>") -> MissionPlan:
    """Parse the text of a QGC ``.plan`` file.

    Parameters
    ----------
    text : str
        The JSON text.
    name : str
        File name used in error messages.

    Returns
    -------
    MissionPlan
        The plan; its first item is current.

    Raises
    ------
    MissionFileError
        If the text is not a plan this module can represent.
    """
    if not text.strip():
        raise MissionFileError(f"{name}: empty file (expected a QGC .plan JSON document)")
    try:
        root = json.loads(text, parse_constant=_reject_constant(name))
    except json.JSONDecodeError as exc:
        hint = " (this looks like a QGC WPL file)" if text.lstrip().startswith("QGC WPL") else ""
        raise MissionFileError(
            f"{name}:{exc.lineno}: invalid JSON: {exc.msg} (column {exc.colno}){hint}"
        ) from None
    except RecursionError:
        raise MissionFileError(f"{name}: invalid JSON: nested too deeply") from None
    root = _object(root, name, "the top level")
    if root.get("fileType") != "Plan":
        raise MissionFileError(f'{name}: fileType is {json.dumps(root.get("fileType"))}, expected "Plan"')
    _version(root, PLAN_FILE_VERSION, name, "plan")
    if "mission" not in root:
        raise MissionFileError(f"{name}: no mission section")
    mission = _object(root["mission"], name, "mission")
    _version(mission, PLAN_MISSION_VERSION, name, "mission")

    home = mission.get("plannedHomePosition")
    planned_home = None
    if home is not None:
        home = _array(home, name, "mission.plannedHomePosition")
        if len(home) != 3:
            raise MissionFileError(
                f"{name}: mission.plannedHomePosition must be [lat, lon, alt], got {len(home)} values"
            )
        lat, lon = _lat_lon(home, name, "plannedHomePosition")
        planned_home = (lat, lon, _number(home[2], name, "plannedHomePosition altitude"))

    speeds = []
    for key, default in (("cruiseSpeed", DEFAULT_CRUISE_SPEED_M_S), ("hoverSpeed", DEFAULT_HOVER_SPEED_M_S)):
        speed = mission.get(key)
        speed_m_s = default if speed is None else _number(speed, name, f"mission.{key}")
        if speed_m_s < 0.0:
            raise MissionFileError(f"{name}: mission.{key} must be >= 0, got {speed_m_s:g}")
        speeds.append(speed_m_s)

    return MissionPlan(
        items=_parse_mission_items(mission, name),
        fence=_parse_geofence(root, name),
        rally=_parse_rally(root, name),
        planned_home=planned_home,
        cruise_speed_m_s=speeds[0],
        hover_speed_m_s=speeds[1],
    )


def _json_param(value: float, where: str, what: str) -> float | None:
    if math.isnan(value):
        return None
    if not math.isfinite(value):
        raise MissionFileError(f"{where}: {what} is {value}; only finite numbers or NaN can be saved")
    return value


def _finite(value: float, where: str, what: str) -> float:
    if not math.isfinite(value):
        raise MissionFileError(f"{where}: {what} must be finite, got {value}")
    return value


def format_plan(plan: MissionPlan, name: str = "<plan>") -> str:
    """Write a plan as QGC ``.plan`` JSON, as QGroundControl writes it.

    Parameters
    ----------
    plan : MissionPlan
        The plan.
    name : str
        File name used in error messages.

    Returns
    -------
    str
        The JSON text (4-space indent, sorted keys, trailing newline).

    Raises
    ------
    MissionFileError
        If an item has an infinite parameter, a ``DO_JUMP`` targets no item, or a rally
        point is not a ``NAV_RALLY_POINT`` in a relative-altitude frame.
    """
    count = len(plan.items)
    items_json = []
    for index, item in enumerate(plan.items):
        where = f"{name}: item {index + 1}"
        params = list(item.params)
        if item.command == CMD_DO_JUMP:
            target = params[0]
            if not (math.isfinite(target) and target.is_integer() and 0 <= target < count):
                raise MissionFileError(
                    f"{where}: DO_JUMP to item {target:g}, which does not exist "
                    f"(the mission has items 0..{count - 1})"
                )
            params[0] = float(int(target) + 1)  # the target's doJumpId
        items_json.append(
            {
                "autoContinue": item.autocontinue,
                "command": item.command,
                "doJumpId": index + 1,
                "frame": item.frame,
                "params": [_json_param(p, where, f"params[{k}]") for k, p in enumerate(params)],
                "type": "SimpleItem",
            }
        )

    polygons = []
    circles = []
    for shape in plan.fence:
        if isinstance(shape, FencePolygon):
            polygons.append(
                {
                    "inclusion": shape.inclusion,
                    "polygon": [[lat, lon] for lat, lon in shape.vertices_deg],
                    "version": PLAN_FENCE_SHAPE_VERSION,
                }
            )
        else:
            circles.append(
                {
                    "circle": {"center": list(shape.center_deg), "radius": shape.radius_m},
                    "inclusion": shape.inclusion,
                    "version": PLAN_FENCE_SHAPE_VERSION,
                }
            )

    points = []
    for k, point in enumerate(plan.rally):
        where = f"{name}: rally point {k + 1}"
        if point.command != CMD_NAV_RALLY_POINT or point.frame not in (
            FRAME_GLOBAL_RELATIVE_ALT,
            FRAME_GLOBAL_RELATIVE_ALT_INT,
        ):
            raise MissionFileError(
                f"{where}: a .plan stores rally points as NAV_RALLY_POINT in "
                f"GLOBAL_RELATIVE_ALT only, got command {point.command} frame {point.frame}"
            )
        lat, lon, alt = point.params[4:]
        points.append([_finite(lat, where, "lat"), _finite(lon, where, "lon"), _finite(alt, where, "alt")])

    home = plan.planned_home if plan.planned_home is not None else DEFAULT_HOME
    root = {
        "fileType": "Plan",
        "geoFence": {"circles": circles, "polygons": polygons, "version": PLAN_GEOFENCE_VERSION},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": _finite(plan.cruise_speed_m_s, name, "cruise speed"),
            "firmwareType": MAV_AUTOPILOT_GENERIC,
            "hoverSpeed": _finite(plan.hover_speed_m_s, name, "hover speed"),
            "items": items_json,
            "plannedHomePosition": [_finite(v, name, "planned home") for v in home],
            "vehicleType": MAV_TYPE_QUADROTOR,
            "version": PLAN_MISSION_VERSION,
        },
        "rallyPoints": {"points": points, "version": PLAN_RALLY_VERSION},
        "version": PLAN_FILE_VERSION,
    }
    return json.dumps(root, indent=4, sort_keys=True, allow_nan=False) + "\n"


# --- QGC WPL 110 --------------------------------------------------------------------------


def _wpl_int(token: str, where: str, field: str, lo: int, hi: int) -> int:
    if not _INT_RE.fullmatch(token):
        raise MissionFileError(f"{where}: {field} {token!r} is not an integer")
    value = int(token)
    if not lo <= value <= hi:
        raise MissionFileError(f"{where}: {field} {value} out of range {lo}..{hi}")
    return value


def _wpl_float(token: str, where: str, field: str) -> float:
    if not _FLOAT_RE.fullmatch(token):
        raise MissionFileError(f"{where}: {field} {token!r} is not a finite number (or nan)")
    return float(token)


def parse_wpl(text: str, name: str = "<wpl>") -> MissionPlan:
    """Parse the text of a ``QGC WPL 110`` file.

    Line (index) 0 is the first mission item, not a home position (see the module notes).

    Parameters
    ----------
    text : str
        The file text.
    name : str
        File name used in error messages.

    Returns
    -------
    MissionPlan
        The plan (items only; no home, fence or rally points).

    Raises
    ------
    MissionFileError
        If the header is wrong or a line is malformed.
    """
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if not text.strip():
        raise MissionFileError(f"{name}: empty file (expected header {WPL_HEADER!r})")
    header = lines[0].strip()
    if header != WPL_HEADER:
        hint = " (this looks like a .plan JSON file)" if text.lstrip().startswith("{") else ""
        shown = header if len(header) <= 40 else header[:40] + "..."
        raise MissionFileError(f"{name}:1: expected header {WPL_HEADER!r}, got {shown!r}{hint}")
    items: list[PlanItem] = []
    for lineno, line in enumerate(lines[1:], start=2):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        where = f"{name}:{lineno}"
        fields = stripped.split()
        if len(fields) != len(_WPL_FIELDS):
            raise MissionFileError(f"{where}: expected {len(_WPL_FIELDS)} fields, got {len(fields)}")
        index = _wpl_int(fields[0], where, "INDEX", 0, 2**31 - 1)
        if index != len(items):
            raise MissionFileError(f"{where}: expected INDEX {len(items)}, got {index}")
        current = _wpl_int(fields[1], where, "CURRENT", 0, 1)
        frame = _wpl_int(fields[2], where, "FRAME", 0, _MAX_FRAME)
        command = _wpl_int(fields[3], where, "COMMAND", 0, _MAX_COMMAND)
        params = tuple(_wpl_float(fields[k], where, _WPL_FIELDS[k]) for k in range(4, 11))
        _check_item_position(frame, params, where, ("LAT", "LON"))
        autocontinue = _wpl_int(fields[11], where, "AUTOCONTINUE", 0, 1)
        items.append(PlanItem(command, frame, params, bool(autocontinue), bool(current)))
    return MissionPlan(items=tuple(items))


def _wpl_number(value: float, where: str, field: str) -> str:
    if math.isinf(value):
        raise MissionFileError(f"{where}: {field} is {value}; only finite numbers or NaN can be saved")
    return repr(value)


def format_wpl(plan: MissionPlan, name: str = "<wpl>") -> str:
    """Write a plan's mission items as tab-separated ``QGC WPL 110`` text.

    Line (index) 0 is the first mission item; no home line is written.

    Parameters
    ----------
    plan : MissionPlan
        The plan; its fence and rally points must be empty (WPL cannot hold them).
    name : str
        File name used in error messages.

    Returns
    -------
    str
        The text, header first, one line per item, trailing newline.

    Raises
    ------
    MissionFileError
        If the plan has a fence or rally points, or an infinite parameter.
    """
    if plan.fence or plan.rally:
        raise MissionFileError(
            f"{name}: a QGC WPL file holds mission items only; "
            "save a plan with a geofence or rally points as .plan"
        )
    lines = [WPL_HEADER]
    for index, item in enumerate(plan.items):
        where = f"{name}: item {index}"
        numbers = [_wpl_number(p, where, _WPL_FIELDS[k + 4]) for k, p in enumerate(item.params)]
        lines.append(
            "\t".join(
                [
                    str(index),
                    str(int(item.current)),
                    str(item.frame),
                    str(item.command),
                    *numbers,
                    str(int(item.autocontinue)),
                ]
            )
        )
    return "\n".join(lines) + "\n"


# --- Files --------------------------------------------------------------------------------


def _format_of(path: str | os.PathLike[str]) -> str:
    suffix = Path(path).suffix.lower()
    if suffix in PLAN_SUFFIXES:
        return "plan"
    if suffix in WPL_SUFFIXES:
        return "wpl"
    known = ", ".join((*PLAN_SUFFIXES, *WPL_SUFFIXES))
    raise MissionFileError(
        f"{os.fspath(path)}: unknown mission file extension {suffix or '(none)'!r} (use one of {known})"
    )


def load(path: str | os.PathLike[str]) -> MissionPlan:
    """Read a mission file, choosing the format by extension.

    Parameters
    ----------
    path : str or path-like
        ``.plan`` (QGC JSON) or ``.waypoints`` / ``.txt`` / ``.mission`` (QGC WPL 110).

    Returns
    -------
    MissionPlan
        The plan.

    Raises
    ------
    MissionFileError
        If the file cannot be read or is not a valid mission file.
    """
    name = os.fspath(path)
    kind = _format_of(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise MissionFileError(f"{name}: cannot read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionFileError(f"{name}: not UTF-8 text (bad byte at offset {exc.start})") from None
    if "\x00" in text:
        raise MissionFileError(f"{name}: binary file (contains NUL bytes)")
    return parse_plan(text, name) if kind == "plan" else parse_wpl(text, name)


def save(plan: MissionPlan, path: str | os.PathLike[str]) -> None:
    """Write a mission file, choosing the format by extension.

    The file is replaced atomically (written next to it, then renamed).

    Parameters
    ----------
    plan : MissionPlan
        The plan.
    path : str or path-like
        ``.plan`` (QGC JSON) or ``.waypoints`` / ``.txt`` / ``.mission`` (QGC WPL 110).

    Raises
    ------
    MissionFileError
        If the extension is unknown, the plan cannot be stored in that format, or the
        file cannot be written.
    """
    name = os.fspath(path)
    kind = _format_of(path)
    text = format_plan(plan, name) if kind == "plan" else format_wpl(plan, name)
    target = Path(path)
    tmp_name = None
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            handle.write(text)
        os.replace(tmp_name, target)
        tmp_name = None
    except OSError as exc:
        raise MissionFileError(f"{name}: cannot write: {exc.strerror or exc}") from None
    finally:
        if tmp_name is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp_name)


# --- Words ----------------------------------------------------------------------------------


def _g(value: float) -> str:
    return f"{value:g}"


def _frame_tag(frame: int) -> str:
    if frame in (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT):
        return "rel"
    if frame in (FRAME_GLOBAL, FRAME_GLOBAL_INT):
        return "AMSL"
    if frame in (FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT):
        return "terrain"
    return f"frame {frame}"


def _has_position(item: PlanItem) -> bool:
    return (
        item.frame in GLOBAL_FRAMES
        and math.isfinite(item.x)
        and math.isfinite(item.y)
        and (item.x, item.y) != (0.0, 0.0)
    )


def _position(item: PlanItem) -> str:
    if item.frame in GLOBAL_FRAMES:
        where = f"{item.x:.6f}, {item.y:.6f}"
    else:
        where = f"x {_g(item.x)}, y {_g(item.y)}"
    if math.isnan(item.z):
        return where
    return f"{where} at {item.z:.1f} m ({_frame_tag(item.frame)})"


def _describe_mode(item: PlanItem) -> str:
    p2, p3 = item.param2, item.param3
    if not (math.isfinite(p2) and p2.is_integer() and p2 >= 0):
        return f"Set mode (param2 {_g(p2)})"
    if p2 >= 65536:
        custom = int(p2)
        main, sub = (custom >> 16) & 0xFF, custom >> 24
    else:
        main = int(p2)
        sub = int(p3) if math.isfinite(p3) and p3.is_integer() else 0
    name = mode_name_for(main, sub)
    return f"Set mode {name}" if name else f"Set mode main {main} sub {sub}"


def describe_item(item: PlanItem) -> str:
    """Describe a mission item in words, for a table.

    Parameters
    ----------
    item : PlanItem
        The item.

    Returns
    -------
    str
        E.g. ``"Take off to 5.0 m"``, ``"Waypoint 47.397742, 8.545594 at 5.0 m (rel),
        hold 0 s, accept 0.5 m"``, ``"Set mode DRIVE"``, ``"Jump to item 2, 3 times"``.
    """
    c = item.command
    p1, p2 = item.param1, item.param2
    if c == CMD_NAV_TAKEOFF:
        return f"Take off to {item.z:.1f} m"
    if c == CMD_NAV_WAYPOINT:
        text = f"Waypoint {_position(item)}"
        if not math.isnan(p1):
            text += f", hold {_g(p1)} s"
        if not math.isnan(p2):
            text += f", accept {_g(p2)} m"
        return text
    if c == CMD_NAV_LAND:
        return f"Land at {item.x:.6f}, {item.y:.6f}" if _has_position(item) else "Land"
    if c == CMD_NAV_RETURN_TO_LAUNCH:
        return "Return to launch"
    if c == CMD_NAV_LOITER_TIME:
        text = f"Loiter {_g(p1)} s"
        return f"{text} at {_position(item)}" if _has_position(item) else text
    if c == CMD_NAV_LOITER_UNLIM:
        return f"Loiter forever at {_position(item)}" if _has_position(item) else "Loiter forever"
    if c == CMD_NAV_LOITER_TURNS:
        return f"Loiter {_g(p1)} turns"
    if c == CMD_NAV_DELAY:
        if math.isfinite(p1) and p1 >= 0:
            return f"Delay {_g(p1)} s"
        h, m, s = (int(v) if math.isfinite(v) else 0 for v in (item.param2, item.param3, item.param4))
        return f"Delay until {h:02d}:{m:02d}:{s:02d} UTC"
    if c == CMD_DO_SET_MODE:
        return _describe_mode(item)
    if c == CMD_DO_CHANGE_SPEED:
        if math.isfinite(p2) and p2 < 0:
            return "Change speed: no change"
        return f"Change speed to {p2:.1f} m/s"
    if c == CMD_DO_JUMP:
        target = int(p1) if math.isfinite(p1) else p1
        if math.isfinite(p2) and p2 < 0:
            return f"Jump to item {target}, forever"
        repeats = int(p2) if math.isfinite(p2) else p2
        return f"Jump to item {target}, {repeats} time{'' if repeats == 1 else 's'}"
    if c == CMD_NAV_RALLY_POINT:
        return f"Rally point {_position(item)}"
    if c in (CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
        kind = "inclusion" if c == CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION else "exclusion"
        return f"Fence {kind} polygon vertex {item.x:.6f}, {item.y:.6f} (of {_g(p1)})"
    if c in (CMD_NAV_FENCE_CIRCLE_INCLUSION, CMD_NAV_FENCE_CIRCLE_EXCLUSION):
        kind = "inclusion" if c == CMD_NAV_FENCE_CIRCLE_INCLUSION else "exclusion"
        return f"Fence {kind} circle {item.x:.6f}, {item.y:.6f}, radius {_g(p1)} m"
    params = ", ".join(_g(p) for p in item.params)
    return f"Command {c} (frame {item.frame}; {params})"
