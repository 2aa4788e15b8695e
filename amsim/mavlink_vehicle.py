"""The vehicle's MAVLink side, without I/O: messages in, messages out, on given clocks.

:class:`MavlinkVehicle` wraps a :class:`amsim.vehicle.Vehicle` and answers what a ground
station sends (commands, mission, parameters, rates, TIMESYNC) and produces telemetry
when it is due on sim time. Protocol re-send timers run on the wall clock passed in
(DESIGN §1). :mod:`amsim.sitl` moves the bytes.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from amsim import __version__
from amsim.actuators import Environment, pwm_us
from amsim.geo import Home
from amsim.mavlink import modes
from amsim.mavlink.commands import Arrival, Command, CommandDedup, Heard, command_ack
from amsim.mavlink.dialect import (
    MSG_ID_PROTOCOL_VERSION,
    MAVLinkMessage,
    ProtocolVersionMessage,
    mavlink,
    statustext_messages,
)
from amsim.mavlink.log_services import LOG_SERVICE_MESSAGES
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.mission_protocol import MissionServer, mission_item_reached_message
from amsim.mavlink.modes import Mode
from amsim.mavlink.param_protocol import ParamServer
from amsim.mavlink.signing import SigningState, unsigned_allowed
from amsim.mavlink.streams import StreamScheduler
from amsim.params import ParamsError, flatten, with_values
from amsim.physics.frames import quaternion_from_euler
from amsim.sensors import G0_M_S2, Sensor
from amsim.state_store import StateStore, preflight_storage
from amsim.vehicle import Outcome, Result, Severity, Vehicle

M = mavlink
_RESULT = {Result.ACCEPTED: M.MAV_RESULT_ACCEPTED, Result.DENIED: M.MAV_RESULT_DENIED,
           Result.TEMPORARILY_REJECTED: M.MAV_RESULT_TEMPORARILY_REJECTED,
           Result.UNSUPPORTED: M.MAV_RESULT_UNSUPPORTED, Result.FAILED: M.MAV_RESULT_FAILED}
_MAV_TYPE = {Environment.AIR: M.MAV_TYPE_QUADROTOR, Environment.GROUND: M.MAV_TYPE_GROUND_ROVER,
             Environment.WATER: M.MAV_TYPE_SURFACE_BOAT}
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT)
# SYS_STATUS sensors the robot has (Fig. 3): gyro, accel, mag, baro, GPS, motors, battery
SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
           | M.MAV_SYS_STATUS_SENSOR_BATTERY | M.MAV_SYS_STATUS_PREARM_CHECK)
_SEVERITY = {Severity.CRITICAL: M.MAV_SEVERITY_CRITICAL, Severity.ERROR: M.MAV_SEVERITY_ERROR,
             Severity.WARNING: M.MAV_SEVERITY_WARNING, Severity.NOTICE: M.MAV_SEVERITY_NOTICE,
             Severity.INFO: M.MAV_SEVERITY_INFO}
FORCE_MAGIC = 21196
_SENSOR_BIT = {Sensor.GYRO: M.MAV_SYS_STATUS_SENSOR_3D_GYRO,
               Sensor.ACCEL: M.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
               Sensor.MAG: M.MAV_SYS_STATUS_SENSOR_3D_MAG,
               Sensor.BARO: M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
               Sensor.GPS: M.MAV_SYS_STATUS_SENSOR_GPS}


def default_intervals(params) -> dict[int, float]:
    """Default stream intervals (s) from the SR_* parameters (0 Hz = not streamed)."""
    sr = params.streams
    groups = (
        (sr.position_hz, (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED)),
        (sr.attitude_hz, (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION)),
        (sr.status_hz, (M.MAVLINK_MSG_ID_SYS_STATUS, M.MAVLINK_MSG_ID_BATTERY_STATUS,
                        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, M.MAVLINK_MSG_ID_MISSION_CURRENT,
                        M.MAVLINK_MSG_ID_CURRENT_MODE, M.MAVLINK_MSG_ID_SYSTEM_TIME)),
        (sr.sensors_hz, (M.MAVLINK_MSG_ID_SCALED_IMU, M.MAVLINK_MSG_ID_SCALED_PRESSURE,
                         M.MAVLINK_MSG_ID_VFR_HUD, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW)),
        (sr.gps_hz, (M.MAVLINK_MSG_ID_GPS_RAW_INT,)),
    )
    # AVAILABLE_MODES_MONITOR at a low rate, as the standard-modes protocol asks: its seq
    # tells a GCS when to re-read AVAILABLE_MODES
    out = {M.MAVLINK_MSG_ID_HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_HOME_POSITION: 2.0,
           M.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR: 5.0}
    for rate_hz, ids in groups:
        if rate_hz > 0:
            out.update(dict.fromkeys(ids, 1.0 / rate_hz))
    return out


def _finite(v: float) -> bool:
    return v is not None and math.isfinite(v)


def _valid_latlon(lat_deg: float, lon_deg: float) -> bool:
    return _finite(lat_deg) and _finite(lon_deg) and -90 <= lat_deg <= 90 and -180 <= lon_deg <= 180


def _valid_alt(alt_amsl_m: float) -> bool:
    """An altitude a target or home can have (m AMSL): finite, from -1 km to 10 km."""
    return _finite(alt_amsl_m) and -1000.0 <= alt_amsl_m <= 10000.0


def _is_relative(frame: int | None) -> bool:
    """Whether a frame's altitude is relative to home (else AMSL)."""
    return frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


class MavlinkVehicle:
    """Autopilot side of MAVLink for one :class:`Vehicle`.

    Parameters
    ----------
    vehicle : Vehicle
        The simulated robot.
    system_id : int
        MAVLink system id (component is always 1, as MAVSDK requires).
    params_path : Path, optional
        Where MAV_CMD_PREFLIGHT_STORAGE saves the parameters (TOML).
    wall_clock : callable
        Wall time in seconds, for protocol re-send timers (tests pass their own).
    store : StateStore, optional
        The state store (DESIGN §7): uploads, clears and PARAM_SETs are written to it before
        they are acknowledged, and refused when that fails. None: nothing is kept.
    """

    def __init__(self, vehicle: Vehicle, system_id: int = 1, params_path: Path | None = None,
                 wall_clock: Callable[[], float] = time.monotonic,
                 store: StateStore | None = None) -> None:
        self.vehicle = vehicle
        self.system_id = system_id
        self.component_id = 1
        self.params_path = params_path
        self.store = store
        self._wall = wall_clock
        self.missions = MissionServer(on_changed=self._mission_changed, system_id=system_id,
                                      component_id=1, persist=self._persist_lists)
        self.param_server = ParamServer(lambda: flatten(self.vehicle.params), self._set_param,
                                        system_id=system_id, component_id=1)
        self.streams = StreamScheduler(default_intervals(vehicle.params))
        self.dedup = CommandDedup()
        self._modes_seq = 0
        self._text_id = 0  # of the last chunked STATUSTEXT
        self.gcs_last_heartbeat_s: float | None = None
        # sim seconds per wall second, set by the loop: a GCS beats on its own (wall) clock,
        # so FS_GCS_TIMEOUT is stretched by it and a fast run loses the GCS as a slow one would
        self.time_scale = 1.0
        self._gcs_lost = False
        self.commands_handled = 0
        self.signing: SigningState | None = None  # set by the Sitl; while on, see _unsigned_refused
        self.log_services = None  # set by the Sitl: LOG_* and FTP (amsim.mavlink.log_services)

    # ------------------------------------------------------------------ inbound
    def handle(self, msg: MAVLinkMessage, peer: str) -> list[MAVLinkMessage]:
        """Answer one message from a ground station, from link peer ``peer`` (a PeerId)."""
        kind = msg.get_type()
        if self.signing is not None and self.signing.key is not None and not msg.get_signed() \
                and self._unsigned_refused(kind, msg):
            return []
        now = self._wall()
        heard = self.dedup.hear((peer, msg.get_srcSystem(), msg.get_srcComponent()),
                                msg.get_seq(), bytes(msg.get_msgbuf()), now)
        if kind in LOG_SERVICE_MESSAGES and self.log_services is not None:
            return self.log_services.handle(msg, peer, now)  # onboard logs, MAVLink FTP
        if kind == "HEARTBEAT":
            if msg.type == M.MAV_TYPE_GCS:
                self.gcs_last_heartbeat_s = self.vehicle.time_s
            return []
        if kind.startswith("MISSION_"):
            out = self.missions.handle(msg, now)
            if self.missions.last_rejection is not None:
                reason = self.missions.last_rejection[3]  # names the item ("item 3: ...")
                self.missions.last_rejection = None
                self.vehicle.say(f"Upload rejected: {reason}", Severity.WARNING)
            if kind == "MISSION_SET_CURRENT" and self._for_me(msg):
                out += self._set_current(int(msg.seq))
            return out
        if kind.startswith("PARAM_"):
            reply = self.param_server.handle(msg, now)
            if reply.error:
                self.vehicle.say(reply.error, Severity.WARNING)
            return list(reply.messages)
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            return self._on_command(Command.from_message(msg), heard)
        if kind == "SET_POSITION_TARGET_GLOBAL_INT" and self._for_me(msg):
            return self._on_position_target_global(msg)
        if kind == "SET_POSITION_TARGET_LOCAL_NED" and self._for_me(msg):
            d = msg.z if not (msg.type_mask & 0b100) else None
            self.vehicle.goto(float(msg.x), float(msg.y), d)
            return []
        if kind == "REQUEST_DATA_STREAM" and self._for_me(msg):
            self.streams.request_data_stream(msg.req_stream_id, msg.req_message_rate,
                                             bool(msg.start_stop))
            return []
        if kind == "TIMESYNC" and msg.tc1 == 0:
            return [M.MAVLink_timesync_message(tc1=int(self._wall() * 1e9), ts1=msg.ts1)]
        if kind == "SET_MODE" and msg.target_system == self.system_id:
            mode = Mode.from_custom_mode(msg.custom_mode)
            if mode is not None:
                self.vehicle.set_mode(mode)
            return []
        return []

    def _unsigned_refused(self, kind: str, msg: MAVLinkMessage) -> bool:
        """Signing is on and ``msg`` is unsigned: True (ignore it, silently, as the spec says)
        unless it is a read-only request (:func:`amsim.mavlink.signing.unsigned_allowed`)."""
        if kind == "HEARTBEAT":
            return True  # not counted: it changes nothing, except that it must not hold off the GCS failsafe
        if unsigned_allowed(kind, getattr(msg, "command", None)):
            return False
        assert self.signing is not None
        self.signing.unsigned_rejected += 1
        return True

    def _for_me(self, msg: MAVLinkMessage) -> bool:
        return getattr(msg, "target_system", 0) in (0, self.system_id)

    def _mission_changed(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        if mission_type == M.MAV_MISSION_TYPE_MISSION:
            self.vehicle.set_mission(items)
            self.vehicle.say(f"Mission of {len(items)} items stored" if items else "Mission cleared")
        elif mission_type == M.MAV_MISSION_TYPE_FENCE:
            self.vehicle.set_fence(items)
            self.vehicle.say(f"Fence of {len(items)} items stored" if items else "Fence cleared")

    def _set_current(self, seq: int) -> list[MAVLinkMessage]:
        self.vehicle.set_mission_current(seq)
        return [self._mission_current()]

    def _persist_lists(self, lists: dict[int, tuple[MissionItem, ...]]) -> bool:
        error = None if self.store is None else self.store.save_missions(lists)
        if error is not None:
            self.vehicle.say(f"Not stored: {error}", Severity.ERROR)
        return error is None

    def _set_param(self, name: str, value: float) -> tuple[bool, float, str | None]:
        old = flatten(self.vehicle.params).get(name, math.nan)
        try:
            params = with_values(self.vehicle.params, {name: value})
        except ParamsError as exc:
            return False, old, str(exc)
        error = None if self.store is None else self.store.save_params(params)
        if error is not None:  # durable before PARAM_VALUE says so; else the old value stays
            return False, old, f"{name} not stored: {error.split(': ', 1)[-1]}"
        self.vehicle.set_params(params)
        return True, flatten(params)[name], None

    def _on_position_target_global(self, msg: MAVLinkMessage) -> list[MAVLinkMessage]:
        lat, lon = msg.lat_int / 1e7, msg.lon_int / 1e7
        if not _valid_latlon(lat, lon):
            return []
        v = self.vehicle
        alt_amsl = msg.alt + (v.home.alt_m if _is_relative(msg.coordinate_frame) else 0.0)
        if not (msg.type_mask & 0b100 or _valid_alt(alt_amsl)):
            return []
        n, e, d = v.origin.ned_from_lla(lat, lon, alt_amsl)
        v.goto(n, e, None if msg.type_mask & 0b100 else d)
        return []

    # ----------------------------------------------------------------- commands
    def _on_command(self, cmd: Command, heard: Heard) -> list[MAVLinkMessage]:
        if not cmd.is_for(self.system_id, self.component_id):
            return []
        # the dedup windows are protocol timers: wall clock, as the GCS's retransmissions are
        now = self._wall()
        previous = self.dedup.lookup(cmd, heard, now, (self.vehicle.mode, self.vehicle.armed))
        if previous is not None:
            return [command_ack(cmd, previous[0], previous[1])]
        if heard.arrival is Arrival.REPEAT:  # of a frame that got no answer (it failed)
            return []
        self.commands_handled += 1
        extra: list[MAVLinkMessage] = []
        outcome = self._execute(cmd, extra)
        result = _RESULT[outcome.result]
        self.dedup.remember(cmd, heard, result, now, state=(self.vehicle.mode, self.vehicle.armed))
        return [command_ack(cmd, result), *extra]

    def _execute(self, cmd: Command, extra: list[MAVLinkMessage]) -> Outcome:
        v, c, p = self.vehicle, cmd.command, cmd.params
        if c == M.MAV_CMD_COMPONENT_ARM_DISARM:
            force = _finite(p[1]) and round(p[1]) == FORCE_MAGIC
            if not _finite(p[0]):
                return Outcome(Result.DENIED, "param1 must be 0 or 1")
            return v.arm(force) if p[0] >= 0.5 else v.disarm(force)
        if c == M.MAV_CMD_NAV_TAKEOFF:
            return v.takeoff(self._takeoff_alt(cmd))
        if c == M.MAV_CMD_NAV_LAND:
            return v.land()
        if c == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return v.return_to_launch()
        if c == M.MAV_CMD_MISSION_START:
            first = int(p[0]) if _finite(p[0]) and p[0] > 0 else None
            return v.start_mission(first)
        if c == M.MAV_CMD_DO_SET_MODE:
            mode = Mode.from_do_set_mode(p[1], p[2]) if _finite(p[1]) else None
            if mode is None:
                v.say(f"Unknown mode {p[1]:g}/{p[2]:g}", Severity.WARNING)
                return Outcome(Result.DENIED, "unknown mode")
            return v.set_mode(mode)
        if c == M.MAV_CMD_DO_SET_STANDARD_MODE:
            mode = Mode.from_standard_mode(int(p[0])) if _finite(p[0]) else None
            if mode is None:
                return Outcome(Result.DENIED, "standard mode not offered")
            return v.set_mode(mode)
        if c == M.MAV_CMD_DO_REPOSITION:
            return self._reposition(cmd)
        if c == M.MAV_CMD_DO_CHANGE_SPEED:
            return v.set_speed(p[1])
        if c == M.MAV_CMD_DO_SET_HOME:
            return self._set_home(cmd)
        if c == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            return v.set_mission_current(int(p[0])) if _finite(p[0]) else Outcome(Result.DENIED)
        if c == M.MAV_CMD_REQUEST_MESSAGE:
            if _finite(p[0]) and int(p[0]) == M.MAVLINK_MSG_ID_AVAILABLE_MODES:
                index = int(p[1]) if _finite(p[1]) else 0  # param2: mode index, 0 = all
                found = modes.available_modes_messages(index)
                extra.extend(found)
                return Outcome(Result.ACCEPTED if found else Result.DENIED)
            msg = self.build(int(p[0])) if _finite(p[0]) else None
            if msg is None:
                return Outcome(Result.UNSUPPORTED if _finite(p[0]) else Result.DENIED)
            extra.extend(msg if isinstance(msg, list) else [msg])
            return Outcome(Result.ACCEPTED)
        if c == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            # a GCS may re-time the heartbeat, never stop it nor slow it below 1 Hz
            beat_ok = not (_finite(p[0]) and int(p[0]) == M.MAVLINK_MSG_ID_HEARTBEAT) or 0 <= p[1] <= 1e6
            ok = beat_ok and _finite(p[0]) and _finite(p[1]) and self.streams.set_interval(int(p[0]), p[1])
            return Outcome(Result.ACCEPTED if ok else Result.DENIED)
        if c == M.MAV_CMD_GET_MESSAGE_INTERVAL:
            if not (_finite(p[0]) and 0 <= p[0] <= 65535):  # MESSAGE_INTERVAL.message_id is uint16
                return Outcome(Result.DENIED, "param1 must be a message id")
            mid = int(p[0])
            extra.append(M.MAVLink_message_interval_message(mid, self.streams.interval_of(mid)))
            return Outcome(Result.ACCEPTED)
        if c == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            extra.append(self._autopilot_version())
            return Outcome(Result.ACCEPTED)
        if c == M.MAV_CMD_REQUEST_PROTOCOL_VERSION:
            extra.append(self._protocol_version())
            return Outcome(Result.ACCEPTED)
        if c == M.MAV_CMD_PREFLIGHT_STORAGE:
            return preflight_storage(p[0], v, self.params_path, self.store)
        return Outcome(Result.UNSUPPORTED, "command not supported")

    def _takeoff_alt(self, cmd: Command) -> float | None:
        alt = cmd.params[6]
        if not _finite(alt):
            return None
        home = self.vehicle.home.alt_m
        # COMMAND_LONG carries AMSL (MAVSDK sends home + relative); small values are
        # relative, as MAVProxy's "takeoff 3" sends them
        if _is_relative(cmd.frame):
            return alt
        return alt - home if home > 50.0 and alt > home - 50.0 else alt

    def _reposition(self, cmd: Command) -> Outcome:
        v, p = self.vehicle, cmd.params
        lat, lon = cmd.lat_deg, cmd.lon_deg
        if not _valid_latlon(lat, lon):
            return Outcome(Result.DENIED, "target position invalid")
        if _finite(p[0]) and p[0] > 0:
            v.set_speed(p[0])
        d = None
        if _finite(p[6]):
            alt_amsl = p[6] + (v.home.alt_m if _is_relative(cmd.frame) else 0.0)
            if not _valid_alt(alt_amsl):
                return Outcome(Result.DENIED, "target altitude invalid")
            d = v.origin.ned_from_lla(lat, lon, alt_amsl)[2]
        n, e, _ = v.origin.ned_from_lla(lat, lon, v.origin.alt_m)
        return v.goto(n, e, d)

    def _set_home(self, cmd: Command) -> Outcome:
        v, p = self.vehicle, cmd.params
        if p[0] >= 0.5:
            lat, lon, alt = v.position_lla()
        else:
            lat, lon, alt = cmd.lat_deg, cmd.lon_deg, p[6]
            if not (_valid_latlon(lat, lon) and _valid_alt(alt)):
                return Outcome(Result.DENIED, "home position invalid")
        v.set_home(Home(lat, lon, alt, v.home.heading_deg))
        return Outcome(Result.ACCEPTED)

    # ----------------------------------------------------------------- outbound
    def tick(self) -> list[MAVLinkMessage]:
        """What is due now: telemetry on sim time, events, protocol re-sends."""
        v = self.vehicle
        out: list[MAVLinkMessage] = []
        wall = self._wall()
        self._gcs_failsafe()
        out += self.missions.tick(wall)
        out += self.param_server.tick(wall)
        if self.log_services is not None:
            out += self.log_services.tick(wall)  # LOG_DATA, FTP bursts
        for mid in self.streams.due(v.time_s):
            msg = self.build(mid)
            if msg is not None:
                out.extend(msg if isinstance(msg, list) else [msg])
        # the vehicle's queues are outboxes: drain them (item reached before the
        # "Mission complete" text that may follow it in the same update)
        while v.reached:
            out.append(mission_item_reached_message(v.reached.popleft().seq))
        while v.events:
            ev = v.events.popleft()
            self._text_id = self._text_id % 0xFFFF + 1  # the id of a chunked text: 1..65535
            out += statustext_messages(_SEVERITY[ev.severity], ev.text, self._text_id)
        return out

    def _gcs_failsafe(self) -> None:
        """FS_GCS_TIMEOUT seconds (sim time) without a GCS heartbeat -> FS_GCS_ACTION."""
        v, fs = self.vehicle, self.vehicle.params.failsafe
        if fs.gcs_timeout_s <= 0 or self.gcs_last_heartbeat_s is None:
            return
        lost = v.time_s - self.gcs_last_heartbeat_s > fs.gcs_timeout_s * max(1.0, self.time_scale)
        if lost and not self._gcs_lost:
            self._gcs_lost = True
            v.say("Failsafe: GCS heartbeat lost", Severity.CRITICAL)
            if v.armed:
                v.failsafe_action(int(fs.gcs_action))
        elif not lost and self._gcs_lost:
            self._gcs_lost = False
            v.say("GCS link regained", Severity.NOTICE)

    def build(self, msg_id: int) -> MAVLinkMessage | list[MAVLinkMessage] | None:
        """Telemetry message ``msg_id`` as it stands now (None if not provided)."""
        builder = self._builders.get(msg_id)
        return builder() if builder else None

    @functools.cached_property
    def _builders(self) -> dict[int, Callable[[], MAVLinkMessage | list[MAVLinkMessage]]]:
        return {
            M.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            M.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            M.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self._attitude_quaternion,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position,
            M.MAVLINK_MSG_ID_GPS_RAW_INT: self._gps_raw,
            M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position,
            M.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud,
            M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._extended_sys_state,
            M.MAVLINK_MSG_ID_BATTERY_STATUS: self._battery_status,
            M.MAVLINK_MSG_ID_HOME_POSITION: self._home_position,
            M.MAVLINK_MSG_ID_MISSION_CURRENT: self._mission_current,
            M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self._servo_output,
            M.MAVLINK_MSG_ID_SCALED_IMU: self._scaled_imu,
            M.MAVLINK_MSG_ID_SCALED_PRESSURE: self._scaled_pressure,
            M.MAVLINK_MSG_ID_SYSTEM_TIME: self._system_time,
            M.MAVLINK_MSG_ID_CURRENT_MODE: lambda: modes.current_mode_message(self.vehicle.mode),
            M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version,
            MSG_ID_PROTOCOL_VERSION: self._protocol_version,
            M.MAVLINK_MSG_ID_AVAILABLE_MODES: modes.available_modes_messages,
            M.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR:
                lambda: modes.available_modes_monitor_message(self._modes_seq),
        }

    @property
    def _boot_ms(self) -> int:
        return int(self.vehicle.time_s * 1000) & 0xFFFFFFFF

    def _heartbeat(self) -> MAVLinkMessage:
        v = self.vehicle
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if v.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if v.mode is Mode.AUTO:
            base |= M.MAV_MODE_FLAG_AUTO_ENABLED
        elif v.mode in (Mode.FLY, Mode.DRIVE, Mode.SAIL):
            base |= M.MAV_MODE_FLAG_GUIDED_ENABLED
        state = M.MAV_STATE_ACTIVE if v.armed else M.MAV_STATE_STANDBY
        if v.armed and (v.failsafe_active or self._gcs_lost):
            state = M.MAV_STATE_CRITICAL  # a failsafe is in force (as ArduPilot reports it)
        return M.MAVLink_heartbeat_message(_MAV_TYPE[v.env], M.MAV_AUTOPILOT_GENERIC, base,
                                           v.mode.custom_mode, state, 3)

    def _sys_status(self) -> MAVLinkMessage:
        v = self.vehicle
        health = SENSORS
        for sensor, ok in v.nav.healthy.items():
            if not ok:
                health &= ~_SENSOR_BIT.get(sensor, 0)
        if v.prearm_failure():
            health &= ~M.MAV_SYS_STATUS_PREARM_CHECK
        if v.battery.remaining_pct <= v.params.failsafe.batt_crit_pct:
            health &= ~M.MAV_SYS_STATUS_SENSOR_BATTERY
        b = v.battery
        # the geofence health bit means "not breached" (as ArduPilot sets it; MAVProxy
        # announces a breach when it is clear); present and enabled while a fence is set
        present = SENSORS | (M.MAV_SYS_STATUS_GEOFENCE if v.fence.shapes else 0)
        if not v.fence_breach:
            health |= M.MAV_SYS_STATUS_GEOFENCE
        return M.MAVLink_sys_status_message(
            present, present, health, 150, int(b.voltage_v * 1000), b.current_cA,
            int(b.remaining_pct), 0, 0, 0, 0, 0, 0)

    # attitude, position and velocity are what the estimator believes (nav.estimate)
    def _estimate_velocity_ned(self) -> np.ndarray:
        return self.vehicle.nav.velocity_ned_m_s

    def _attitude(self) -> MAVLinkMessage:
        x = self.vehicle.nav.estimate
        return M.MAVLink_attitude_message(self._boot_ms, x[3], x[4], x[5] % (2 * math.pi) - (
            2 * math.pi if x[5] % (2 * math.pi) > math.pi else 0.0), x[9], x[10], x[11])

    def _attitude_quaternion(self) -> MAVLinkMessage:
        x = self.vehicle.nav.estimate
        q = quaternion_from_euler(x[3], x[4], x[5])
        return M.MAVLink_attitude_quaternion_message(self._boot_ms, *q, x[9], x[10], x[11])

    def _global_position(self) -> MAVLinkMessage:
        v = self.vehicle
        x = v.nav.estimate
        lat, lon, alt = v.origin.lla_from_ned(float(x[0]), float(x[1]), float(x[2]))
        vel = self._estimate_velocity_ned()
        rel = (v.home_ned[2] - x[2])
        hdg = int(math.degrees(x[5]) % 360 * 100)
        return M.MAVLink_global_position_int_message(
            self._boot_ms, int(lat * 1e7), int(lon * 1e7), int(alt * 1000), int(rel * 1000),
            int(vel[0] * 100), int(vel[1] * 100), int(vel[2] * 100), hdg)

    def _gps_raw(self) -> MAVLinkMessage:
        g = self.vehicle.nav.gps
        vel = g.v_ned_m_s
        gs = math.hypot(vel[0], vel[1])
        cog = round(math.degrees(math.atan2(vel[1], vel[0])) % 360 * 100) % 36000 if gs > 0.05 else 65535
        # u-blox NEO-6M (amsim.sensors.Neo6mSpec): eph/epv are HDOP/VDOP x 100; h_acc,
        # v_acc (mm) and vel_acc (mm/s) the 1-sigma accuracies of the extension fields
        return M.MAVLink_gps_raw_int_message(
            int(g.time_s * 1e6), g.fix_type.value, round(g.lat_deg * 1e7), round(g.lon_deg * 1e7),
            round(g.alt_m * 1000), g.eph, g.epv, round(gs * 100), cog, g.satellites,
            0, round(g.h_acc_m * 1000), round(g.v_acc_m * 1000),
            round(g.vel_acc_m_s * 1000), 0, 0)

    def _local_position(self) -> MAVLinkMessage:
        x = self.vehicle.nav.estimate
        vel = self._estimate_velocity_ned()
        return M.MAVLink_local_position_ned_message(self._boot_ms, x[0], x[1], x[2],
                                                    vel[0], vel[1], vel[2])

    def _vfr_hud(self) -> MAVLinkMessage:
        v = self.vehicle
        x = v.nav.estimate
        vel = self._estimate_velocity_ned()
        gs = math.hypot(vel[0], vel[1])
        throttle = int(100 * float(np.max(v.actuators[0:4]) if v.airborne
                                   else np.max(np.abs(v.actuators[4:8]))))
        return M.MAVLink_vfr_hud_message(gs, gs, int(math.degrees(x[5]) % 360), throttle,
                                         v.origin.alt_m - x[2], -vel[2])

    def _extended_sys_state(self) -> MAVLinkMessage:
        return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED,
                                                    int(self.vehicle.landed_state))

    def _battery_status(self) -> MAVLinkMessage:
        b = self.vehicle.battery
        cell_mv = int(b.voltage_v / 3 * 1000)
        cells = [cell_mv] * 3 + [65535] * 7
        return M.MAVLink_battery_status_message(
            0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, 2500, cells,
            b.current_cA, int(b.used_ah * 1000), -1, int(b.remaining_pct))

    def _home_position(self) -> MAVLinkMessage:
        v = self.vehicle
        h = v.home
        n, e, d = v.home_ned
        return M.MAVLink_home_position_message(int(h.lat_deg * 1e7), int(h.lon_deg * 1e7),
                                               int(h.alt_m * 1000), n, e, d, [1.0, 0, 0, 0],
                                               0.0, 0.0, 0.0)

    def _mission_current(self) -> MAVLinkMessage:
        v = self.vehicle
        total = len(v.mission)
        if not total:
            state = M.MISSION_STATE_NO_MISSION
        elif v.mission_done:
            state = M.MISSION_STATE_COMPLETE
        elif v.mode is Mode.AUTO:
            state = M.MISSION_STATE_ACTIVE
        elif v.mission_seq > 0:
            state = M.MISSION_STATE_PAUSED
        else:
            state = M.MISSION_STATE_NOT_STARTED
        seq = min(v.mission_seq, max(total - 1, 0))
        return M.MAVLink_mission_current_message(seq, total, state,
                                                 1 if v.mode is Mode.AUTO else 0)

    def _servo_output(self) -> MAVLinkMessage:
        pwm = pwm_us(self.vehicle.actuators)
        return M.MAVLink_servo_output_raw_message(int(self.vehicle.time_s * 1e6) & 0xFFFFFFFF, 0,
                                                  *pwm)

    def _scaled_imu(self) -> MAVLinkMessage:
        # ADXL345, L3G4200D, HMC5883L (amsim.sensors): mG, mrad/s, mgauss as the spec says
        imu, g0 = self.vehicle.nav.imu, G0_M_S2
        a, w, m = imu.accel_b_m_s2, imu.gyro_b_rad_s, imu.mag_b_gauss
        temp_cdeg = round(self.vehicle.nav.baro.temperature_degC * 100)
        return M.MAVLink_scaled_imu_message(
            self._boot_ms, round(a[0] / g0 * 1000), round(a[1] / g0 * 1000),
            round(a[2] / g0 * 1000), round(w[0] * 1000), round(w[1] * 1000), round(w[2] * 1000),
            round(m[0] * 1000), round(m[1] * 1000), round(m[2] * 1000), temp_cdeg or 1)

    def _scaled_pressure(self) -> MAVLinkMessage:
        b = self.vehicle.nav.baro  # BMP085 (amsim.sensors.Bmp085Spec)
        return M.MAVLink_scaled_pressure_message(self._boot_ms, b.pressure_hPa, 0.0,
                                                 round(b.temperature_degC * 100))

    def _system_time(self) -> MAVLinkMessage:
        return M.MAVLink_system_time_message(int(time.time() * 1e6), self._boot_ms)

    def _protocol_version(self) -> MAVLinkMessage:
        # MAVLink 2 only (version 200); hashes unknown (zeros), as the spec allows
        return ProtocolVersionMessage(200, 200, 200, [0] * 8, [0] * 8)

    def _autopilot_version(self) -> MAVLinkMessage:
        major, minor, patch = (int(x) for x in __version__.split(".")[:3])
        sw = (major << 24) | (minor << 16) | (patch << 8) | 0xFF
        ftp = M.MAV_PROTOCOL_CAPABILITY_FTP if self.log_services is not None else 0
        return M.MAVLink_autopilot_version_message(
            CAPABILITIES | ftp, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x1209, 0x5A11,
            0x414D53494D000000 | self.system_id, [0] * 18)
