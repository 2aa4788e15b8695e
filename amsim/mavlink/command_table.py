"""The vehicle's commands (COMMAND_LONG / COMMAND_INT) as a table MAV_CMD → handler.

Each handler takes the adapter (:class:`amsim.mavlink.vehicle.MavlinkVehicle`), the normalised
:class:`~amsim.mavlink.commands.Command` and a list to which it appends what is sent after the
COMMAND_ACK (a requested message, say); it returns the vehicle's :class:`Outcome`, which the
adapter turns into the ACK's MAV_RESULT. A command the table lacks is answered
MAV_RESULT_UNSUPPORTED (:func:`execute`). Adding a command is one entry in :data:`COMMANDS`.
No I/O.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING

from amsim.geo import Home
from amsim.mavlink import modes
from amsim.mavlink.commands import Command
from amsim.mavlink.dialect import ARM_FORCE_MAGIC, MSG_ID_PROTOCOL_VERSION, MAVLinkMessage, mavlink
from amsim.mavlink.modes import Mode
from amsim.state_store import preflight_storage
from amsim.vehicle import Outcome, Result, Severity

if TYPE_CHECKING:
    from amsim.mavlink.vehicle import MavlinkVehicle

__all__ = ["COMMANDS", "UNSUPPORTED", "Handler", "execute", "finite", "is_relative",
           "valid_alt", "valid_latlon"]

M = mavlink

Handler = Callable[["MavlinkVehicle", Command, list[MAVLinkMessage]], Outcome]
"""A command handler: (adapter, command, messages to send after the ACK) → outcome."""

UNSUPPORTED = Outcome(Result.UNSUPPORTED, "command not supported")
"""The answer to a command the table lacks."""

_MAX_MESSAGE_ID = 65535  # MESSAGE_INTERVAL.message_id is a uint16
_MAX_BEAT_INTERVAL_US = 1e6  # a GCS may re-time the heartbeat, never slow it below 1 Hz


# --------------------------------------------------------------------- checks of values
def finite(v: float | None) -> bool:
    """Whether ``v`` is a number (not None, NaN or infinite)."""
    return v is not None and math.isfinite(v)


def valid_latlon(lat_deg: float, lon_deg: float) -> bool:
    """Whether a latitude and longitude are finite and on the globe."""
    return finite(lat_deg) and finite(lon_deg) and -90 <= lat_deg <= 90 and -180 <= lon_deg <= 180


def valid_alt(alt_amsl_m: float) -> bool:
    """An altitude a target or home can have (m AMSL): finite, from -1 km to 10 km."""
    return finite(alt_amsl_m) and -1000.0 <= alt_amsl_m <= 10000.0


def is_relative(frame: int | None) -> bool:
    """Whether a frame's altitude is relative to home (else AMSL)."""
    return frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


# ------------------------------------------------------------------------ the handlers
def _arm_disarm(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params
    force = finite(p[1]) and round(p[1]) == ARM_FORCE_MAGIC
    if not finite(p[0]):
        return Outcome(Result.DENIED, "param1 must be 0 or 1")
    return mv.vehicle.arm(force) if p[0] >= 0.5 else mv.vehicle.disarm(force)


def _takeoff_alt(mv: MavlinkVehicle, cmd: Command) -> float | None:
    alt = cmd.params[6]
    if not finite(alt):
        return None
    home = mv.vehicle.home.alt_m
    # COMMAND_LONG carries AMSL (MAVSDK sends home + relative); small values are
    # relative, as MAVProxy's "takeoff 3" sends them
    if is_relative(cmd.frame):
        return alt
    return alt - home if home > 50.0 and alt > home - 50.0 else alt


def _takeoff(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    return mv.vehicle.takeoff(_takeoff_alt(mv, cmd))


def _land(mv: MavlinkVehicle, _cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    return mv.vehicle.land()


def _return_to_launch(mv: MavlinkVehicle, _cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    return mv.vehicle.return_to_launch()


def _mission_start(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params
    first = int(p[0]) if finite(p[0]) and p[0] > 0 else None
    return mv.vehicle.start_mission(first)


def _set_mode(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params
    mode = Mode.from_do_set_mode(p[1], p[2]) if finite(p[1]) else None
    if mode is None:
        mv.vehicle.say(f"Unknown mode {p[1]:g}/{p[2]:g}", Severity.WARNING)
        return Outcome(Result.DENIED, "unknown mode")
    return mv.vehicle.set_mode(mode)


def _set_standard_mode(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params
    mode = Mode.from_standard_mode(int(p[0])) if finite(p[0]) else None
    if mode is None:
        return Outcome(Result.DENIED, "standard mode not offered")
    return mv.vehicle.set_mode(mode)


def _reposition(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    v, p = mv.vehicle, cmd.params
    lat, lon = cmd.lat_deg, cmd.lon_deg
    if not valid_latlon(lat, lon):
        return Outcome(Result.DENIED, "target position invalid")
    if finite(p[0]) and p[0] > 0:
        v.set_speed(p[0])
    d = None
    if finite(p[6]):
        alt_amsl = p[6] + (v.home.alt_m if is_relative(cmd.frame) else 0.0)
        if not valid_alt(alt_amsl):
            return Outcome(Result.DENIED, "target altitude invalid")
        d = v.origin.ned_from_lla(lat, lon, alt_amsl)[2]
    n, e, _ = v.origin.ned_from_lla(lat, lon, v.origin.alt_m)
    return v.goto(n, e, d)


def _change_speed(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    return mv.vehicle.set_speed(cmd.params[1], cmd.params[0])


def _set_home(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    v, p = mv.vehicle, cmd.params
    if p[0] >= 0.5:  # param1 1: here
        lat, lon, alt = v.position_lla()
    else:
        lat, lon, alt = cmd.lat_deg, cmd.lon_deg, p[6]
        if not (valid_latlon(lat, lon) and valid_alt(alt)):
            return Outcome(Result.DENIED, "home position invalid")
    v.set_home(Home(lat, lon, alt, v.home.heading_deg))
    return Outcome(Result.ACCEPTED)


def _set_mission_current(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params
    return mv.vehicle.set_mission_current(int(p[0])) if finite(p[0]) else Outcome(Result.DENIED)


def _request_message(mv: MavlinkVehicle, cmd: Command, extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params
    if finite(p[0]) and int(p[0]) == M.MAVLINK_MSG_ID_AVAILABLE_MODES:
        index = int(p[1]) if finite(p[1]) else 0  # param2: mode index, 0 = all
        found = modes.available_modes_messages(index)
        extra.extend(found)
        return Outcome(Result.ACCEPTED if found else Result.DENIED)
    msg = mv.build(int(p[0])) if finite(p[0]) else None
    if msg is None:
        return Outcome(Result.UNSUPPORTED if finite(p[0]) else Result.DENIED)
    extra.extend(msg if isinstance(msg, list) else [msg])
    return Outcome(Result.ACCEPTED)


def _set_message_interval(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params
    beat = finite(p[0]) and int(p[0]) == M.MAVLINK_MSG_ID_HEARTBEAT
    beat_ok = not beat or 0 <= p[1] <= _MAX_BEAT_INTERVAL_US
    ok = beat_ok and finite(p[0]) and finite(p[1]) and mv.streams.set_interval(int(p[0]), p[1])
    return Outcome(Result.ACCEPTED if ok else Result.DENIED)


def _get_message_interval(mv: MavlinkVehicle, cmd: Command, extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params
    if not (finite(p[0]) and 0 <= p[0] <= _MAX_MESSAGE_ID):
        return Outcome(Result.DENIED, "param1 must be a message id")
    mid = int(p[0])
    extra.append(M.MAVLink_message_interval_message(mid, mv.streams.interval_of(mid)))
    return Outcome(Result.ACCEPTED)


def _request_autopilot_capabilities(mv: MavlinkVehicle, _cmd: Command,
                                    extra: list[MAVLinkMessage]) -> Outcome:
    extra.append(mv.build(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    return Outcome(Result.ACCEPTED)


def _request_protocol_version(mv: MavlinkVehicle, _cmd: Command,
                              extra: list[MAVLinkMessage]) -> Outcome:
    extra.append(mv.build(MSG_ID_PROTOCOL_VERSION))
    return Outcome(Result.ACCEPTED)


def _preflight_storage(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    return preflight_storage(cmd.params[0], mv.vehicle, mv.params_path, mv.store)


def _pause_continue(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params
    if not finite(p[0]) or p[0] not in (0.0, 1.0):
        return Outcome(Result.DENIED, "param1 must be 0 (pause) or 1 (continue)")
    return mv.vehicle.pause_mission(p[0] == 0.0)


def _land_start(mv: MavlinkVehicle, _cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    return mv.vehicle.land_start()


def _reboot(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    """param1 1: reboot the autopilot, only disarmed (ArduPilot refuses it armed); the Sitl
    reboots after this ACK went out (:meth:`amsim.sitl.Sitl.reboot`)."""
    p = cmd.params
    if not finite(p[0]) or round(p[0]) != 1:
        return Outcome(Result.UNSUPPORTED, "only param1 1 (reboot the autopilot)")
    if mv.vehicle.armed:
        mv.vehicle.say("Reboot refused: armed", Severity.WARNING)
        return Outcome(Result.DENIED, "armed: disarm first")
    mv.reboot_requested = True
    mv.vehicle.say("Rebooting", Severity.NOTICE)
    return Outcome(Result.ACCEPTED)


def _inject_failure(mv: MavlinkVehicle, cmd: Command, _extra: list[MAVLinkMessage]) -> Outcome:
    p = cmd.params  # FAILURE_UNIT, FAILURE_TYPE, instance (0 all); DENIED while SIM_FAIL_EN = 0
    if not (finite(p[0]) and finite(p[1])):
        return Outcome(Result.DENIED, "param1, param2 must be FAILURE_UNIT, FAILURE_TYPE")
    out = mv.vehicle.inject_failure(p[0], p[1], p[2] if finite(p[2]) else 0.0)
    if out.result is not Result.ACCEPTED:  # the reason reaches the GCS, as a refused mode's
        mv.vehicle.say(f"Failure injection refused: {out.reason}", Severity.WARNING)
    return out


COMMANDS: Mapping[int, Handler] = MappingProxyType({
    M.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
    M.MAV_CMD_NAV_TAKEOFF: _takeoff,
    M.MAV_CMD_NAV_LAND: _land,
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH: _return_to_launch,
    M.MAV_CMD_MISSION_START: _mission_start,
    M.MAV_CMD_DO_SET_MODE: _set_mode,
    M.MAV_CMD_DO_SET_STANDARD_MODE: _set_standard_mode,
    M.MAV_CMD_DO_REPOSITION: _reposition,
    M.MAV_CMD_DO_CHANGE_SPEED: _change_speed,
    M.MAV_CMD_DO_SET_HOME: _set_home,
    M.MAV_CMD_DO_SET_MISSION_CURRENT: _set_mission_current,
    M.MAV_CMD_REQUEST_MESSAGE: _request_message,
    M.MAV_CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
    M.MAV_CMD_GET_MESSAGE_INTERVAL: _get_message_interval,
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _request_autopilot_capabilities,
    M.MAV_CMD_REQUEST_PROTOCOL_VERSION: _request_protocol_version,
    M.MAV_CMD_PREFLIGHT_STORAGE: _preflight_storage,
    M.MAV_CMD_DO_PAUSE_CONTINUE: _pause_continue,
    M.MAV_CMD_DO_LAND_START: _land_start,
    M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: _reboot,
    M.MAV_CMD_INJECT_FAILURE: _inject_failure,
})
"""MAV_CMD → its handler: every command the vehicle executes (DESIGN §4)."""


def execute(mv: MavlinkVehicle, cmd: Command, extra: list[MAVLinkMessage]) -> Outcome:
    """Run ``cmd`` on the adapter's vehicle by the table; :data:`UNSUPPORTED` when it has none.

    Parameters
    ----------
    mv : MavlinkVehicle
        The adapter (its vehicle, streams, telemetry builders, parameter file, store).
    cmd : Command
        The command, addressed to this vehicle and not a repeat.
    extra : list of MAVLinkMessage
        Receives what is sent after the COMMAND_ACK.
    """
    handler = COMMANDS.get(cmd.command)
    return UNSUPPORTED if handler is None else handler(mv, cmd, extra)
