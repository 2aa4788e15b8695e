"""A synthetic fleet's telemetry for the live view (:func:`feed`), as a ground station
receives it (:func:`wire`), folded into states and logged (:func:`log_all`)."""

from __future__ import annotations

import functools
import inspect
import math

from amgcs.telemetry import Fleet
from amsim.geo import Home
from amsim.mavlink.dialect import mavlink, roundtrip

LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0
HOME = Home(LAT0, LON0, ALT0)
AUTO = (4 << 16) | (4 << 24)
DRIVE = 16 << 16
#: The message types the vehicle streams (DESIGN §3), as the synthetic feed sends them.
STREAMED = ("ATTITUDE", "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "GPS_RAW_INT",
            "LOCAL_POSITION_NED", "VFR_HUD", "SERVO_OUTPUT_RAW", "SCALED_IMU", "SCALED_PRESSURE",
            "SYS_STATUS", "BATTERY_STATUS", "EXTENDED_SYS_STATE", "MISSION_CURRENT", "SYSTEM_TIME",
            "CURRENT_MODE", "HEARTBEAT", "HOME_POSITION")


def lla(n: float, e: float, d: float) -> tuple[float, float, float]:
    return HOME.lla_from_ned(n, e, d)


def feed(sysid: int, seconds: float, rate_hz: float = 50.0, t0_ms: int = 1000,
         skip: tuple[str, ...] = ()) -> list[dict]:
    """A synthetic telemetry stream: every streamed type at ``rate_hz``.

    The vehicle drives (ground) for the first third, flies for the second, sails for the
    last, moving on a circle of 5 m; ``time_boot_ms`` runs from ``t0_ms``.
    """
    out: list[dict] = []
    n = int(seconds * rate_hz)
    for k in range(n):
        t_ms = t0_ms + round(k * 1000 / rate_hz)
        s = k / rate_hz
        mav_type = 10 if s < seconds / 3 else (2 if s < 2 * seconds / 3 else 11)
        north, east = 5 * math.sin(s / 5), 5 - 5 * math.cos(s / 5)
        down = -3.0 if mav_type == 2 else 0.0
        lat, lon, alt = lla(north, east, down)
        b = {"_sysid": sysid}
        msgs = {
            "HEARTBEAT": {"type": mav_type, "autopilot": 0, "base_mode": 129 if s > 1 else 1,
                          "custom_mode": AUTO if s > 1 else DRIVE, "system_status": 4,
                          "mavlink_version": 3},
            "ATTITUDE": {"time_boot_ms": t_ms, "roll": 0.1, "pitch": -0.05, "yaw": (s / 5) % math.pi,
                         "rollspeed": 0.01, "pitchspeed": 0.02, "yawspeed": 0.2},
            "ATTITUDE_QUATERNION": {"time_boot_ms": t_ms, "q1": 1.0, "q2": 0.0, "q3": 0.0, "q4": 0.0,
                                    "rollspeed": 0.0, "pitchspeed": 0.0, "yawspeed": 0.0,
                                    "repr_offset_q": [0.0] * 4},
            "GLOBAL_POSITION_INT": {"time_boot_ms": t_ms, "lat": round(lat * 1e7), "lon": round(lon * 1e7),
                                    "alt": round(alt * 1000), "relative_alt": round(-down * 1000),
                                    "vx": 100, "vy": -20, "vz": 0, "hdg": 9000},
            "GPS_RAW_INT": {"time_usec": t_ms * 1000, "fix_type": 3, "lat": round(lat * 1e7),
                            "lon": round(lon * 1e7), "alt": round(alt * 1000), "eph": 120, "epv": 180,
                            "vel": 100, "cog": 0, "satellites_visible": 10},
            "LOCAL_POSITION_NED": {"time_boot_ms": t_ms, "x": north, "y": east, "z": down, "vx": 1.0,
                                   "vy": -0.2, "vz": 0.0},
            "VFR_HUD": {"airspeed": 1.0, "groundspeed": 1.02, "heading": 90, "throttle": 50, "alt": alt,
                        "climb": 0.0},
            "SERVO_OUTPUT_RAW": {"time_usec": t_ms * 1000, "port": 0,
                                 **{f"servo{i}_raw": 1000 + 100 * i for i in range(1, 9)}},
            "SCALED_IMU": {"time_boot_ms": t_ms, "xacc": 0, "yacc": 0, "zacc": -1000, "xgyro": 0,
                           "ygyro": 0, "zgyro": 0, "xmag": 210, "ymag": 0, "zmag": 430},
            "SCALED_PRESSURE": {"time_boot_ms": t_ms, "press_abs": 955.0, "press_diff": 0.0,
                                "temperature": 2000},
            "SYS_STATUS": {"voltage_battery": 12000, "current_battery": 500, "battery_remaining": 90},
            "BATTERY_STATUS": {"id": 0, "voltages": [4000, 4000, 4100] + [65535] * 7, "current_battery": 550,
                               "battery_remaining": 80, "voltages_ext": [0, 0, 0, 0]},
            "EXTENDED_SYS_STATE": {"vtol_state": 0, "landed_state": 2},
            "MISSION_CURRENT": {"seq": min(int(s // 5), 2), "total": 3, "mission_state": 3,
                                "mission_mode": 1},
            "SYSTEM_TIME": {"time_unix_usec": 0, "time_boot_ms": t_ms},
            "CURRENT_MODE": {"standard_mode": 3, "custom_mode": AUTO, "intended_custom_mode": AUTO},
            "HOME_POSITION": {"latitude": round(LAT0 * 1e7), "longitude": round(LON0 * 1e7),
                              "altitude": round(ALT0 * 1000), "x": 0.0, "y": 0.0, "z": 0.0,
                              "q": [1.0, 0, 0, 0], "approach_x": 0.0, "approach_y": 0.0, "approach_z": 0.0},
        }
        for kind in STREAMED:
            if kind not in skip:
                out.append({**b, "mavpackettype": kind, **msgs[kind]})
    return out


@functools.cache
def _required(kind: str) -> tuple[type, tuple[str, ...]]:
    cls = getattr(mavlink, f"MAVLink_{kind.lower()}_message")
    params = inspect.signature(cls.__init__).parameters.values()
    return cls, tuple(p.name for p in params if p.default is inspect.Parameter.empty and p.name != "self")


def wire(m: dict):
    """The feed's message as a ground station receives it (fields it leaves out are 0)."""
    cls, required = _required(m["mavpackettype"])
    fields = {k: v.encode() if isinstance(v, str) else v for k, v in m.items()
              if k not in ("mavpackettype", "_sysid")}
    for name in required:
        fields.setdefault(name, 0)
    return roundtrip(cls(**fields), m["_sysid"], 1)


class FeedClock:
    """A wall clock for the view that moves as the feed is played at real time: each message
    takes its share of a period of :func:`feed` (every streamed type at 50 Hz), so the view's
    wall-timed flushes do not depend on how fast this machine runs the test."""

    def __init__(self, rate_hz: float = 50.0) -> None:
        self.now_s = 0.0
        self.step_s = 1.0 / (rate_hz * len(STREAMED))

    def __call__(self) -> float:
        return self.now_s

    def saw(self, m) -> None:
        self.now_s += self.step_s


def log_all(viewer, messages, fleet: Fleet | None = None, clock: FeedClock | None = None) -> Fleet:
    """Each message into its sender's state, and the state into the view (as amgcs does);
    ``clock``, the view's wall clock, follows the feed."""
    fleet = Fleet() if fleet is None else fleet
    for m in messages:
        if clock is not None:
            clock.saw(m)
        msg = wire(m) if isinstance(m, dict) else m
        state = fleet.feed(msg)
        if state is not None:
            viewer.log_state(state, msg.get_type())
    return fleet
