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
        # the streams' state in groups: streams with the same interval, next deadline and last
        # send are due together (a default rate's streams always are), so a period checks
        # each group once; a group is [next_s, last_s, interval_s, bit] (-inf: due at once)
        self._groups: list[list] = []
        self._group_of: dict[int, list] = {}
        self._ids_of_mask: dict[int, tuple[int, ...]] = {}  # due groups' bits -> ids, table order
        self._earliest_s = -math.inf  # no stream is due before this (any change resets it)
        self.reset()

    def reset(self) -> None:
        """Back to the default rates (everything due at the next call)."""
        self._interval_s = {m: i for m, i in self._defaults_s.items() if m in self.supported}
        self._regroup({})

    def _state(self, msg_id: int) -> tuple[float, float | None]:
        """A stream's next deadline (-inf: due at the next call) and last send (None: not
        since it was enabled)."""
        g = self._group_of.get(msg_id)
        return (-math.inf, None) if g is None else (g[0], g[1])

    def _regroup(self, states: dict[int, tuple[float, float | None]]) -> None:
        """Group the enabled streams by their state (``states``: next deadline and last
        send of each; absent: due at once)."""
        keys: dict[tuple, list] = {}
        self._group_of = {}
        for msg_id, interval_s in self._interval_s.items():
            next_s, last_s = states.get(msg_id, (-math.inf, None))
            key = (interval_s, next_s, None if next_s == -math.inf else last_s)
            group = keys.get(key)
            if group is None:
                group = keys[key] = [next_s, key[2], interval_s, 1 << len(keys)]
            self._group_of[msg_id] = group
        self._groups = list(keys.values())
        self._ids_of_mask = {}
        self._earliest_s = -math.inf

    def _changed(self) -> dict[int, tuple[float, float | None]]:
        """Every stream's state, to regroup after a change."""
        return {m: (g[0], g[1]) for m, g in self._group_of.items()}

    def due(self, now_s: float) -> list[int]:
        """Message ids to send at ``now_s``, in table order.

        A stream keeps its phase (the next send is one interval after the
        previous deadline); a stream that fell more than an interval behind
        restarts from ``now_s`` instead of bursting.
        """
        return list(self.due_ids(now_s))

    def due_ids(self, now_s: float) -> tuple[int, ...]:
        """:meth:`due` as a tuple shared by every period with the same streams due (the
        loop's path: not to be changed)."""
        if now_s < self._earliest_s:
            return ()  # nothing due yet (most control periods between the 25 Hz streams)
        earliest = math.inf
        mask = 0
        for g in self._groups:
            next_s = g[0]
            if now_s < next_s:
                if next_s < earliest:
                    earliest = next_s
                continue
            mask |= g[3]
            g[1] = now_s
            next_s += g[2]
            next_s = next_s if next_s > now_s else now_s + g[2]
            g[0] = next_s
            if next_s < earliest:
                earliest = next_s
        self._earliest_s = earliest
        ids = self._ids_of_mask.get(mask)
        if ids is None:
            ids = self._ids_of_mask[mask] = tuple(
                m for m, g in self._group_of.items() if g[3] & mask)
        return ids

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
        states = self._changed()
        next_s, last_s = self._state(msg_id)
        self._interval_s[msg_id] = interval_s
        if last_s is not None and next_s != -math.inf:
            states[msg_id] = (min(next_s, last_s + interval_s), last_s)
        self._regroup(states)

    def _disable(self, msg_id: int) -> None:
        self._interval_s.pop(msg_id, None)
        states = self._changed()
        states.pop(msg_id, None)
        self._regroup(states)
