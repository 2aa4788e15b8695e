"""The live Rerun scene: vehicles' states in, entities out.

:class:`LiveViewer` draws what :class:`~amgcs.telemetry.VehicleState` says -- it never reads a
MAVLink field itself: feed it the state of a vehicle after each of its messages, with the
message's type (:meth:`LiveViewer.log_state`; :class:`~amgcs.telemetry.Fleet` gives a state per
system id), the uploaded mission (:meth:`LiveViewer.log_mission`) and the world
(:meth:`LiveViewer.log_world`).

Entity tree (one vehicle per MAVLink system id, prefix ``world/vehicles/<sysid>``; see
:mod:`amsim.viz_blueprint` and ``docs/viewer.md``)::

    world                                 ViewCoordinates FRD (NED), static
    world/water/<name>                    Mesh3D (filled), static
    world/water/<name>/outline            LineStrips3D, static
    world/vehicles/<id>/body              Transform3D over time (+ static body geometry below)
    world/vehicles/<id>/body/marker       Points3D, static: the body at a readable size (UI points)
    world/vehicles/<id>/trail/<block>     LineStrips3D over time, one block per 30 s, by environment
    world/vehicles/<id>/home              Points3D, static (from HOME_POSITION)
    world/vehicles/<id>/mission/waypoints Points3D, static
    world/vehicles/<id>/mission/path      LineStrips3D, static (the planned path)
    world/vehicles/<id>/mission/current   Points3D over time (MISSION_CURRENT)
    plots/vehicles/<id>/<group>           Scalars over time, one instance per signal (LIVE_SERIES)
    plots/vehicles/<id>/events            Scalars over time: failures active, manual input (steps)
    log/vehicles/<id>                     TextLog over time
    events/vehicles/<id>                  TextLog over time: "Failure: ..." and "Manual: ..." lines
    map/vehicles/<id>/position            GeoPoints over time (one per trail point)
    map/vehicles/<id>/track/<block>       GeoLineStrings over time (the trail's blocks, lat/lon)
    map/vehicles/<id>/home                GeoPoints, static
    map/vehicles/<id>/mission/waypoints   GeoPoints, static
    map/vehicles/<id>/mission/path        GeoLineStrings, static
    world/plan/legs/<k>, map/plan/legs/<k>, plan/legs   a planner's legs and table (:mod:`amgcs.view.plan`)

Each vehicle's samples are kept by a :class:`~amgcs.view.track.Track`.
The 3D frame is NED (m) from the first HOME_POSITION received, or the first
GLOBAL_POSITION_INT when that comes before any home, by the one geodesy
(:class:`amsim.geo.Home`). Time is the ``sim_time`` timeline
(:data:`amsim.viz_blueprint.TIMELINE`): the vehicle's ``time_boot_ms``, as a duration.
States without a time yet are held until the first one; messages without ``time_boot_ms``
take the vehicle's latest time.

Throughput: samples are buffered per entity and sent with ``send_columns`` once
:data:`FLUSH_S` of vehicle time (but at most every :data:`FLUSH_MIN_WALL_S` of wall time)
or :data:`FLUSH_WALL_S` of wall time has passed, and on
:meth:`LiveViewer.flush` / :meth:`LiveViewer.close`. The trail keeps one point per
:data:`TRAIL_DT_S` and is cut into blocks of :data:`amsim.viz_blueprint.TRAIL_BLOCK_S`, so
its cost stays linear in the length of the mission.
"""

from __future__ import annotations

import atexit
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import rerun as rr

from amgcs.telemetry import VehicleState
from amgcs.view import plan as plan_view
from amgcs.view.events import EventKind, parse_event
from amgcs.view.geometry import mission_geometry, triangulate_polygon
from amgcs.view.track import FLUSH_MIN_WALL_S, FLUSH_S, FLUSH_WALL_S, Track, times
from amsim import viz_blueprint as vb
from amsim.geo import Home
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.modes import ENVIRONMENT_OF_MAV_TYPE
from amsim.mission_files import MissionPlan, describe_item
from amsim.params import Params

__all__ = ["APPLICATION_ID", "FLUSH_S", "MESSAGE_TYPES", "PLOT_WINDOW_S", "LiveViewer", "vehicle_prefix"]

APPLICATION_ID = "amgcs_live"
#: The time-series panels show this much vehicle time before the cursor (the whole
#: history stays in the recording; widen it in the viewer's panel settings).
PLOT_WINDOW_S = 120.0
#: The message types whose states the view draws (the others are ignored). Of these, ATTITUDE,
#: ATTITUDE_QUATERNION, GLOBAL_POSITION_INT and LOCAL_POSITION_NED carry ``time_boot_ms``.
MESSAGE_TYPES = ("ATTITUDE", "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED",
                 "VFR_HUD", "SERVO_OUTPUT_RAW", "SYS_STATUS", "BATTERY_STATUS", "HEARTBEAT",
                 "HOME_POSITION", "STATUSTEXT", "MISSION_ITEM_REACHED", "MISSION_CURRENT")
#: States held per vehicle before its first ``time_boot_ms``.
EARLY_LIMIT = 200

_WATER_FILL = (30, 120, 220, 90)
_WATER_LINE = (20, 90, 200)
_HOME_COLOR = (40, 200, 80)
# sizes in UI points (Rerun reads a negative radius so): they stay visible at any zoom,
# from a 1 m hop to a lake 200 m across
_PATH_R, _WAYPOINT_R, _HOME_R, _CURRENT_R = -1.5, -5.0, -7.0, -8.0
_WAYPOINT_COLOR = (250, 200, 0)
_LEVELS = {mavlink.MAV_SEVERITY_EMERGENCY: "CRITICAL", mavlink.MAV_SEVERITY_ALERT: "CRITICAL",
           mavlink.MAV_SEVERITY_CRITICAL: "CRITICAL", mavlink.MAV_SEVERITY_ERROR: "ERROR",
           mavlink.MAV_SEVERITY_WARNING: "WARN", mavlink.MAV_SEVERITY_NOTICE: "INFO",
           mavlink.MAV_SEVERITY_INFO: "INFO", mavlink.MAV_SEVERITY_DEBUG: "DEBUG"}
#: Table 1's wheels E, F (servo5, servo6) turn both ways: PWM 1500 is stop.
_REVERSIBLE = (False, False, False, False, True, True, False, False)


def vehicle_prefix(sysid: int | str) -> str:
    """The entity prefix of MAVLink system ``sysid``: ``world/vehicles/<sysid>``; or of a
    vehicle named otherwise (a sysid heard on a second network: ``5-link2``, see
    :meth:`LiveViewer.log_state`)."""
    return f"{vb.WORLD}/vehicles/{sysid if isinstance(sysid, str) else int(sysid)}"


def _or_nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def _actuator(pwm_us: int | None, reversible: bool) -> float:
    """A servo output normalised as Table 1 drives it: 0..1, or -1..1 for a wheel (unused: a gap)."""
    if pwm_us is None:
        return math.nan
    return (pwm_us - 1500) / 500.0 if reversible else (pwm_us - 1000) / 1000.0


Handler = Callable[[Track, VehicleState, float], None]


class LiveViewer:
    """Any number of vehicles' states into one Rerun recording (see the module notes).

    Build it with :func:`amgcs.view.open_viewer`; tests may pass their own ``rec``.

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
    wall_clock
        The wall clock (s) the flushes are timed on (tests play a feed on their own).
    """

    def __init__(self, rec: rr.RecordingStream, url: str | None = None, params: Params | None = None,
                 on_close: Callable[[], None] | None = None,
                 wall_clock: Callable[[], float] = time.monotonic) -> None:
        self._rec = rec
        self.url = url
        self._params = params or Params()
        self._on_close = on_close
        self._vehicles: dict[str, Track] = {}  # by name: the sysid, or "<sysid>-link<K>"
        self._origin: Home | None = None
        self._world: Any = None
        self._world_logged = False
        self._plan_legs: tuple[Any, ...] = ()
        self._closed = False
        #: States skipped because a value could not be drawn (a NaN position, ...).
        self.dropped = 0
        self._wall = wall_clock
        self._handlers: dict[str, Handler] = {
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
        return [v.sysid for v in self._vehicles.values()]

    @property
    def names(self) -> list[str]:
        """The vehicles' names in the entity tree, in order of appearance."""
        return list(self._vehicles)

    def log_state(self, state: VehicleState, kind: str, name: str | None = None) -> None:
        """Draw what the message of type ``kind`` changed in vehicle ``state.sysid``'s state.

        ``name``: the vehicle's entity tree ``world/vehicles/<name>`` (default the sysid; a
        fleet's view names a sysid heard on a second MAVLink network ``<sysid>-link<K>``).

        Types the view does not use are ignored, as is a state the message did not change
        (:attr:`VehicleState.updates`: a second battery, another servo port). Cheap: samples
        are buffered and sent in columns.
        """
        handler = self._handlers.get(kind)
        if handler is None or self._closed or state.sysid is None:
            return
        key = str(state.sysid) if name is None else name
        v = self._vehicles.get(key) or self._add_vehicle(state.sysid, key)
        if state.updates <= v.updates:
            return
        v.updates = state.updates
        if state.time_boot_ms is None:
            if len(v.early) < EARLY_LIMIT:
                v.early.append((state, kind))
            return
        t = state.time_boot_ms / 1000.0
        first = v.t is None
        v.t, v.t_ms = t, state.time_boot_ms
        if first:
            v.flushed_t, v.flushed_wall = t, self._wall()
            early, v.early = v.early, []
            for s, k in early:
                self._handle(self._handlers[k], v, s, t)
        v.messages += 1
        if not self._handle(handler, v, state, t):
            return
        since_s = self._wall() - v.flushed_wall
        if since_s >= FLUSH_WALL_S or (abs(t - v.flushed_t) >= FLUSH_S and since_s >= FLUSH_MIN_WALL_S):
            v.flush(self._rec, self._wall())

    def _handle(self, handler: Handler, v: Track, state: VehicleState, t: float) -> bool:
        try:
            handler(v, state, t)
        except (TypeError, ValueError, OverflowError):
            self.dropped += 1  # a state without what it should have: skipped
            return False
        return True

    def log_mission(self, sysid: int, plan: MissionPlan, name: str | None = None) -> None:
        """Draw ``plan`` as vehicle ``sysid``'s (or ``name``'s) mission: waypoints and planned
        path (static).

        Before the view's frame is known (no position or home yet) the mission is kept and
        drawn as soon as it is; it is drawn again when the vehicle's home changes.
        """
        key = str(int(sysid)) if name is None else name
        v = self._vehicles.get(key) or self._add_vehicle(int(sysid), key)
        v.plan = plan
        if self._draw_mission(v):
            self._draw_home(v)

    def log_world(self, world: Any) -> None:
        """Draw the world's water bodies (``World.water_bodies``) at their level (static).

        Each is a filled translucent surface (its outer ring) with the outline of every
        ring. A world without water bodies draws nothing. Drawn once the frame is known.
        """
        self._world = world
        self._world_logged = False
        self._draw_world()

    def log_plan_legs(self, legs: tuple[Any, ...], origin: Home | None = None) -> None:
        """Draw a planner's legs (:mod:`amgcs.view.plan`: ``world/plan``, ``map/plan``, the
        table), static, once the frame is known; ``origin`` sets the frame if none is yet (a
        plan drawn without a vehicle)."""
        self._plan_legs = tuple(legs)
        if self._origin is None and origin is not None:
            self._set_origin(origin.lat_deg, origin.lon_deg, origin.alt_m)  # draws them
        elif self._origin is not None and self._plan_legs:
            plan_view.log_plan_legs(self._rec, self._plan_legs, self._origin)

    def flush(self) -> None:
        """Send every buffered sample now."""
        for v in self._vehicles.values():
            v.flush(self._rec, self._wall())
        self._rec.flush(timeout_sec=10.0)

    def close(self) -> None:
        """Flush everything and close the sinks; an ``.rrd`` is complete after this."""
        if self._closed:
            return
        atexit.unregister(self.close)
        try:
            for v in self._vehicles.values():
                v.flush(self._rec, self._wall())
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
    def _add_vehicle(self, sysid: int, name: str) -> Track:
        prefix = vehicle_prefix(name)
        ent = vb.vehicle_entities(prefix)
        series: dict[str, tuple[list[int], list[tuple[float, ...]]]] = {}
        paths: dict[str, str] = {}
        for g in vb.LIVE_SERIES:
            series[g.name] = ([], [])
            paths[g.name] = ent.group(g.name)
        v = Track(sysid, len(self._vehicles), ent, series, paths, name=name)
        self._vehicles[name] = v
        color = vb.vehicle_color(v.index)
        vb.log_vehicle_geometry(self._rec, prefix, self._params, color=color, label=name)
        vb.log_group_styles(self._rec, prefix, vb.LIVE_SERIES)
        self._rec.log(f"{ent.mission}/current",
                      rr.Points3D.from_fields(colors=[_WAYPOINT_COLOR], radii=_CURRENT_R), static=True)
        self._rec.log(f"{ent.map}/position", rr.GeoPoints.from_fields(colors=[color], radii=_CURRENT_R),
                      static=True)
        self._rec.send_blueprint(vb.build_blueprint([vehicle_prefix(k) for k in self._vehicles],
                                                    series=vb.LIVE_SERIES, plot_window_s=PLOT_WINDOW_S,
                                                    live=True))
        return v

    def _set_origin(self, lat: float, lon: float, alt: float) -> None:
        self._origin = Home(lat, lon, alt)
        for v in self._vehicles.values():
            self._draw_mission(v)  # first: it finds the items at home, which the home's label names
            self._draw_home(v)
        self._draw_world()
        if self._plan_legs:
            plan_view.log_plan_legs(self._rec, self._plan_legs, self._origin)

    # ------------------------------------------------------------------ handlers
    def _global_position(self, v: Track, s: VehicleState, t: float) -> None:
        lat, lon, alt = s.lat_deg, s.lon_deg, s.alt_amsl_m
        if self._origin is None:
            self._set_origin(lat, lon, alt)
        assert self._origin is not None
        v.last_gpi_t = t
        v.start_events()
        v.position(self._rec, t, *self._origin.ned_from_lla(lat, lon, alt), lat_lon_deg=(lat, lon))
        v.add("altitude_amsl", alt)
        v.add("altitude_home", s.alt_rel_m)
        v.add("velocity", *s.velocity_ned_m_s)

    def _local_position(self, v: Track, s: VehicleState, t: float) -> None:
        if v.fresh(v.last_gpi_t, t):
            return
        off = (0.0, 0.0, 0.0)
        if v.home is not None and self._origin is not None:
            hn, he, hd = self._origin.ned_from_lla(*v.home)
            off = (hn - v.home_local[0], he - v.home_local[1], hd - v.home_local[2])
        x, y, z = s.local_position_ned_m
        n, e, d = off[0] + x, off[1] + y, off[2] + z
        v.start_events()
        ll = (math.nan, math.nan)
        if self._origin is not None:
            ll = self._origin.lla_from_ned(n, e, d)[:2]
        v.position(self._rec, t, n, e, d, lat_lon_deg=ll)
        v.add("velocity", *s.local_velocity_ned_m_s)

    def _attitude_sample(self, v: Track, s: VehicleState) -> None:
        w, x, y, z = s.quaternion_wxyz
        v.quat = (x, y, z, w)
        v.add("attitude", *s.attitude_rad)
        v.add("rates", *s.rates_rad_s)
        if v.have_pos:
            v.pose()

    def _attitude(self, v: Track, s: VehicleState, t: float) -> None:
        v.last_att_t = t
        self._attitude_sample(v, s)

    def _attitude_quaternion(self, v: Track, s: VehicleState, t: float) -> None:
        if not v.fresh(v.last_att_t, t):  # ATTITUDE first; the quaternion when it is missing
            self._attitude_sample(v, s)

    def _vfr_hud(self, v: Track, s: VehicleState, t: float) -> None:
        v.add("speed", s.groundspeed_m_s, s.airspeed_m_s, s.climb_m_s)

    def _servo_output(self, v: Track, s: VehicleState, t: float) -> None:
        v.add("actuators", *(_actuator(us, rev) for us, rev in zip(s.servo_us, _REVERSIBLE, strict=True)))

    def _battery(self, v: Track, s: VehicleState) -> None:
        v.add("battery", _or_nan(s.battery_v), _or_nan(s.battery_a), _or_nan(s.battery_pct))  # unknown: gaps

    def _sys_status(self, v: Track, s: VehicleState, t: float) -> None:
        if not v.fresh(v.last_batt_t, t):  # BATTERY_STATUS first; SYS_STATUS when it is missing
            self._battery(v, s)

    def _battery_status(self, v: Track, s: VehicleState, t: float) -> None:
        v.last_batt_t = t
        self._battery(v, s)

    def _heartbeat(self, v: Track, s: VehicleState, t: float) -> None:
        if s.mav_type not in ENVIRONMENT_OF_MAV_TYPE:
            return
        env = s.environment
        if env != v.env:
            v.say(f"environment {env}" if v.env is None else f"environment {v.env} → {env}")
            if v.env is None:  # the trail so far was drawn before any HEARTBEAT: give it this one
                v.trail_env = [env] * len(v.trail_env)
            v.env = env
        if s.mode != v.mode:
            v.say(f"mode {s.mode}" if v.mode is None else f"mode {v.mode} → {s.mode}")
            v.mode = s.mode
        if s.armed != v.armed:
            if v.armed is not None or s.armed:
                v.say("armed" if s.armed else "disarmed")
            v.armed = s.armed

    def _home_position(self, v: Track, s: VehicleState, t: float) -> None:
        home = s.home
        v.home_local = s.home_local_ned_m or (0.0, 0.0, 0.0)
        if v.home is not None and all(abs(a - b) < 1e-7 for a, b in zip(home[:2], v.home[:2], strict=True)) \
                and abs(home[2] - v.home[2]) < 0.01:
            return
        if v.home is not None:
            v.say(f"home moved to {home[0]:.7f}, {home[1]:.7f}, {home[2]:.1f} m")
        v.home = home
        if self._origin is None:
            self._set_origin(*home)
        else:
            self._draw_mission(v)
            self._draw_home(v)

    def _statustext(self, v: Track, s: VehicleState, t: float) -> None:
        text = s.texts[-1]
        level = _LEVELS.get(text.severity, "INFO")
        v.say(text.text.strip(), level)
        event = parse_event(text.text)
        if event is None:
            return
        if event.kind is EventKind.FAILURE and event.begins and level in ("INFO", "DEBUG", "WARN"):
            level = "ERROR"  # a failure is an error in the events log, whatever its severity
        v.event(event.text, level)
        v.start_events()
        before = v.events.values()
        if v.events.apply(event):  # a step: the old value and the new one, at this time
            v.add("events", *before)
            v.add("events", *v.events.values())

    def _item_reached(self, v: Track, s: VehicleState, t: float) -> None:
        seq = s.mission_reached
        text = f"reached mission item {seq}"
        if v.plan is not None and 0 <= seq < len(v.plan.items):
            text += f": {describe_item(v.plan.items[seq])}"
        v.say(text)

    def _mission_current(self, v: Track, s: VehicleState, t: float) -> None:
        seq = s.mission_seq
        if seq == v.mission_seq:
            return
        v.mission_seq = seq
        g = v.geometry
        if g is None or seq not in g.seqs:
            return
        k = g.seqs.index(seq)
        self._rec.send_columns(f"{v.entities.mission}/current",
                               indexes=[times([v.t_ms])],
                               columns=rr.Points3D.columns(positions=g.points[k:k + 1],
                                                           labels=[f"current: {g.labels[k]}"]))

    # ------------------------------------------------------------------ drawing
    def _draw_home(self, v: Track) -> None:
        if self._origin is None or v.home is None:
            return
        label = " · ".join((f"home {v.name}", *v.at_home))
        self._rec.log(v.entities.home, rr.Points3D([self._origin.ned_from_lla(*v.home)], radii=_HOME_R,
                                                   colors=[_HOME_COLOR], labels=[label],
                                                   show_labels=True), static=True)
        self._rec.log(f"{v.entities.map}/home",
                      rr.GeoPoints(lat_lon=[v.home[:2]], radii=_HOME_R, colors=[_HOME_COLOR]), static=True)

    def _draw_mission(self, v: Track) -> bool:
        """Draw the mission; whether the labels of the items at home changed (redraw home)."""
        if self._origin is None or v.plan is None:
            return False
        g = mission_geometry(v.plan, self._origin, v.home)
        v.geometry = g
        color = vb.vehicle_color(v.index)
        marks = g.marks(None if v.home is None else self._origin.ned_from_lla(*v.home))
        self._rec.log(f"{v.entities.mission}/waypoints",
                      rr.Points3D(marks.points, radii=_WAYPOINT_R, colors=[_WAYPOINT_COLOR],
                                  labels=list(marks.labels), show_labels=True), static=True)
        self._rec.log(f"{v.entities.mission}/path",
                      rr.LineStrips3D([g.path] if len(g.path) > 1 else [], colors=[(*color, 160)],
                                      radii=_PATH_R), static=True)
        lla = self._origin.lla_from_ned
        self._rec.log(f"{v.entities.map}/mission/waypoints",
                      rr.GeoPoints(lat_lon=[lla(*p)[:2] for p in g.points], radii=_WAYPOINT_R,
                                   colors=[_WAYPOINT_COLOR]), static=True)
        self._rec.log(f"{v.entities.map}/mission/path",
                      rr.GeoLineStrings(lat_lon=[[lla(*p)[:2] for p in g.path]] if len(g.path) > 1 else [],
                                        radii=_PATH_R, colors=[(*color, 160)]), static=True)
        changed, v.at_home = marks.at_home != v.at_home, marks.at_home
        return changed

    def _draw_world(self) -> None:
        if self._origin is None or self._world is None or self._world_logged:
            return
        self._world_logged = True
        for i, body in enumerate(getattr(self._world, "water_bodies", ()) or ()):
            self._draw_water(i, body)

    def _draw_water(self, i: int, body: Any) -> None:
        name = str(getattr(body, "name", "") or f"water{i}")
        leaf = "".join(c if c.isalnum() or c in "-_" else "_" for c in name) or f"water{i}"
        rings = [np.asarray(r, dtype=float) for r in getattr(body, "rings_lat_lon_deg", ())]
        if not rings:
            return
        origin = self._origin
        down = origin.alt_m - float(getattr(body, "level_alt_m", origin.alt_m))
        strips = []
        for r in rings:
            ne = origin.ne_from_lat_lon(r)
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

