"""The live Rerun view of ``amgcs watch --rerun``: telemetry in, a Rerun recording out.

:func:`open_viewer` opens the sinks chosen by :class:`ViewerOptions` -- the native viewer
(``spawn``), Rerun's web viewer served on 127.0.0.1 (``web``), an ``.rrd`` file
(``save_path``), a running viewer or server (``connect_url``) -- and returns a
:class:`LiveViewer`. The ground station feeds it every decoded message
(:meth:`LiveViewer.log_message`, a pymavlink ``msg.to_dict()`` plus ``"_sysid"``), the
uploaded mission (:meth:`LiveViewer.log_mission`) and the world (:meth:`LiveViewer.log_world`).
No pymavlink import here: messages are plain dicts.

Entity tree (one vehicle per MAVLink system id, prefix ``world/vehicles/<sysid>``; see
:mod:`amsim.viz_blueprint` and ``docs/viewer.md``)::

    world                                 ViewCoordinates FRD (NED), static
    world/water/<name>                    Mesh3D (filled), static
    world/water/<name>/outline            LineStrips3D, static
    world/vehicles/<id>/body              Transform3D over time (+ static body geometry below)
    world/vehicles/<id>/trail/<block>     LineStrips3D over time, one block per 30 s, by environment
    world/vehicles/<id>/home              Points3D, static (from HOME_POSITION)
    world/vehicles/<id>/mission/waypoints Points3D, static
    world/vehicles/<id>/mission/path      LineStrips3D, static (the planned path)
    world/vehicles/<id>/mission/current   Points3D over time (MISSION_CURRENT)
    plots/vehicles/<id>/<group>           Scalars over time, one instance per signal (LIVE_SERIES)
    log/vehicles/<id>                     TextLog over time

The 3D frame is NED (m) from the first HOME_POSITION received, or the first
GLOBAL_POSITION_INT when that comes before any home. Time is the ``sim_time`` timeline
(:data:`amsim.viz_blueprint.TIMELINE`): the vehicle's ``time_boot_ms``, as a duration.
Messages without ``time_boot_ms`` take the vehicle's latest time; those that arrive before
any time are held until the first one.

Throughput: samples are buffered per entity and sent with ``send_columns`` once
:data:`FLUSH_S` of vehicle time (or :data:`FLUSH_WALL_S` of wall time) has passed, and on
:meth:`LiveViewer.flush` / :meth:`LiveViewer.close`. The trail keeps one point per
:data:`TRAIL_DT_S` and is cut into blocks of :data:`amsim.viz_blueprint.TRAIL_BLOCK_S`, so
its cost stays linear in the length of the mission.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from amgcs import missions as mf
from amsim import viz_blueprint as vb
from amsim.geo import Home
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import LAT_LON_FRAMES, MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params

__all__ = [
    "APPLICATION_ID",
    "FLUSH_S",
    "MESSAGE_TYPES",
    "PLOT_WINDOW_S",
    "LiveViewer",
    "MissionGeometry",
    "ViewerError",
    "ViewerOptions",
    "has_display",
    "mission_geometry",
    "normalize_connect_url",
    "open_viewer",
    "triangulate_polygon",
    "vehicle_prefix",
]

APPLICATION_ID = "amgcs_live"
#: Buffered samples go out after this much vehicle time ...
FLUSH_S = 0.5
#: ... or this much wall time, whichever comes first.
FLUSH_WALL_S = 0.5
#: The trail keeps one point per this much vehicle time (and one at every environment change).
TRAIL_DT_S = 0.1
_TRAIL_DT_MS = round(TRAIL_DT_S * 1000)
#: A position source (GLOBAL_POSITION_INT, ATTITUDE, BATTERY_STATUS) counts as present for this long.
SOURCE_TIMEOUT_S = 2.0
#: The time-series panels show this much vehicle time before the cursor (the whole
#: history stays in the recording; widen it in the viewer's panel settings).
PLOT_WINDOW_S = 120.0
#: The message types the view uses (the others are ignored). Of these, ATTITUDE,
#: ATTITUDE_QUATERNION, GLOBAL_POSITION_INT and LOCAL_POSITION_NED carry ``time_boot_ms``.
MESSAGE_TYPES = ("ATTITUDE", "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED",
                 "VFR_HUD", "SERVO_OUTPUT_RAW", "SYS_STATUS", "BATTERY_STATUS", "HEARTBEAT",
                 "HOME_POSITION", "STATUSTEXT", "MISSION_ITEM_REACHED", "MISSION_CURRENT")
#: Messages held per vehicle before its first ``time_boot_ms``.
EARLY_LIMIT = 200

_ENV_OF_TYPE = {2: "air", 10: "ground", 11: "water"}
_MAV_AUTOPILOT_INVALID = 8
_ARMED = 128
_WATER_FILL = (30, 120, 220, 90)
_WATER_LINE = (20, 90, 200)
_HOME_COLOR = (40, 200, 80)
# sizes in UI points (Rerun reads a negative radius so): they stay visible at any zoom,
# from a 1 m hop to a lake 200 m across
_TRAIL_R, _PATH_R, _WAYPOINT_R, _HOME_R, _CURRENT_R = -2.5, -1.5, -5.0, -7.0, -8.0
_LEVELS = {0: "CRITICAL", 1: "CRITICAL", 2: "CRITICAL", 3: "ERROR", 4: "WARN", 5: "INFO",
           6: "INFO", 7: "DEBUG"}


class ViewerError(RuntimeError):
    """The viewer could not be opened (port in use, bad URL, no display, ...); one line."""


@dataclass(frozen=True)
class ViewerOptions:
    """Where the live view goes; any combination. None of them: the default for the machine.

    Attributes
    ----------
    spawn
        Start (or reuse) the native Rerun viewer on ``grpc_port`` (needs a display).
    web
        Serve Rerun's web viewer on ``http://127.0.0.1:<web_port>`` with a gRPC server on
        ``127.0.0.1:<grpc_port>``; :attr:`LiveViewer.url` opens the recording.
    save_path
        Also write an ``.rrd`` file (complete after :meth:`LiveViewer.close`).
    connect_url
        Stream to a running viewer or server: ``rerun+http://HOST:PORT/proxy`` (also
        ``rerun://``, ``rerun+https://``, ``HOST:PORT`` or a bare port).
    web_port, grpc_port
        Ports for ``web`` / ``spawn``; 0 picks free ones, None the defaults (9090, 9876).
        With both ``spawn`` and ``web`` the native viewer gets a free port.
    server_memory_limit
        How much the web viewer's gRPC server buffers for viewers that connect late.
    """

    spawn: bool = False
    web: bool = False
    save_path: str | os.PathLike[str] | None = None
    connect_url: str | None = None
    web_port: int | None = 9090
    grpc_port: int | None = 9876
    server_memory_limit: str = "1GiB"


def has_display() -> bool:
    """Whether a native viewer window can open here (macOS, Windows, or X11/Wayland set)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def vehicle_prefix(sysid: int) -> str:
    """The entity prefix of MAVLink system ``sysid``: ``world/vehicles/<sysid>``."""
    return f"{vb.WORLD}/vehicles/{int(sysid)}"


# --------------------------------------------------------------------------- geometry


class _Frame:
    """The local NED frame (m) of the view, tangent at ``origin`` (linearised once)."""

    def __init__(self, origin: Home) -> None:
        self.origin = origin
        n1 = origin.ned_from_lla(origin.lat_deg + 0.01, origin.lon_deg, origin.alt_m)[0]
        e1 = origin.ned_from_lla(origin.lat_deg, origin.lon_deg + 0.01, origin.alt_m)[1]
        self.m_per_deg_lat = n1 / 0.01
        self.m_per_deg_lon = e1 / 0.01

    def ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        o = self.origin
        return ((lat_deg - o.lat_deg) * self.m_per_deg_lat, (lon_deg - o.lon_deg) * self.m_per_deg_lon,
                o.alt_m - alt_m)

    def ne_array(self, lat_lon_deg: np.ndarray) -> np.ndarray:
        ll = np.asarray(lat_lon_deg, dtype=float).reshape(-1, 2)
        return np.column_stack([(ll[:, 0] - self.origin.lat_deg) * self.m_per_deg_lat,
                                (ll[:, 1] - self.origin.lon_deg) * self.m_per_deg_lon])


def triangulate_polygon(ring: np.ndarray) -> np.ndarray:
    """Triangles of a simple polygon by ear clipping.

    Parameters
    ----------
    ring
        ``(k, 2)`` vertices in order (either winding); a closing vertex equal to the
        first is ignored.

    Returns
    -------
    numpy.ndarray
        ``(k - 2, 3)`` vertex indices into ``ring`` (fewer for a degenerate ring).
    """
    pts = np.asarray(ring, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n > 1 and np.allclose(pts[0], pts[-1]):
        n -= 1
    if n < 3:
        return np.zeros((0, 3), dtype=np.uint32)
    p = pts[:n]
    area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    idx = list(range(n)) if area > 0 else list(range(n - 1, -1, -1))
    tris: list[tuple[int, int, int]] = []
    eps = 1e-12 * max(1.0, float(np.ptp(p, axis=0).max()) ** 2)
    while len(idx) > 3:
        m = len(idx)
        for k in range(m):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % m]
            a, b, c = p[i0], p[i1], p[i2]
            cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
            if cross <= eps:
                continue  # reflex or flat corner
            others = np.array([j for j in idx if j not in (i0, i1, i2)], dtype=int)
            if len(others):
                q = p[others]
                d1 = (b[0] - a[0]) * (q[:, 1] - a[1]) - (b[1] - a[1]) * (q[:, 0] - a[0])
                d2 = (c[0] - b[0]) * (q[:, 1] - b[1]) - (c[1] - b[1]) * (q[:, 0] - b[0])
                d3 = (a[0] - c[0]) * (q[:, 1] - c[1]) - (a[1] - c[1]) * (q[:, 0] - c[0])
                if np.any((d1 >= -eps) & (d2 >= -eps) & (d3 >= -eps)):
                    continue  # another vertex inside this ear
            tris.append((i0, i1, i2))
            del idx[k]
            break
        else:
            break  # no ear: self-intersecting or degenerate; keep what we have
    if len(idx) == 3:
        tris.append((idx[0], idx[1], idx[2]))
    return np.array(tris, dtype=np.uint32).reshape(-1, 3)


@dataclass(frozen=True)
class MissionGeometry:
    """A mission drawn in the view's NED frame: positioned items and the planned path."""

    seqs: tuple[int, ...]
    points: np.ndarray  # (k, 3) NED of the items with a place
    labels: tuple[str, ...]
    path: np.ndarray  # (m, 3) the planned path, from home


def mission_geometry(plan: mf.MissionPlan, frame_origin: Home,
                     home_lla: tuple[float, float, float] | None = None) -> MissionGeometry:
    """Where the items of ``plan`` are, and the path the vehicle is planned to take.

    Items with a position (global frames, lat/lon set) are placed at it; ``NAV_TAKEOFF``
    without one climbs above the previous point; ``NAV_LAND`` without one descends to
    home's level below it; ``NAV_RETURN_TO_LAUNCH`` goes back to home and down. Relative
    altitudes (every frame but GLOBAL and GLOBAL_INT, which are AMSL) are above
    ``home_lla`` (else the plan's planned home, else the origin).

    Parameters
    ----------
    plan
        The mission.
    frame_origin
        The origin of the NED frame.
    home_lla
        The vehicle's home (lat deg, lon deg, alt m AMSL), if known.

    Returns
    -------
    MissionGeometry
    """
    frame = _Frame(frame_origin)
    home = home_lla or plan.planned_home or (frame_origin.lat_deg, frame_origin.lon_deg,
                                             frame_origin.alt_m)
    base_alt = float(home[2])
    home_ned = np.array(frame.ned(*home))
    prev = home_ned.copy()
    seqs: list[int] = []
    points: list[np.ndarray] = []
    labels: list[str] = []
    path: list[np.ndarray] = [home_ned]
    amsl = {mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT}

    def down_of(item: MissionItem, fallback: float) -> float:
        # GLOBAL frames are AMSL; the others (relative, terrain, MISSION) above home
        if not math.isfinite(item.z):
            return fallback
        alt = item.z if item.frame in amsl else item.z + base_alt
        return frame.origin.alt_m - alt

    for seq, item in enumerate(plan.items):
        placed = item.frame in LAT_LON_FRAMES and (item.x, item.y) != (0, 0)
        c = item.command
        if placed:
            n, e, _ = frame.ned(item.lat_deg, item.lon_deg, base_alt)
            d = down_of(item, prev[2])
            if c == mavlink.MAV_CMD_NAV_LAND:
                d = frame.origin.alt_m - base_alt
            pt = np.array([n, e, d])
        elif c == mavlink.MAV_CMD_NAV_TAKEOFF:
            pt = np.array([prev[0], prev[1], down_of(item, prev[2])])
        elif c == mavlink.MAV_CMD_NAV_LAND:
            pt = np.array([prev[0], prev[1], frame.origin.alt_m - base_alt])
        elif c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            path.append(np.array([home_ned[0], home_ned[1], prev[2]]))
            pt = home_ned.copy()
        else:
            continue
        seqs.append(seq)
        points.append(pt)
        labels.append(f"{seq} {mf.item_label(item)}")
        path.append(pt)
        prev = pt
    return MissionGeometry(tuple(seqs), np.array(points, dtype=float).reshape(-1, 3), tuple(labels),
                           np.array(path, dtype=float).reshape(-1, 3))


def _quat_xyzw(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    cf, sf = math.cos(phi / 2), math.sin(phi / 2)
    ct, st = math.cos(theta / 2), math.sin(theta / 2)
    cp, sp = math.cos(psi / 2), math.sin(psi / 2)
    return (sf * ct * cp - cf * st * sp, cf * st * cp + sf * ct * sp,
            cf * ct * sp - sf * st * cp, cf * ct * cp + sf * st * sp)


def _euler(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return phi, theta, psi


def _times(ms: list[int]) -> rr.TimeColumn:
    """The ``sim_time`` column of times in ms (exact: no float seconds on the way)."""
    return rr.TimeColumn(vb.TIMELINE, duration=np.asarray(ms, dtype=np.int64).astype("timedelta64[ms]"))


def _text(value: Any) -> str:
    if isinstance(value, bytes | bytearray):
        value = value.decode("utf-8", errors="replace")
    return str(value).split("\x00", 1)[0].strip()


# --------------------------------------------------------------------------- vehicles


@dataclass
class _Vehicle:
    """What the view keeps about one system id: buffers, and the state that events compare."""

    sysid: int
    index: int
    entities: vb.VehicleEntities
    series: dict[str, tuple[list[int], list[tuple[float, ...]]]]
    paths: dict[str, str]
    t: float | None = None  # the latest time_boot_ms, s
    t_ms: int = 0  # ... and in ms: buffers hold ms, so the timeline is exact
    early: list[Mapping[str, Any]] = field(default_factory=list)
    flushed_t: float = 0.0
    flushed_wall: float = 0.0
    # pose
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    have_pos: bool = False
    body_t: list[int] = field(default_factory=list)
    body_pos: list[tuple[float, float, float]] = field(default_factory=list)
    body_quat: list[tuple[float, float, float, float]] = field(default_factory=list)
    last_gpi_t: float = -math.inf
    last_att_t: float = -math.inf
    last_batt_t: float = -math.inf
    # trail
    block: int = 0
    block_start: float | None = None
    trail_pts: list[tuple[float, float, float]] = field(default_factory=list)
    trail_env: list[str] = field(default_factory=list)
    trail_last_ms: int = 0
    trail_dirty: bool = False
    # events
    env: str | None = None
    mode: str | None = None
    armed: bool | None = None
    home: tuple[float, float, float] | None = None
    home_local: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mission_seq: int | None = None
    plan: mf.MissionPlan | None = None
    geometry: MissionGeometry | None = None
    log_t: list[int] = field(default_factory=list)
    log_text: list[str] = field(default_factory=list)
    log_level: list[str] = field(default_factory=list)
    messages: int = 0

    def add(self, group: str, *values: float) -> None:
        """One sample of every signal of ``group`` (in :data:`LIVE_SERIES` order), now."""
        ts, vs = self.series[group]
        ts.append(self.t_ms)
        vs.append(values)

    def say(self, t: float, text: str, level: str = "INFO") -> None:
        self.log_t.append(self.t_ms)
        self.log_text.append(text)
        self.log_level.append(level)


class LiveViewer:
    """Telemetry of any number of vehicles into one Rerun recording (see the module notes).

    Build it with :func:`open_viewer`; tests may pass their own ``rec``.

    Parameters
    ----------
    rec
        The recording stream, its sinks set.
    url
        The web viewer URL, if one is served.
    params
        Body dimensions for the drawn vehicles.
    on_close
        Called after the recording is flushed and disconnected (stops a web server).
    """

    def __init__(self, rec: rr.RecordingStream, url: str | None = None, params: Params | None = None,
                 on_close: Callable[[], None] | None = None) -> None:
        self._rec = rec
        self.url = url
        self._params = params or Params()
        self._on_close = on_close
        self._vehicles: dict[int, _Vehicle] = {}
        self._frame: _Frame | None = None
        self._world: Any = None
        self._world_logged = False
        self._closed = False
        #: Messages skipped because a field was missing or malformed.
        self.dropped = 0
        self._wall = time.monotonic
        self._handlers: dict[str, Callable[[_Vehicle, Mapping[str, Any], float], None]] = {
            "ATTITUDE": self._attitude,
            "ATTITUDE_QUATERNION": self._attitude_quaternion,
            "GLOBAL_POSITION_INT": self._global_position,
            "LOCAL_POSITION_NED": self._local_position,
            "VFR_HUD": self._vfr_hud,
            "SERVO_OUTPUT_RAW": self._servo_output,
            "SYS_STATUS": self._sys_status,
            "BATTERY_STATUS": self._battery_status,
            "HEARTBEAT": self._heartbeat,
            "HOME_POSITION": self._home_position,
            "STATUSTEXT": self._statustext,
            "MISSION_ITEM_REACHED": self._item_reached,
            "MISSION_CURRENT": self._mission_current,
        }
        assert set(self._handlers) == set(MESSAGE_TYPES)
        atexit.register(self.close)  # an .rrd complete, a web server stopped, even without close()
        rec.set_log_tick_enabled(False)
        rec.set_log_time_enabled(False)
        vb.log_world(rec)

    # ------------------------------------------------------------------ public
    @property
    def recording(self) -> rr.RecordingStream:
        """The underlying stream."""
        return self._rec

    @property
    def sysids(self) -> list[int]:
        """The system ids seen so far, in order of appearance."""
        return list(self._vehicles)

    def log_message(self, msg: Mapping[str, Any]) -> None:
        """Log one message: a pymavlink ``msg.to_dict()`` with ``"_sysid"`` added.

        Types the view does not use are ignored, as are messages from a GCS (a HEARTBEAT
        whose type is not a vehicle's). Cheap: samples are buffered and sent in columns.
        """
        handler = self._handlers.get(msg.get("mavpackettype"))
        if handler is None or self._closed:
            return
        sysid = int(msg.get("_sysid", 1))
        v = self._vehicles.get(sysid)
        if v is None:
            if msg["mavpackettype"] == "HEARTBEAT" and msg.get("type") not in _ENV_OF_TYPE:
                return  # a GCS or other non-vehicle system: no entity tree for it
            v = self._add_vehicle(sysid)
        t_ms = msg.get("time_boot_ms")
        if t_ms is not None:
            if not isinstance(t_ms, int) or t_ms < 0:
                self.dropped += 1
                return
            t = t_ms / 1000.0
            first = v.t is None
            v.t = t
            v.t_ms = t_ms
            if first:
                v.flushed_t = t
                v.flushed_wall = self._wall()
                early, v.early = v.early, []
                for m in early:
                    self._handle(self._handlers[m["mavpackettype"]], v, m, t)
        elif v.t is None:
            if len(v.early) < EARLY_LIMIT:
                v.early.append(msg)
            return
        else:
            t = v.t
        v.messages += 1
        if not self._handle(handler, v, msg, t):
            return
        if abs(t - v.flushed_t) >= FLUSH_S or self._wall() - v.flushed_wall >= FLUSH_WALL_S:
            self._flush_vehicle(v)

    def _handle(self, handler: Callable[[_Vehicle, Mapping[str, Any], float], None], v: _Vehicle,
                msg: Mapping[str, Any], t: float) -> bool:
        try:
            handler(v, msg, t)
        except (KeyError, TypeError, ValueError, OverflowError):
            self.dropped += 1  # a message without the fields it should have: skipped
            return False
        return True

    def log_mission(self, sysid: int, plan: mf.MissionPlan) -> None:
        """Draw ``plan`` as vehicle ``sysid``'s mission: waypoints and planned path (static).

        Before the view's frame is known (no position or home yet) the mission is kept and
        drawn as soon as it is; it is drawn again when the vehicle's home changes.
        """
        v = self._vehicles.get(int(sysid)) or self._add_vehicle(int(sysid))
        v.plan = plan
        self._draw_mission(v)

    def log_world(self, world: Any) -> None:
        """Draw the world's water bodies (``World.water_bodies``) at their level (static).

        Each is a filled translucent surface (its outer ring) with the outline of every
        ring. A world without water bodies draws nothing. Drawn once the frame is known.
        """
        self._world = world
        self._world_logged = False
        self._draw_world()

    def flush(self) -> None:
        """Send every buffered sample now."""
        for v in self._vehicles.values():
            self._flush_vehicle(v)
        self._rec.flush(timeout_sec=10.0)

    def close(self) -> None:
        """Flush everything and close the sinks; an ``.rrd`` is complete after this."""
        if self._closed:
            return
        atexit.unregister(self.close)
        try:
            for v in self._vehicles.values():
                self._flush_vehicle(v)
            self._rec.flush(timeout_sec=30.0)
        finally:
            self._closed = True
            self._rec.disconnect()
            if self._on_close is not None:
                self._on_close()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ vehicles
    def _add_vehicle(self, sysid: int) -> _Vehicle:
        prefix = vehicle_prefix(sysid)
        ent = vb.vehicle_entities(prefix)
        series: dict[str, tuple[list[int], list[tuple[float, ...]]]] = {}
        paths: dict[str, str] = {}
        for g in vb.LIVE_SERIES:
            series[g.name] = ([], [])
            paths[g.name] = ent.group(g.name)
        v = _Vehicle(sysid, len(self._vehicles), ent, series, paths)
        self._vehicles[sysid] = v
        color = vb.vehicle_color(v.index)
        vb.log_vehicle_geometry(self._rec, prefix, self._params, color=color)
        vb.log_group_styles(self._rec, prefix, vb.LIVE_SERIES)
        self._rec.log(f"{ent.mission}/current",
                      rr.Points3D.from_fields(colors=[(250, 200, 0)], radii=_CURRENT_R), static=True)
        self._rec.send_blueprint(vb.build_blueprint([vehicle_prefix(s) for s in self._vehicles],
                                                    series=vb.LIVE_SERIES, plot_window_s=PLOT_WINDOW_S))
        return v

    def _set_frame(self, lat: float, lon: float, alt: float) -> None:
        self._frame = _Frame(Home(lat, lon, alt))
        for v in self._vehicles.values():
            if v.home is not None:
                self._draw_home(v)
            self._draw_mission(v)
        self._draw_world()

    # ------------------------------------------------------------------ handlers
    def _pose(self, v: _Vehicle, t: float) -> None:
        v.body_t.append(v.t_ms)
        v.body_pos.append(v.pos)
        v.body_quat.append(v.quat)

    def _position(self, v: _Vehicle, t: float, n: float, e: float, d: float) -> None:
        v.pos = (n, e, d)
        v.have_pos = True
        v.add("position", n, e, d)
        self._pose(v, t)
        env = v.env or "unknown"
        if v.block_start is None:
            v.block_start = t
        elif t - v.block_start >= vb.TRAIL_BLOCK_S or t < v.block_start:
            self._send_trail(v)
            v.block += 1
            v.block_start = t
            v.trail_pts = v.trail_pts[-1:]
            v.trail_env = v.trail_env[-1:]
        dt_ms = v.t_ms - v.trail_last_ms
        if not v.trail_pts or dt_ms >= _TRAIL_DT_MS or dt_ms < 0 or v.trail_env[-1] != env:
            v.trail_pts.append(v.pos)
            v.trail_env.append(env)
            v.trail_last_ms = v.t_ms
            v.trail_dirty = True

    def _global_position(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        lat, lon, alt = m["lat"] / 1e7, m["lon"] / 1e7, m["alt"] / 1000.0
        if self._frame is None:
            self._set_frame(lat, lon, alt)
        assert self._frame is not None
        v.last_gpi_t = t
        n, e, d = self._frame.ned(lat, lon, alt)
        self._position(v, t, n, e, d)
        v.add("altitude", alt, m["relative_alt"] / 1000.0)
        v.add("velocity", m["vx"] / 100.0, m["vy"] / 100.0, m["vz"] / 100.0)

    def _local_position(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        if t - v.last_gpi_t < SOURCE_TIMEOUT_S and t >= v.last_gpi_t:
            return
        off = (0.0, 0.0, 0.0)
        if v.home is not None and self._frame is not None:
            hn, he, hd = self._frame.ned(*v.home)
            off = (hn - v.home_local[0], he - v.home_local[1], hd - v.home_local[2])
        self._position(v, t, off[0] + m["x"], off[1] + m["y"], off[2] + m["z"])
        v.add("velocity", m["vx"], m["vy"], m["vz"])

    def _euler_sample(self, v: _Vehicle, t: float, phi: float, theta: float, psi: float,
                      p: float, q: float, r: float) -> None:
        v.add("attitude", phi, theta, psi)
        v.add("rates", p, q, r)
        if v.have_pos:
            self._pose(v, t)

    def _attitude(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        v.last_att_t = t
        phi, theta, psi = m["roll"], m["pitch"], m["yaw"]
        v.quat = _quat_xyzw(phi, theta, psi)
        self._euler_sample(v, t, phi, theta, psi, m["rollspeed"], m["pitchspeed"], m["yawspeed"])

    def _attitude_quaternion(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        if t - v.last_att_t < SOURCE_TIMEOUT_S and t >= v.last_att_t:
            return
        w, x, y, z = m["q1"], m["q2"], m["q3"], m["q4"]
        norm = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
        w, x, y, z = w / norm, x / norm, y / norm, z / norm
        v.quat = (x, y, z, w)
        self._euler_sample(v, t, *_euler(w, x, y, z), m["rollspeed"], m["pitchspeed"], m["yawspeed"])

    def _vfr_hud(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        v.add("speed", m["groundspeed"], m["airspeed"], m["climb"])

    _ACTUATORS = tuple((f"servo{i + 1}_raw", i in (4, 5)) for i in range(8))

    def _servo_output(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        if m.get("port", 0) != 0:
            return
        values = []
        for fld, reversible in self._ACTUATORS:
            pwm = m.get(fld, 0)
            if pwm in (0, 65535):
                values.append(math.nan)  # channel unused: a gap
            else:
                values.append((pwm - 1500) / 500.0 if reversible else (pwm - 1000) / 1000.0)
        v.add("actuators", *values)

    def _battery(self, v: _Vehicle, t: float, volts: float | None, amps: float | None,
                 pct: float | None) -> None:
        nan = math.nan  # unknown values: gaps
        v.add("battery", nan if volts is None else volts, nan if amps is None else amps,
              nan if pct is None else pct)

    def _sys_status(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        if t - v.last_batt_t < SOURCE_TIMEOUT_S and t >= v.last_batt_t:
            return
        mv, ca, pct = m["voltage_battery"], m["current_battery"], m["battery_remaining"]
        self._battery(v, t, mv / 1000.0 if mv != 65535 else None, ca / 100.0 if ca >= 0 else None,
                      float(pct) if pct >= 0 else None)

    def _battery_status(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        if m.get("id", 0) != 0:
            return
        v.last_batt_t = t
        cells = [c for c in m.get("voltages", ()) if c != 65535]
        cells += [c for c in m.get("voltages_ext", ()) or () if c not in (0, 65535)]
        ca, pct = m["current_battery"], m["battery_remaining"]
        self._battery(v, t, sum(cells) / 1000.0 if cells else None, ca / 100.0 if ca >= 0 else None,
                      float(pct) if pct >= 0 else None)

    def _heartbeat(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        env = _ENV_OF_TYPE.get(m.get("type"))
        if env is None or m.get("autopilot") == _MAV_AUTOPILOT_INVALID:
            return
        if env != v.env:
            v.say(t, f"environment {env}" if v.env is None else f"environment {v.env} → {env}")
            if v.env is None:  # the trail so far was drawn before any HEARTBEAT: give it this one
                v.trail_env = [env] * len(v.trail_env)
            v.env = env
        mode = Mode.from_custom_mode(int(m.get("custom_mode", 0)))
        name = mode.name if mode is not None else f"custom_mode {m.get('custom_mode', 0)}"
        if name != v.mode:
            v.say(t, f"mode {name}" if v.mode is None else f"mode {v.mode} → {name}")
            v.mode = name
        armed = bool(int(m.get("base_mode", 0)) & _ARMED)
        if armed != v.armed:
            if v.armed is not None or armed:
                v.say(t, "armed" if armed else "disarmed")
            v.armed = armed

    def _home_position(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        home = (m["latitude"] / 1e7, m["longitude"] / 1e7, m["altitude"] / 1000.0)
        v.home_local = (float(m.get("x", 0.0)), float(m.get("y", 0.0)), float(m.get("z", 0.0)))
        if v.home is not None and all(abs(a - b) < 1e-7 for a, b in zip(home[:2], v.home[:2],
                                                                      strict=True)) \
                and abs(home[2] - v.home[2]) < 0.01:
            return
        if v.home is not None:
            v.say(t, f"home moved to {home[0]:.7f}, {home[1]:.7f}, {home[2]:.1f} m")
        v.home = home
        if self._frame is None:
            self._set_frame(*home)
        else:
            self._draw_home(v)
            self._draw_mission(v)

    def _statustext(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        v.say(t, _text(m.get("text", "")), _LEVELS.get(int(m.get("severity", 6)), "INFO"))

    def _item_reached(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        seq = int(m["seq"])
        text = f"reached mission item {seq}"
        if v.plan is not None and 0 <= seq < len(v.plan.items):
            text += f": {mf.describe_item(v.plan.items[seq])}"
        v.say(t, text)

    def _mission_current(self, v: _Vehicle, m: Mapping[str, Any], t: float) -> None:
        seq = int(m["seq"])
        if seq == v.mission_seq:
            return
        v.mission_seq = seq
        g = v.geometry
        if g is None or seq not in g.seqs:
            return
        k = g.seqs.index(seq)
        self._rec.send_columns(f"{v.entities.mission}/current",
                               indexes=[_times([v.t_ms])],
                               columns=rr.Points3D.columns(positions=g.points[k:k + 1],
                                                           labels=[f"current: {g.labels[k]}"]))

    # ------------------------------------------------------------------ drawing
    def _draw_home(self, v: _Vehicle) -> None:
        if self._frame is None or v.home is None:
            return
        self._rec.log(v.entities.home, rr.Points3D([self._frame.ned(*v.home)], radii=_HOME_R,
                                                   colors=[_HOME_COLOR], labels=[f"home {v.sysid}"],
                                                   show_labels=True), static=True)

    def _draw_mission(self, v: _Vehicle) -> None:
        if self._frame is None or v.plan is None:
            return
        g = mission_geometry(v.plan, self._frame.origin, v.home)
        v.geometry = g
        color = vb.vehicle_color(v.index)
        self._rec.log(f"{v.entities.mission}/waypoints",
                      rr.Points3D(g.points, radii=_WAYPOINT_R, colors=[(250, 200, 0)], labels=list(g.labels),
                                  show_labels=True), static=True)
        self._rec.log(f"{v.entities.mission}/path",
                      rr.LineStrips3D([g.path] if len(g.path) > 1 else [], colors=[(*color, 160)],
                                      radii=_PATH_R), static=True)

    def _draw_world(self) -> None:
        if self._frame is None or self._world is None or self._world_logged:
            return
        self._world_logged = True
        for i, body in enumerate(getattr(self._world, "water_bodies", ()) or ()):
            name = str(getattr(body, "name", "") or f"water{i}")
            leaf = "".join(c if c.isalnum() or c in "-_" else "_" for c in name) or f"water{i}"
            rings = [np.asarray(r, dtype=float) for r in getattr(body, "rings_lat_lon_deg", ())]
            if not rings:
                continue
            down = self._frame.origin.alt_m - float(getattr(body, "level_alt_m", self._frame.origin.alt_m))
            strips = []
            for r in rings:
                ne = self._frame.ne_array(r)
                if len(ne) and not np.allclose(ne[0], ne[-1]):
                    ne = np.vstack([ne, ne[:1]])
                strips.append(np.column_stack([ne, np.full(len(ne), down)]))
            outer = strips[0]
            tris = triangulate_polygon(outer[:, :2])
            path = f"{vb.WORLD}/water/{leaf}"
            if len(tris):
                self._rec.log(path, rr.Mesh3D(vertex_positions=outer, triangle_indices=tris,
                                              albedo_factor=_WATER_FILL), static=True)
            self._rec.log(f"{path}/outline", rr.LineStrips3D(strips, colors=[_WATER_LINE], radii=_PATH_R,
                                                             labels=[name] + [""] * (len(strips) - 1)),
                          static=True)

    # ------------------------------------------------------------------ flushing
    def _send_trail(self, v: _Vehicle) -> None:
        if not v.trail_dirty or not v.trail_pts:
            return
        v.trail_dirty = False
        strips: list[list[tuple[float, float, float]]] = []
        colors: list[vb.RGB] = []
        start = 0
        envs = v.trail_env
        for k in range(1, len(envs) + 1):
            if k == len(envs) or envs[k] != envs[start]:
                # each run of one environment, joined to the next run's first point
                strips.append(v.trail_pts[start:min(k + 1, len(envs))])
                colors.append(vb.ENVIRONMENT_COLORS.get(envs[start], vb.ENVIRONMENT_COLORS["unknown"]))
                start = k
        self._rec.send_columns(
            v.entities.trail_block(v.block),
            indexes=[_times([v.trail_last_ms])],
            columns=rr.LineStrips3D.columns(strips=strips, colors=colors,
                                            radii=[_TRAIL_R] * len(strips)).partition([len(strips)]))

    def _flush_vehicle(self, v: _Vehicle) -> None:
        rec = self._rec
        for key, (ts, vs) in v.series.items():
            if ts:
                rec.send_columns(v.paths[key], indexes=[_times(ts)],
                                 columns=rr.Scalars.columns(scalars=np.array(vs, dtype=np.float64)))
                ts.clear()
                vs.clear()
        if v.body_t:
            rec.send_columns(v.entities.body, indexes=[_times(v.body_t)],
                             columns=rr.Transform3D.columns(translation=v.body_pos, quaternion=v.body_quat))
            v.body_t, v.body_pos, v.body_quat = [], [], []
        self._send_trail(v)
        if v.log_t:
            rec.send_columns(v.entities.log, indexes=[_times(v.log_t)],
                             columns=rr.TextLog.columns(text=v.log_text, level=v.log_level))
            v.log_t, v.log_text, v.log_level = [], [], []
        v.flushed_t = v.t if v.t is not None else 0.0
        v.flushed_wall = self._wall()


# --------------------------------------------------------------------------- sinks


def _check_port(port: int, what: str) -> int:
    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise ViewerError(f"{what} {port!r} is not a port number (0-65535)")
    return port


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _port_in_use(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return True
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


def normalize_connect_url(url: str) -> str:
    """``rerun+http://HOST:PORT/proxy`` from a URL, ``HOST:PORT`` or a port; ViewerError if bad."""
    text = url.strip()
    if text.isdigit():
        return f"rerun+http://127.0.0.1:{_check_port(int(text), 'port')}/proxy"
    if "://" not in text:
        text = f"rerun+http://{text}/proxy"
    parts = urllib.parse.urlsplit(text)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in ("rerun", "rerun+http", "rerun+https") or not parts.hostname or port is None \
            or parts.path != "/proxy":
        raise ViewerError(f"bad Rerun URL {url!r}: expected rerun+http://HOST:PORT/proxy "
                          "(or rerun://, rerun+https://, HOST:PORT, PORT)")
    return text


def _rerun_executable() -> str:
    with contextlib.suppress(ImportError):
        import rerun_cli

        here = Path(rerun_cli.__file__).parent
        for cand in (here / "Rerun.app" / "Contents" / "MacOS" / "Rerun", here / "rerun",
                     here / "rerun.exe"):
            if cand.is_file():
                return str(cand)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerError("the rerun viewer binary is not installed (pip install rerun-sdk)")
    return found


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class _WebServer:
    """``rerun --serve-web`` bound to 127.0.0.1: the web viewer and a gRPC server for it."""

    def __init__(self, web_port: int, grpc_port: int, memory_limit: str) -> None:
        self.web_port = web_port or _free_port()
        self.grpc_port = grpc_port or _free_port()
        if self.web_port == self.grpc_port:
            raise ViewerError(f"web viewer and gRPC ports are both {self.web_port}; choose two ports")
        for port, what in ((self.web_port, "web viewer"), (self.grpc_port, "gRPC")):
            if _port_in_use(port):
                raise ViewerError(f"{what} port {port} is already in use on 127.0.0.1")
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 - closed in stop()
        cmd = [_rerun_executable(), "--serve-web", "--bind", "127.0.0.1", "--port", str(self.grpc_port),
               "--web-viewer-port", str(self.web_port), "--server-memory-limit", memory_limit]
        # its own session, so a Ctrl-C meant for amgcs does not cut the viewer off before the
        # last flush; it still ends with us: close() stops it, so does exit (atexit), and on
        # Linux the kernel sends it SIGTERM if we die without either (PR_SET_PDEATHSIG)
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self._log, stderr=self._log,
                                     start_new_session=True, preexec_fn=_die_with_parent)
        atexit.register(self.stop)
        deadline = time.monotonic() + 30.0
        waiting = [self.web_port, self.grpc_port]
        while waiting:
            if self.proc.poll() is not None:
                raise ViewerError(f"the Rerun web viewer server exited: {self._last_line()}")
            if time.monotonic() > deadline:
                self.stop()
                raise ViewerError("the Rerun web viewer server did not start within 30 s")
            with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
                s.settimeout(0.2)
                if s.connect_ex(("127.0.0.1", waiting[0])) == 0:
                    waiting.pop(0)
                    continue
            time.sleep(0.05)
        self.grpc_url = f"rerun+http://127.0.0.1:{self.grpc_port}/proxy"
        self.url = f"http://127.0.0.1:{self.web_port}/?url={urllib.parse.quote(self.grpc_url, safe='')}"

    def _last_line(self) -> str:
        self._log.seek(0)
        lines = [ln for ln in self._log.read().decode("utf-8", "replace").splitlines() if ln.strip()]
        return lines[-1].strip() if lines else f"exit status {self.proc.returncode}"

    def stop(self) -> None:
        atexit.unregister(self.stop)
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        with contextlib.suppress(OSError):
            self._log.close()


def open_viewer(opts: ViewerOptions, *, params: Params | None = None) -> LiveViewer:
    """Open the sinks ``opts`` asks for and return the viewer to feed.

    With none of ``spawn``, ``web``, ``save_path``, ``connect_url`` set: the native
    viewer where there is a display (:func:`has_display`), else the web viewer.

    Raises
    ------
    ViewerError
        A port in use, a bad URL, no display for ``spawn``, an unwritable file, or the
        viewer failing to start.
    """
    spawn, web = bool(opts.spawn), bool(opts.web)
    if not (spawn or web or opts.save_path or opts.connect_url):
        spawn, web = (True, False) if has_display() else (False, True)
    web_port = _check_port(9090 if opts.web_port is None else opts.web_port, "web port")
    grpc_port = _check_port(9876 if opts.grpc_port is None else opts.grpc_port, "gRPC port")
    connect = normalize_connect_url(opts.connect_url) if opts.connect_url else None
    if spawn and not has_display():
        raise ViewerError("no display for the native Rerun viewer (DISPLAY is not set); "
                          "use --web or --save FILE.rrd")
    sinks: list[Any] = []
    save = None
    if opts.save_path is not None:
        save = Path(opts.save_path)
        if save.is_dir():
            raise ViewerError(f"{save} is a directory, not an .rrd file")
        try:
            save.parent.mkdir(parents=True, exist_ok=True)
            with open(save, "wb"):
                pass
        except OSError as exc:
            raise ViewerError(f"cannot write {save}: {exc.strerror or exc}") from None
        sinks.append(rr.FileSink(save))
    if connect is not None:
        sinks.append(rr.GrpcSink(connect))
    server = None
    if web:
        server = _WebServer(web_port, grpc_port, opts.server_memory_limit)
        sinks.append(rr.GrpcSink(server.grpc_url))
    try:
        if spawn:
            port = grpc_port if (grpc_port and not web) else _free_port()
            try:
                rr.spawn(port=port, connect=False, hide_welcome_screen=True,
                         executable_path=_rerun_executable())
            except Exception as exc:
                raise ViewerError(f"could not start the native Rerun viewer: {exc}") from None
            url = f"rerun+http://127.0.0.1:{port}/proxy"
            if url != connect:
                sinks.append(rr.GrpcSink(url))
        rec = rr.RecordingStream(APPLICATION_ID)
        try:
            rec.set_sinks(*sinks)
        except ValueError as exc:
            raise ViewerError(f"cannot open the Rerun sinks: {exc}") from None
        rec.send_recording_name("amgcs live telemetry")
    except BaseException:
        if server is not None:
            server.stop()
        raise
    return LiveViewer(rec, url=server.url if server else None, params=params,
                      on_close=server.stop if server else None)

