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
from collections.abc import Callable, Mapping
from pathlib import Path
from types import MappingProxyType

from amsim.autopilot.manual import sticks_from_manual_control, sticks_from_rc
from amsim.mavlink import command_table, telemetry
from amsim.mavlink.commands import Arrival, Command, CommandDedup, Heard, command_ack
from amsim.mavlink.dialect import (
    MSG_ID_PROTOCOL_VERSION,
    MAVLinkMessage,
    mavlink,
    statustext_messages,
)
from amsim.mavlink.frames import Kind, materialize
from amsim.mavlink.log_services import LOG_SERVICE_MESSAGES
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.mission_protocol import MissionServer, mission_item_reached_message
from amsim.mavlink.modes import Mode, available_modes_messages, available_modes_monitor_message
from amsim.mavlink.param_protocol import ParamServer
from amsim.mavlink.signing import SigningState, unsigned_allowed
from amsim.mavlink.streams import StreamScheduler, default_intervals
from amsim.params import INTEGER_PARAMS, ParamsError, flatten, with_values
from amsim.state_store import StateStore
from amsim.vehicle import Result, Severity, Vehicle

__all__ = ["MESSAGES", "MavlinkVehicle", "MessageHandler", "default_intervals"]

M = mavlink
_RESULT = {Result.ACCEPTED: M.MAV_RESULT_ACCEPTED, Result.DENIED: M.MAV_RESULT_DENIED,
           Result.TEMPORARILY_REJECTED: M.MAV_RESULT_TEMPORARILY_REJECTED,
           Result.UNSUPPORTED: M.MAV_RESULT_UNSUPPORTED, Result.FAILED: M.MAV_RESULT_FAILED}
_SEVERITY = {Severity.EMERGENCY: M.MAV_SEVERITY_EMERGENCY,
             Severity.CRITICAL: M.MAV_SEVERITY_CRITICAL, Severity.ERROR: M.MAV_SEVERITY_ERROR,
             Severity.WARNING: M.MAV_SEVERITY_WARNING, Severity.NOTICE: M.MAV_SEVERITY_NOTICE,
             Severity.INFO: M.MAV_SEVERITY_INFO}

MessageHandler = Callable[["MavlinkVehicle", MAVLinkMessage, Heard, float], list[MAVLinkMessage]]
"""A message handler: (adapter, message, how its frame was heard, wall clock now) → replies."""


# ------------------------------------------------------------------ inbound messages
def _heartbeat(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard, _now: float) -> list:
    if msg.type == M.MAV_TYPE_GCS:
        mv.gcs_last_heartbeat_s = mv.vehicle.time_s
    return []


def _mission(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard, now: float) -> list:
    out = mv.missions.handle(msg, now)
    if mv.missions.last_rejection is not None:
        reason = mv.missions.last_rejection[3]  # names the item ("item 3: ...")
        mv.missions.last_rejection = None
        mv.vehicle.say(f"Upload rejected: {reason}", Severity.WARNING)
    return out


def _mission_set_current(mv: MavlinkVehicle, msg: MAVLinkMessage, heard: Heard, now: float) -> list:
    out = _mission(mv, msg, heard, now)
    if mv.for_me(msg):
        mv.vehicle.set_mission_current(int(msg.seq))
        out.append(mv.build(M.MAVLINK_MSG_ID_MISSION_CURRENT))
    return out


def _param(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard, now: float) -> list:
    reply = mv.param_server.handle(msg, now)
    if reply.error:
        mv.vehicle.say(reply.error, Severity.WARNING)
    return list(reply.messages)


def _command(mv: MavlinkVehicle, msg: MAVLinkMessage, heard: Heard, _now: float) -> list:
    return mv.on_command(Command.from_message(msg), heard)


def _position_target_global(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard,
                            _now: float) -> list:
    if not mv.for_me(msg):
        return []
    lat, lon = msg.lat_int / 1e7, msg.lon_int / 1e7
    if not command_table.valid_latlon(lat, lon):
        return []
    v = mv.vehicle
    no_alt = msg.type_mask & M.POSITION_TARGET_TYPEMASK_Z_IGNORE
    alt_amsl = msg.alt + (v.home.alt_m if command_table.is_relative(msg.coordinate_frame) else 0.0)
    if not (no_alt or command_table.valid_alt(alt_amsl)):
        return []
    n, e, d = v.origin.ned_from_lla(lat, lon, alt_amsl)
    v.goto(n, e, None if no_alt else d)
    return []


def _position_target_local(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard,
                           _now: float) -> list:
    if mv.for_me(msg):
        d = msg.z if not (msg.type_mask & M.POSITION_TARGET_TYPEMASK_Z_IGNORE) else None
        mv.vehicle.goto(float(msg.x), float(msg.y), d)
    return []


def _request_data_stream(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard,
                         _now: float) -> list:
    if mv.for_me(msg):
        mv.streams.request_data_stream(msg.req_stream_id, msg.req_message_rate,
                                       bool(msg.start_stop))
    return []


def _timesync(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard, _now: float) -> list:
    if msg.tc1 != 0:  # an answer to someone's request, not a request
        return []
    return [M.MAVLink_timesync_message(tc1=int(mv.wall_s() * 1e9), ts1=msg.ts1)]


def _set_mode(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard, _now: float) -> list:
    if msg.target_system == mv.system_id:
        mode = Mode.from_custom_mode(msg.custom_mode)
        if mode is not None:
            mv.vehicle.set_mode(mode)
    return []


def _manual_control(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard, _now: float) -> list:
    """MANUAL_CONTROL (QGC's joystick, MAVSDK ``manual_control``): the sticks (DESIGN §8)."""
    if int(msg.target) in (0, mv.system_id):
        mv.vehicle.autopilot.manual.time_scale = mv.time_scale
        mv.vehicle.manual_input(sticks_from_manual_control(msg.x, msg.y, msg.z, msg.r))
    return []


def _rc_override(mv: MavlinkVehicle, msg: MAVLinkMessage, _heard: Heard, _now: float) -> list:
    """RC_CHANNELS_OVERRIDE (MAVProxy ``rc 3 1700``): channels 1-4 as the sticks."""
    if mv.for_me(msg):
        mv.vehicle.autopilot.manual.time_scale = mv.time_scale
        mv.vehicle.manual_input(sticks_from_rc(msg.chan1_raw, msg.chan2_raw, msg.chan3_raw,
                                               msg.chan4_raw))
    return []


def _family(prefix: str, handler: MessageHandler) -> dict[str, MessageHandler]:
    """``handler`` for every message of the dialect whose name starts with ``prefix``."""
    return {cls.msgname: handler for cls in M.mavlink_map.values()
            if cls.msgname.startswith(prefix)}


MESSAGES: Mapping[str, MessageHandler] = MappingProxyType({
    "HEARTBEAT": _heartbeat,
    **_family("MISSION_", _mission),  # the mission protocol (MissionServer)
    "MISSION_SET_CURRENT": _mission_set_current,
    **_family("PARAM_", _param),  # the parameter protocol (ParamServer)
    "COMMAND_LONG": _command,
    "COMMAND_INT": _command,
    "SET_POSITION_TARGET_GLOBAL_INT": _position_target_global,
    "SET_POSITION_TARGET_LOCAL_NED": _position_target_local,
    "REQUEST_DATA_STREAM": _request_data_stream,
    "TIMESYNC": _timesync,
    "SET_MODE": _set_mode,
    "MANUAL_CONTROL": _manual_control,
    "RC_CHANNELS_OVERRIDE": _rc_override,
})
"""Message type → its handler: what the vehicle answers; every other message is ignored.
Adding a message is one entry here (or in :attr:`MavlinkVehicle.handlers` at run time)."""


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

    Attributes
    ----------
    handlers : dict
        Message type → :data:`MessageHandler`, a copy of :data:`MESSAGES`: a handler added
        here answers that message type on this vehicle.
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
                                        system_id=system_id, component_id=1,
                                        int_names=INTEGER_PARAMS)
        self.streams = StreamScheduler(default_intervals(vehicle.params))
        self.dedup = CommandDedup()
        self.handlers: dict[str, MessageHandler] = dict(MESSAGES)
        self.modes_seq = 0  # AVAILABLE_MODES_MONITOR.seq: changes when the modes offered do
        self._text_id = 0  # of the last chunked STATUSTEXT
        self.gcs_last_heartbeat_s: float | None = None
        # sim seconds per wall second, set by the loop: a GCS beats on its own (wall) clock,
        # so FS_GCS_TIMEOUT is stretched by it and a fast run loses the GCS as a slow one would
        self.time_scale = 1.0
        self._gcs_lost = False
        self.commands_handled = 0
        self.signing: SigningState | None = None  # set by the Sitl; while on, see _unsigned_refused
        self.log_services = None  # set by the Sitl: LOG_* and FTP (amsim.mavlink.log_services)
        self.reboot_requested = False  # MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: the Sitl reboots
        # the protocol servers have nothing to tick until a message comes (handle clears it)
        self._servers_idle = False

    @property
    def gcs_lost(self) -> bool:
        """Whether the GCS failsafe holds (no GCS heartbeat for FS_GCS_TIMEOUT)."""
        return self._gcs_lost

    def wall_s(self) -> float:
        """The wall clock the protocol timers run on (s)."""
        return self._wall()

    @property
    def link_off(self) -> bool:
        """An injected MAVLink signal failure is in force (on sim time, SIM_FAIL_LINK_S)."""
        return self.vehicle.time_s < self.vehicle.failures.link_off_until_s

    def for_me(self, msg: MAVLinkMessage) -> bool:
        """Whether ``msg`` is addressed to this vehicle (or to every system)."""
        return getattr(msg, "target_system", 0) in (0, self.system_id)

    # ------------------------------------------------------------------ inbound
    def handle(self, msg: MAVLinkMessage, peer: str) -> list[MAVLinkMessage]:
        """Answer one message from a ground station, from link peer ``peer`` (a PeerId)."""
        kind = msg.get_type()
        self._servers_idle = False  # (what it starts, the servers' ticks go on with)
        if self.link_off:
            return []  # an injected MAVLink signal failure: nothing heard (docs/failures.md)
        if self.signing is not None and self.signing.key is not None and not msg.get_signed() \
                and self._unsigned_refused(kind, msg):
            return []
        now = self._wall()
        heard = self.dedup.hear((peer, msg.get_srcSystem(), msg.get_srcComponent()),
                                msg.get_seq(), bytes(msg.get_msgbuf()), now)
        if kind in LOG_SERVICE_MESSAGES and self.log_services is not None:
            return self.log_services.handle(msg, peer, now)  # onboard logs, MAVLink FTP
        handler = self.handlers.get(kind)
        return [] if handler is None else handler(self, msg, heard, now)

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

    def _mission_changed(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        if mission_type == M.MAV_MISSION_TYPE_MISSION:
            self.vehicle.set_mission(items)
            self.vehicle.say(f"Mission of {len(items)} items stored" if items else "Mission cleared")
        elif mission_type == M.MAV_MISSION_TYPE_FENCE:
            self.vehicle.set_fence(items)
            self.vehicle.say(f"Fence of {len(items)} items stored" if items else "Fence cleared")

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

    # ----------------------------------------------------------------- commands
    def on_command(self, cmd: Command, heard: Heard) -> list[MAVLinkMessage]:
        """COMMAND_ACK (and what the command sends after it) for ``cmd``, run by
        :mod:`amsim.mavlink.command_table` unless it is a repeat (:class:`CommandDedup`)."""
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
        outcome = command_table.execute(self, cmd, extra)
        result = _RESULT[outcome.result]
        self.dedup.remember(cmd, heard, result, now, state=(self.vehicle.mode, self.vehicle.armed))
        return [command_ack(cmd, result), *extra]

    # ----------------------------------------------------------------- outbound
    def tick(self) -> list[MAVLinkMessage]:
        """What is due now: telemetry on sim time, events, protocol re-sends."""
        return materialize(self.tick_outgoing())

    def tick_outgoing(self) -> list:
        """:meth:`tick` as the codec takes it: the streamed telemetry as ``(kind, args)``
        pairs (:mod:`amsim.mavlink.frames`: packed without building the messages, the same
        bytes), the rest as messages."""
        v = self.vehicle
        out: list = []
        wall = self._wall()
        if self.gcs_last_heartbeat_s is not None:  # (no GCS heard yet: no GCS failsafe)
            self._gcs_failsafe()
        if v.time_s < v.failures.link_off_until_s:  # (link_off)
            return out  # nothing sent; the texts wait in the vehicle's queue
        if not self._servers_idle:  # (a vehicle nobody talks to: skipped, they would give nothing)
            out += self.missions.tick(wall)
            out += self.param_server.tick(wall)
            services = self.log_services
            if services is not None:
                out += services.tick(wall)  # LOG_DATA, FTP bursts
            self._servers_idle = (self.missions.idle and self.param_server.idle
                                  and (services is None or services.idle))
        fields = self._fields
        for mid in self.streams.due_ids(v.time_s):
            packed = fields.get(mid)
            if packed is not None:
                out.append((packed[0], packed[1](v)))
                continue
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
        return builder(self.vehicle) if builder else None

    @functools.cached_property
    def _fields(self) -> dict[int, tuple[Kind, Callable[[Vehicle], tuple]]]:
        """Message id → (kind, the arguments of its message now), for the builders that are
        :class:`telemetry.Streamed` (the others: :attr:`_builders`)."""
        out = {mid: (b.kind, b.fields) for mid, b in telemetry.VEHICLE_BUILDERS.items()
               if isinstance(b, telemetry.Streamed)}
        out[M.MAVLINK_MSG_ID_HEARTBEAT] = (
            telemetry.heartbeat.kind, lambda v: telemetry.heartbeat.fields(v, self._gcs_lost))
        out[M.MAVLINK_MSG_ID_SYSTEM_TIME] = (
            telemetry.system_time.kind, lambda v: telemetry.system_time.fields(v, time.time()))
        return out

    @functools.cached_property
    def _builders(self) -> dict[int, Callable[[Vehicle], MAVLinkMessage | list[MAVLinkMessage]]]:
        """Message id → builder of the vehicle: :data:`telemetry.VEHICLE_BUILDERS` and those
        that need the adapter's state too."""
        return {
            M.MAVLINK_MSG_ID_HEARTBEAT: lambda v: telemetry.heartbeat(v, self._gcs_lost),
            **telemetry.VEHICLE_BUILDERS,
            M.MAVLINK_MSG_ID_SYSTEM_TIME: lambda v: telemetry.system_time(v, time.time()),
            M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: lambda _v: telemetry.autopilot_version(
                self.system_id, ftp=self.log_services is not None),
            MSG_ID_PROTOCOL_VERSION: lambda _v: telemetry.protocol_version(),
            M.MAVLINK_MSG_ID_AVAILABLE_MODES: lambda _v: available_modes_messages(),
            M.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR:
                lambda _v: available_modes_monitor_message(self.modes_seq),
        }
