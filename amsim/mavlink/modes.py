"""Flight modes (DESIGN section 2) and the messages that advertise them.

``custom_mode`` uses the PX4 layout ``main << 16 | sub << 24`` so that MAVSDK
decodes it for a generic autopilot; MAVProxy gets names from the shipped
``custom_mode_map.json``; QGC reads AVAILABLE_MODES.
"""

from __future__ import annotations

import enum
import json
import math
import os
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from amsim.mavlink.dialect import MAVLinkMessage, encode_text, mavlink

__all__ = [
    "ENVIRONMENT_OF_MAV_TYPE",
    "MAVPROXY_MAV_TYPES",
    "MAV_TYPE_OF_ENVIRONMENT",
    "Mode",
    "available_modes_message",
    "available_modes_messages",
    "available_modes_monitor_message",
    "current_mode_message",
    "environment_of_mav_type",
    "install_mavproxy_mode_map",
    "mav_type_of_environment",
    "mavproxy_mode_map",
]

MAV_TYPE_OF_ENVIRONMENT = MappingProxyType({
    "air": mavlink.MAV_TYPE_QUADROTOR,
    "ground": mavlink.MAV_TYPE_GROUND_ROVER,
    "water": mavlink.MAV_TYPE_SURFACE_BOAT,
})
"""The HEARTBEAT ``type`` of each environment (DESIGN section 2), by its lower-case name: the
vehicle reports it, the ground station reads the environment back from it."""

ENVIRONMENT_OF_MAV_TYPE = MappingProxyType({t: env for env, t in MAV_TYPE_OF_ENVIRONMENT.items()})
"""The environment name of each HEARTBEAT ``type`` the vehicle reports."""

MAVPROXY_MAV_TYPES = tuple(MAV_TYPE_OF_ENVIRONMENT.values())
"""MAV_TYPE values the vehicle reports (air, ground, water)."""


def mav_type_of_environment(environment: Any) -> int:
    """HEARTBEAT ``type`` of an environment given by name (``"air"``) or by an enum member whose
    name is one (``Environment.AIR``); KeyError for another."""
    return MAV_TYPE_OF_ENVIRONMENT[str(getattr(environment, "name", environment)).lower()]


def environment_of_mav_type(mav_type: int) -> str | None:
    """Environment name (``"air"``, ``"ground"``, ``"water"``) of a HEARTBEAT ``type``; None for
    a type the vehicle never reports."""
    return ENVIRONMENT_OF_MAV_TYPE.get(int(mav_type))

_MODE_NAME_LEN = 35


class Mode(enum.Enum):
    """The vehicle's modes: value = (main, sub, standard mode)."""

    FLY = (3, 0, mavlink.MAV_STANDARD_MODE_POSITION_HOLD)
    TAKEOFF = (4, 2, mavlink.MAV_STANDARD_MODE_TAKEOFF)
    HOLD = (4, 3, mavlink.MAV_STANDARD_MODE_NON_STANDARD)
    AUTO = (4, 4, mavlink.MAV_STANDARD_MODE_MISSION)
    RTL = (4, 5, mavlink.MAV_STANDARD_MODE_SAFE_RECOVERY)
    LAND = (4, 6, mavlink.MAV_STANDARD_MODE_LAND)
    DRIVE = (16, 0, mavlink.MAV_STANDARD_MODE_NON_STANDARD)
    SAIL = (17, 0, mavlink.MAV_STANDARD_MODE_NON_STANDARD)

    @property
    def main(self) -> int:
        """PX4-style main mode number."""
        return self.value[0]

    @property
    def sub(self) -> int:
        """PX4-style sub mode number."""
        return self.value[1]

    @property
    def standard_mode(self) -> int:
        """MAV_STANDARD_MODE value (0 = NON_STANDARD)."""
        return self.value[2]

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT ``custom_mode``: ``main << 16 | sub << 24``."""
        return (self.main << 16) | (self.sub << 24)

    @property
    def display_name(self) -> str:
        """Name shown by ground stations."""
        return self.name

    @property
    def index(self) -> int:
        """1-based AVAILABLE_MODES index."""
        return list(Mode).index(self) + 1

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> Mode | None:
        """Mode whose main and sub bytes match ``custom_mode`` (None if none).

        The low 16 bits (reserved in the PX4 layout) are ignored.
        """
        main = (int(custom_mode) >> 16) & 0xFF
        sub = (int(custom_mode) >> 24) & 0xFF
        for mode in cls:
            if mode.main == main and mode.sub == sub:
                return mode
        return None

    @classmethod
    def from_do_set_mode(cls, param2: float, param3: float = 0.0) -> Mode | None:
        """Mode requested by MAV_CMD_DO_SET_MODE.

        Parameters
        ----------
        param2 : float
            Main mode, or the whole ``custom_mode`` when >= 65536 (as
            pymavlink/MAVProxy send it).
        param3 : float
            Sub mode (used only when ``param2`` is a main mode; NaN reads as 0).

        Returns
        -------
        Mode or None
            None for a value that names no mode.
        """
        if not math.isfinite(param2) or param2 < 0:
            return None
        if param2 >= 65536:
            return cls.from_custom_mode(int(param2))
        sub = param3 if math.isfinite(param3) else 0.0
        if param2 != int(param2) or sub != int(sub):
            return None
        for mode in cls:
            if mode.main == int(param2) and mode.sub == int(sub):
                return mode
        return None

    @classmethod
    def from_standard_mode(cls, standard_mode: int) -> Mode | None:
        """Mode for a MAV_STANDARD_MODE (None for NON_STANDARD or unknown)."""
        if standard_mode == mavlink.MAV_STANDARD_MODE_NON_STANDARD:
            return None
        for mode in cls:
            if mode.standard_mode == standard_mode:
                return mode
        return None

    @classmethod
    def from_name(cls, name: str) -> Mode | None:
        """Mode by (case-insensitive) display name."""
        return cls.__members__.get(name.strip().upper())


def available_modes_message(mode: Mode, properties: int = 0) -> MAVLinkMessage:
    """AVAILABLE_MODES (435) for one mode.

    Parameters
    ----------
    mode : Mode
        The mode to describe.
    properties : int
        MAV_MODE_PROPERTY bits (0 = selectable, not advanced).
    """
    return mavlink.MAVLink_available_modes_message(
        number_modes=len(Mode),
        mode_index=mode.index,
        standard_mode=mode.standard_mode,
        custom_mode=mode.custom_mode,
        properties=properties,
        mode_name=encode_text(mode.display_name, _MODE_NAME_LEN),
    )


def available_modes_messages(index: int = 0) -> list[MAVLinkMessage]:
    """AVAILABLE_MODES answers to MAV_CMD_REQUEST_MESSAGE.

    Parameters
    ----------
    index : int
        1-based mode index (REQUEST_MESSAGE param2), or 0 for all modes.

    Returns
    -------
    list of MAVLinkMessage
        One message per mode; empty for an index out of range.
    """
    modes = list(Mode)
    if index == 0:
        return [available_modes_message(m) for m in modes]
    if 1 <= index <= len(modes):
        return [available_modes_message(modes[index - 1])]
    return []


def current_mode_message(mode: Mode, intended: Mode | None = None) -> MAVLinkMessage:
    """CURRENT_MODE (436).

    Parameters
    ----------
    mode : Mode
        Mode in force.
    intended : Mode, optional
        Mode last requested by the operator (defaults to ``mode``).
    """
    intended = mode if intended is None else intended
    return mavlink.MAVLink_current_mode_message(
        standard_mode=mode.standard_mode,
        custom_mode=mode.custom_mode,
        intended_custom_mode=intended.custom_mode,
    )


def available_modes_monitor_message(seq: int = 0) -> MAVLinkMessage:
    """AVAILABLE_MODES_MONITOR (437); ``seq`` changes when the mode list does."""
    return mavlink.MAVLink_available_modes_monitor_message(seq=seq % 256)


def mavproxy_mode_map() -> dict[str, dict[str, str]]:
    """pymavlink ``custom_mode_map.json`` content: MAV_TYPE -> custom_mode -> name.

    Keys are decimal strings, as pymavlink's ``mavutil`` reads them
    (``int(mav_type)``, ``int(mode_num)``).
    """
    names = {str(m.custom_mode): m.display_name for m in Mode}
    return {str(t): dict(names) for t in MAVPROXY_MAV_TYPES}


def shipped_mode_map_path() -> Path:
    """Path of ``amsim/data/custom_mode_map.json`` inside the package."""
    return Path(str(resources.files("amsim").joinpath("data", "custom_mode_map.json")))


def install_mavproxy_mode_map(home: Path | None = None) -> Path:
    """Merge the vehicle's mode names into ``HOME/.pymavlink/custom_mode_map.json``.

    Other MAV_TYPE keys in an existing file are kept; within the vehicle's three
    MAV_TYPEs, its custom modes are added or renamed and other entries kept.
    pymavlink reads the file when ``mavutil`` is imported, so start MAVProxy
    afterwards.

    Parameters
    ----------
    home : Path, optional
        Home directory (default: the user's).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        If the existing file is not a JSON object of objects (it is left alone).
    """
    home = Path.home() if home is None else Path(home)
    path = home / ".pymavlink" / "custom_mode_map.json"
    merged: dict[str, dict[str, str]] = {}
    if path.exists():
        try:
            existing = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path} is not valid JSON ({exc}); not modified") from exc
        if not isinstance(existing, dict) or not all(isinstance(v, dict) for v in existing.values()):
            raise ValueError(f"{path} is not a MAV_TYPE -> mode map; not modified")
        merged = {str(k): {str(n): str(v) for n, v in m.items()} for k, m in existing.items()}
    for mav_type, names in mavproxy_mode_map().items():
        merged.setdefault(mav_type, {}).update(names)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(merged, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path
