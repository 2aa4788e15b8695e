"""Telemetry rate scheduler on sim time.

A table message id -> interval; :meth:`StreamScheduler.due` says which messages
to send now.  Rates change by SET_MESSAGE_INTERVAL (MAVLink semantics: -1
disables, 0 restores the default) and by the legacy REQUEST_DATA_STREAM groups,
mapped to message ids as ArduPilot maps them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from types import MappingProxyType

from amsim.mavlink.dialect import mavlink

__all__ = ["DATA_STREAM_GROUPS", "DEFAULT_INTERVALS_S", "ON_REQUEST", "StreamScheduler", "default_intervals"]


def _hz(rate_hz: float) -> float:
    return 1.0 / rate_hz


DEFAULT_INTERVALS_S: Mapping[int, float] = MappingProxyType(
    {
        mavlink.MAVLINK_MSG_ID_HEARTBEAT: _hz(1),
        mavlink.MAVLINK_MSG_ID_ATTITUDE: _hz(25),
        mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: _hz(25),
        mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: _hz(25),
        mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: _hz(25),
        mavlink.MAVLINK_MSG_ID_VFR_HUD: _hz(10),
        mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: _hz(5),
        mavlink.MAVLINK_MSG_ID_SYS_STATUS: _hz(2),
        mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: _hz(1),
        mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: _hz(1),
        mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: _hz(1),
        mavlink.MAVLINK_MSG_ID_CURRENT_MODE: _hz(1),
        mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: _hz(1),
        mavlink.MAVLINK_MSG_ID_HOME_POSITION: _hz(0.5),
        mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: _hz(10),
        mavlink.MAVLINK_MSG_ID_SCALED_IMU: _hz(10),
        mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE: _hz(10),
    }
)
"""Default stream intervals in seconds (DESIGN section 3)."""

DATA_STREAM_GROUPS: Mapping[int, tuple[int, ...]] = MappingProxyType(
    {
        mavlink.MAV_DATA_STREAM_RAW_SENSORS: (
            mavlink.MAVLINK_MSG_ID_RAW_IMU,
            mavlink.MAVLINK_MSG_ID_SCALED_IMU,
            mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE,
        ),
        mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: (
            mavlink.MAVLINK_MSG_ID_SYS_STATUS,
            mavlink.MAVLINK_MSG_ID_MISSION_CURRENT,
            mavlink.MAVLINK_MSG_ID_GPS_RAW_INT,
            mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT,
            mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
        ),
        mavlink.MAV_DATA_STREAM_RC_CHANNELS: (
            mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
            mavlink.MAVLINK_MSG_ID_RC_CHANNELS,
        ),
        mavlink.MAV_DATA_STREAM_POSITION: (
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
        ),
        mavlink.MAV_DATA_STREAM_EXTRA1: (
            mavlink.MAVLINK_MSG_ID_ATTITUDE,
            mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
        ),
        mavlink.MAV_DATA_STREAM_EXTRA2: (mavlink.MAVLINK_MSG_ID_VFR_HUD,),
        mavlink.MAV_DATA_STREAM_EXTRA3: (
            mavlink.MAVLINK_MSG_ID_SYSTEM_TIME,
            mavlink.MAVLINK_MSG_ID_BATTERY_STATUS,
        ),
    }
)
"""REQUEST_DATA_STREAM groups -> message ids (ArduPilot's grouping).

MAV_DATA_STREAM_ALL (0) means every group.  HEARTBEAT, HOME_POSITION and
CURRENT_MODE belong to no group, as in ArduPilot.
"""

ON_REQUEST: frozenset[int] = frozenset({
    mavlink.MAVLINK_MSG_ID_SIM_STATE,
    mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION,
})
"""Messages streamed only when asked for (SET_MESSAGE_INTERVAL): the truth (DESIGN §9)."""


def default_intervals(params) -> dict[int, float]:
    """Default stream intervals (s) from the SR_* parameters (0 Hz = not streamed)."""
    sr = params.streams
    M = mavlink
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


class StreamScheduler:
    """Decides which telemetry messages are due, on sim time.

    Parameters
    ----------
    defaults_s : mapping, optional
        Message id -> default interval in seconds (default
        :data:`DEFAULT_INTERVALS_S`).
    supported : iterable of int, optional
        Message ids the vehicle can stream; default: those of ``defaults_s``, of
        :data:`DATA_STREAM_GROUPS` and :data:`ON_REQUEST`.  Messages in a group but absent from
        ``supported`` are skipped.
    min_interval_s : float
        Shortest interval accepted (faster requests are clamped).
    """

    def __init__(
        self,
        defaults_s: Mapping[int, float] | None = None,
        supported: Iterable[int] | None = None,
        min_interval_s: float = 0.002,
    ) -> None:
        self._defaults_s = dict(DEFAULT_INTERVALS_S if defaults_s is None else defaults_s)
        if supported is None:
            ids = set(self._defaults_s) | ON_REQUEST
            for group in DATA_STREAM_GROUPS.values():
                ids.update(group)
            supported = ids
        self.supported = frozenset(supported)
        self.min_interval_s = min_interval_s
        self._interval_s: dict[int, float] = {}
        self._next_s: dict[int, float] = {}
        self._last_s: dict[int, float] = {}
        self._earliest_s = -math.inf  # no stream is due before this (any change resets it)
        self.reset()

    def reset(self) -> None:
        """Back to the default rates (everything due at the next call)."""
        self._interval_s = {m: i for m, i in self._defaults_s.items() if m in self.supported}
        self._next_s.clear()
        self._last_s.clear()
        self._earliest_s = -math.inf

    def due(self, now_s: float) -> list[int]:
        """Message ids to send at ``now_s``, in table order.

        A stream keeps its phase (the next send is one interval after the
        previous deadline); a stream that fell more than an interval behind
        restarts from ``now_s`` instead of bursting.
        """
        out: list[int] = []
        if now_s < self._earliest_s:
            return out  # nothing due yet (most control periods between the 25 Hz streams)
        earliest = math.inf
        for msg_id, interval_s in self._interval_s.items():
            next_s = self._next_s.get(msg_id, -math.inf)
            if now_s < next_s:
                if next_s < earliest:
                    earliest = next_s
                continue
            out.append(msg_id)
            self._last_s[msg_id] = now_s
            next_s += interval_s
            next_s = next_s if next_s > now_s else now_s + interval_s
            self._next_s[msg_id] = next_s
            if next_s < earliest:
                earliest = next_s
        self._earliest_s = earliest
        return out

    def set_interval(self, msg_id: int, interval_us: float) -> bool:
        """Apply MAV_CMD_SET_MESSAGE_INTERVAL.

        Parameters
        ----------
        msg_id : int
            Message id.
        interval_us : float
            -1 disables, 0 restores the default, > 0 is the interval in µs.

        Returns
        -------
        bool
            False when the message cannot be streamed or the value is invalid
            (answer MAV_RESULT_DENIED / UNSUPPORTED).
        """
        msg_id = int(msg_id)
        if msg_id not in self.supported or not math.isfinite(interval_us):
            return False
        if interval_us == -1:
            self._disable(msg_id)
        elif interval_us == 0:
            if msg_id in self._defaults_s:
                self._set(msg_id, self._defaults_s[msg_id])
            else:
                self._disable(msg_id)
        elif interval_us > 0:
            self._set(msg_id, interval_us * 1e-6)
        else:
            return False
        return True

    def request_data_stream(self, stream_id: int, rate_hz: float, start: bool) -> bool:
        """Apply REQUEST_DATA_STREAM to every message of the group.

        Parameters
        ----------
        stream_id : int
            MAV_DATA_STREAM (0 = all groups).
        rate_hz : float
            New rate; 0 (or ``start`` false) stops the group.
        start : bool
            False stops the group.

        Returns
        -------
        bool
            False for an unknown group.
        """
        if stream_id == mavlink.MAV_DATA_STREAM_ALL:
            groups = list(DATA_STREAM_GROUPS.values())
        elif stream_id in DATA_STREAM_GROUPS:
            groups = [DATA_STREAM_GROUPS[stream_id]]
        else:
            return False
        for group in groups:
            for msg_id in group:
                if msg_id not in self.supported:
                    continue
                if start and math.isfinite(rate_hz) and rate_hz > 0:
                    self._set(msg_id, 1.0 / rate_hz)
                else:
                    self._disable(msg_id)
        return True

    def interval_of(self, msg_id: int) -> int:
        """MESSAGE_INTERVAL.interval_us: -1 disabled, 0 not available, else µs."""
        if msg_id not in self.supported:
            return 0
        interval_s = self._interval_s.get(msg_id)
        if interval_s is None:
            return -1
        return round(interval_s * 1e6)

    def intervals_s(self) -> dict[int, float]:
        """Current table of enabled streams (message id -> seconds)."""
        return dict(self._interval_s)

    def _set(self, msg_id: int, interval_s: float) -> None:
        interval_s = max(interval_s, self.min_interval_s)
        self._interval_s[msg_id] = interval_s
        self._earliest_s = -math.inf
        last_s = self._last_s.get(msg_id)
        next_s = self._next_s.get(msg_id)
        if last_s is not None and next_s is not None:
            self._next_s[msg_id] = min(next_s, last_s + interval_s)

    def _disable(self, msg_id: int) -> None:
        self._interval_s.pop(msg_id, None)
        self._next_s.pop(msg_id, None)
        self._earliest_s = -math.inf
