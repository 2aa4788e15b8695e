"""Mission items as stored by the vehicle, their wire forms, and validation."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from amsim.mavlink.dialect import MAVLinkMessage, mavlink
from amsim.mavlink.modes import Mode

__all__ = [
    "GLOBAL_FRAMES",
    "LAT_LON_FRAMES",
    "MISSION_COMMANDS",
    "MissionItem",
    "ValidationResult",
    "validate_items",
]

ValidationResult = tuple[int, int | None, str]
"""(MAV_MISSION_RESULT, index of the bad item or None, human reason)."""

GLOBAL_FRAMES = frozenset(
    {
        mavlink.MAV_FRAME_GLOBAL,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink.MAV_FRAME_GLOBAL_INT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    }
)
"""The global frames the vehicle flies in (x/y latitude/longitude, degE7 in :class:`MissionItem`)."""

LAT_LON_FRAMES = GLOBAL_FRAMES | {mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
                                  mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}
"""Every frame whose x/y are latitude/longitude: :data:`GLOBAL_FRAMES` and the terrain frames
(QGC writes them; the vehicle refuses them)."""

_MISSION_FRAME = mavlink.MAV_FRAME_MISSION
_ANY_FRAME = GLOBAL_FRAMES | {_MISSION_FRAME}
_INT32_MAX = 2**31 - 1
_INT32_MIN = -(2**31)

_MISSION_TYPE = mavlink.MAV_MISSION_TYPE_MISSION
_FENCE_TYPE = mavlink.MAV_MISSION_TYPE_FENCE
_RALLY_TYPE = mavlink.MAV_MISSION_TYPE_RALLY

MISSION_COMMANDS: dict[int, dict[int, frozenset[int]]] = {
    _MISSION_TYPE: {
        mavlink.MAV_CMD_NAV_WAYPOINT: GLOBAL_FRAMES,
        mavlink.MAV_CMD_NAV_LOITER_TIME: GLOBAL_FRAMES,
        mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: _ANY_FRAME,
        mavlink.MAV_CMD_NAV_LAND: GLOBAL_FRAMES,
        mavlink.MAV_CMD_NAV_TAKEOFF: GLOBAL_FRAMES,
        mavlink.MAV_CMD_NAV_DELAY: _ANY_FRAME,
        mavlink.MAV_CMD_DO_JUMP: _ANY_FRAME,
        mavlink.MAV_CMD_DO_CHANGE_SPEED: _ANY_FRAME,
        mavlink.MAV_CMD_DO_SET_MODE: _ANY_FRAME,
        mavlink.MAV_CMD_NAV_LOITER_UNLIM: GLOBAL_FRAMES,
        mavlink.MAV_CMD_NAV_LOITER_TURNS: GLOBAL_FRAMES,
        mavlink.MAV_CMD_DO_SET_HOME: _ANY_FRAME,
        mavlink.MAV_CMD_DO_LAND_START: _ANY_FRAME,
    },
    _FENCE_TYPE: {
        mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: GLOBAL_FRAMES,
        mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: GLOBAL_FRAMES,
        mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: GLOBAL_FRAMES,
        mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: GLOBAL_FRAMES,
    },
    _RALLY_TYPE: {
        mavlink.MAV_CMD_NAV_RALLY_POINT: GLOBAL_FRAMES,
    },
}
"""Supported commands per mission type, each with the frames it accepts."""

_POSITIONLESS = frozenset(
    {
        mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
        mavlink.MAV_CMD_NAV_DELAY,
        mavlink.MAV_CMD_DO_JUMP,
        mavlink.MAV_CMD_DO_CHANGE_SPEED,
        mavlink.MAV_CMD_DO_SET_MODE,
        mavlink.MAV_CMD_DO_LAND_START,
    }
)
"""Mission commands whose x, y and z mean nothing: any value (NaN too) is accepted there, as
ArduPilot and PX4 do (MAVSDK's Mission plugin sends DO_CHANGE_SPEED with z = NaN)."""

_POLYGON_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    }
)
_CIRCLE_COMMANDS = frozenset(
    {mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION}
)


def _position_scale(frame: int) -> float:
    """Factor from the float (MISSION_ITEM) x/y to the int (MISSION_ITEM_INT) x/y."""
    if frame in LAT_LON_FRAMES:
        return 1e7
    if frame == _MISSION_FRAME:
        return 1.0
    return 1e4


def _to_int32(value: float) -> int:
    """Round to int32; NaN and out-of-range values saturate (and then fail validation)."""
    if math.isnan(value):
        return _INT32_MAX
    if value >= _INT32_MAX:
        return _INT32_MAX
    if value <= _INT32_MIN:
        return _INT32_MIN
    return round(value)


def _wire_int(value: float, scale: float, what: str) -> int:
    """A float x/y as MISSION_ITEM_INT carries it; NaN (unset) is 0, as MAVSDK sends it."""
    if math.isnan(value):
        return 0
    scaled = value * scale
    if not (math.isfinite(scaled) and _INT32_MIN <= round(scaled) <= _INT32_MAX):
        raise ValueError(f"{what} = {value:g} does not fit MISSION_ITEM_INT's int32 {what}")
    return round(scaled)


def _same_float(a: float, b: float) -> bool:
    return a == b or (a != a and b != b)  # NaN equals NaN here


@dataclass(frozen=True)
class MissionItem:
    """One mission, fence or rally item, as MISSION_ITEM_INT carries it: stored by the vehicle,
    read from and written to mission files by the ground station.

    Attributes
    ----------
    seq : int
        Index in its list; 0 is the first real item (no home item).
    frame : int
        MAV_FRAME.
    command : int
        MAV_CMD.
    current : int
        1 for the item to start at.
    autocontinue : int
        1 to continue to the next item when done.
    param1, param2, param3, param4 : float
        Command parameters (NaN allowed where MAVLink means "unchanged").
    x, y : int
        Latitude/longitude in degE7 for global frames, otherwise the
        MISSION_ITEM_INT integer encoding (metres * 1e4 for local frames).
    z : float
        Altitude in metres (or param7).
    mission_type : int
        MAV_MISSION_TYPE (MISSION, FENCE or RALLY).

    Notes
    -----
    Equality treats NaN parameters as equal to each other (a file read twice gives equal items).
    """

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = _MISSION_TYPE

    def _key(self) -> tuple:
        return (self.seq, self.frame, self.command, self.current, self.autocontinue, self.x, self.y,
                self.mission_type)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MissionItem):
            return NotImplemented
        return self._key() == other._key() and all(
            _same_float(a, b) for a, b in zip(self._floats(), other._floats(), strict=True))

    def __hash__(self) -> int:
        return hash((self._key(), tuple(None if f != f else f for f in self._floats())))

    def _floats(self) -> tuple[float, float, float, float, float]:
        return (self.param1, self.param2, self.param3, self.param4, self.z)

    @classmethod
    def from_params(cls, command: int, frame: int, params: Sequence[float], *, current: bool = False,
                    autocontinue: bool = True, seq: int = 0, mission_type: int = _MISSION_TYPE
                    ) -> MissionItem:
        """Build from the seven parameters as files and MISSION_ITEM hold them.

        Parameters
        ----------
        command, frame : int
            MAV_CMD and MAV_FRAME.
        params : sequence of 7 float
            ``param1``-``param4``, x (latitude deg in :data:`LAT_LON_FRAMES`), y (longitude deg),
            z (altitude m). NaN x/y (unset) become 0, as MISSION_ITEM_INT senders write them.
        current, autocontinue : bool
            The flags.
        seq, mission_type : int
            Place and list.

        Raises
        ------
        ValueError
            Not seven parameters, or an x/y that MISSION_ITEM_INT cannot carry.
        """
        p = [float(v) for v in params]
        if len(p) != 7:
            raise ValueError(f"a mission item has 7 params, got {len(p)}")
        scale = _position_scale(int(frame))
        return cls(int(seq), int(frame), int(command), int(bool(current)), int(bool(autocontinue)),
                   p[0], p[1], p[2], p[3], _wire_int(p[4], scale, "x"), _wire_int(p[5], scale, "y"), p[6],
                   int(mission_type))

    @property
    def params(self) -> tuple[float, float, float, float, float, float, float]:
        """The seven parameters as files and MISSION_ITEM hold them (x/y in degrees in
        :data:`LAT_LON_FRAMES`, metres in local frames)."""
        scale = _position_scale(self.frame)
        return (self.param1, self.param2, self.param3, self.param4, self.x / scale, self.y / scale, self.z)

    @property
    def is_global(self) -> bool:
        """True when x/y are latitude/longitude in a frame the vehicle flies in."""
        return self.frame in GLOBAL_FRAMES

    @property
    def lat_deg(self) -> float:
        """Latitude in degrees (lat/lon frames)."""
        return self.x / 1e7

    @property
    def lon_deg(self) -> float:
        """Longitude in degrees (lat/lon frames)."""
        return self.y / 1e7

    @classmethod
    def from_mission_item_int(cls, msg: MAVLinkMessage) -> MissionItem:
        """Build from a decoded MISSION_ITEM_INT."""
        return cls(
            seq=int(msg.seq),
            frame=int(msg.frame),
            command=int(msg.command),
            current=int(msg.current),
            autocontinue=int(msg.autocontinue),
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=int(msg.x),
            y=int(msg.y),
            z=float(msg.z),
            mission_type=int(msg.mission_type),
        )

    @classmethod
    def from_mission_item(cls, msg: MAVLinkMessage) -> MissionItem:
        """Build from a decoded legacy MISSION_ITEM (float lat/lon in degrees)."""
        scale = _position_scale(int(msg.frame))
        return cls(
            seq=int(msg.seq),
            frame=int(msg.frame),
            command=int(msg.command),
            current=int(msg.current),
            autocontinue=int(msg.autocontinue),
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=_to_int32(float(msg.x) * scale),
            y=_to_int32(float(msg.y) * scale),
            z=float(msg.z),
            mission_type=int(msg.mission_type),
        )

    @classmethod
    def from_message(cls, msg: MAVLinkMessage) -> MissionItem:
        """Build from either MISSION_ITEM_INT or MISSION_ITEM."""
        if msg.get_type() == "MISSION_ITEM":
            return cls.from_mission_item(msg)
        return cls.from_mission_item_int(msg)

    def to_mission_item_int(self, target_system: int = 0, target_component: int = 0) -> MAVLinkMessage:
        """MISSION_ITEM_INT carrying this item."""
        return mavlink.MAVLink_mission_item_int_message(
            target_system,
            target_component,
            self.seq,
            self.frame,
            self.command,
            self.current,
            self.autocontinue,
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            self.x,
            self.y,
            self.z,
            self.mission_type,
        )

    def to_mission_item(self, target_system: int = 0, target_component: int = 0) -> MAVLinkMessage:
        """Legacy MISSION_ITEM carrying this item (x/y as float degrees)."""
        scale = _position_scale(self.frame)
        return mavlink.MAVLink_mission_item_message(
            target_system,
            target_component,
            self.seq,
            self.frame,
            self.command,
            self.current,
            self.autocontinue,
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            self.x / scale,
            self.y / scale,
            self.z,
            self.mission_type,
        )


_SPEED_SENTINELS = (-1.0, -2.0)  # DO_CHANGE_SPEED: -1 no change, -2 default speed
_OK: ValidationResult = (mavlink.MAV_MISSION_ACCEPTED, None, "")


def _is_whole(value: float) -> bool:
    return math.isfinite(value) and value == int(value)


def _check_position(item: MissionItem, i: int) -> ValidationResult | None:
    if not item.is_global:
        return None
    if not -900_000_000 <= item.x <= 900_000_000:
        return (mavlink.MAV_MISSION_INVALID_PARAM5_X, i, f"item {i}: latitude out of range")
    if not -1_800_000_000 <= item.y <= 1_800_000_000:
        return (mavlink.MAV_MISSION_INVALID_PARAM6_Y, i, f"item {i}: longitude out of range")
    return None


def _check_jump(item: MissionItem, i: int, count: int) -> ValidationResult | None:
    target = item.param1
    if not _is_whole(target) or not 0 <= target < count:
        return (mavlink.MAV_MISSION_INVALID_PARAM1, i, f"item {i}: DO_JUMP to missing item")
    if int(target) == i:
        return (mavlink.MAV_MISSION_INVALID_PARAM1, i, f"item {i}: DO_JUMP to itself")
    if not _is_whole(item.param2) or item.param2 < -1:
        return (mavlink.MAV_MISSION_INVALID_PARAM2, i, f"item {i}: bad DO_JUMP repeat count")
    return None


def _check_speed(item: MissionItem, i: int, _count: int) -> ValidationResult | None:
    speed = item.param2
    if not math.isfinite(speed) or (speed < 0 and speed not in _SPEED_SENTINELS):
        return (mavlink.MAV_MISSION_INVALID_PARAM2, i, f"item {i}: negative or non-finite speed")
    return None


def _check_time(item: MissionItem, i: int, _count: int) -> ValidationResult | None:
    delay_s = item.param1
    by_clock = item.command == mavlink.MAV_CMD_NAV_DELAY and delay_s == -1
    if not by_clock and (not math.isfinite(delay_s) or delay_s < 0):
        return (mavlink.MAV_MISSION_INVALID_PARAM1, i, f"item {i}: negative time")
    return None


def _check_turns(item: MissionItem, i: int, _count: int) -> ValidationResult | None:
    if not (math.isfinite(item.param1) and item.param1 >= 0):
        return (mavlink.MAV_MISSION_INVALID_PARAM1, i, f"item {i}: bad number of turns")
    if not math.isfinite(item.param3):
        return (mavlink.MAV_MISSION_INVALID_PARAM3, i, f"item {i}: bad loiter radius")
    return None


def _check_home(item: MissionItem, i: int, _count: int) -> ValidationResult | None:
    if item.param1 < 0.5 and not (math.isfinite(item.z) and -1000.0 <= item.z <= 10000.0):
        return (mavlink.MAV_MISSION_INVALID_PARAM7, i, f"item {i}: bad DO_SET_HOME altitude")
    return None


def _check_mode(item: MissionItem, i: int, _count: int) -> ValidationResult | None:
    if Mode.from_do_set_mode(item.param2, item.param3) is None:
        return (mavlink.MAV_MISSION_INVALID_PARAM2, i, f"item {i}: unknown mode")
    return None


_ITEM_CHECKS = {
    mavlink.MAV_CMD_DO_JUMP: _check_jump,
    mavlink.MAV_CMD_DO_CHANGE_SPEED: _check_speed,
    mavlink.MAV_CMD_NAV_DELAY: _check_time,
    mavlink.MAV_CMD_NAV_LOITER_TIME: _check_time,
    mavlink.MAV_CMD_NAV_LOITER_TURNS: _check_turns,
    mavlink.MAV_CMD_DO_SET_HOME: _check_home,
    mavlink.MAV_CMD_DO_SET_MODE: _check_mode,
}
"""MAV_CMD -> the check of its parameters (item, index, count) -> problem or None."""


def _check_mission_item(item: MissionItem, i: int, count: int) -> ValidationResult | None:
    check = _ITEM_CHECKS.get(item.command)
    return None if check is None else check(item, i, count)


def _check_fence(items: Sequence[MissionItem]) -> ValidationResult | None:
    i = 0
    while i < len(items):
        item = items[i]
        if item.command in _CIRCLE_COMMANDS:
            if not math.isfinite(item.param1) or item.param1 <= 0:
                return (mavlink.MAV_MISSION_INVALID_PARAM1, i, f"item {i}: bad circle radius")
            i += 1
            continue
        n = item.param1
        if not _is_whole(n) or n < 3:
            return (mavlink.MAV_MISSION_INVALID_PARAM1, i, f"item {i}: polygon needs >= 3 vertices")
        for j in range(i, i + int(n)):
            if j >= len(items) or items[j].command != item.command or items[j].param1 != n:
                bad = min(j, len(items) - 1)
                return (
                    mavlink.MAV_MISSION_INVALID_PARAM1,
                    bad,
                    f"item {bad}: polygon of {int(n)} vertices starting at item {i} is incomplete",
                )
        i += int(n)
    return None


def validate_items(items: Sequence[MissionItem], mission_type: int) -> ValidationResult:
    """Check a complete list against what the vehicle can execute.

    Parameters
    ----------
    items : sequence of MissionItem
        The whole list, in seq order.
    mission_type : int
        MAV_MISSION_TYPE of the list.

    Returns
    -------
    tuple
        ``(MAV_MISSION_RESULT, bad_index or None, reason)``; ACCEPTED with
        index None and an empty reason when valid.
    """
    supported = MISSION_COMMANDS.get(mission_type)
    if supported is None:
        return (mavlink.MAV_MISSION_INVALID, None, f"unsupported mission type {mission_type}")
    for i, item in enumerate(items):
        frames = supported.get(item.command)
        if frames is None:
            return (mavlink.MAV_MISSION_UNSUPPORTED, i, f"item {i}: command {item.command} unsupported")
        if item.frame not in frames:
            return (
                mavlink.MAV_MISSION_UNSUPPORTED_FRAME,
                i,
                f"item {i}: frame {item.frame} unsupported for command {item.command}",
            )
        bad = None
        if item.command not in _POSITIONLESS:
            bad = _check_position(item, i)
            if bad is None and not math.isfinite(item.z):
                bad = (mavlink.MAV_MISSION_INVALID_PARAM7, i, f"item {i}: altitude not finite")
        if bad is None and mission_type == _MISSION_TYPE:
            bad = _check_mission_item(item, i, len(items))
        if bad is not None:
            return bad
    if mission_type == _FENCE_TYPE:
        return _check_fence(items) or _OK
    return _OK
