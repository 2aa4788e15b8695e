"""Mission files: QGroundControl ``.plan`` JSON and ``QGC WPL 110`` text.

Both formats are read and written so that QGroundControl, MAVProxy (``wp load``,
through pymavlink's ``mavwp.MAVWPLoader``) and MAVSDK
(``mission_raw.import_qgroundcontrol_mission``) accept our files, and so that files
written by those tools load here.

Modules: :mod:`~amsim.mission_files.model` (:class:`MissionPlan`), :mod:`~amsim.mission_files.plan`
(``.plan``), :mod:`~amsim.mission_files.fence` (its ``geoFence``), :mod:`~amsim.mission_files.wpl`,
:mod:`~amsim.mission_files.files` (load/save by extension), :mod:`~amsim.mission_files.describe`
(items in words), :mod:`~amsim.mission_files.check` (the vehicle's own check, offline). No I/O
but files, no pymavlink import, no click: the vocabulary comes from amsim (items
:class:`~amsim.mavlink.mission_items.MissionItem`, fence shapes :mod:`amsim.geofence`,
modes :class:`~amsim.mavlink.modes.Mode`, positions :class:`amsim.geo.Home`).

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
* **Items as MAVLink carries them.** Each item is a
  :class:`~amsim.mavlink.mission_items.MissionItem`, as MISSION_ITEM_INT carries it and the
  vehicle stores it: command, frame, ``param1``-``param4`` and z (NaN for "unset", written as
  ``null`` in JSON and ``nan`` in WPL), x/y as integers (degE7 for latitude/longitude, so a
  file's position is kept to 1e-7 degree, about 1 cm; an unset -- null or nan -- x/y is 0, as
  MAVSDK's importer makes it), autocontinue and current. A file value that MISSION_ITEM_INT
  cannot carry is refused with its place. A ``DO_JUMP`` item's ``param1`` is the seq of its
  target. Build items with :meth:`MissionItem.from_params` (the seven parameters as files
  hold them); :attr:`MissionItem.params` gives them back.
* **.plan specifics**: :mod:`amsim.mission_files.plan`. **WPL specifics**: :mod:`amsim.mission_files.wpl`.
* **DO_SET_MODE.** ``param1`` = 1 (``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED``), ``param2`` =
  main mode, ``param3`` = sub mode, in the PX4 layout the vehicle uses
  (``custom_mode = main << 16 | sub << 24``; see :class:`~amsim.mavlink.modes.Mode`). A
  ``param2`` of 65536 or more is read as the whole ``custom_mode``, as MAVProxy sends it.

Errors a user can cause (bad files, unwritable paths) raise :class:`MissionFileError`
whose message names the file, the line (WPL) or item (``.plan``, counted from 1 in the
``items`` array) and what is wrong, e.g. ``flight.waypoints:7: expected 12 fields, got 9``.
"""

from __future__ import annotations

from amsim.geofence import FenceCircle, FenceItem, FencePolygon
from amsim.mavlink.mission_items import MissionItem
from amsim.mission_files.check import check_plan
from amsim.mission_files.describe import describe_item, item_label
from amsim.mission_files.files import PLAN_SUFFIXES, WPL_SUFFIXES, format_of, load, save
from amsim.mission_files.model import (
    DEFAULT_CRUISE_SPEED_M_S,
    DEFAULT_HOME,
    DEFAULT_HOVER_SPEED_M_S,
    MissionFileError,
    MissionPlan,
    set_mode_item,
)
from amsim.mission_files.plan import format_plan, parse_plan
from amsim.mission_files.wpl import WPL_HEADER, format_wpl, parse_wpl

__all__ = [
    "DEFAULT_CRUISE_SPEED_M_S",
    "DEFAULT_HOME",
    "DEFAULT_HOVER_SPEED_M_S",
    "PLAN_SUFFIXES",
    "WPL_HEADER",
    "WPL_SUFFIXES",
    "FenceCircle",
    "FenceItem",
    "FencePolygon",
    "MissionFileError",
    "MissionItem",
    "MissionPlan",
    "check_plan",
    "describe_item",
    "format_of",
    "format_plan",
    "format_wpl",
    "item_label",
    "load",
    "parse_plan",
    "parse_wpl",
    "save",
    "set_mode_item",
]
