"""The vehicle: one robot, three environments, the modes of DESIGN §2 and the mission.

:class:`Vehicle` owns the simulation state and decides, each control period, which
environment model and controller run (only that environment's actuators move, Table 1),
what the current target is, and when a mode or mission item is done. It does no I/O:
commands come in as method calls that return a :class:`Outcome`, events go out as
:class:`StatusText` entries in the :attr:`Vehicle.events` outbox (drained by the MAVLink
side; bounded, the oldest drop first if nobody drains it), and time is the vehicle's own sim
time, advanced by :meth:`Vehicle.advance`.

The unified state is the flying model's 16-vector (``amsim.physics.air``): NED position,
Euler angles, body velocity, body rates, rotor speeds. On the ground the rover model moves
``n, e, psi`` (eq. 18) with ``u``, ``r`` from the wheels; on water the vessel model moves
``n, e, psi, u, v, r`` (eq. 36); the other components stay level and still.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np

from amsim import closed_loop
from amsim.actuators import Environment, normalised
from amsim.battery import Battery, air_effort, ground_effort, water_effort
from amsim.control import drive as drive_ctl
from amsim.control import fly as fly_ctl
from amsim.control import sail as sail_ctl
from amsim.geo import Home
from amsim.geofence import Geofence
from amsim.land_detector import LandDetector, Touchdown, lift_shortfall, touchdown_text
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params, kernel
from amsim.physics import air, ground
from amsim.physics.frames import R_BE
from amsim.sensors import Navigation, SensorConfig, Truth
from amsim.vehicle_types import (
    ACCEPTED,
    ItemPhase,
    LandedState,
    MissionEvent,
    Outcome,
    Result,
    Severity,
    StatusText,
)
from amsim.world import SurfaceKind, World

PHYSICS_RATE_HZ = 400.0
CONTROL_TICKS = 8  # physics steps per vehicle update: 400 Hz / 8 = 50 Hz

# MAV_CMD numbers of the mission items the vehicle flies (DESIGN §4)
NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF = 16, 19, 20, 21, 22
NAV_DELAY, DO_SET_MODE, DO_JUMP, DO_CHANGE_SPEED = 93, 176, 177, 178
FRAME_GLOBAL, FRAME_MISSION, FRAME_GLOBAL_REL, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL_INT = 0, 2, 3, 5, 6


def _compiled(dispatcher, args: tuple):
    """The compiled entry point of a numba function for the types of ``args`` (loaded from
    numba's cache or compiled on first use). Calling it skips numba's per-call type
    dispatch, which costs ~4 µs a call for the parameter named tuples; the callers pass the
    same types every time (float64 arrays, and scalars made float/int/bool explicitly)."""
    return dispatcher.compile(tuple(dispatcher.typeof_pyval(a) for a in args))


def _environment_on(kind: SurfaceKind) -> Environment:
    """The environment of a robot resting on a surface of ``kind``."""
    return Environment.WATER if kind is SurfaceKind.WATER else Environment.GROUND


class Vehicle:
    """The robot, its modes and its mission; advance it with :meth:`advance`.

    Parameters
    ----------
    params : Params
        Every parameter; replace with :meth:`set_params` (takes effect at the next tick).
    home : Home
        Start position; the vehicle starts there, on the surface, disarmed, in DRIVE.
    world : World
        What is under the vehicle (ground height, water).
    """

    def __init__(self, params: Params, home: Home, world: World | None = None,
                 sensors: SensorConfig | None = None) -> None:
        self.origin = home  # the local NED frame's origin; fixed for the run
        self.home = home  # where RTL returns (DO_SET_HOME moves it)
        self.world = world or World.flat(home)
        self.time_s = 0.0
        self.armed = False
        self.x = np.zeros(air.N_STATE)
        self.x[5] = math.radians(home.heading_deg)
        kind, height_d = self.world.surface_at(0.0, 0.0)
        self.x[2] = height_d
        self.env = _environment_on(kind)
        self.mode = Mode.SAIL if self.env is Environment.WATER else Mode.DRIVE
        self.landed_state = LandedState.ON_GROUND
        self.events: deque[StatusText] = deque(maxlen=200)
        self.reached: deque[MissionEvent] = deque(maxlen=200)
        self.mission: tuple[MissionItem, ...] = ()
        self.fence = Geofence()
        self.fence_breach = ""  # why the fence is breached now ('' when it is not)
        self.mission_seq = 0
        self.mission_done = False
        self._phase = ItemPhase.START
        self._phase_until_s = 0.0
        self._jumps_left: dict[int, int] = {}
        self.speed_cap_m_s = math.inf
        self.actuators = np.zeros(8)
        self.last_touchdown_speed_m_s = 0.0
        self.max_touchdown_speed_m_s = 0.0  # largest touchdown speed of the run (m/s)
        self._land_detector = LandDetector()
        self._touching = True  # the truth rests on the surface (the estimator's contact)
        self._heave_m = 0.0  # depth below the floating rest (m, down), after a splash-down
        self._heave_rate_m_s = 0.0
        self._at_shore = False  # stopped at a shoreline (NAV_SHORE = 0), reported once
        self._parked_goal: tuple[float, float] | None = None  # see _surface_goal
        self._target = np.zeros(4)  # n, e, d, psi of the current goal
        self._ctrl_fly = np.zeros(fly_ctl.N_CTRL)
        self._ctrl_drive = np.zeros(drive_ctl.N_CTRL)
        self._ctrl_sail = np.zeros(sail_ctl.N_CTRL)
        self._return_home = False
        self.set_params(params)
        self.battery = Battery()
        self._battery_level = 0  # 0 ok, 1 low, 2 critical (failsafes fire once per level)
        # sensors + estimator; None: perfect sensors (the paper's assumption)
        self.nav = Navigation(sensors or SensorConfig(perfect=True), params)
        self.nav.update(Truth.of_vehicle(self, 0.0))
        self._wet = self.nav.water_detected
        self._hold_here()

    # ----------------------------------------------------------------- parameters
    def set_params(self, params: Params) -> None:
        """Use ``params`` from the next tick on (a gain change changes the response)."""
        self.params = params
        if hasattr(self, "nav"):
            self.nav.set_params(params)
        self._entry: dict = {}  # compiled entry points per numba function (see _compiled)
        self._k = {
            "air": kernel(params.air), "ground": kernel(params.ground),
            "water": kernel(params.water), "fly": kernel(params.fly),
            "drive": kernel(params.drive), "sail": kernel(params.sail),
            "limits": kernel(params.limits),
        }

    # ----------------------------------------------------------------- helpers
    def say(self, text: str, severity: Severity = Severity.INFO) -> None:
        """Queue a STATUSTEXT."""
        self.events.append(StatusText(self.time_s, severity, text))

    @property
    def surface(self) -> tuple[SurfaceKind, float]:
        """What is below the vehicle now, and its height (NED down, m)."""
        return self.surface_under(float(self.x[0]), float(self.x[1]))

    def surface_under(self, n_m: float, e_m: float) -> tuple[SurfaceKind, float]:
        """``World.surface_at(n, e)``, remembering the last point asked (an update asks for
        its new position twice: the shoreline check and the truth the sensors sample)."""
        memo = self.__dict__.get("_surface_memo")
        if memo is not None and memo[0] == n_m and memo[1] == e_m and memo[2] is self.world:
            return memo[3]
        out = self.world.surface_at(n_m, e_m)
        self._surface_memo = (n_m, e_m, self.world, out)
        return out

    @property
    def airborne(self) -> bool:
        return self.env is Environment.AIR

    @property
    def velocity_ned_m_s(self) -> np.ndarray:
        """Velocity in NED (m/s)."""
        if self.env is Environment.AIR:
            return R_BE(self.x[3], self.x[4], self.x[5]) @ self.x[6:9]
        c, s = math.cos(self.x[5]), math.sin(self.x[5])
        u, v = self.x[6], self.x[7]
        return np.array([c * u - s * v, s * u + c * v, 0.0])

    @property
    def height_above_surface_m(self) -> float:
        return float(self.surface[1] - self.x[2])

    @property
    def xe(self) -> np.ndarray:
        """What the vehicle believes its state is: the estimator's 16-vector (the truth
        before the estimator exists or with perfect sensors). Navigation decisions and the
        controllers use it; contact and the environment follow the truth :attr:`x`."""
        nav = getattr(self, "nav", None)
        return self.x if nav is None else nav.estimate

    def _x_err(self) -> np.ndarray:
        """Estimate minus truth (16), what the controllers see on top of the truth."""
        err = self.xe - self.x
        err[5] = (err[5] + math.pi) % (2.0 * math.pi) - math.pi
        return err

    def _hold_here(self) -> None:
        xe = self.xe
        self._target = np.array([xe[0], xe[1], xe[2], xe[5]])

    def _set_mode(self, mode: Mode) -> None:
        if mode not in (Mode.RTL, Mode.AUTO):
            self._return_home = False  # a return (RTL mode or mission item) ends here
        if mode is not self.mode:
            self.mode = mode
            self.say(f"Mode {mode.name}")

    def _surface_mode(self) -> Mode:
        return Mode.SAIL if self.env is Environment.WATER else Mode.DRIVE

    # ----------------------------------------------------------------- commands
    def arm(self, force: bool = False) -> Outcome:
        """Arm after the pre-arm checks (``force`` skips them, like MAV_CMD 400 p2 21196)."""
        if self.armed:
            return ACCEPTED
        if not force:
            reason = self.prearm_failure()
            if reason:
                self.say(f"Arming refused: {reason}", Severity.WARNING)
                return Outcome(Result.DENIED, reason)
        self.armed = True
        self._hold_here()
        self.say("Armed")
        return ACCEPTED

    def prearm_failure(self) -> str:
        """Why the vehicle may not arm now ('' if it may)."""
        if self.battery.remaining_pct <= self.params.failsafe.batt_crit_pct:
            return f"battery {self.battery.remaining_pct:.0f}% is at or below critical"
        if self.mode in (Mode.AUTO,) and not self.mission:
            return "AUTO without a mission"
        return ""

    def disarm(self, force: bool = False) -> Outcome:
        """Disarm; refused in the air unless ``force`` (the motors stop, it falls)."""
        if not self.armed:
            return ACCEPTED
        if self.airborne and not force:
            self.say("Disarm refused: airborne", Severity.WARNING)
            return Outcome(Result.DENIED, "airborne: land first or force")
        self.armed = False
        self.say("Disarmed")
        return ACCEPTED

    def set_mode(self, mode: Mode) -> Outcome:
        """Change mode, refused with a reason when it does not fit the environment."""
        reason = self._mode_refusal(mode)
        if reason:
            self.say(f"{mode.name} refused: {reason}", Severity.WARNING)
            return Outcome(Result.DENIED, reason)
        if mode is Mode.TAKEOFF:
            return self.takeoff(self.params.nav.takeoff_alt_m)
        if mode is Mode.LAND:
            return self.land()
        if mode is Mode.RTL:
            return self.return_to_launch()
        if mode is Mode.AUTO:
            return self.start_mission()
        self._set_mode(mode)
        self._hold_here()
        return ACCEPTED

    def _mode_refusal(self, mode: Mode) -> str:
        if mode is Mode.DRIVE and self.env is not Environment.GROUND:
            return "not on ground: " + ("airborne, LAND first" if self.airborne else "on water")
        if mode is Mode.SAIL and self.env is not Environment.WATER:
            return "not on water: " + ("airborne, LAND first" if self.airborne else "on dry land")
        if mode is Mode.FLY and not self.airborne:
            return "not airborne: use TAKEOFF"
        if mode is Mode.LAND and not self.airborne:
            return "not airborne"
        if mode is Mode.TAKEOFF and not self.armed:
            return "disarmed: arm first"
        if mode is Mode.AUTO and not self.mission:
            return "no mission uploaded"
        return ""

    def takeoff(self, alt_m: float | None = None) -> Outcome:
        """Climb to ``alt_m`` above the surface (default NAV_TKO_ALT), then FLY."""
        if not self.armed:
            self.say("Takeoff refused: disarmed", Severity.WARNING)
            return Outcome(Result.DENIED, "disarmed: arm first")
        alt = self.params.nav.takeoff_alt_m if alt_m is None or not math.isfinite(alt_m) else alt_m
        ceiling = self.params.limits.altitude_max_m
        reason = lift_shortfall(self.params)
        if reason:
            reason = f"no lift: {reason}"
        elif alt <= 0.0 or alt > ceiling:
            reason = f"takeoff altitude {alt:g} m outside 0..{ceiling:g} m (LIM_ALT_MAX)"
        if reason:
            self.say(f"Takeoff refused: {reason}", Severity.WARNING)
            return Outcome(Result.DENIED, reason)
        self._begin_takeoff(alt)
        self._set_mode(Mode.TAKEOFF)
        return ACCEPTED

    def _begin_takeoff(self, alt_m: float) -> None:
        if not self.airborne:
            self.env = Environment.AIR
            self.landed_state = LandedState.TAKEOFF
            self._ctrl_fly[:] = 0.0
            self.x[6:12] = 0.0
            self._heave_m = self._heave_rate_m_s = 0.0
            self._at_shore = False
            self.actuators = np.zeros(8)  # wheels or pumps stop; the rotors spin up next
            self._land_detector.reset()
            self.say(f"Takeoff to {alt_m:.1f} m")
        xe = self.xe
        self._target = np.array([xe[0], xe[1], self._surface_d_est() - alt_m, xe[5]])

    def land(self) -> Outcome:
        """Descend onto what is below; on touchdown switch to DRIVE or SAIL."""
        if not self.airborne:
            return Outcome(Result.DENIED, "not airborne")
        self._begin_land(self.xe[0], self.xe[1])
        self._set_mode(Mode.LAND)
        return ACCEPTED

    def _surface_d_est(self) -> float:
        """The surface below in the estimator's frame (NED down, m): the map's height at the
        true position shifted by the estimate's altitude error."""
        return float(self.surface[1] + (self.xe[2] - self.x[2]))

    def _begin_land(self, n_m: float, e_m: float) -> None:
        self.landed_state = LandedState.LANDING
        self._target = np.array([n_m, e_m, self.xe[2], self.xe[5]])
        self.say("Landing")

    def return_to_launch(self) -> Outcome:
        """Return home: on the surface if home is reachable there, else by air, and land."""
        if not self.armed:
            return Outcome(Result.DENIED, "disarmed")
        self._return_home = True
        self._set_mode(Mode.RTL)
        self._rtl_begin()
        return ACCEPTED

    def _rtl_begin(self) -> None:
        hn, he, _ = self.home_ned
        xe = self.xe
        if not self.airborne and self._reachable_on_surface(hn, he):
            self._target = np.array([hn, he, xe[2], xe[5]])
            return
        if not self.airborne:
            self._begin_takeoff(self.params.nav.rtl_alt_m)
        alt_d = min(xe[2], self._surface_d_est() - self.params.nav.rtl_alt_m)
        self._target = np.array([hn, he, alt_d, xe[5]])

    def _reachable_on_surface(self, n_m: float, e_m: float) -> bool:
        """Whether (n, e) can be reached without flying: the straight way is all of one
        kind, or the robot crosses shorelines (NAV_SHORE = 1) as the amphibian it is."""
        if self.params.nav.shore_action >= 0.5:
            return True
        here, there = (float(self.xe[0]), float(self.xe[1])), (n_m, e_m)
        return (self.world.surface_at(*there)[0] is self.world.surface_at(*here)[0]
                and self.world.connected(here, there))

    def _home_dist_m(self) -> float:
        hn, he, _ = self.home_ned
        return math.hypot(self.xe[0] - hn, self.xe[1] - he)

    def goto(self, n_m: float, e_m: float, d_m: float | None = None) -> Outcome:
        """Guided go-to (DO_REPOSITION, SET_POSITION_TARGET_*) in FLY, DRIVE or SAIL."""
        if not all(math.isfinite(v) for v in (n_m, e_m)):
            return Outcome(Result.DENIED, "target is not finite")
        if self.mode in (Mode.HOLD, Mode.AUTO, Mode.RTL):
            self._set_mode(Mode.FLY if self.airborne else self._surface_mode())
        if self.mode not in (Mode.FLY, Mode.DRIVE, Mode.SAIL):
            return Outcome(Result.TEMPORARILY_REJECTED, f"busy in {self.mode.name}")
        xe = self.xe
        d = xe[2] if d_m is None or not math.isfinite(d_m) or not self.airborne else d_m
        self._target = np.array([n_m, e_m, d, xe[5]])
        self.say(f"Going to {n_m:.1f} N {e_m:.1f} E")
        return ACCEPTED

    def set_speed(self, speed_m_s: float) -> Outcome:
        """DO_CHANGE_SPEED: cap the horizontal speed (m/s; -1 or 0 resets)."""
        if not math.isfinite(speed_m_s) or speed_m_s < -1.0:
            return Outcome(Result.DENIED, f"speed {speed_m_s} is not valid")
        self.speed_cap_m_s = math.inf if speed_m_s <= 0.0 else speed_m_s
        return ACCEPTED

    def set_home(self, home: Home) -> None:
        """Move home (DO_SET_HOME); the local frame stays where it is."""
        self.home = replace(home)
        self.say(f"Home set to {home.lat_deg:.7f}, {home.lon_deg:.7f}, {home.alt_m:.1f} m")

    @property
    def home_ned(self) -> tuple[float, float, float]:
        """Home in the local frame (m) (kept while home and origin stay the same objects)."""
        memo = self.__dict__.get("_home_ned_memo")
        if memo is not None and memo[0] is self.home and memo[1] is self.origin:
            return memo[2]
        ned = self.origin.ned_from_lla(self.home.lat_deg, self.home.lon_deg, self.home.alt_m)
        self._home_ned_memo = (self.home, self.origin, ned)
        return ned

    # ----------------------------------------------------------------- mission
    def set_mission(self, items: tuple[MissionItem, ...]) -> None:
        """Replace the mission (already validated and complete)."""
        self.mission = tuple(items)
        self.mission_seq = 0
        self.mission_done = False
        self._phase = ItemPhase.START
        self._jumps_left = {}
        if self.mode is Mode.AUTO and not self.mission:
            self._set_mode(Mode.FLY if self.airborne else self._surface_mode())
            self._hold_here()

    def set_mission_current(self, seq: int) -> Outcome:
        if not 0 <= seq < max(len(self.mission), 1):
            return Outcome(Result.DENIED, f"no mission item {seq}")
        self.mission_seq = seq
        self.mission_done = False
        self._phase = ItemPhase.START
        return ACCEPTED

    def start_mission(self, first: int | None = None) -> Outcome:
        """MISSION_START / AUTO: run the mission from ``first`` (or the current item)."""
        if not self.mission:
            self.say("Mission start refused: no mission", Severity.WARNING)
            return Outcome(Result.DENIED, "no mission uploaded")
        if not self.armed:
            self.say("Mission start refused: disarmed", Severity.WARNING)
            return Outcome(Result.DENIED, "disarmed: arm first")
        if first is not None:
            out = self.set_mission_current(first)
            if not out.ok:
                return out
        if self.mission_done:
            self.mission_seq = 0
            self.mission_done = False
        self._phase = ItemPhase.START
        self._jumps_left = {}
        self._set_mode(Mode.AUTO)
        return ACCEPTED

    def _item_ned(self, item: MissionItem) -> tuple[float, float, float | None]:
        """North, east (m) and down (m, or None when the item has no altitude)."""
        if item.frame in (FRAME_GLOBAL, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL, FRAME_GLOBAL_REL_INT):
            if item.x == 0 and item.y == 0:
                n, e = float(self.xe[0]), float(self.xe[1])
            else:
                n, e, _ = self.origin.ned_from_lla(item.x / 1e7, item.y / 1e7, self.origin.alt_m)
            if item.frame in (FRAME_GLOBAL, FRAME_GLOBAL_INT):
                d = self.origin.alt_m - item.z
            else:
                d = self.home_ned[2] - item.z
            return n, e, d
        return float(self.xe[0]), float(self.xe[1]), None

    def _mission_step(self) -> None:
        """Run the current mission item (called every vehicle update in AUTO)."""
        for _ in range(len(self.mission) + 1):  # DO_ items complete at once
            if self.mission_seq >= len(self.mission):
                if not self.mission_done:
                    self.mission_done = True
                    self.say("Mission complete")
                    self._set_mode(Mode.HOLD)
                    self._hold_here()
                return
            item = self.mission[self.mission_seq]
            if not self._run_item(item):
                return
            self.reached.append(MissionEvent(self.time_s, item.seq))
            if item.command in (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND, NAV_LOITER_TIME, NAV_DELAY,
                                NAV_RETURN_TO_LAUNCH):
                self.say(f"Reached item #{item.seq}")
            self.mission_seq += 1
            self._phase = ItemPhase.START

    def _run_item(self, item: MissionItem) -> bool:
        """Advance ``item``; True when it is complete."""
        cmd, start = item.command, self._phase is ItemPhase.START
        self._phase = ItemPhase.RUNNING if start else self._phase
        nav = self.params.nav
        if cmd == NAV_TAKEOFF:
            _, _, d = self._item_ned(item)
            alt = -d if d is not None and -d > 0 else nav.takeoff_alt_m
            if start:
                self._begin_takeoff(min(alt, self.params.limits.altitude_max_m))
            return self.airborne and abs(self.xe[2] - self._target[2]) < nav.arrive_alt_m
        if cmd == NAV_WAYPOINT:
            n, e, d = self._item_ned(item)
            xe = self.xe
            if start:
                keep_d = xe[2] if (d is None or not self.airborne) else d
                self._target = np.array([n, e, keep_d, xe[5]])
            if self._phase is ItemPhase.HOLDING:
                return self.time_s >= self._phase_until_s
            radius = item.param2 if item.param2 > 0 else nav.wp_radius_m
            dist = math.hypot(xe[0] - n, xe[1] - e)
            alt_ok = (not self.airborne) or abs(xe[2] - self._target[2]) < nav.arrive_alt_m
            if dist <= radius and alt_ok:
                if item.param1 > 0:
                    self._phase = ItemPhase.HOLDING
                    self._phase_until_s = self.time_s + item.param1
                    return False
                return True
            return False
        if cmd == NAV_LAND:
            if start:
                if not self.airborne:
                    return True
                n, e, _ = self._item_ned(item)
                self._begin_land(n, e)
            return not self.airborne
        if cmd in (NAV_LOITER_TIME, NAV_DELAY):
            if start:
                self._hold_here()
                self._phase_until_s = self.time_s + max(item.param1, 0.0)
            return self.time_s >= self._phase_until_s
        if cmd == NAV_RETURN_TO_LAUNCH:
            if start:
                self._return_home = True
                self._rtl_begin()
            return not self._return_home
        if cmd == DO_CHANGE_SPEED:
            self.set_speed(item.param2)
            return True
        if cmd == DO_JUMP:
            target, repeat = int(item.param1), int(item.param2)
            left = self._jumps_left.setdefault(item.seq, repeat)
            if left != 0:
                if left > 0:
                    self._jumps_left[item.seq] = left - 1
                self.mission_seq = target - 1  # +1 when this item completes
            return True
        if cmd == DO_SET_MODE:
            return self._mission_set_mode(item)
        return True

    def _mission_set_mode(self, item: MissionItem) -> bool:
        """DO_SET_MODE inside AUTO: DRIVE/SAIL/FLY choose locomotion and AUTO goes on;
        any other mode is switched to and leaves AUTO (as ArduPilot does)."""
        try:
            mode = Mode.from_do_set_mode(item.param2, item.param3)
        except ValueError:
            self.say(f"Item #{item.seq}: unknown mode", Severity.WARNING)
            return True
        if mode in (Mode.DRIVE, Mode.SAIL, Mode.FLY):
            reason = self._mode_refusal(mode)
            if reason:
                self.say(f"Item #{item.seq}: {mode.name} refused: {reason}", Severity.WARNING)
                self._set_mode(Mode.HOLD)
                self._hold_here()
                return False
            return True
        self.set_mode(mode)
        return False

    # ----------------------------------------------------------------- simulation
    def _run(self, dispatcher, *args):
        """``dispatcher(*args)`` through its compiled entry point (:func:`_compiled`)."""
        fn = self._entry.get(dispatcher)
        if fn is None:
            fn = self._entry[dispatcher] = _compiled(dispatcher, args)
        return fn(*args)

    def advance(self, ticks: int = CONTROL_TICKS) -> None:
        """Run ``ticks`` physics steps with the current commands, then update the modes."""
        dt = 1.0 / PHYSICS_RATE_HZ
        if self.env is Environment.AIR:
            self._advance_air(ticks, dt)
        elif self.env is Environment.GROUND:
            self._advance_ground(ticks, dt)
        else:
            self._advance_water(ticks, dt)
        self.time_s += ticks * dt
        # touching the surface, the estimator holds its altitude to the map's under its
        # position (the ground-contact constraint, docs/sensors.md)
        xe, touching = self.xe, self._touching or not self.airborne
        self.nav.update(Truth.of_vehicle(self, ticks * dt), self.world.surface_at(
            float(xe[0]), float(xe[1]))[1] if touching else None)
        if self.nav.water_detected is not self._wet:  # the paper's water sensor (SparkFun H2O)
            self._wet = self.nav.water_detected
            self.say("Water sensor: wet" if self._wet else "Water sensor: dry")
        self._battery_failsafe()
        self._fence_failsafe()
        if self.mode is Mode.AUTO:
            self._mission_step()

    def _advance_air(self, ticks: int, dt: float) -> None:
        k, nav = self._k, self.params.nav
        kind, surf_d = self.surface
        target = fly_ctl.make_target(
            self._target[0], self._target[1], self._target[2], self._target[3],
            min(nav.fly_speed_m_s, self.speed_cap_m_s), nav.climb_speed_m_s)
        if self.landed_state is LandedState.LANDING:
            target[2] = self._surface_d_est() + 1.0  # aim below the surface; contact stops it
            target[5] = nav.land_speed_m_s
        self.x, self._ctrl_fly, last, impact = self._run(
            closed_loop.run_fly_estimated,
            self.x, target, self._ctrl_fly, self.world.wind_ned(self.time_s), k["fly"],
            k["limits"], k["air"], float(dt), int(ticks), False, float(surf_d), bool(self.armed),
            self._x_err())
        cmd = last[0, 16:20]  # rotor commands of the last step (0 when disarmed)
        self.actuators = normalised(Environment.AIR, cmd, self.params)
        self.last_touchdown_speed_m_s = max(self.last_touchdown_speed_m_s, impact)
        self.battery.drain(Environment.AIR, air_effort(cmd, self.params), ticks * dt)
        self._air_update(kind, surf_d, impact)

    def _advance_ground(self, ticks: int, dt: float) -> None:
        k = self._k
        x3 = np.array([self.x[0], self.x[1], self.x[5]])
        err = self._x_err()
        vmax = self.speed_cap_m_s if self.armed else 0.0
        tn, te = self._surface_goal()
        x3, self._ctrl_drive, last = self._run(
            closed_loop.run_drive_estimated, x3, drive_ctl.make_target(tn, te, vmax),
            self._ctrl_drive, k["drive"], k["limits"], k["ground"], float(dt), int(ticks), False,
            np.array([err[0], err[1], err[5]]))
        wheels = last[0, 3:5]
        u, r = self._run(ground.body_velocity, float(wheels[0]), float(wheels[1]), k["ground"])
        kind, surf_d = self.surface_under(float(x3[0]), float(x3[1]))
        if self._at_shoreline(kind, Environment.GROUND):
            return
        self._settle_on_surface(x3[0], x3[1], x3[2], surf_d)
        self.x[6], self.x[11] = u, r
        # at a crossing the wheels stop and the pumps take over from the next update
        self.actuators = (normalised(Environment.GROUND, wheels, self.params)
                          if self.env is Environment.GROUND else np.zeros(8))
        self.battery.drain(Environment.GROUND, ground_effort(u, self.params), ticks * dt)
        self._surface_update()

    def _advance_water(self, ticks: int, dt: float) -> None:
        k = self._k
        x6 = np.array([self.x[0], self.x[1], self.x[5], self.x[6], self.x[7], self.x[11]])
        err = self._x_err()
        tn, te = self._surface_goal()
        tgt = sail_ctl.make_target(tn, te, self.speed_cap_m_s if self.armed else 0.0)
        x6, self._ctrl_sail, last = self._run(
            closed_loop.run_sail_estimated, x6, tgt, self._ctrl_sail,
            self.hull_disturbance(),
            k["sail"], k["limits"], k["water"], float(self.params.air.mass_kg),
            float(self.params.air.Izz_kg_m2), float(dt), int(ticks), False,
            np.array([err[0], err[1], err[5], err[6], err[7], err[11]]))
        pumps = last[0, 6:8]
        kind, surf_d = self.surface_under(float(x6[0]), float(x6[1]))
        if self._at_shoreline(kind, Environment.WATER):
            return
        self._settle_on_surface(x6[0], x6[1], x6[2], surf_d)
        self.x[6], self.x[7], self.x[11] = x6[3], x6[4], x6[5]
        self._heave(ticks * dt)
        self.actuators = (normalised(Environment.WATER, pumps, self.params)
                          if self.env is Environment.WATER else np.zeros(8))
        self.battery.drain(Environment.WATER, water_effort(float(pumps.sum())), ticks * dt)
        self._surface_update()

    def hull_disturbance(self) -> np.ndarray:
        """Current, wind and wave forces on the hull now (``World.water_disturbance``) for
        the live parameters: the mass a PARAM_SET gave, the added masses, the air density."""
        return self.world.water_disturbance(self.time_s, float(self.x[5]), float(self.x[0]),
                                            float(self.x[1]), params=self.params)

    def _surface_goal(self) -> tuple[float, float]:
        """Where the rover or boat steers to. Once at its goal (within NAV_WP_RADIUS of the
        estimate) it parks: it aims at wherever it believes it is, so it does not chase the
        GPS error, until the estimate wanders NAV_LOIT_R away or the goal changes (like
        ArduPilot Rover's LOIT_RADIUS)."""
        nav, xe, goal = self.params.nav, self.xe, (float(self._target[0]), float(self._target[1]))
        dist = math.hypot(xe[0] - goal[0], xe[1] - goal[1])
        if self._parked_goal != goal or dist > nav.loiter_radius_m:
            self._parked_goal = None
        if self._parked_goal is None and dist < nav.wp_radius_m:
            self._parked_goal = goal
        return (float(xe[0]), float(xe[1])) if self._parked_goal is not None else goal

    def _heave(self, duration_s: float) -> None:
        """Float after a splash-down: buoyancy rho g A_wp z and a damper bring the hull back
        to its floating rest (z = 0, a linear mass-spring-damper in heave, semi-implicit
        Euler at the physics rate). The vessel model itself is planar (eq. 36)."""
        if self._heave_m == 0.0 and self._heave_rate_m_s == 0.0:
            return
        w, m = self.params.water, self.params.air.mass_kg
        k_N_m = w.rho_water_kg_m3 * self.params.air.g_m_s2 * w.waterplane_area_m2
        c = 2.0 * w.heave_damping_ratio * math.sqrt(k_N_m * m)
        dt = 1.0 / PHYSICS_RATE_HZ
        z, zd = self._heave_m, self._heave_rate_m_s
        for _ in range(max(1, round(duration_s / dt))):
            zd += (-(k_N_m * z) - c * zd) / m * dt
            z += zd * dt
        if abs(z) < 1e-5 and abs(zd) < 1e-4:
            z, zd = 0.0, 0.0
        self._heave_m, self._heave_rate_m_s = z, zd
        self.x[2] += z
        self.x[8] = zd

    def _at_shoreline(self, kind: SurfaceKind, env: Environment) -> bool:
        """Handle the surface under a driving or sailing robot's new position being of
        another ``kind``; True when it stopped there (the step is undone). NAV_SHORE = 1
        crosses and switches locomotion (the mode follows: DRIVE <-> SAIL, AUTO stays AUTO);
        0 stops at the shoreline in HOLD and says so."""
        new_env = _environment_on(kind)
        if new_env is env:
            self._at_shore = False
            return False
        if self.params.nav.shore_action >= 0.5:
            self.env = new_env
            self._ctrl_drive[:] = 0.0
            self._ctrl_sail[:] = 0.0
            self._heave_m = self._heave_rate_m_s = 0.0
            if new_env is Environment.WATER:
                self.say("Shoreline: entered the water, sailing")
            else:
                self.say("Shoreline: beached, driving")
            if self.mode in (Mode.DRIVE, Mode.SAIL):
                self._set_mode(self._surface_mode())
            return False
        # stop: stay where the surface is still ours, still
        self.x[6:16] = 0.0
        self.actuators = np.zeros(8)
        if not self._at_shore:
            self._at_shore = True
            what = "water" if new_env is Environment.WATER else "dry land"
            self.say(f"Stopped at the shoreline: {what} ahead (NAV_SHORE = 0)", Severity.WARNING)
            self._set_mode(Mode.HOLD)
            self._hold_here()
        return True

    def _settle_on_surface(self, n_m: float, e_m: float, psi_rad: float, surface_d_m: float) -> None:
        """Put the state at (n, e, psi) on the surface there (its height ``surface_d_m``,
        NED down), level, still, rotors stopped; the caller then sets the planar velocities
        its model moves."""
        self.x[0], self.x[1], self.x[5] = n_m, e_m, psi_rad
        self.x[2] = surface_d_m
        self.x[3:5] = 0.0
        self.x[6:16] = 0.0

    def _air_update(self, kind: SurfaceKind, surf_d: float, impact: float) -> None:
        nav = self.params.nav
        on_surface = self._touching = bool(self.x[2] >= surf_d - 1e-6)
        if self.landed_state is LandedState.TAKEOFF and surf_d - self.x[2] > 0.5 * nav.takeoff_alt_m:
            self.landed_state = LandedState.IN_AIR
        if self.mode is Mode.TAKEOFF and abs(self.xe[2] - self._target[2]) < nav.arrive_alt_m:
            self.landed_state = LandedState.IN_AIR
            self.say("Takeoff complete")
            self._set_mode(Mode.FLY)
        if (self._return_home and self.landed_state is not LandedState.LANDING
                and self._home_dist_m() < nav.wp_radius_m):
            hn, he, _ = self.home_ned
            self._begin_land(hn, he)
        if not on_surface:
            self.last_touchdown_speed_m_s = 0.0  # a brush with the surface is no touchdown
        cause = (Touchdown.FALL if not self.armed else Touchdown.LANDING
                 if self.landed_state is LandedState.LANDING else Touchdown.DETECTED)
        climb_m_s = -float(self.velocity_ned_m_s[2]) if on_surface else 0.0
        rested = self._land_detector.update(self.time_s, on_surface, climb_m_s, nav.land_detect_s)
        if on_surface and (cause is not Touchdown.DETECTED or rested):
            self._touchdown(kind, cause)

    def _touchdown(self, kind: SurfaceKind, cause: Touchdown) -> None:
        """On the surface: the environment below takes over (its mode, or AUTO goes on after
        a landing); ``cause`` words the report (``amsim.land_detector``)."""
        speed = self.last_touchdown_speed_m_s
        self.max_touchdown_speed_m_s = max(self.max_touchdown_speed_m_s, speed)
        self.env = _environment_on(kind)
        self.landed_state = LandedState.ON_GROUND
        self.x[3:5] = 0.0
        self.x[6:16] = 0.0
        self.actuators = np.zeros(8)  # rotors off; wheels or pumps from the next update
        self._ctrl_drive[:] = 0.0
        self._ctrl_sail[:] = 0.0
        where = "water" if kind is SurfaceKind.WATER else "ground"
        energy_J = 0.5 * self.params.air.mass_kg * speed ** 2
        hard = speed > self.params.nav.hard_landing_m_s
        if kind is SurfaceKind.WATER:
            # buoyancy and water drag take over: the hull dips with the touchdown speed
            self._heave_m, self._heave_rate_m_s = 0.0, speed
        self.last_touchdown_speed_m_s = 0.0
        self._return_home = False
        self._land_detector.reset()
        planned, shortfall = cause is Touchdown.LANDING, lift_shortfall(self.params)
        if cause is Touchdown.DETECTED and shortfall:
            self.say(f"No lift: {shortfall}", Severity.WARNING)
        if self.mode is not Mode.AUTO or not planned:  # an unplanned touchdown ends AUTO
            self._set_mode(self._surface_mode())
        self.say(touchdown_text(cause, where, speed, energy_J, hard, self._surface_mode().name),
                 Severity.CRITICAL if hard and not planned else
                 Severity.WARNING if hard or not planned else Severity.INFO)
        self._hold_here()

    def _surface_update(self) -> None:
        if self._return_home and self._home_dist_m() < self.params.nav.wp_radius_m:
            self._return_home = False
            self.say("Home reached")
            if self.mode is Mode.RTL:
                self._set_mode(Mode.HOLD)
            self._hold_here()

    def failsafe_action(self, action: int) -> None:
        """Run a failsafe action: 1 HOLD, 2 RTL, 3 LAND (0 does nothing)."""
        if action == 1:
            self.set_mode(Mode.HOLD)
        elif action == 2:
            self.return_to_launch()
        elif action == 3:
            if self.airborne:
                self.land()
            else:
                self.set_mode(Mode.HOLD)

    def set_fence(self, items: tuple[MissionItem, ...]) -> None:
        """Replace the geofence with a (validated, complete) FENCE mission."""
        self.fence = Geofence.from_items(items, self.origin)

    @property
    def failsafe_active(self) -> bool:
        """A battery or fence failsafe is in force (HEARTBEAT reports MAV_STATE_CRITICAL)."""
        return self._battery_level > 0 or bool(self.fence_breach)

    def _fence_failsafe(self) -> None:
        fs = self.params.failsafe
        reason = ""
        if fs.fence_enable >= 0.5 and self.armed:
            xe = self.xe
            reason = self.fence.breach(float(xe[0]), float(xe[1]))
            ceiling_m = self.params.limits.altitude_max_m + fs.fence_alt_margin_m
            if not reason and self.home_ned[2] - xe[2] > ceiling_m:
                reason = f"above the {ceiling_m:g} m ceiling"
        if reason and not self.fence_breach:
            self.fence_breach = reason
            self.say(f"Failsafe: geofence breach: {reason}", Severity.CRITICAL)
            if self.mode not in (Mode.RTL, Mode.LAND):
                self.failsafe_action(int(fs.fence_action))
        elif not reason and self.fence_breach:
            self.fence_breach = ""
            self.say("Geofence breach cleared", Severity.NOTICE)

    def _battery_failsafe(self) -> None:
        fs, pct = self.params.failsafe, self.battery.remaining_pct
        level = 2 if pct <= fs.batt_crit_pct else 1 if pct <= fs.batt_low_pct else 0
        if level > self._battery_level:
            self._battery_level = level
            name, action = (("critical", fs.batt_crit_action) if level == 2
                            else ("low", fs.batt_low_action))
            self.say(f"Failsafe: battery {name} {pct:.0f}%", Severity.CRITICAL)
            if self.armed:
                self.failsafe_action(int(action))

    # ----------------------------------------------------------------- telemetry
    def position_lla(self) -> tuple[float, float, float]:
        """Latitude, longitude (deg), altitude AMSL (m)."""
        return self.origin.lla_from_ned(float(self.x[0]), float(self.x[1]), float(self.x[2]))
