"""QGroundControl ``.plan`` JSON: read and written as QGC does.

Every SimpleItem gets ``doJumpId`` = its position + 1 (the first item is 1, QGC's planned
home being 0), and a ``DO_JUMP``'s ``param1`` in the file is the ``doJumpId`` of its target;
the reader maps it back to the seq. (MAVSDK's importer copies ``param1`` as it is, so a
mission with ``DO_JUMP`` imported through MAVSDK jumps one item later than QGC would make it.)
A ``.plan`` has no "current" flag: on reading, the first item is current, as MAVSDK marks it.
A plan without ``planned_home`` is written with :data:`~amsim.mission_files.model.DEFAULT_HOME`.
Complex items (survey, corridor scan, ...) are refused. The ``geoFence`` section:
:mod:`amsim.mission_files.fence`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import MissionItem
from amsim.mission_files import json_checks as js
from amsim.mission_files.fence import format_geofence, parse_geofence
from amsim.mission_files.model import (
    DEFAULT_CRUISE_SPEED_M_S,
    DEFAULT_HOME,
    DEFAULT_HOVER_SPEED_M_S,
    MissionFileError,
    MissionPlan,
    check_position,
    checked_item,
)

__all__ = ["format_plan", "parse_plan"]

FILE_VERSION = 1
MISSION_VERSION = 2
RALLY_VERSION = 2
MAX_COMMAND = 65535
MAX_FRAME = 255
_DO_JUMP = mavlink.MAV_CMD_DO_JUMP
_RALLY_POINT = mavlink.MAV_CMD_NAV_RALLY_POINT
_RALLY_FRAMES = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


# --- reading ----------------------------------------------------------------------------------


def _simple_item(raw: dict[str, Any], where: str) -> tuple[MissionItem, int | None]:
    for key in ("command", "frame", "params", "autoContinue"):
        if key not in raw:
            raise MissionFileError(f"{where}: SimpleItem has no {key!r}")
    command = js.integer(raw["command"], where, "command", 0, MAX_COMMAND)
    frame = js.integer(raw["frame"], where, "frame", 0, MAX_FRAME)
    params_raw = js.array(raw["params"], where, "params")
    if len(params_raw) != 7:
        raise MissionFileError(f"{where}: params must hold 7 values, got {len(params_raw)}")
    params = tuple(js.number(v, where, f"params[{k}]", null_ok=True) for k, v in enumerate(params_raw))
    names = ("params[4] (latitude)", "params[5] (longitude)")
    check_position(frame, params, where, names)
    autocontinue = js.boolean(raw["autoContinue"], where, "autoContinue")
    jump_id = None
    if raw.get("doJumpId") is not None:
        jump_id = js.integer(raw["doJumpId"], where, "doJumpId", -(2**31), 2**31 - 1)
    return checked_item(command, frame, params, autocontinue, False, where, names), jump_id


def _read_item(raw: Any, where: str) -> tuple[MissionItem, int | None]:
    raw = js.obj(raw, where, "the item")
    kind = raw.get("type")
    if kind == "ComplexItem":
        complex_type = raw.get("complexItemType", "?")
        raise MissionFileError(f"{where}: ComplexItem {complex_type!r} is not supported "
                               "(convert it to simple waypoints in QGC first)")
    if kind != "SimpleItem":
        raise MissionFileError(f"{where}: unknown item type {json.dumps(kind)}")
    return _simple_item(raw, where)


def _mission_items(mission: dict[str, Any], name: str) -> tuple[MissionItem, ...]:
    if "items" not in mission:
        # QGC always writes it ("items": [] for no mission): a file without it is not a plan
        # of no items, and uploading it would clear the vehicle's mission
        raise MissionFileError(f'{name}: mission has no "items" key (an empty mission is "items": [])')
    parsed: list[MissionItem] = []
    jump_ids: dict[int, int] = {}
    for index, raw in enumerate(js.array(mission["items"], name, "mission.items")):
        item, jump_id = _read_item(raw, f"{name}: item {index + 1}")
        if jump_id is not None and jump_id >= 0:
            jump_ids.setdefault(jump_id, index)
        parsed.append(item)
    items: list[MissionItem] = []
    for index, item in enumerate(parsed):
        if item.command == _DO_JUMP:
            target = item.param1
            if not (math.isfinite(target) and target.is_integer()) or int(target) not in jump_ids:
                raise MissionFileError(
                    f"{name}: item {index + 1}: DO_JUMP to doJumpId {target:g}, which no item has")
            item = dataclasses.replace(item, param1=float(jump_ids[int(target)]))
        items.append(dataclasses.replace(item, current=int(index == 0)))
    return tuple(items)


def _rally(root: dict[str, Any], name: str) -> tuple[MissionItem, ...]:
    if root.get("rallyPoints") is None:
        return ()
    rally = js.obj(root["rallyPoints"], name, "rallyPoints")
    js.version(rally, RALLY_VERSION, name, "rallyPoints")
    points = []
    for k, raw in enumerate(js.array(rally.get("points", []), name, "rallyPoints.points")):
        where = f"{name}: rally point {k + 1}"
        raw = js.array(raw, where, "the point")
        if len(raw) != 3:
            raise MissionFileError(f"{where}: must be [lat, lon, alt], got {len(raw)} values")
        lat, lon = js.lat_lon(raw, where, "point")
        alt_m = js.number(raw[2], where, "altitude")
        points.append(MissionItem.from_params(_RALLY_POINT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                              (0.0, 0.0, 0.0, 0.0, lat, lon, alt_m), current=k == 0))
    return tuple(points)


def _planned_home(mission: dict[str, Any], name: str) -> tuple[float, float, float] | None:
    home = mission.get("plannedHomePosition")
    if home is None:
        return None
    home = js.array(home, name, "mission.plannedHomePosition")
    if len(home) != 3:
        raise MissionFileError(f"{name}: mission.plannedHomePosition must be [lat, lon, alt], "
                               f"got {len(home)} values")
    lat, lon = js.lat_lon(home, name, "plannedHomePosition")
    return lat, lon, js.number(home[2], name, "plannedHomePosition altitude")


def _speed(mission: dict[str, Any], name: str, key: str, default: float) -> float:
    speed = mission.get(key)
    speed_m_s = default if speed is None else js.number(speed, name, f"mission.{key}")
    if speed_m_s < 0.0:
        raise MissionFileError(f"{name}: mission.{key} must be >= 0, got {speed_m_s:g}")
    return speed_m_s


def _reject_constant(name: str):
    def reject(token: str) -> float:
        raise MissionFileError(f"{name}: non-finite number {token} is not valid in a .plan (write null)")

    return reject


def _root(text: str, name: str) -> dict[str, Any]:
    if not text.strip():
        raise MissionFileError(f"{name}: empty file (expected a QGC .plan JSON document)")
    try:
        root = json.loads(text, parse_constant=_reject_constant(name))
    except json.JSONDecodeError as exc:
        hint = " (this looks like a QGC WPL file)" if text.lstrip().startswith("QGC WPL") else ""
        raise MissionFileError(
            f"{name}:{exc.lineno}: invalid JSON: {exc.msg} (column {exc.colno}){hint}") from None
    except RecursionError:
        raise MissionFileError(f"{name}: invalid JSON: nested too deeply") from None
    root = js.obj(root, name, "the top level")
    if root.get("fileType") != "Plan":
        raise MissionFileError(f'{name}: fileType is {json.dumps(root.get("fileType"))}, expected "Plan"')
    js.version(root, FILE_VERSION, name, "plan")
    return root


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
    root = _root(text, name)
    if "mission" not in root:
        raise MissionFileError(f"{name}: no mission section")
    mission = js.obj(root["mission"], name, "mission")
    js.version(mission, MISSION_VERSION, name, "mission")
    return MissionPlan(
        items=_mission_items(mission, name),
        fence=parse_geofence(root, name),
        rally=_rally(root, name),
        planned_home=_planned_home(mission, name),
        cruise_speed_m_s=_speed(mission, name, "cruiseSpeed", DEFAULT_CRUISE_SPEED_M_S),
        hover_speed_m_s=_speed(mission, name, "hoverSpeed", DEFAULT_HOVER_SPEED_M_S),
    )


# --- writing ----------------------------------------------------------------------------------


def _item_json(item: MissionItem, index: int, count: int, where: str) -> dict[str, Any]:
    params = list(item.params)
    if item.command == _DO_JUMP:
        target = params[0]
        if not (math.isfinite(target) and target.is_integer() and 0 <= target < count):
            raise MissionFileError(f"{where}: DO_JUMP to item {target:g}, which does not exist "
                                   f"(the mission has items 0..{count - 1})")
        params[0] = float(int(target) + 1)  # the target's doJumpId
    return {
        "autoContinue": bool(item.autocontinue),
        "command": item.command,
        "doJumpId": index + 1,
        "frame": item.frame,
        "params": [js.json_param(p, where, f"params[{k}]") for k, p in enumerate(params)],
        "type": "SimpleItem",
    }


def _rally_json(point: MissionItem, where: str) -> list[float]:
    if point.command != _RALLY_POINT or point.frame not in _RALLY_FRAMES:
        raise MissionFileError(f"{where}: a .plan stores rally points as NAV_RALLY_POINT in "
                               f"GLOBAL_RELATIVE_ALT only, got command {point.command} frame {point.frame}")
    lat, lon, alt = point.params[4:]
    return [js.finite(lat, where, "lat"), js.finite(lon, where, "lon"), js.finite(alt, where, "alt")]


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
    items = [_item_json(item, index, count, f"{name}: item {index + 1}")
             for index, item in enumerate(plan.items)]
    points = [_rally_json(point, f"{name}: rally point {k + 1}") for k, point in enumerate(plan.rally)]
    home = plan.planned_home if plan.planned_home is not None else DEFAULT_HOME
    root = {
        "fileType": "Plan",
        "geoFence": format_geofence(plan.fence),
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": js.finite(plan.cruise_speed_m_s, name, "cruise speed"),
            "firmwareType": mavlink.MAV_AUTOPILOT_GENERIC,
            "hoverSpeed": js.finite(plan.hover_speed_m_s, name, "hover speed"),
            "items": items,
            "plannedHomePosition": [js.finite(v, name, "planned home") for v in home],
            "vehicleType": mavlink.MAV_TYPE_QUADROTOR,
            "version": MISSION_VERSION,
        },
        "rallyPoints": {"points": points, "version": RALLY_VERSION},
        "version": FILE_VERSION,
    }
    return json.dumps(root, indent=4, sort_keys=True, allow_nan=False) + "\n"
