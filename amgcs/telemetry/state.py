"""The vehicle as seen from the ground: a frozen snapshot updated from messages, one per vehicle.

No I/O: messages are anything with ``get_type()`` and the MAVLink field names as attributes
(decoded pymavlink messages in practice). :func:`update` folds one message into a
:class:`VehicleState`, with the product's names (DESIGN section 2's environments and modes,
:mod:`amsim.mavlink.modes`) and units; everything downstream -- the status screen, ``fly``'s
legs and verdict, the Rerun view -- reads the state, never the messages' fields.
:class:`Fleet` keeps a state per system id for the vehicles heard on one or more links.

Examples
--------
>>> state = VehicleState()
>>> state.mode is None
True
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from amgcs.telemetry.statustext import StatusText, text_of
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.modes import Mode, environment_of_mav_type

__all__ = [
    "MISSION_STATES",
    "Fleet",
    "VehicleState",
    "environment_of",
    "is_vehicle_heartbeat",
    "mode_name",
    "update",
]

#: MISSION_STATE values (MISSION_CURRENT.mission_state) in words: "no mission", "active", ...
MISSION_STATES: dict[int, str] = {
    v: e.name[len("MISSION_STATE_"):].lower().replace("_", " ")
    for v, e in mavlink.enums["MISSION_STATE"].items() if not e.name.endswith("_ENUM_END")
}
_GPS_FIX = {mavlink.GPS_FIX_TYPE_NO_GPS: "no GPS", mavlink.GPS_FIX_TYPE_NO_FIX: "no fix",
            mavlink.GPS_FIX_TYPE_2D_FIX: "2D fix", mavlink.GPS_FIX_TYPE_3D_FIX: "3D fix",
            mavlink.GPS_FIX_TYPE_DGPS: "DGPS", mavlink.GPS_FIX_TYPE_RTK_FLOAT: "RTK float",
            mavlink.GPS_FIX_TYPE_RTK_FIXED: "RTK fixed"}
_LANDED = {mavlink.MAV_LANDED_STATE_UNDEFINED: "unknown", mavlink.MAV_LANDED_STATE_ON_GROUND: "on ground",
           mavlink.MAV_LANDED_STATE_IN_AIR: "in air", mavlink.MAV_LANDED_STATE_TAKEOFF: "taking off",
           mavlink.MAV_LANDED_STATE_LANDING: "landing"}
_UINT16_UNKNOWN = 65535
_UNUSED_SERVO = (0, _UINT16_UNKNOWN)
_KEEP_TEXTS = 10


def mode_name(custom_mode: int) -> str:
    """Name of a HEARTBEAT ``custom_mode`` (``custom 0x...`` when not a vehicle mode)."""
    mode = Mode.from_custom_mode(custom_mode)
    return mode.name if mode is not None else f"custom 0x{int(custom_mode):08x}"


def environment_of(mav_type: int) -> str:
    """Environment name of a HEARTBEAT ``type`` (``type N`` when unknown)."""
    return environment_of_mav_type(mav_type) or f"type {int(mav_type)}"


def is_vehicle_heartbeat(msg: Any) -> bool:
    """A HEARTBEAT of a vehicle's autopilot (not of a ground station or a component without one)."""
    return (msg.get_type() == "HEARTBEAT" and msg.type != mavlink.MAV_TYPE_GCS
            and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID)


@dataclass(frozen=True)
class VehicleState:
    """What the ground knows about one vehicle; None = not received yet.

    Units: degrees, metres, m/s, rad, rad/s, volts, amperes, microseconds (servo outputs),
    seconds of vehicle time.
    """

    sysid: int | None = None
    time_s: float | None = None  # last time_boot_ms seen
    mav_type: int | None = None
    environment: str | None = None
    mode: str | None = None
    custom_mode: int | None = None
    armed: bool | None = None
    system_status: int | None = None
    lat_deg: float | None = None
    lon_deg: float | None = None
    alt_amsl_m: float | None = None
    alt_rel_m: float | None = None
    velocity_ned_m_s: tuple[float, float, float] | None = None
    groundspeed_m_s: float | None = None
    climb_m_s: float | None = None
    heading_deg: float | None = None
    landed_state: str | None = None
    battery_v: float | None = None
    battery_a: float | None = None
    battery_pct: int | None = None
    battery_used_mah: float | None = None
    gps_fix: str | None = None
    gps_satellites: int | None = None
    gps_hdop: float | None = None
    home: tuple[float, float, float] | None = None
    mission_seq: int | None = None
    mission_total: int | None = None
    mission_state: str | None = None
    mission_reached: int | None = None
    texts: tuple[StatusText, ...] = field(default=())
    messages: int = 0
    # what the Rerun view draws besides (not in the status screen)
    updates: int = 0  # messages that changed more than the time (a follower's "anything new?")
    time_boot_ms: int | None = None  # time_s exactly, for the view's timeline
    attitude_rad: tuple[float, float, float] | None = None  # roll, pitch, yaw
    rates_rad_s: tuple[float, float, float] | None = None  # roll, pitch, yaw rates
    quaternion_wxyz: tuple[float, float, float, float] | None = None  # the same attitude, unit
    local_position_ned_m: tuple[float, float, float] | None = None  # LOCAL_POSITION_NED, from home
    local_velocity_ned_m_s: tuple[float, float, float] | None = None
    airspeed_m_s: float | None = None
    servo_us: tuple[int | None, ...] | None = None  # SERVO_OUTPUT_RAW port 0, servo1..8 (None: unused)
    home_local_ned_m: tuple[float, float, float] | None = None  # HOME_POSITION x, y, z

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``status --json`` (the status screen's fields)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name in _STATUS_FIELDS}
        out["texts"] = [
            {"time_s": t.time_s, "severity": t.severity_name, "text": t.text} for t in self.texts
        ]
        if self.velocity_ned_m_s is not None:
            out["velocity_ned_m_s"] = list(self.velocity_ned_m_s)
        if self.home is not None:
            out["home"] = list(self.home)
        return out


_VIEW_FIELDS = frozenset({"updates", "time_boot_ms", "attitude_rad", "rates_rad_s", "quaternion_wxyz",
                          "local_position_ned_m", "local_velocity_ned_m_s", "airspeed_m_s", "servo_us",
                          "home_local_ned_m"})
_STATUS_FIELDS = frozenset(f.name for f in dataclasses.fields(VehicleState)) - _VIEW_FIELDS


# --------------------------------------------------------------------------- decoding, per message


def _battery_voltage(msg: Any) -> float | None:
    cells = [c for c in getattr(msg, "voltages", []) if c != _UINT16_UNKNOWN]
    ext = [c for c in getattr(msg, "voltages_ext", []) or [] if c not in (0, _UINT16_UNKNOWN)]
    if not cells:
        return None
    return (sum(cells) + sum(ext)) / 1000.0


def _quaternion_wxyz(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    cf, sf = math.cos(phi / 2), math.sin(phi / 2)
    ct, st = math.cos(theta / 2), math.sin(theta / 2)
    cp, sp = math.cos(psi / 2), math.sin(psi / 2)
    return (cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp, cf * st * cp + sf * ct * sp,
            cf * ct * sp - sf * st * cp)


def _euler(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return phi, theta, psi


def _heartbeat(msg: Any, state: VehicleState) -> dict[str, Any]:
    if msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
        return {}  # a component without an autopilot (camera, gimbal) of the same system
    return {"sysid": msg.get_srcSystem(), "mav_type": int(msg.type), "environment": environment_of(msg.type),
            "custom_mode": int(msg.custom_mode), "mode": mode_name(msg.custom_mode),
            "armed": bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
            "system_status": int(msg.system_status)}


def _global_position(msg: Any, state: VehicleState) -> dict[str, Any]:
    vel = (msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0)
    ch = {"lat_deg": msg.lat / 1e7, "lon_deg": msg.lon / 1e7, "alt_amsl_m": msg.alt / 1000.0,
          "alt_rel_m": msg.relative_alt / 1000.0, "velocity_ned_m_s": vel,
          "groundspeed_m_s": math.hypot(vel[0], vel[1]), "climb_m_s": 0.0 - vel[2] + 0.0}
    if msg.hdg != _UINT16_UNKNOWN:
        ch["heading_deg"] = msg.hdg / 100.0
    return ch


def _local_position(msg: Any, state: VehicleState) -> dict[str, Any]:
    return {"local_position_ned_m": (float(msg.x), float(msg.y), float(msg.z)),
            "local_velocity_ned_m_s": (float(msg.vx), float(msg.vy), float(msg.vz))}


def _attitude(msg: Any, state: VehicleState) -> dict[str, Any]:
    euler = (float(msg.roll), float(msg.pitch), float(msg.yaw))
    return {"attitude_rad": euler, "rates_rad_s": (float(msg.rollspeed), float(msg.pitchspeed),
                                                   float(msg.yawspeed)),
            "quaternion_wxyz": _quaternion_wxyz(*euler)}


def _attitude_quaternion(msg: Any, state: VehicleState) -> dict[str, Any]:
    w, x, y, z = (float(v) for v in (msg.q1, msg.q2, msg.q3, msg.q4))
    norm = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    q = (w / norm, x / norm, y / norm, z / norm)
    return {"quaternion_wxyz": q, "attitude_rad": _euler(*q),
            "rates_rad_s": (float(msg.rollspeed), float(msg.pitchspeed), float(msg.yawspeed))}


def _vfr_hud(msg: Any, state: VehicleState) -> dict[str, Any]:
    return {"groundspeed_m_s": float(msg.groundspeed), "climb_m_s": float(msg.climb),
            "airspeed_m_s": float(msg.airspeed)}


def _servo_output(msg: Any, state: VehicleState) -> dict[str, Any]:
    if getattr(msg, "port", 0) != 0:
        return {}
    raw = (getattr(msg, f"servo{i}_raw", 0) for i in range(1, 9))
    return {"servo_us": tuple(None if v in _UNUSED_SERVO else int(v) for v in raw)}


def _sys_status(msg: Any, state: VehicleState) -> dict[str, Any]:
    ch: dict[str, Any] = {}
    if msg.voltage_battery != _UINT16_UNKNOWN:
        ch["battery_v"] = msg.voltage_battery / 1000.0
    if msg.current_battery != -1:
        ch["battery_a"] = msg.current_battery / 100.0
    if msg.battery_remaining != -1:
        ch["battery_pct"] = int(msg.battery_remaining)
    return ch


def _battery_status(msg: Any, state: VehicleState) -> dict[str, Any]:
    if getattr(msg, "id", 0) != 0:
        return {}  # the vehicle has one battery, id 0
    ch: dict[str, Any] = {}
    volts = _battery_voltage(msg)
    if volts is not None:
        ch["battery_v"] = volts
    if msg.current_battery != -1:
        ch["battery_a"] = msg.current_battery / 100.0
    if msg.current_consumed != -1:
        ch["battery_used_mah"] = float(msg.current_consumed)
    if msg.battery_remaining != -1:
        ch["battery_pct"] = int(msg.battery_remaining)
    return ch


def _gps_raw(msg: Any, state: VehicleState) -> dict[str, Any]:
    return {"gps_fix": _GPS_FIX.get(int(msg.fix_type), f"fix {msg.fix_type}"),
            "gps_satellites": None if msg.satellites_visible == 255 else int(msg.satellites_visible),
            "gps_hdop": None if msg.eph == _UINT16_UNKNOWN else msg.eph / 100.0}


def _extended_sys_state(msg: Any, state: VehicleState) -> dict[str, Any]:
    return {"landed_state": _LANDED.get(int(msg.landed_state), str(msg.landed_state))}


def _home_position(msg: Any, state: VehicleState) -> dict[str, Any]:
    return {"home": (msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0),
            "home_local_ned_m": (float(getattr(msg, "x", 0.0)), float(getattr(msg, "y", 0.0)),
                                 float(getattr(msg, "z", 0.0)))}


def _mission_current(msg: Any, state: VehicleState) -> dict[str, Any]:
    return {"mission_seq": int(msg.seq), "mission_total": int(getattr(msg, "total", 0)),
            "mission_state": MISSION_STATES.get(int(getattr(msg, "mission_state", 0)), "unknown")}


def _item_reached(msg: Any, state: VehicleState) -> dict[str, Any]:
    return {"mission_reached": int(msg.seq)}


def _statustext(msg: Any, state: VehicleState) -> dict[str, Any]:
    text = StatusText(state.time_s, int(msg.severity), text_of(msg.text))
    return {"texts": (*state.texts, text)[-_KEEP_TEXTS:]}


_DECODERS: dict[str, Callable[[Any, VehicleState], dict[str, Any]]] = {
    "HEARTBEAT": _heartbeat,
    "GLOBAL_POSITION_INT": _global_position,
    "LOCAL_POSITION_NED": _local_position,
    "ATTITUDE": _attitude,
    "ATTITUDE_QUATERNION": _attitude_quaternion,
    "VFR_HUD": _vfr_hud,
    "SERVO_OUTPUT_RAW": _servo_output,
    "SYS_STATUS": _sys_status,
    "BATTERY_STATUS": _battery_status,
    "GPS_RAW_INT": _gps_raw,
    "EXTENDED_SYS_STATE": _extended_sys_state,
    "HOME_POSITION": _home_position,
    "MISSION_CURRENT": _mission_current,
    "MISSION_ITEM_REACHED": _item_reached,
    "STATUSTEXT": _statustext,
}
#: The message types that change more than the time and the message count.
DECODED_TYPES = frozenset(_DECODERS)


def update(state: VehicleState, msg: Any) -> VehicleState:
    """Fold one message from the vehicle into the state.

    Parameters
    ----------
    state : VehicleState
        Current snapshot.
    msg : message
        A decoded MAVLink message from the vehicle.

    Returns
    -------
    VehicleState
        The new snapshot.
    """
    ch: dict[str, Any] = {"messages": state.messages + 1}
    t = getattr(msg, "time_boot_ms", None)
    if t is not None:
        ch["time_s"] = t / 1000.0
        ch["time_boot_ms"] = int(t)
    decode = _DECODERS.get(msg.get_type())
    changes = decode(msg, state) if decode is not None else None
    if changes:
        ch.update(changes)
        ch["updates"] = state.updates + 1
    return _replace(state, ch)


def _replace(state: VehicleState, changes: dict[str, Any]) -> VehicleState:
    """``dataclasses.replace`` without re-running ``__init__`` (thousands per second at speedup 0)."""
    new = object.__new__(VehicleState)
    new.__dict__.update(state.__dict__)
    new.__dict__.update(changes)
    return new


# --------------------------------------------------------------------------- many vehicles


class Fleet:
    """The vehicles heard on one or more links: a :class:`VehicleState` per system id.

    A system becomes a vehicle with its first message, unless that is the HEARTBEAT of a
    ground station or of a component without an autopilot (:func:`is_vehicle_heartbeat`).
    """

    def __init__(self) -> None:
        self._states: dict[int, VehicleState] = {}

    def feed(self, msg: Any) -> VehicleState | None:
        """Fold ``msg`` into its sender's state; return it (None: the sender is no vehicle)."""
        sysid = msg.get_srcSystem()
        state = self._states.get(sysid)
        if state is None:
            if msg.get_type() == "HEARTBEAT" and not is_vehicle_heartbeat(msg):
                return None
            state = VehicleState(sysid=sysid)
        state = update(state, msg)
        self._states[sysid] = state
        return state

    def get(self, sysid: int | None) -> VehicleState | None:
        """The state of vehicle ``sysid`` (None when not heard)."""
        return None if sysid is None else self._states.get(sysid)

    @property
    def sysids(self) -> list[int]:
        """The vehicles heard, in order of appearance."""
        return list(self._states)

    def __len__(self) -> int:
        return len(self._states)
