"""The vehicle's onboard log: one DataFlash ``.bin`` per armed period (ArduPilot's habit).

:class:`OnboardLog` is called once per control period (``update(vehicle)``); at arming it
opens the next numbered log in its :class:`~amsim.onboard_log.folder.LogFolder`, while
armed it writes what the vehicle is and believes, at disarming it closes the log. It only
reads the vehicle: a run with the log is the same run as one without.

Records (``docs/logs.md``), at 25 Hz (every other control period) unless said:

- ``SIM`` the truth: attitude (deg), latitude/longitude, altitude AMSL, local NED position
  and velocity;
- ``ATT``, ``EST`` the estimate (what navigation and telemetry use);
- ``ACT`` actuators A–H of Table 1, normalised;
- at 10 Hz: ``POS`` the estimate's latitude/longitude, ``CTUN`` the controller's target
  (local NED position, yaw) and the DO_CHANGE_SPEED speed (-1: default), ``RCOU`` A–H as
  pulse widths (µs), ``BAT``;
- ``GPS`` (5 Hz: the NEO-6M solution, with a GPS week/ms from the wall clock at arming, so
  readers give real UTC times);
- on change: ``MODE``, ``ENV`` (environment, landed state, surface below, water sensor;
  checked at 10 Hz),
  ``EV`` (armed 10, disarmed 11, landed 18, not landed 28: ArduPilot's ids), ``MSG``
  (every STATUSTEXT); at the start ``PARM`` (every parameter with its default).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

from amsim import __version__
from amsim.actuators import pwm_us
from amsim.onboard_log.dataflash import DataFlashWriter, RecordGroup, RecordType
from amsim.onboard_log.folder import LogFolder
from amsim.params import Params, flatten

R = RecordType
RECORD_TYPES = (
    R(32, "PARM", "QNff", "TimeUS,Name,Value,Default", "s---", "F---"),
    R(35, "MSG", "QZ", "TimeUS,Message", "s-", "F-"),
    R(64, "MODE", "QNBB", "TimeUS,Mode,ModeNum,Rsn", "s---", "F---"),
    R(65, "EV", "QB", "TimeUS,Id", "s-", "F-"),
    R(66, "ENV", "QBBBB", "TimeUS,Env,Land,Surf,Wet", "s----", "F----"),
    R(67, "SIM", "QfffLLfffffff", "TimeUS,Roll,Pitch,Yaw,Lat,Lng,Alt,PN,PE,PD,VN,VE,VD",
      "sdddDUmmmmnnn", "F000GG0000000"),
    R(68, "ATT", "Qffff", "TimeUS,Roll,Pitch,Yaw,DesYaw", "sdddd", "F0000"),
    R(69, "POS", "QLLff", "TimeUS,Lat,Lng,Alt,RelHomeAlt", "sDUmm", "FGG00"),
    R(70, "EST", "Qffffff", "TimeUS,PN,PE,PD,VN,VE,VD", "smmmnnn", "F000000"),
    R(71, "CTUN", "Qfffff", "TimeUS,TPN,TPE,TPD,TYaw,SpdCap", "smmmdn", "F00000"),
    R(72, "ACT", "Qffffffff", "TimeUS,A,B,C,D,E,F,G,H", "s--------", "F--------"),
    R(73, "RCOU", "QHHHHHHHH", "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8", "sYYYYYYYY", "F--------"),
    R(74, "BAT", "QBfffB", "TimeUS,Inst,Volt,Curr,CurrTot,RemPct", "s#vAa%", "F-000-"),
    R(75, "GPS", "QBIHBfLLfff", "TimeUS,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,VZ",
      "s----?DUmnn", "F----0GG000"),
)
_TYPES = {r.name: r for r in RECORD_TYPES}
_FAST = RecordGroup(*(_TYPES[n] for n in ("SIM", "ATT", "EST", "ACT")))  # written together
_SLOW = RecordGroup(*(_TYPES[n] for n in ("POS", "CTUN", "RCOU", "BAT")))
EV_ARMED, EV_DISARMED, EV_LAND_COMPLETE, EV_NOT_LANDED = 10, 11, 18, 28
FAST_PERIOD_S = 0.04  # SIM, ATT, EST, ACT: 25 Hz (at 50 Hz the log cost ~20 % of a pass)
SLOW_PERIOD_S = 0.1  # POS, CTUN, RCOU, BAT, ENV
GPS_PERIOD_S = 0.2
FLUSH_PERIOD_S = 1.0
_GPS_EPOCH_UNIX_S = 315964800  # 1980-01-06 00:00:00 UTC
_GPS_LEAP_S = 18  # GPS - UTC (DFReader subtracts it back)


def gps_week_ms(unix_s: float) -> tuple[int, int]:
    """GPS week and milliseconds into it of a UNIX time."""
    gps_s = unix_s - _GPS_EPOCH_UNIX_S + _GPS_LEAP_S
    week = int(gps_s // 604800)
    return week, round((gps_s - week * 604800) * 1000)


def _wrap_deg(rad: float) -> float:
    """Yaw in degrees, 0..360 (as ArduPilot logs it)."""
    return math.degrees(rad) % 360.0


def controller_target(vehicle: Any) -> tuple[float, float, float, float]:
    """The goal the controllers steer to now: north, east, down (m), yaw (rad).

    The vehicle keeps it in ``_target`` (no public name yet); this is the one place that
    reads it, so a rename touches one line."""
    t = getattr(vehicle, "target_ned_yaw", None)
    if t is None:
        t = getattr(vehicle, "_target", (math.nan,) * 4)
    tolist = getattr(t, "tolist", None)  # an array: its values as Python floats at once
    if tolist is not None:
        t = tolist()
    return float(t[0]), float(t[1]), float(t[2]), float(t[3])


class OnboardLog:
    """One log per armed period in ``folder``.

    Parameters
    ----------
    folder : LogFolder
        Where the logs go.
    defaults : Params
        The default parameters (PARM's Default column).
    utc_clock : callable
        UNIX time (s), read once at arming (LOG_ENTRY's time and the GPS week/ms).
    """

    def __init__(self, folder: LogFolder, defaults: Params | None = None,
                 utc_clock: Callable[[], float] = time.time) -> None:
        self.folder = folder
        self._defaults = flatten(defaults if defaults is not None else Params())
        self._utc = utc_clock
        self._file: BinaryIO | None = None
        self._writer: DataFlashWriter | None = None
        self.number: int | None = None  # the log being written (None: disarmed)
        self.path: Path | None = None
        self.logs_written = 0
        self._last_event: object | None = None
        self._open_failed = False  # this armed period's log could not be created
        self._last_mode: object | None = None  # the last MODE and ENV written (None: none yet)
        self._last_env: tuple | None = None
        self._next_fast_s = self._next_slow_s = self._next_gps_s = self._next_flush_s = 0.0
        self._t0_sim_s = 0.0
        self._t0_utc_s = 0.0

    @property
    def active(self) -> bool:
        return self._writer is not None

    # ------------------------------------------------------------------ life cycle
    def update(self, vehicle: Any) -> None:
        """One control period: open at arming, write while armed, close at disarming."""
        armed = vehicle.armed
        if self._writer is None:
            if armed and not self._open_failed:
                self._open(vehicle)
            if self._writer is None:
                self._open_failed = self._open_failed and armed  # said once per armed period
                self._skip_events(vehicle)
                return
        ts = vehicle.time_s  # (read once: writing changes neither)
        t = round(ts * 1e6)  # (_us)
        self._write_events(vehicle)
        self._write_changes(vehicle, t, ts, armed)
        self._write_period(vehicle, t, ts, armed)
        if not armed:
            self._ev(vehicle, EV_DISARMED)
            self.close()
        elif ts >= self._next_flush_s:
            self._next_flush_s = ts + FLUSH_PERIOD_S
            self._writer.flush()

    def close(self) -> None:
        """Close the log being written (if any)."""
        if self._file is not None:
            self._file.close()
        self._file = self._writer = None
        self.number = self.path = None

    def flush(self) -> None:
        """Make what was written so far readable from the file (a download of the open log)."""
        if self._writer is not None:
            self._writer.flush()

    def _open(self, vehicle: Any) -> None:
        number, path = self.folder.new_log_path()
        try:
            self._file = open(path, "wb")  # noqa: SIM115 (kept open for the armed period)
        except OSError as exc:
            vehicle.say(f"Log {path.name} not written: {exc.strerror or exc}")
            self._file = None
            self._open_failed = True
            return
        self._writer = DataFlashWriter(self._file, RECORD_TYPES)
        self.number, self.path = number, path
        self.logs_written += 1
        self._last_mode = self._last_env = None
        self._next_fast_s = self._next_slow_s = self._next_gps_s = self._next_flush_s = 0.0
        self._t0_sim_s, self._t0_utc_s = vehicle.time_s, self._utc()
        t = self._us(vehicle)
        w = self._writer
        w.write("MSG", t, f"amsim {__version__}: multi-environment robot (fly, drive, sail)")
        w.write("MSG", t, f"Log {path.name}")
        for name, value in flatten(vehicle.params).items():
            w.write("PARM", t, name, value, self._defaults.get(name, math.nan))
        self._ev(vehicle, EV_ARMED)

    # ------------------------------------------------------------------ records
    @staticmethod
    def _us(vehicle: Any) -> int:
        return round(vehicle.time_s * 1e6)

    def _ev(self, vehicle: Any, event_id: int) -> None:
        assert self._writer is not None
        self._writer.write("EV", self._us(vehicle), event_id)

    def _new_events(self, vehicle: Any) -> list:
        """STATUSTEXTs queued since the last update (the queue may or may not be drained
        by the MAVLink side between two updates)."""
        events = vehicle.events
        if not events or events[-1] is self._last_event:
            return []  # nothing new (most periods): no copy of the queue
        items = list(events)
        start = 0
        if self._last_event is not None:
            for i in range(len(items) - 1, -1, -1):
                if items[i] is self._last_event:
                    start = i + 1
                    break
        if items:
            self._last_event = items[-1]
        return items[start:]

    def _skip_events(self, vehicle: Any) -> None:
        self._new_events(vehicle)

    def _write_events(self, vehicle: Any) -> None:
        assert self._writer is not None
        for ev in self._new_events(vehicle):
            self._writer.write("MSG", round(ev.time_s * 1e6), ev.text)

    def _write_changes(self, vehicle: Any, t: int, ts: float, armed: bool) -> None:
        """MODE, ENV and landed EV records when they change (and at the start); ``t`` the
        records' time (µs), ``ts`` the sim time, ``armed`` the vehicle's."""
        w = self._writer
        assert w is not None
        mode = vehicle.mode
        if self._last_mode is not mode:
            self._last_mode = mode
            w.write("MODE", t, mode.name, mode.main, 0)
        if armed and ts < self._next_slow_s and self._last_env is not None:
            return  # checked at 10 Hz (what is below costs a world lookup), and at the end
        kind = vehicle.surface[0]
        wet = bool(vehicle.nav.water_detected)
        env = (int(vehicle.env), int(vehicle.landed_state), int(kind.name == "WATER"), wet)
        previous = self._last_env
        if previous != env:
            self._last_env = env
            w.write("ENV", t, *env)
            was_down = previous is not None and previous[1] == 1  # LandedState.ON_GROUND
            if previous is not None and was_down != (env[1] == 1):
                self._ev(vehicle, EV_NOT_LANDED if was_down else EV_LAND_COMPLETE)

    def _write_period(self, vehicle: Any, t: int, ts: float, armed: bool) -> None:
        """The 25 Hz, 10 Hz and 5 Hz records that are due (at disarming, the last period of a
        log, all of them). Arrays are read as Python lists once (numpy scalars are slow to
        index and to pack one by one)."""
        end = not armed
        xe = act = None
        if end or ts >= self._next_fast_s:
            self._next_fast_s = ts + FAST_PERIOD_S - 1e-9
            xe, act = self._write_fast(vehicle, t)
        if end or ts >= self._next_slow_s:
            self._next_slow_s = ts + SLOW_PERIOD_S - 1e-9
            self._write_slow(vehicle, t, xe or vehicle.nav.estimate.tolist(),
                             act or vehicle.actuators.tolist())
        if end or ts >= self._next_gps_s:
            self._next_gps_s = ts + GPS_PERIOD_S - 1e-9
            self._write_gps(vehicle, t)

    def _write_fast(self, vehicle: Any, t: int) -> tuple[list, list]:
        """SIM, ATT, EST, ACT (25 Hz); returns the estimate and the actuators as lists."""
        w = self._writer
        assert w is not None
        x, v = vehicle.x.tolist(), vehicle.velocity_ned_m_s.tolist()
        lat, lon, alt = vehicle.origin.lla_from_ned(x[0], x[1], x[2])
        nav = vehicle.nav
        xe, ve = nav.estimate.tolist(), nav.velocity_ned_m_s.tolist()
        tyaw = controller_target(vehicle)[3]
        act = vehicle.actuators.tolist()
        deg = math.degrees
        w.put_group(_FAST,
                    (t, deg(x[3]), deg(x[4]), deg(x[5]) % 360.0, lat, lon, alt,  # SIM
                     x[0], x[1], x[2], v[0], v[1], v[2]),
                    (t, deg(xe[3]), deg(xe[4]), deg(xe[5]) % 360.0, deg(tyaw) % 360.0),  # ATT
                    (t, xe[0], xe[1], xe[2], ve[0], ve[1], ve[2]),  # EST
                    (t, *act))  # ACT
        return xe, act

    def _write_slow(self, vehicle: Any, t: int, xe: list, act: list) -> None:
        """POS, CTUN, RCOU, BAT (10 Hz)."""
        w = self._writer
        assert w is not None
        lat_e, lon_e, alt_e = vehicle.origin.lla_from_ned(xe[0], xe[1], xe[2])
        tn, te, td, tyaw = controller_target(vehicle)
        b = vehicle.battery
        w.put_group(_SLOW,
                    (t, lat_e, lon_e, alt_e, vehicle.home_ned[2] - xe[2]),  # POS
                    (t, tn, te, td, _wrap_deg(tyaw), vehicle.speeds.logged_m_s()),  # CTUN
                    (t, *pwm_us(act)),  # RCOU
                    (t, 0, b.voltage_v, b.current_a, b.used_ah, round(b.remaining_pct)))  # BAT

    def _write_gps(self, vehicle: Any, t: int) -> None:
        g = vehicle.nav.gps
        week, ms = gps_week_ms(self._t0_utc_s + vehicle.time_s - self._t0_sim_s)
        vel = g.v_ned_m_s
        assert self._writer is not None
        self._writer.write("GPS", t, g.fix_type.value, ms, week, g.satellites, g.eph / 100.0,
                           g.lat_deg, g.lon_deg, g.alt_m, math.hypot(vel[0], vel[1]), vel[2])
