"""A mission plan as the files hold it: mission items, geofence, rally points, planned home.

The items are :class:`amsim.mavlink.mission_items.MissionItem`, the one item type of vehicle
and ground station (as MISSION_ITEM_INT carries them: latitude/longitude in degE7), and the
fence shapes are :mod:`amsim.geofence`'s, decoded and encoded by its functions.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence

from amsim.geo import Home
from amsim.geofence import FenceItem, fence_to_items
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import LAT_LON_FRAMES, MissionItem
from amsim.mavlink.modes import Mode

__all__ = [
    "DEFAULT_CRUISE_SPEED_M_S",
    "DEFAULT_HOME",
    "DEFAULT_HOVER_SPEED_M_S",
    "MissionFileError",
    "MissionPlan",
    "check_position",
    "checked_item",
    "numbered",
    "set_mode_item",
]

_HOME = Home()
#: Default home (Zurich, as PX4's SITL; the vehicle's default ``--home``): latitude deg,
#: longitude deg, altitude m AMSL.
DEFAULT_HOME: tuple[float, float, float] = (_HOME.lat_deg, _HOME.lon_deg, _HOME.alt_m)
DEFAULT_CRUISE_SPEED_M_S = 1.0
DEFAULT_HOVER_SPEED_M_S = 1.0


class MissionFileError(ValueError):
    """A mission file (or a plan to be saved) is not acceptable.

    The message names the file, the line or item, and what is wrong.
    """


def check_position(frame: int, params: Sequence[float], where: str, names: tuple[str, str]) -> None:
    """MissionFileError (at ``where``, calling x and y ``names``) for a latitude/longitude out
    of range in a lat/lon frame (NaN is allowed: unset)."""
    if frame in LAT_LON_FRAMES:
        for value, name, limit in ((params[4], names[0], 90.0), (params[5], names[1], 180.0)):
            if math.isfinite(value) and abs(value) > limit:
                raise MissionFileError(f"{where}: {name} {value} out of range {-limit:g}..{limit:g}")


def checked_item(command: int, frame: int, params: Sequence[float], autocontinue: bool, current: bool,
                 where: str, names: tuple[str, str]) -> MissionItem:
    """The item a file line or entry describes; MissionFileError (at ``where``) for a position
    :func:`check_position` refuses or an x/y that MISSION_ITEM_INT cannot carry."""
    check_position(frame, params, where, names)
    try:
        return MissionItem.from_params(command, frame, params, current=current, autocontinue=autocontinue)
    except ValueError as exc:
        raise MissionFileError(f"{where}: {exc}") from None


def numbered(items: Iterable[MissionItem], mission_type: int) -> tuple[MissionItem, ...]:
    """``items`` with ``seq`` counted from 0 and ``mission_type`` set (unchanged items kept)."""
    return tuple(it if (it.seq, it.mission_type) == (seq, mission_type)
                 else dataclasses.replace(it, seq=seq, mission_type=mission_type)
                 for seq, it in enumerate(items))


@dataclasses.dataclass(frozen=True)
class MissionPlan:
    """A mission with its geofence, rally points and planning metadata.

    Parameters
    ----------
    items : tuple of MissionItem
        Mission items; seq 0 is the first real item (no home item). Renumbered from 0, with
        mission type MISSION.
    fence : tuple of FencePolygon or FenceCircle
        Geofence shapes.
    rally : tuple of MissionItem
        Rally points: ``NAV_RALLY_POINT`` (5100) items, frame GLOBAL_RELATIVE_ALT; renumbered,
        mission type RALLY.
    planned_home : (float, float, float) or None
        Planned home as (latitude deg, longitude deg, altitude m AMSL).
    cruise_speed_m_s : float
        Planned cruise (surface) speed.
    hover_speed_m_s : float
        Planned hover (flying) speed.
    """

    items: tuple[MissionItem, ...] = ()
    fence: tuple[FenceItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()
    planned_home: tuple[float, float, float] | None = None
    cruise_speed_m_s: float = DEFAULT_CRUISE_SPEED_M_S
    hover_speed_m_s: float = DEFAULT_HOVER_SPEED_M_S

    def __post_init__(self) -> None:
        object.__setattr__(self, "items", numbered(self.items, mavlink.MAV_MISSION_TYPE_MISSION))
        object.__setattr__(self, "fence", tuple(self.fence))
        object.__setattr__(self, "rally", numbered(self.rally, mavlink.MAV_MISSION_TYPE_RALLY))
        if self.planned_home is not None:
            home = tuple(float(v) for v in self.planned_home)
            if len(home) != 3:
                raise ValueError(f"planned_home needs (lat, lon, alt), got {len(home)} values")
            object.__setattr__(self, "planned_home", home)
        object.__setattr__(self, "cruise_speed_m_s", float(self.cruise_speed_m_s))
        object.__setattr__(self, "hover_speed_m_s", float(self.hover_speed_m_s))

    def fence_mission_items(self) -> tuple[MissionItem, ...]:
        """The geofence as a FENCE mission (:func:`amsim.geofence.fence_to_items`)."""
        return fence_to_items(self.fence)

    def rally_mission_items(self) -> tuple[MissionItem, ...]:
        """The rally points as a RALLY mission (first item current)."""
        return tuple(dataclasses.replace(item, current=int(i == 0)) for i, item in enumerate(self.rally))


def set_mode_item(mode: Mode | str) -> MissionItem:
    """A ``DO_SET_MODE`` mission item switching to ``mode`` (a :class:`Mode` or its name, any case):
    param1 = 1 (``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED``), param2 = main, param3 = sub, frame MISSION.

    Raises
    ------
    KeyError
        If the name is not a mode of the vehicle.
    """
    if not isinstance(mode, Mode):
        found = Mode.from_name(mode)
        if found is None:
            raise KeyError(f"unknown mode {mode!r}; known: {', '.join(m.name for m in Mode)}")
        mode = found
    return MissionItem.from_params(
        mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_FRAME_MISSION,
        (float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(mode.main), float(mode.sub),
         0.0, 0.0, 0.0, 0.0))
