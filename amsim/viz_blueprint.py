"""The Rerun view of the robot: entity layout, blueprint and static body geometry.

One layout serves the ``amsim paper --rrd`` recording, the live ground-station view and
``make demo``. Each vehicle has three entity trees, named from one *prefix*
(``world/fly``, ``world/vehicles/1``, or a bare key such as ``fly``):

- ``world/<key>``: the 3D scene, in the NED earth frame (x North, y East, z Down)

  - ``world/<key>/body``: the vehicle pose (``Transform3D`` over time); its children are
    the static body geometry in the FRD body frame: ``frame``, ``arms``, ``rotors``
    (A–D), ``wheels`` (E, F), ``pumps`` (G, H);
  - ``world/<key>/trail``: the path flown so far (``LineStrips3D`` over time);
  - ``world/<key>/path``: the whole path, faint (static, for recordings);
  - ``world/<key>/target``: the goal point;

- ``plots/<key>/<group>/<signal>``: one ``Scalars`` series per signal, grouped as in
  :data:`SERIES` (the paper recording: position, attitude, body velocity, body rates,
  rotors, wheels, pumps); live, ``plots/<key>/<group>`` holds all the signals of a group of
  :data:`LIVE_SERIES` as the instances of one ``Scalars`` (position, altitude, attitude,
  body rates, speeds, velocity, actuators A–H, battery);
- ``log/<key>``: a ``TextLog`` of events and results.

The live view (:mod:`amgcs.live_view`) adds, per vehicle, ``world/<key>/trail/<block>``
(the trail in blocks of :data:`TRAIL_BLOCK_S`, coloured by environment),
``world/<key>/home`` and ``world/<key>/mission/{waypoints,path,current}``, and, shared,
``world/water/<name>`` (the world's water bodies).

``world`` carries ``ViewCoordinates.FRD`` (x forward = North, y right = East, z down), so
the viewer puts "up" at -z and altitude (negative z in NED) rises on screen.

Time is the ``sim_time`` timeline (:data:`TIMELINE`), a duration in seconds: the time
since the start of a paper run, or the vehicle's ``time_boot_ms`` (its sim time) live.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from amsim.params import Params

WORLD = "world"
PLOTS = "plots"
LOG = "log"
#: The live view's map (``GeoPoints``, ``GeoLineStrings``: lat/lon, for Rerun's map view).
MAP = "map"
#: The live view's failure and manual-input events (``TextLog``).
EVENTS = "events"
#: The timeline everything is logged on: seconds of sim time (from the start of a paper
#: run, or the vehicle's ``time_boot_ms`` in the live view).
TIMELINE = "sim_time"
#: The live trail is cut into blocks of this much vehicle time, one entity each.
TRAIL_BLOCK_S = 30.0

RGB = tuple[int, int, int]

#: Colours given to vehicles in order (fly, drive, sail for the paper recording).
VEHICLE_COLORS: tuple[RGB, ...] = (
    (66, 135, 245), (245, 150, 40), (30, 180, 160), (200, 70, 200), (120, 200, 60),
)


@dataclass(frozen=True)
class Series:
    """One time series: its entity leaf, the data column it plots, its legend and colour."""

    leaf: str
    column: str
    label: str
    color: RGB


@dataclass(frozen=True)
class SeriesGroup:
    """A panel of time series sharing a unit, logged under ``plots/<key>/<name>``."""

    name: str
    title: str
    series: tuple[Series, ...]


_R, _G, _B, _K = (220, 60, 60), (60, 170, 60), (60, 110, 230), (150, 150, 150)

#: The time-series panels, with the ``amsim.paper.COLUMNS`` column each signal comes from.
SERIES: tuple[SeriesGroup, ...] = (
    SeriesGroup("position", "Position NED [m]", (
        Series("x", "x_m", "x North [m]", _R),
        Series("y", "y_m", "y East [m]", _G),
        Series("z", "z_m", "z Down [m]", _B),
    )),
    SeriesGroup("attitude", "Attitude [rad]", (
        Series("phi", "phi_rad", "roll φ [rad]", _R),
        Series("theta", "theta_rad", "pitch θ [rad]", _G),
        Series("psi", "psi_rad", "yaw ψ [rad]", _B),
    )),
    SeriesGroup("velocity", "Body velocity [m/s]", (
        Series("u", "u_m_s", "surge u [m/s]", _R),
        Series("v", "v_m_s", "sway v [m/s]", _G),
        Series("w", "w_m_s", "heave w [m/s]", _B),
    )),
    SeriesGroup("rates", "Body rates [rad/s]", (
        Series("p", "p_rad_s", "roll rate p [rad/s]", _R),
        Series("q", "q_rad_s", "pitch rate q [rad/s]", _G),
        Series("r", "r_rad_s", "yaw rate r [rad/s]", _B),
    )),
    SeriesGroup("rotors", "Rotors A–D [rad/s]", (
        Series("A", "A_rotor_rad_s", "A front-left [rad/s]", _R),
        Series("B", "B_rotor_rad_s", "B front-right [rad/s]", _G),
        Series("C", "C_rotor_rad_s", "C rear-right [rad/s]", _B),
        Series("D", "D_rotor_rad_s", "D rear-left [rad/s]", _K),
    )),
    SeriesGroup("wheels", "Wheels E, F [rad/s]", (
        Series("E", "E_wheel_rad_s", "E left [rad/s]", _R),
        Series("F", "F_wheel_rad_s", "F right [rad/s]", _G),
    )),
    SeriesGroup("pumps", "Pumps G, H [N]", (
        Series("G", "G_pump_N", "G port [N]", _R),
        Series("H", "H_pump_N", "H starboard [N]", _G),
    )),
)

_C, _M, _Y, _O = (20, 170, 190), (190, 60, 190), (200, 160, 20), (230, 120, 30)

#: The live view's panels; ``column`` names the telemetry field each signal comes from
#: (see :mod:`amgcs.live_view`). Live, each group is one entity whose ``Scalars`` hold one
#: instance per signal, in this order (one chunk per group and flush, not one per signal);
#: every group's signals come from one message type.
LIVE_SERIES: tuple[SeriesGroup, ...] = (
    SeriesGroup("position", "Position NED from home [m]", (
        Series("x", "north_m", "x North [m]", _R),
        Series("y", "east_m", "y East [m]", _G),
        Series("z", "down_m", "z Down [m]", _B),
    )),
    # AMSL (hundreds of metres) and above home (a few metres) each on its own axes
    SeriesGroup("altitude_amsl", "Altitude AMSL [m]", (
        Series("amsl", "GLOBAL_POSITION_INT.alt", "AMSL [m]", _B),
    )),
    SeriesGroup("altitude_home", "Altitude above home [m]", (
        Series("relative", "GLOBAL_POSITION_INT.relative_alt", "above home [m]", _G),
    )),
    SeriesGroup("attitude", "Attitude [rad]", (
        Series("phi", "ATTITUDE.roll", "roll φ [rad]", _R),
        Series("theta", "ATTITUDE.pitch", "pitch θ [rad]", _G),
        Series("psi", "ATTITUDE.yaw", "yaw ψ [rad]", _B),
    )),
    SeriesGroup("rates", "Body rates [rad/s]", (
        Series("p", "ATTITUDE.rollspeed", "roll rate p [rad/s]", _R),
        Series("q", "ATTITUDE.pitchspeed", "pitch rate q [rad/s]", _G),
        Series("r", "ATTITUDE.yawspeed", "yaw rate r [rad/s]", _B),
    )),
    SeriesGroup("speed", "Speeds [m/s]", (
        Series("ground", "VFR_HUD.groundspeed", "ground speed [m/s]", _K),
        Series("air", "VFR_HUD.airspeed", "air speed [m/s]", _C),
        Series("climb", "VFR_HUD.climb", "climb [m/s]", _M),
    )),
    SeriesGroup("velocity", "Velocity NED [m/s]", (
        Series("vn", "GLOBAL_POSITION_INT.vx", "v North [m/s]", _R),
        Series("ve", "GLOBAL_POSITION_INT.vy", "v East [m/s]", _G),
        Series("vd", "GLOBAL_POSITION_INT.vz", "v Down [m/s]", _B),
    )),
    SeriesGroup("actuators", "Actuators A–H [normalised]", (
        Series("A", "SERVO_OUTPUT_RAW.servo1_raw", "A rotor front-left", _R),
        Series("B", "SERVO_OUTPUT_RAW.servo2_raw", "B rotor front-right", _G),
        Series("C", "SERVO_OUTPUT_RAW.servo3_raw", "C rotor rear-right", _B),
        Series("D", "SERVO_OUTPUT_RAW.servo4_raw", "D rotor rear-left", _K),
        Series("E", "SERVO_OUTPUT_RAW.servo5_raw", "E wheel left", _O),
        Series("F", "SERVO_OUTPUT_RAW.servo6_raw", "F wheel right", _Y),
        Series("G", "SERVO_OUTPUT_RAW.servo7_raw", "G pump port", _C),
        Series("H", "SERVO_OUTPUT_RAW.servo8_raw", "H pump starboard", _M),
    )),
    SeriesGroup("battery", "Battery [V, A, %]", (
        Series("voltage", "BATTERY_STATUS.voltages", "voltage [V]", _B),
        Series("current", "BATTERY_STATUS.current_battery", "current [A]", _R),
        Series("remaining", "BATTERY_STATUS.battery_remaining", "remaining [%]", _G),
    )),
    # step series from the STATUSTEXTs "Failure: ..." and "Manual: ..." (amgcs.view.events)
    SeriesGroup("events", "Failures, manual input", (
        Series("failures", "STATUSTEXT Failure:", "failures active", _R),
        Series("manual", "STATUSTEXT Manual:", "manual input", _Y),
    )),
)

#: Trail colours by environment (HEARTBEAT ``type``): air, ground, water, unknown.
ENVIRONMENT_COLORS: dict[str, RGB] = {
    "air": (150, 90, 230), "ground": (160, 105, 45), "water": (20, 140, 230), "unknown": (140, 140, 140),
}


@dataclass(frozen=True)
class VehicleEntities:
    """The entity paths of one vehicle; build it with :func:`vehicle_entities`.

    Attributes
    ----------
    key
        The vehicle's path below the roots, e.g. ``"fly"`` or ``"vehicles/1"``.
    world, plots, log
        ``world/<key>``, ``plots/<key>`` and ``log/<key>``.
    """

    key: str
    world: str
    plots: str
    log: str

    @property
    def body(self) -> str:
        """The entity carrying the pose; the body geometry hangs below it."""
        return f"{self.world}/body"

    @property
    def trail(self) -> str:
        """The path travelled so far (``LineStrips3D`` over time)."""
        return f"{self.world}/trail"

    @property
    def path(self) -> str:
        """The whole path of a finished run (static)."""
        return f"{self.world}/path"

    @property
    def target(self) -> str:
        """The goal point."""
        return f"{self.world}/target"

    @property
    def home(self) -> str:
        """The vehicle's home (live view, from HOME_POSITION)."""
        return f"{self.world}/home"

    @property
    def mission(self) -> str:
        """The uploaded mission: ``waypoints``, planned ``path``, ``current`` item (live view)."""
        return f"{self.world}/mission"

    @property
    def map(self) -> str:
        """``map/<key>``: the vehicle on the map (live view): ``position``, ``track/<block>``,
        ``home``, ``mission/{waypoints,path}``."""
        return f"{MAP}/{self.key}"

    @property
    def events(self) -> str:
        """``events/<key>``: failures and manual input (``TextLog``, live view)."""
        return f"{EVENTS}/{self.key}"

    def map_track_block(self, index: int) -> str:
        """Block ``index`` of the track on the map (the trail's block ``index``, in lat/lon)."""
        return f"{self.map}/track/{index:04d}"

    def trail_block(self, index: int) -> str:
        """Block ``index`` of the live trail (:data:`TRAIL_BLOCK_S` of vehicle time each)."""
        return f"{self.trail}/{index:04d}"

    def series(self, group: str, leaf: str) -> str:
        """The entity of one time series, e.g. ``plots/fly/position/x``."""
        return f"{self.plots}/{group}/{leaf}"

    def group(self, name: str) -> str:
        """The entity of one panel's series, e.g. ``plots/vehicles/1/position`` (live view)."""
        return f"{self.plots}/{name}"


def vehicle_entities(prefix: str) -> VehicleEntities:
    """The entity paths of the vehicle named by ``prefix``.

    Parameters
    ----------
    prefix
        ``"world/<key>"`` or just ``"<key>"`` (``key`` may itself hold slashes, e.g.
        ``"world/vehicles/1"``). Leading and trailing slashes are ignored.

    Returns
    -------
    VehicleEntities
        ``world/<key>``, ``plots/<key>`` and ``log/<key>``.

    Raises
    ------
    ValueError
        If the prefix names no vehicle (empty, or the bare ``world`` root).
    """
    key = prefix.strip("/")
    if key.startswith(f"{WORLD}/"):
        key = key[len(WORLD) + 1:]
    if not key or key == WORLD:
        raise ValueError(f"vehicle prefix {prefix!r} names no vehicle")
    return VehicleEntities(key, f"{WORLD}/{key}", f"{PLOTS}/{key}", f"{LOG}/{key}")


def vehicle_color(index: int) -> RGB:
    """The colour of the ``index``-th vehicle (cycling through :data:`VEHICLE_COLORS`)."""
    return VEHICLE_COLORS[index % len(VEHICLE_COLORS)]


def _plots_panel(v: VehicleEntities, series: Sequence[SeriesGroup],
                 window_s: float | None) -> rrb.Grid:
    ranges = None
    if window_s is not None:
        ranges = rrb.VisibleTimeRange(
            TIMELINE, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-window_s),
            end=rrb.TimeRangeBoundary.cursor_relative())
    views = [
        rrb.TimeSeriesView(origin=f"{v.plots}/{g.name}", name=f"{v.key}: {g.title}",
                           plot_legend=rrb.PlotLegend(corner="RightTop"), time_ranges=ranges)
        for g in series
    ]
    return rrb.Grid(*views, grid_columns=2, name=v.key)


def build_blueprint(prefixes: Sequence[str], *, collapse_panels: bool = False,
                    series: Sequence[SeriesGroup] = SERIES,
                    plot_window_s: float | None = None, live: bool = False) -> rrb.Blueprint:
    """The amsim view of one or more vehicles.

    Left: the 3D world (every vehicle's body, trail, path and target, NED) above the text
    log of every vehicle. Right: one tab per vehicle with its time-series panels
    (:data:`SERIES`: position, attitude, body velocity, body rates, rotors A–D, wheels E/F,
    pumps G/H).

    Parameters
    ----------
    prefixes
        The vehicles' prefixes, as :func:`vehicle_entities` reads them (e.g.
        ``["world/fly", "world/drive"]`` or ``["world/vehicles/1"]``).
    collapse_panels
        Hide the viewer's blueprint, selection and time panels (for embedding).
    series
        The panels of each vehicle's tab: :data:`SERIES` (paper recording, the default)
        or :data:`LIVE_SERIES` (live view).
    plot_window_s
        Show only the last this many seconds before the time cursor in the time-series
        panels (the live view: a long mission stays quick to draw); None shows everything.
    live
        The live view's layout: the 3D world and a **Map** (``map``, Rerun's map view) as
        tabs, and the log and an **Events** log (``events``) as tabs below them.

    Returns
    -------
    rerun.blueprint.Blueprint
        Ready for ``RecordingStream.send_blueprint``.

    Raises
    ------
    ValueError
        If ``prefixes`` is empty or names a vehicle twice.
    """
    vehicles = [vehicle_entities(p) for p in prefixes]
    if not vehicles:
        raise ValueError("build_blueprint needs at least one vehicle prefix")
    keys = [v.key for v in vehicles]
    if len(set(keys)) != len(keys):
        raise ValueError(f"vehicle prefixes name a vehicle twice: {keys}")
    world = rrb.Spatial3DView(origin=WORLD, name="World (NED)")
    log = rrb.TextLogView(origin=LOG, name="Log")
    plots = rrb.Tabs(*[_plots_panel(v, series, plot_window_s) for v in vehicles], name="Time series")
    top: rrb.Container | rrb.View = world
    bottom: rrb.Container | rrb.View = log
    if live:
        top = rrb.Tabs(world, rrb.MapView(origin=MAP, name="Map"), name="World")
        bottom = rrb.Tabs(log, rrb.TextLogView(origin=EVENTS, name="Events"), name="Logs")
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(top, bottom, row_shares=[3, 1]), plots,
                       column_shares=[1, 1]),
        collapse_panels=collapse_panels,
    )


def log_world(rec: rr.RecordingStream) -> None:
    """Log the static world frame: NED axes (``ViewCoordinates.FRD``) at ``world``."""
    rec.log(WORLD, rr.ViewCoordinates.FRD, static=True)


def log_series_styles(rec: rr.RecordingStream, prefix: str,
                      series: Sequence[SeriesGroup] = SERIES) -> None:
    """Log the legend name and colour of each time series of a vehicle, once (static)."""
    v = vehicle_entities(prefix)
    for group in series:
        for s in group.series:
            rec.log(v.series(group.name, s.leaf),
                    rr.SeriesLines(names=s.label, colors=s.color, widths=1.5), static=True)


def log_group_styles(rec: rr.RecordingStream, prefix: str,
                     series: Sequence[SeriesGroup] = LIVE_SERIES) -> None:
    """Log the legend names and colours of grouped series (one entity per group, static)."""
    v = vehicle_entities(prefix)
    for group in series:
        rec.log(v.group(group.name),
                rr.SeriesLines(names=[s.label for s in group.series],
                               colors=[s.color for s in group.series],
                               widths=[1.5] * len(group.series)), static=True)


def _circle(center: np.ndarray, radius: float, normal_axis: int, n: int = 32) -> np.ndarray:
    """A closed polyline circle of ``radius`` about ``center``, normal to ``normal_axis``."""
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    u, w = [i for i in range(3) if i != normal_axis]
    pts = np.tile(center, (n + 1, 1)).astype(float)
    pts[:, u] += radius * np.cos(a)
    pts[:, w] += radius * np.sin(a)
    return pts


def rotor_positions(params: Params) -> np.ndarray:
    """Rotor hubs A, B, C, D in the FRD body frame (m), shape (4, 3).

    Eq. 13 gives each rotor a moment arm ``l`` about both x and y, and Table 1's roll
    and pitch rows put A, D on the left (-y) and A, B in front (+x): A front-left
    ``(l, -l)``, B front-right ``(l, l)``, C rear-right ``(-l, l)``, D rear-left ``(-l, -l)``.
    """
    arm = params.air.arm_m
    return np.array([[arm, -arm, 0.0], [arm, arm, 0.0], [-arm, arm, 0.0], [-arm, -arm, 0.0]])


def wheel_positions(params: Params) -> np.ndarray:
    """Wheel hubs E (left), F (right) in the FRD body frame (m), shape (2, 3).

    The differential-drive model (eq. 15–18) is planar about the axle midpoint, so the
    axle sits at the body origin with the wheels ``L/2`` either side.
    """
    half = params.ground.track_m / 2.0
    return np.array([[0.0, -half, 0.0], [0.0, half, 0.0]])


def pump_positions(params: Params) -> np.ndarray:
    """Pump nozzles G (port), H (starboard) in the FRD body frame (m), shape (2, 3).

    Eq. 25–27 give only the lateral offset ``B_y``; the pumps are drawn at the stern.
    """
    by = params.water.pump_offset_m
    stern = -params.air.arm_m
    return np.array([[stern, -by, 0.0], [stern, by, 0.0]])


#: Propeller radius for drawing: APC 10x4.7 (Fig. 3), 10 in diameter.
PROPELLER_RADIUS_M = 0.127


#: The body's marker (``body/marker``), in UI points: the vehicle stays visible at any zoom,
#: from its 0.5 m frame up close to a speck over a 200 m lake.
BODY_MARKER_RADIUS_UI = 9.0


def log_vehicle_geometry(rec: rr.RecordingStream, prefix: str, params: Params,
                         color: RGB = VEHICLE_COLORS[0], label: str | None = None) -> None:
    """Log the static body of one vehicle below ``world/<key>/body`` (FRD body frame).

    A box for the frame, the two diagonal arms, rotor discs A–D at the arm ends (eq. 13
    layout, front rotors red), the wheels E, F as vertical circles of radius ``R`` at
    ``±L/2``, the pumps G, H as forward thrust arrows at ``±B_y``, and the body axes; and
    a marker at the body origin of :data:`BODY_MARKER_RADIUS_UI` UI points (``body/marker``),
    so the vehicle is seen at any zoom (the metric body is drawn to scale inside it when
    zoomed in). Everything is ``static=True``: log it once; the pose on ``body`` moves it.

    Parameters
    ----------
    rec
        The stream to log to.
    prefix
        The vehicle's prefix (see :func:`vehicle_entities`).
    params
        Dimensions: ``air.arm_m``, ``ground.wheel_radius_m``, ``ground.track_m``,
        ``water.pump_offset_m``.
    color
        The colour of the frame, arms and marker.
    label
        The marker's label (the live view: the system id), or none.
    """
    v = vehicle_entities(prefix)
    arm = params.air.arm_m
    rotors = rotor_positions(params)
    wheels = wheel_positions(params)
    pumps = pump_positions(params)
    rec.log(v.body, rr.TransformAxes3D(axis_length=arm), static=True)
    rec.log(f"{v.body}/marker",
            rr.Points3D([[0.0, 0.0, 0.0]], radii=-BODY_MARKER_RADIUS_UI, colors=[(*color, 200)],
                        labels=None if label is None else [label], show_labels=label is not None),
            static=True)
    rec.log(f"{v.body}/frame",
            rr.Boxes3D(half_sizes=[[0.45 * arm, 0.35 * arm, 0.04]], colors=[color],
                       fill_mode="solid"), static=True)
    rec.log(f"{v.body}/arms",
            rr.LineStrips3D([rotors[[0, 2]], rotors[[1, 3]]], colors=[color], radii=0.008),
            static=True)
    hub_up = np.array([0.0, 0.0, -0.04])  # discs drawn just above the frame (z is down)
    rec.log(f"{v.body}/rotors",
            rr.LineStrips3D([_circle(c + hub_up, PROPELLER_RADIUS_M, 2) for c in rotors],
                            colors=[(230, 60, 60), (230, 60, 60), (90, 90, 90), (90, 90, 90)],
                            radii=0.005, labels=["A", "B", "C", "D"], show_labels=True),
            static=True)
    rec.log(f"{v.body}/wheels",
            rr.LineStrips3D([_circle(c, params.ground.wheel_radius_m, 1) for c in wheels],
                            colors=[(40, 40, 40)], radii=0.01, labels=["E", "F"],
                            show_labels=True),
            static=True)
    rec.log(f"{v.body}/pumps",
            rr.Arrows3D(origins=pumps, vectors=[[0.5 * arm, 0.0, 0.0]] * 2,
                        colors=[(30, 120, 220)], radii=0.01, labels=["G", "H"],
                        show_labels=True),
            static=True)


def log_target(rec: rr.RecordingStream, prefix: str, target_m: Sequence[float], *,
               static: bool = True, color: RGB = (250, 200, 0)) -> None:
    """Log the goal point ``target_m`` (NED, m) of a vehicle at ``world/<key>/target``.

    Parameters
    ----------
    rec
        The stream to log to.
    prefix
        The vehicle's prefix (see :func:`vehicle_entities`).
    target_m
        ``(x, y, z)`` NED.
    static
        Log once for the whole recording (a fixed goal); ``False`` logs at the stream's
        current time, for goals that change (live view).
    color
        The marker colour.
    """
    v = vehicle_entities(prefix)
    x, y, z = (float(c) for c in target_m)
    rec.log(v.target, rr.Points3D([[x, y, z]], radii=0.06, colors=[color],
                                  labels=[f"{v.key} target ({x:g}, {y:g}, {z:g})"],
                                  show_labels=True), static=static)
