"""Commands over a link (COMMAND_LONG / COMMAND_INT, answered by COMMAND_ACK): re-sent on
silence, a refusal carrying the vehicle's STATUSTEXT; the vehicle's modes by name."""

from __future__ import annotations

import math
from collections.abc import Sequence

from amgcs.link.errors import CommandRefused, CommandTimeout, UnknownMode
from amsim.mavlink.dialect import ARM_FORCE_MAGIC, mavlink
from amsim.mavlink.modes import Mode

__all__ = ["COMMAND_RETRIES", "COMMAND_RETRY_S", "FAILURE_KINDS", "FAILURE_UNITS", "CommandsMixin",
           "mode_by_name"]

COMMAND_RETRY_S = 1.0  # wait for a COMMAND_ACK before re-sending (confirmation + 1)
COMMAND_RETRIES = 6  # re-sends of a command: 7 tries in all


def _short_names(enum: str, prefixes: tuple[str, ...]) -> dict[str, int]:
    """MAVLink's ``enum`` by short name (``FAILURE_UNIT_SENSOR_GPS`` -> ``GPS``)."""
    names = {}
    for value, entry in mavlink.enums[enum].items():
        if entry.name.endswith("_ENUM_END"):
            continue
        name = entry.name
        for prefix in prefixes:
            name = name.removeprefix(prefix)
        names[name] = value
    return names


#: MAVLink's FAILURE_UNIT by short name (GYRO, ACCEL, MAG, BARO, GPS, ..., BATTERY, MOTOR,
#: ..., MAVLINK_SIGNAL); the vehicle answers UNSUPPORTED for a unit it does not simulate
FAILURE_UNITS = _short_names("FAILURE_UNIT", ("FAILURE_UNIT_SENSOR_", "FAILURE_UNIT_SYSTEM_"))
#: MAVLink's FAILURE_TYPE by short name (OK repairs, OFF, STUCK, GARBAGE, WRONG, SLOW, ...)
FAILURE_KINDS = _short_names("FAILURE_TYPE", ("FAILURE_TYPE_",))


def mode_by_name(name: str) -> Mode:
    """The vehicle mode called ``name`` (case-insensitive).

    Raises
    ------
    UnknownMode
        Naming the valid modes.
    """
    mode = Mode.from_name(name)
    if mode is None:
        raise UnknownMode(f"unknown mode {name!r}; valid modes: {', '.join(m.name for m in Mode)}")
    return mode


class CommandsMixin:
    """The commands of :class:`amgcs.link.Client` (over the methods of
    :class:`~amgcs.link.connection.Link`)."""

    def command(self, command: int, params: Sequence[float], what: str, *, frame: int | None = None,
                ack_timeout_s: float | None = None, retries: int | None = None) -> int:
        """Send a command and wait for its COMMAND_ACK; re-send on silence.

        Parameters
        ----------
        command : int
            MAV_CMD.
        params : sequence of 7 float
            param1..param7 (for COMMAND_INT, param5/6 are degE7 integers).
        what : str
            The command in words, for errors.
        frame : int, optional
            Send as COMMAND_INT in this MAV_FRAME (else COMMAND_LONG).
        ack_timeout_s, retries : float, int, optional
            Wait per try and number of re-sends (default :attr:`retry_s` or
            :data:`COMMAND_RETRY_S`, and :attr:`retries` or :data:`COMMAND_RETRIES`).

        Returns
        -------
        int
            MAV_RESULT_ACCEPTED.

        Raises
        ------
        CommandRefused, CommandTimeout
        """
        if ack_timeout_s is None:
            ack_timeout_s = COMMAND_RETRY_S if self.retry_s is None else float(self.retry_s)
        if retries is None:
            retries = COMMAND_RETRIES if self.retries is None else int(self.retries)
        p = [float(v) for v in params]
        mark = self.text_mark()
        ts, tc = self.target_system, self.target_component
        ack = None
        for attempt in range(retries + 1):
            if frame is None:
                msg = mavlink.MAVLink_command_long_message(ts, tc, command, min(attempt, 255), *p)
            else:
                msg = mavlink.MAVLink_command_int_message(ts, tc, frame, command, 0, 0,
                                                          p[0], p[1], p[2], p[3],
                                                          int(p[4]), int(p[5]), p[6])
            self.send(msg)
            ack = self.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command,
                                ack_timeout_s)
            if ack is not None:
                break
        if ack is None:
            raise CommandTimeout(f"{what}: no answer from the vehicle after {retries + 1} tries"
                                 + self.signing_hint())
        if ack.result == mavlink.MAV_RESULT_IN_PROGRESS:
            ack = self.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command
                                and m.result != mavlink.MAV_RESULT_IN_PROGRESS)
            if ack is None:
                raise CommandTimeout(f"{what}: still in progress after {self.timeout_s:g} s")
        if ack.result != mavlink.MAV_RESULT_ACCEPTED:
            raise CommandRefused(what, ack.result, self._reason(mark))
        return int(ack.result)

    def set_mode(self, name: str | Mode) -> Mode:
        """MAV_CMD_DO_SET_MODE with param1 = custom mode enabled, param2 = main, param3 = sub."""
        mode = name if isinstance(name, Mode) else mode_by_name(name)
        self.command(mavlink.MAV_CMD_DO_SET_MODE,
                     (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode.main, mode.sub, 0, 0, 0, 0),
                     f"mode {mode.name}")
        return mode

    def arm(self, force: bool = False) -> None:
        """Arm and wait until the heartbeat says armed."""
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                     (1, ARM_FORCE_MAGIC if force else 0, 0, 0, 0, 0, 0), "arm")
        self._wait_armed(True)

    def disarm(self, force: bool = False) -> None:
        """Disarm (``force``: even in the air) and wait until the heartbeat says so."""
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                     (0, ARM_FORCE_MAGIC if force else 0, 0, 0, 0, 0, 0), "disarm")
        self._wait_armed(False)

    def _wait_armed(self, armed: bool) -> None:
        # only a heartbeat sent after the COMMAND_ACK counts: the pump reads in order
        hb = self.wait_for(lambda m: m.get_type() == "HEARTBEAT"
                           and bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) == armed)
        if hb is None:
            word = "armed" if armed else "disarmed"
            raise CommandTimeout(f"the vehicle accepted but its heartbeat never showed it {word}")

    def takeoff(self, alt_m: float) -> None:
        """MAV_CMD_NAV_TAKEOFF to ``alt_m`` above the surface (param7)."""
        self.command(mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan, math.nan, math.nan, alt_m),
                     f"takeoff to {alt_m:g} m")

    def land(self) -> None:
        """MAV_CMD_NAV_LAND here."""
        self.command(mavlink.MAV_CMD_NAV_LAND, (0, 0, 0, math.nan, math.nan, math.nan, math.nan), "land")

    def rtl(self) -> None:
        """MAV_CMD_NAV_RETURN_TO_LAUNCH."""
        self.command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0,) * 7, "return to launch")

    def inject_failure(self, unit: int, kind: int, instance: int = 0) -> None:
        """MAV_CMD_INJECT_FAILURE: FAILURE_UNIT ``unit`` fails as FAILURE_TYPE ``kind``
        (FAILURE_TYPE_OK repairs it); ``instance`` 0 is every one of that unit."""
        self.command(mavlink.MAV_CMD_INJECT_FAILURE, (unit, kind, instance, 0, 0, 0, 0), "inject failure")

    def hold(self) -> None:
        """Mode HOLD."""
        self.set_mode(Mode.HOLD)

    def goto(self, lat_deg: float, lon_deg: float, alt_m: float | None = None) -> None:
        """MAV_CMD_DO_REPOSITION as COMMAND_INT in GLOBAL_RELATIVE_ALT_INT (alt None: keep)."""
        alt = math.nan if alt_m is None else float(alt_m)
        self.command(mavlink.MAV_CMD_DO_REPOSITION,
                     (-1, mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, math.nan,
                      round(lat_deg * 1e7), round(lon_deg * 1e7), alt),
                     f"go to {lat_deg:.7f}, {lon_deg:.7f}", frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)

    def mission_start(self, first: int = 0) -> None:
        """MAV_CMD_MISSION_START from item ``first``."""
        self.command(mavlink.MAV_CMD_MISSION_START, (first, 0, 0, 0, 0, 0, 0), "mission start")
