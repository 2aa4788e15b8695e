"""One vehicle's part of the live recording: its samples buffered per entity, its trail (in
3D and on the map), its logs, and their flush to Rerun as columns (:class:`Track`).
:class:`~amgcs.view.scene.LiveViewer` keeps a track per system id and fills it from the
vehicle's states."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import rerun as rr

from amgcs.view.events import EventState
from amgcs.view.geometry import MissionGeometry
from amsim import viz_blueprint as vb
from amsim.mission_files import MissionPlan

__all__ = ["FLUSH_MIN_WALL_S", "FLUSH_S", "FLUSH_WALL_S", "SOURCE_TIMEOUT_S", "TRAIL_DT_S", "Track", "times"]

#: Buffered samples go out after this much vehicle time ...
FLUSH_S = 0.5
#: ... or this much wall time, whichever comes first;
FLUSH_WALL_S = 0.5
#: but not again within this much wall time: a vehicle far faster than real time
#: (``--speedup 0``) would have the view send its trail hundreds of times a wall second, and
#: the ground station fall behind its link (``amgcs fly --save`` stopped at "uploading").
FLUSH_MIN_WALL_S = 0.05
#: The trail keeps one point per this much vehicle time (and one at every environment change).
TRAIL_DT_S = 0.1
_TRAIL_DT_MS = round(TRAIL_DT_S * 1000)
#: A source (GLOBAL_POSITION_INT, ATTITUDE, BATTERY_STATUS) counts as present for this long.
SOURCE_TIMEOUT_S = 2.0
_TRAIL_R = -2.5  # UI points


def times(ms: list[int]) -> rr.TimeColumn:
    """The ``sim_time`` column of times in ms (exact: no float seconds on the way)."""
    return rr.TimeColumn(vb.TIMELINE, duration=np.asarray(ms, dtype=np.int64).astype("timedelta64[ms]"))


@dataclass
class Track:
    """What the view keeps about one system id: buffers, and the state that events compare."""

    sysid: int
    index: int
    entities: vb.VehicleEntities
    series: dict[str, tuple[list[int], list[tuple[float, ...]]]]
    paths: dict[str, str]
    t: float | None = None  # the latest time_boot_ms, s
    t_ms: int = 0  # ... and in ms: buffers hold ms, so the timeline is exact
    updates: int = -1  # VehicleState.updates of the last state drawn
    early: list = field(default_factory=list)  # (state, kind) before the first time
    name: str = ""  # its entity tree's name: the sysid, or "<sysid>-link<K>" on another network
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
    trail_ll: list[tuple[float, float]] = field(default_factory=list)  # lat, lon of trail_pts
    geo_t: list[int] = field(default_factory=list)  # the map position, one per trail point
    geo_ll: list[tuple[float, float]] = field(default_factory=list)
    trail_last_ms: int = 0
    trail_dirty: bool = False
    # events
    env: str | None = None
    mode: str | None = None
    armed: bool | None = None
    home: tuple[float, float, float] | None = None
    home_local: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mission_seq: int | None = None
    plan: MissionPlan | None = None
    geometry: MissionGeometry | None = None
    at_home: tuple[str, ...] = ()  # labels of the mission items at home
    events: EventState = field(default_factory=EventState)
    events_started: bool = False
    ev_t: list[int] = field(default_factory=list)
    ev_text: list[str] = field(default_factory=list)
    ev_level: list[str] = field(default_factory=list)
    log_t: list[int] = field(default_factory=list)
    log_text: list[str] = field(default_factory=list)
    log_level: list[str] = field(default_factory=list)
    messages: int = 0

    def add(self, group: str, *values: float) -> None:
        """One sample of every signal of ``group`` (in :data:`LIVE_SERIES` order), now."""
        ts, vs = self.series[group]
        ts.append(self.t_ms)
        vs.append(values)

    def say(self, text: str, level: str = "INFO") -> None:
        """A line of the text log now."""
        self.log_t.append(self.t_ms)
        self.log_text.append(text)
        self.log_level.append(level)

    def start_events(self) -> None:
        """The marker series' first sample, (0, 0), at the first position (or event) once."""
        if not self.events_started:
            self.events_started = True
            self.add("events", *self.events.values())

    def event(self, text: str, level: str) -> None:
        """A line of the events log (failures, manual input) now."""
        self.ev_t.append(self.t_ms)
        self.ev_text.append(text)
        self.ev_level.append(level)

    def fresh(self, since_t: float, t: float) -> bool:
        """Whether a source last seen at ``since_t`` is still present at ``t``."""
        return t - since_t < SOURCE_TIMEOUT_S and t >= since_t

    def pose(self) -> None:
        """A body pose sample now (the latest position and attitude)."""
        self.body_t.append(self.t_ms)
        self.body_pos.append(self.pos)
        self.body_quat.append(self.quat)

    def position(self, rec: rr.RecordingStream, t: float, n: float, e: float, d: float,
                 lat_lon_deg: tuple[float, float] = (math.nan, math.nan)) -> None:
        """A position sample (NED m; lat/lon deg for the map, NaN when unknown) now: the
        position series, the pose, the trail and the map."""
        if not all(math.isfinite(c) for c in (n, e, d)):
            raise ValueError("position not finite")
        self.pos = (n, e, d)
        self.have_pos = True
        self.add("position", n, e, d)
        self.pose()
        env = self.env or "unknown"
        if self.block_start is None:
            self.block_start = t
        elif t - self.block_start >= vb.TRAIL_BLOCK_S or t < self.block_start:
            self.send_trail(rec)
            self.block += 1
            self.block_start = t
            self.trail_pts = self.trail_pts[-1:]
            self.trail_env = self.trail_env[-1:]
            self.trail_ll = self.trail_ll[-1:]
        dt_ms = self.t_ms - self.trail_last_ms
        if not self.trail_pts or dt_ms >= _TRAIL_DT_MS or dt_ms < 0 or self.trail_env[-1] != env:
            self.trail_pts.append(self.pos)
            self.trail_env.append(env)
            self.trail_ll.append(lat_lon_deg)
            if all(math.isfinite(c) for c in lat_lon_deg):
                self.geo_t.append(self.t_ms)
                self.geo_ll.append(lat_lon_deg)
            self.trail_last_ms = self.t_ms
            self.trail_dirty = True

    def send_trail(self, rec: rr.RecordingStream) -> None:
        """The current trail block, whole (a strip per run of one environment)."""
        if not self.trail_dirty or not self.trail_pts:
            return
        self.trail_dirty = False
        strips: list[list[tuple[float, float, float]]] = []
        geo: list[list[tuple[float, float]]] = []
        colors: list[vb.RGB] = []
        start = 0
        envs = self.trail_env
        for k in range(1, len(envs) + 1):
            if k == len(envs) or envs[k] != envs[start]:
                # each run of one environment, joined to the next run's first point
                end = min(k + 1, len(envs))
                strips.append(self.trail_pts[start:end])
                geo.append([ll for ll in self.trail_ll[start:end] if all(math.isfinite(c) for c in ll)])
                colors.append(vb.ENVIRONMENT_COLORS.get(envs[start], vb.ENVIRONMENT_COLORS["unknown"]))
                start = k
        index = [times([self.trail_last_ms])]
        rec.send_columns(
            self.entities.trail_block(self.block), indexes=index,
            columns=rr.LineStrips3D.columns(strips=strips, colors=colors,
                                            radii=[_TRAIL_R] * len(strips)).partition([len(strips)]))
        kept = [k for k, g in enumerate(geo) if g]
        if kept:
            rec.send_columns(
                self.entities.map_track_block(self.block), indexes=index,
                columns=rr.GeoLineStrings.columns(line_strings=[geo[k] for k in kept],
                                                  colors=[colors[k] for k in kept],
                                                  radii=[_TRAIL_R] * len(kept)).partition([len(kept)]))

    def flush(self, rec: rr.RecordingStream, wall_s: float) -> None:
        """Send every buffered sample (``wall_s``: the wall clock now)."""
        for key, (ts, vs) in self.series.items():
            if ts:
                rec.send_columns(self.paths[key], indexes=[times(ts)],
                                 columns=rr.Scalars.columns(scalars=np.array(vs, dtype=np.float64)))
                ts.clear()
                vs.clear()
        if self.body_t:
            rec.send_columns(self.entities.body, indexes=[times(self.body_t)],
                             columns=rr.Transform3D.columns(translation=self.body_pos,
                                                            quaternion=self.body_quat))
            self.body_t, self.body_pos, self.body_quat = [], [], []
        self.send_trail(rec)
        if self.geo_t:
            rec.send_columns(f"{self.entities.map}/position", indexes=[times(self.geo_t)],
                             columns=rr.GeoPoints.columns(positions=self.geo_ll))
            self.geo_t, self.geo_ll = [], []
        if self.ev_t:
            rec.send_columns(self.entities.events, indexes=[times(self.ev_t)],
                             columns=rr.TextLog.columns(text=self.ev_text, level=self.ev_level))
            self.ev_t, self.ev_text, self.ev_level = [], [], []
        if self.log_t:
            rec.send_columns(self.entities.log, indexes=[times(self.log_t)],
                             columns=rr.TextLog.columns(text=self.log_text, level=self.log_level))
            self.log_t, self.log_text, self.log_level = [], [], []
        self.flushed_t = self.t if self.t is not None else 0.0
        self.flushed_wall = wall_s
