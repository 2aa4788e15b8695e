"""The vehicle as seen from the ground: a frozen snapshot updated from messages, and legs.

No I/O and no pymavlink import: messages are anything with ``get_type()`` and the
MAVLink field names as attributes (decoded pymavlink messages in practice).

:func:`update` folds one message into a :class:`VehicleState`; :class:`LegTracker`
cuts a flight into legs (a leg ends when the environment changes) and measures each
one on the vehicle's clock (``time_boot_ms``): duration, distance travelled
(GLOBAL_POSITION_INT) and energy used (BATTERY_STATUS).

Examples
--------
>>> state = VehicleState()
>>> state.mode is None
True
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from amsim.mavlink.modes import Mode

__all__ = [
    "ENVIRONMENTS",
    "MISSION_STATES",
    "SEVERITIES",
    "Leg",
    "LegTracker",
    "StatusText",
    "StatusTextJoiner",
    "VehicleState",
    "distance_m",
    "environment_of",
    "format_legs",
    "format_status",
    "mode_name",
    "update",
]

MAV_TYPE_QUADROTOR = 2
MAV_TYPE_GROUND_ROVER = 10
MAV_TYPE_SURFACE_BOAT = 11
MAV_MODE_FLAG_SAFETY_ARMED = 128
MISSION_STATE_COMPLETE = 5

#: HEARTBEAT MAV_TYPE -> environment name.
ENVIRONMENTS: dict[int, str] = {
    MAV_TYPE_QUADROTOR: "air",
    MAV_TYPE_GROUND_ROVER: "ground",
    MAV_TYPE_SURFACE_BOAT: "water",
}
#: MISSION_STATE values (MISSION_CURRENT.mission_state).
MISSION_STATES: dict[int, str] = {
    0: "unknown",
    1: "no mission",
    2: "not started",
    3: "active",
    4: "paused",
    5: "complete",
}
#: MAV_SEVERITY values.
SEVERITIES: tuple[str, ...] = (
    "EMERGENCY",
    "ALERT",
    "CRITICAL",
    "ERROR",
    "WARNING",
    "NOTICE",
    "INFO",
    "DEBUG",
)
_GPS_FIX = {0: "no GPS", 1: "no fix", 2: "2D fix", 3: "3D fix", 4: "DGPS", 5: "RTK float", 6: "RTK fixed"}
_LANDED = {0: "unknown", 1: "on ground", 2: "in air", 3: "taking off", 4: "landing"}
_EARTH_RADIUS_M = 6_371_008.8
_KEEP_TEXTS = 10


def mode_name(custom_mode: int) -> str:
    """Name of a HEARTBEAT ``custom_mode`` (``custom 0x...`` when not a vehicle mode)."""
    mode = Mode.from_custom_mode(custom_mode)
    return mode.name if mode is not None else f"custom 0x{int(custom_mode):08x}"


def environment_of(mav_type: int) -> str:
    """Environment name of a HEARTBEAT ``type`` (``type N`` when unknown)."""
    return ENVIRONMENTS.get(int(mav_type), f"type {int(mav_type)}")


def distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Great-circle distance between two positions (haversine), in metres."""
    p1, p2 = math.radians(lat1_deg), math.radians(lat2_deg)
    dp, dl = p2 - p1, math.radians(lon2_deg - lon1_deg)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * _EARTH_RADIUS_M * math.asin(min(1.0, math.sqrt(a)))


@dataclass(frozen=True)
class StatusText:
    """One STATUSTEXT: vehicle time (s, None if unknown), severity, text."""

    time_s: float | None
    severity: int
    text: str

    @property
    def severity_name(self) -> str:
        """``WARNING``, ``INFO``, ..."""
        return SEVERITIES[self.severity] if 0 <= self.severity < len(SEVERITIES) else str(self.severity)


_CHUNK_LEN = 50  # characters of one STATUSTEXT chunk
_LOST = "..."  # stands for lost chunks in a text handed on incomplete
_KEEP_DONE = 64  # texts remembered after they were handed on (to drop repeated chunks)


class StatusTextJoiner:
    """Joins the chunks of long STATUSTEXTs (MAVLink 2 ``id``, ``chunk_seq``) into whole texts.

    https://mavlink.io/en/messages/common.html#STATUSTEXT: ``id`` 0 is a whole text; a
    longer text comes as chunks of 50 characters sharing a non-zero ``id``, ``chunk_seq``
    from 0, the last one shorter than 50 (a NUL ends it). A text is handed on when its last
    chunk and every chunk before it have arrived. A sender's text that lost chunks is handed
    on with ``...`` where they were missing once another of its texts arrives (a sender
    sends a text's chunks one after the other), or when more than ``max_pending``
    texts wait. A chunk equal to one of a text already handed on (the link repeated it) is
    dropped; another text under a used ``id`` (the vehicle restarted) is not.
    """

    def __init__(self, max_pending: int = 16) -> None:
        self.max_pending = max_pending
        # (sysid, compid, id) -> severity and the chunks received (chunk_seq -> text)
        self._pending: dict[tuple[int, int, int], tuple[int, dict[int, str]]] = {}
        self._done: dict[tuple[int, int, int], dict[int, str]] = {}  # texts handed on lately

    def feed(self, msg: Any) -> list[tuple[int, str]]:
        """One STATUSTEXT in; the ``(severity, text)`` complete now, oldest first."""
        severity, text = int(msg.severity), _text(msg.text)
        text_id = int(getattr(msg, "id", 0) or 0)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        key = (*src, text_id)
        seq = int(getattr(msg, "chunk_seq", 0) or 0)
        if text_id and self._done.get(key, {}).get(seq) == text:
            return []  # a chunk the link repeated, of a text already handed on
        out = [self._joined(k, complete=False) for k in list(self._pending)
               if k[:2] == src and k != key]
        if text_id == 0:
            return [*out, (severity, text)]
        chunks = self._pending.setdefault(key, (severity, {}))[1]
        chunks[seq] = text
        last = [seq for seq, chunk in chunks.items() if len(chunk) < _CHUNK_LEN]
        if last and all(seq in chunks for seq in range(min(last))):
            out.append(self._joined(key, complete=True))
        while len(self._pending) > self.max_pending:
            out.append(self._joined(next(iter(self._pending)), complete=False))
        return out

    def _joined(self, key: tuple[int, int, int], complete: bool) -> tuple[int, str]:
        severity, chunks = self._pending.pop(key)
        self._done[key] = chunks
        while len(self._done) > _KEEP_DONE:
            del self._done[next(iter(self._done))]
        ends = [seq for seq, chunk in chunks.items() if len(chunk) < _CHUNK_LEN]
        end = min(ends) if ends else max(chunks)
        parts = [chunks.get(seq, _LOST) for seq in range(end + 1)]
        if not complete and not ends:
            parts.append(_LOST)
        return severity, "".join(parts)


@dataclass(frozen=True)
class VehicleState:
    """What the ground knows about one vehicle; None = not received yet.

    Units: degrees, metres, m/s, volts, amperes, seconds of vehicle time.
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

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        out = dataclasses.asdict(self)
        out["texts"] = [
            {"time_s": t.time_s, "severity": t.severity_name, "text": t.text} for t in self.texts
        ]
        if self.velocity_ned_m_s is not None:
            out["velocity_ned_m_s"] = list(self.velocity_ned_m_s)
        if self.home is not None:
            out["home"] = list(self.home)
        return out


def _text(value: Any) -> str:
    if isinstance(value, bytes):
        value = value.decode("ascii", errors="replace")
    return str(value).split("\x00", 1)[0]


def _battery_voltage(msg: Any) -> float | None:
    cells = [c for c in getattr(msg, "voltages", []) if c not in (65535, 0xFFFF)]
    ext = [c for c in getattr(msg, "voltages_ext", []) or [] if c not in (0, 65535)]
    if not cells:
        return None
    return (sum(cells) + sum(ext)) / 1000.0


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
        The new snapshot (``state`` itself for messages that change nothing).
    """
    kind = msg.get_type()
    ch: dict[str, Any] = {"messages": state.messages + 1}
    t = getattr(msg, "time_boot_ms", None)
    if t is not None:
        ch["time_s"] = t / 1000.0
    if kind == "HEARTBEAT":
        ch.update(
            sysid=msg.get_srcSystem(),
            mav_type=int(msg.type),
            environment=environment_of(msg.type),
            custom_mode=int(msg.custom_mode),
            mode=mode_name(msg.custom_mode),
            armed=bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED),
            system_status=int(msg.system_status),
        )
    elif kind == "GLOBAL_POSITION_INT":
        vel = (msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0)
        ch.update(
            lat_deg=msg.lat / 1e7,
            lon_deg=msg.lon / 1e7,
            alt_amsl_m=msg.alt / 1000.0,
            alt_rel_m=msg.relative_alt / 1000.0,
            velocity_ned_m_s=vel,
            groundspeed_m_s=math.hypot(vel[0], vel[1]),
            climb_m_s=0.0 - vel[2] + 0.0,
        )
        if msg.hdg != 65535:
            ch["heading_deg"] = msg.hdg / 100.0
    elif kind == "VFR_HUD":
        ch.update(groundspeed_m_s=float(msg.groundspeed), climb_m_s=float(msg.climb))
    elif kind == "SYS_STATUS":
        if msg.voltage_battery != 65535:
            ch["battery_v"] = msg.voltage_battery / 1000.0
        if msg.current_battery != -1:
            ch["battery_a"] = msg.current_battery / 100.0
        if msg.battery_remaining != -1:
            ch["battery_pct"] = int(msg.battery_remaining)
    elif kind == "BATTERY_STATUS":
        volts = _battery_voltage(msg)
        if volts is not None:
            ch["battery_v"] = volts
        if msg.current_battery != -1:
            ch["battery_a"] = msg.current_battery / 100.0
        if msg.current_consumed != -1:
            ch["battery_used_mah"] = float(msg.current_consumed)
        if msg.battery_remaining != -1:
            ch["battery_pct"] = int(msg.battery_remaining)
    elif kind == "GPS_RAW_INT":
        ch.update(
            gps_fix=_GPS_FIX.get(int(msg.fix_type), f"fix {msg.fix_type}"),
            gps_satellites=None if msg.satellites_visible == 255 else int(msg.satellites_visible),
            gps_hdop=None if msg.eph == 65535 else msg.eph / 100.0,
        )
    elif kind == "EXTENDED_SYS_STATE":
        ch["landed_state"] = _LANDED.get(int(msg.landed_state), str(msg.landed_state))
    elif kind == "HOME_POSITION":
        ch["home"] = (msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0)
    elif kind == "MISSION_CURRENT":
        ch.update(
            mission_seq=int(msg.seq),
            mission_total=int(getattr(msg, "total", 0)),
            mission_state=MISSION_STATES.get(int(getattr(msg, "mission_state", 0)), "unknown"),
        )
    elif kind == "MISSION_ITEM_REACHED":
        ch["mission_reached"] = int(msg.seq)
    elif kind == "STATUSTEXT":
        text = StatusText(state.time_s, int(msg.severity), _text(msg.text))
        ch["texts"] = (*state.texts, text)[-_KEEP_TEXTS:]
    return _replace(state, ch)


def _replace(state: VehicleState, changes: dict[str, Any]) -> VehicleState:
    """``dataclasses.replace`` without re-running ``__init__`` (thousands per second at speedup 0)."""
    new = object.__new__(VehicleState)
    new.__dict__.update(state.__dict__)
    new.__dict__.update(changes)
    return new


def _fmt(value: float | None, spec: str, unit: str = "") -> str:
    if value is None:
        return "-"
    return f"{value:{spec}}{unit}"


def format_status(state: VehicleState, texts: int = 5) -> list[str]:
    """One screen of what matters, as lines of text."""
    armed = "-" if state.armed is None else ("ARMED" if state.armed else "disarmed")
    pos = (
        "-"
        if state.lat_deg is None
        else f"{state.lat_deg:.7f}, {state.lon_deg:.7f}"
    )
    mission = "-"
    if state.mission_state is not None:
        if state.mission_total:
            mission = f"item {state.mission_seq} of {state.mission_total} ({state.mission_state})"
        else:
            mission = state.mission_state
    battery = "-"
    if state.battery_v is not None:
        battery = f"{state.battery_v:.2f} V"
        if state.battery_a is not None:
            battery += f", {state.battery_a:.2f} A"
        if state.battery_pct is not None:
            battery += f", {state.battery_pct}%"
        if state.battery_used_mah is not None:
            battery += f", {state.battery_used_mah:.0f} mAh used"
    gps = state.gps_fix or "-"
    if state.gps_satellites is not None:
        gps += f", {state.gps_satellites} satellites"
    if state.gps_hdop is not None:
        gps += f", HDOP {state.gps_hdop:.1f}"
    lines = [
        f"vehicle      system {state.sysid if state.sysid is not None else '-'}"
        f", time {_fmt(state.time_s, '.1f', ' s')}",
        f"mode         {state.mode or '-'}",
        f"environment  {state.environment or '-'}"
        + (f" ({state.landed_state})" if state.landed_state else ""),
        f"armed        {armed}",
        f"position     {pos}",
        f"altitude     {_fmt(state.alt_rel_m, '.1f', ' m')} above home"
        f", {_fmt(state.alt_amsl_m, '.1f', ' m')} AMSL",
        f"speed        {_fmt(state.groundspeed_m_s, '.2f', ' m/s')} ground"
        f", {_fmt(state.climb_m_s, '.2f', ' m/s')} climb"
        f", heading {_fmt(state.heading_deg, '.0f', '°')}",
        f"battery      {battery}",
        f"GPS          {gps}",
        f"mission      {mission}",
    ]
    shown = state.texts[-texts:] if texts else ()
    lines.append("messages     " + ("-" if not shown else ""))
    for t in shown:
        when = _fmt(t.time_s, '.1f', ' s')
        lines.append(f"  {when:>9}  {t.severity_name:<8} {t.text}")
    return lines


# --------------------------------------------------------------------------- legs


@dataclass(frozen=True)
class Leg:
    """One leg of a flight: a stretch in one environment.

    ``end_s`` is None while the leg goes on. Times are vehicle seconds.
    """

    number: int
    environment: str
    mode: str
    start_s: float
    end_s: float | None = None
    distance_m: float = 0.0
    energy_wh: float = 0.0

    @property
    def duration_s(self) -> float:
        """Length of the leg (up to its last update while it goes on)."""
        return 0.0 if self.end_s is None else self.end_s - self.start_s

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        return {
            "leg": self.number,
            "environment": self.environment,
            "mode": self.mode,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "duration_s": self.duration_s,
            "distance_m": self.distance_m,
            "energy_wh": self.energy_wh,
        }


class LegTracker:
    """Cuts the flight into legs and measures them from the vehicle's messages.

    Feed every message of the vehicle with :meth:`feed`; it returns the leg that
    started with that message, if any (to print a progress line). A leg starts with
    the first HEARTBEAT and whenever the HEARTBEAT's environment (MAV_TYPE) changes.

    Distance sums the great-circle steps between consecutive GLOBAL_POSITION_INT.
    Energy is ``current_consumed`` (mAh) × voltage from BATTERY_STATUS when the vehicle
    reports consumption, otherwise voltage × current integrated over vehicle time.
    """

    def __init__(self) -> None:
        self.legs: list[Leg] = []
        self._time_s: float | None = None
        self._pos: tuple[float, float] | None = None
        self._used_mah: float | None = None
        self._power_at: tuple[float, float] | None = None  # (time s, watts)
        self._mode = "-"
        self._start_unknown = False

    @property
    def current(self) -> Leg | None:
        """The leg going on (None before the first heartbeat)."""
        return self.legs[-1] if self.legs else None

    def _add(self, **changes: float) -> None:
        leg = self.legs[-1]
        self.legs[-1] = dataclasses.replace(
            leg,
            distance_m=leg.distance_m + changes.get("distance_m", 0.0),
            energy_wh=leg.energy_wh + changes.get("energy_wh", 0.0),
            end_s=self._time_s if self._time_s is not None else leg.end_s,
        )

    def feed(self, msg: Any) -> Leg | None:
        """Account for one message; return the leg it started, if it started one."""
        kind = msg.get_type()
        t = getattr(msg, "time_boot_ms", None)
        if t is not None:
            self._time_s = t / 1000.0
            if self._start_unknown and self.legs:
                self._start_unknown = False
                self.legs[-1] = dataclasses.replace(self.legs[-1], start_s=self._time_s, end_s=self._time_s)
        if kind == "HEARTBEAT":
            env = environment_of(msg.type)
            self._mode = mode_name(msg.custom_mode)
            if self.current is None or self.current.environment != env:
                return self._start(env)
        if self.current is None:
            return None
        if kind == "GLOBAL_POSITION_INT":
            pos = (msg.lat / 1e7, msg.lon / 1e7)
            step = distance_m(*self._pos, *pos) if self._pos is not None else 0.0
            self._pos = pos
            self._add(distance_m=step)
        elif kind == "BATTERY_STATUS":
            volts = _battery_voltage(msg)
            if volts is None:
                return None
            energy = 0.0
            if msg.current_consumed != -1:
                used = float(msg.current_consumed)
                if self._used_mah is not None and used >= self._used_mah:
                    energy = (used - self._used_mah) / 1000.0 * volts
                self._used_mah = used
            elif msg.current_battery != -1 and self._time_s is not None:
                watts = volts * msg.current_battery / 100.0
                if self._power_at is not None and self._time_s > self._power_at[0]:
                    energy = 0.5 * (watts + self._power_at[1]) * (self._time_s - self._power_at[0]) / 3600
                self._power_at = (self._time_s, watts)
            self._add(energy_wh=energy)
        elif self._time_s is not None:
            self._add()
        return None

    def begin(self, environment: str, mode: str, time_s: float | None) -> Leg:
        """Start the first leg from what is already known (e.g. at MISSION_START)."""
        if time_s is not None:
            self._time_s = time_s
        self._mode = mode
        return self._start(environment)

    def finish(self) -> None:
        """End the leg going on at the last vehicle time seen."""
        if self.legs and self._time_s is not None:
            self.legs[-1] = dataclasses.replace(self.legs[-1], end_s=self._time_s)

    def _start(self, env: str) -> Leg:
        start = self._time_s if self._time_s is not None else 0.0
        self._start_unknown = self._time_s is None
        if self.legs:
            self.legs[-1] = dataclasses.replace(self.legs[-1], end_s=start)
        leg = Leg(len(self.legs) + 1, env, self._mode, start, start)
        self.legs.append(leg)
        return leg

    def feed_all(self, msgs: Iterable[Any]) -> None:
        """Feed several messages."""
        for msg in msgs:
            self.feed(msg)

    def totals(self) -> tuple[float, float, float]:
        """(duration s, distance m, energy Wh) over all legs."""
        return (
            sum(leg.duration_s for leg in self.legs),
            sum(leg.distance_m for leg in self.legs),
            sum(leg.energy_wh for leg in self.legs),
        )


def format_legs(legs: Iterable[Leg]) -> list[str]:
    """The summary table: leg, environment, duration, distance, energy, and a total."""
    legs = list(legs)
    lines = [f"{'leg':>3}  {'environment':<11}  {'duration s':>10}  {'distance m':>10}  {'energy Wh':>9}"]
    for leg in legs:
        lines.append(
            f"{leg.number:>3}  {leg.environment:<11}  {leg.duration_s:>10.1f}  "
            f"{leg.distance_m:>10.1f}  {leg.energy_wh:>9.3f}"
        )
    dur = sum(leg.duration_s for leg in legs)
    dist = sum(leg.distance_m for leg in legs)
    energy = sum(leg.energy_wh for leg in legs)
    lines.append(f"{'all':>3}  {'':<11}  {dur:>10.1f}  {dist:>10.1f}  {energy:>9.3f}")
    return lines
