"""The autopilot: modes (DESIGN §2) and their transitions, arming, the commands, the
mission, the failsafes — seeing the estimate, never the truth.

:class:`Autopilot` decides, each control period, what the plant steers to
(:meth:`setpoint`, from :class:`amsim.autopilot.guidance.Guidance`), and, from what the
plant reports (:class:`amsim.plant.PlantStep`: contact, shoreline) and the navigation's
estimate, when a mode or a mission item is done. What it knows of the plant comes through
named signals only (docs/architecture.md): the environment the plant is in, its contact
with the surface, the surface below as a range-finder sees it, the battery monitor. No
I/O: commands are method calls that return an :class:`Outcome`, events go out as
:class:`StatusText` entries in :attr:`events` (bounded, the oldest drop first).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np

from amsim.actuators import Environment
from amsim.autopilot.failsafes import Failsafes
from amsim.autopilot.failure_reactions import FailureReactions
from amsim.autopilot.guidance import Guidance
from amsim.autopilot.land_detector import LandDetector, Touchdown, lift_shortfall, touchdown_text
from amsim.autopilot.manual import ManualControl, Sticks
from amsim.autopilot.mission import MissionExecutor
from amsim.autopilot.speed import Speeds
from amsim.autopilot.types import (
    ACCEPTED,
    ItemPhase,
    LandedState,
    MissionEvent,
    Outcome,
    Result,
    Severity,
    StatusText,
)
from amsim.geo import Home
from amsim.geofence import Geofence
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params
from amsim.physics import state as ix
from amsim.plant import Contact, Plant, PlantStep, Setpoint
from amsim.world import SurfaceKind, World

# enum members read every control period, looked up once (a member read from its class
# costs ~0.1 us in Python 3.11, a module global ~0.01 us)
_AIR, _AUTO, _TAKEOFF_MODE = Environment.AIR, Mode.AUTO, Mode.TAKEOFF
_TAKEOFF, _IN_AIR, _LANDING = LandedState.TAKEOFF, LandedState.IN_AIR, LandedState.LANDING


class Autopilot(Guidance, Failsafes, FailureReactions):
    """Modes, commands, mission and failsafes of one robot.

    Parameters
    ----------
    params : Params
        Every parameter (replace with :meth:`set_params`).
    origin, home : Home
        The local frame's origin (fixed) and where RTL returns (DO_SET_HOME moves it).
    plant : Plant
        The robot it commands (its signals: environment, contact, battery) and the map
        of its world (what is reachable on the surface).
    nav : Navigation
        Its estimate of the state (:attr:`xe`).
    """

    def __init__(self, params: Params, origin: Home, home: Home, plant: Plant, nav) -> None:
        self.params = params
        self.origin, self.home = origin, home
        self.plant, self.nav = plant, nav
        self.armed = False
        self.mode = Mode.SAIL if plant.env is Environment.WATER else Mode.DRIVE
        self.landed_state = LandedState.ON_GROUND
        self.events: deque[StatusText] = deque(maxlen=200)
        self.reached: deque[MissionEvent] = deque(maxlen=200)
        self.executor = MissionExecutor()
        self.fence = Geofence()
        self.fence_breach = ""  # why the fence is breached now ('' when it is not)
        self.speeds = Speeds()  # what DO_CHANGE_SPEED asked (amsim.autopilot.speed)
        self._land_detector = LandDetector()
        self.manual = ManualControl()  # the sticks (DESIGN §8)
        self._parked_goal: tuple[float, float] | None = None  # see _surface_goal
        self._target = np.zeros(4)  # n, e, d, psi of the current goal
        self._return_home = False
        self._battery_level = 0  # 0 ok, 1 low, 2 critical (failsafes fire once per level)
        self._wet = nav.water_detected
        self._landed_at: tuple[float, float, float] | None = None  # time, n, e of a landing
        self._hold_here()

    # ----------------------------------------------------------------- signals
    @property
    def xe(self) -> np.ndarray:
        """The estimate (16-vector): what every decision here uses."""
        return self.nav.estimate

    @property
    def time_s(self) -> float:
        return self.plant.time_s

    @property
    def world(self) -> World:
        return self.plant.world

    @property
    def env(self) -> Environment:
        """The environment the plant moves in (a plant signal)."""
        return self.plant.env

    @property
    def airborne(self) -> bool:
        return self.plant.env is _AIR

    @property
    def battery(self):
        """The battery monitor (the plant's pack)."""
        return self.plant.battery

    @property
    def mission(self) -> tuple[MissionItem, ...]:
        return self.executor.items

    def say(self, text: str, severity: Severity = Severity.INFO) -> None:
        """Queue a STATUSTEXT."""
        self.events.append(StatusText(self.time_s, severity, text))

    def _set_mode(self, mode: Mode) -> None:
        if mode not in (Mode.RTL, Mode.AUTO):
            self._return_home = False  # a return (RTL mode or mission item) ends here
        if mode is not self.mode:
            self.mode = mode
            self.say(f"Mode {mode.name}")

    def _surface_mode(self) -> Mode:
        return Mode.SAIL if self.env is Environment.WATER else Mode.DRIVE

    # ----------------------------------------------------------------- each update
    def on_plant_step(self, step: PlantStep) -> None:
        """What the plant's step means for the modes: takeoff done, touchdown (flying);
        a shoreline crossed or stopped at, home reached (on the surface)."""
        if step.contact is not None:
            self._air_update(step.contact)
            return
        shore = step.shoreline
        if step.stopped:
            if shore is not None and shore.first:
                what = "water" if shore.new_env is Environment.WATER else "dry land"
                self.say(f"Stopped at the shoreline: {what} ahead (NAV_SHORE = 0)",
                         Severity.WARNING)
                self._set_mode(Mode.HOLD)
                self._hold_here()
            return
        if shore is not None:
            if shore.new_env is Environment.WATER:
                self.say("Shoreline: entered the water, sailing")
            else:
                self.say("Shoreline: beached, driving")
            if self.mode in (Mode.DRIVE, Mode.SAIL):
                self._set_mode(self._surface_mode())
        if self._return_home:
            self._surface_update()

    def after_navigation(self) -> None:
        """After the estimate was updated: the water sensor, the failsafes, the mission."""
        # each step's own early-outs tested here (no new failure, disarmed without a breach,
        # no manual input yet, no landing waiting): a period costs no calls for them
        if self.nav.water_detected is not self._wet:  # the paper's water sensor (SparkFun H2O)
            self._wet = self.nav.water_detected
            self.say("Water sensor: wet" if self._wet else "Water sensor: dry")
        if self.plant.failures.new:
            self._failure_reactions()
        if self._battery_level < 2:  # critical is the last level: nothing more to announce
            self._battery_failsafe()
        if self.armed or self.fence_breach:
            self._fence_failsafe()
        if self.manual.heard_s is not None:
            self.manual.check(self)
        if self._landed_at is not None:
            self._auto_disarm()
        if self.mode is _AUTO:
            self.executor.step(self)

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
        if mode is Mode.FLY and not self.airborne and not self._manual_live():
            return "not airborne: use TAKEOFF (or FLY with manual control)"
        if mode is Mode.LAND and not self.airborne:
            return "not airborne"
        if mode is Mode.TAKEOFF and not self.armed:
            return "disarmed: arm first"
        if mode is Mode.AUTO and not self.mission:
            return "no mission uploaded"
        return ""

    # ----------------------------------------------------------------- manual control
    def manual_input(self, sticks: Sticks) -> None:
        """New sticks (MANUAL_CONTROL, RC_CHANNELS_OVERRIDE), read in FLY, DRIVE, SAIL."""
        self.manual.put(sticks, self.time_s, self.params.manual.deadzone)

    def _manual_live(self) -> bool:
        return self.armed and self.manual.live(self.time_s, self.params.manual.timeout_s)

    def manual_takeoff(self) -> None:
        """FLY on a surface, throttle above centre: lift off and fly the sticks."""
        self.plant.lift_off()
        self.landed_state = LandedState.TAKEOFF
        self._land_detector.reset()
        self.say("Takeoff (manual)")

    def setpoint(self) -> Setpoint:
        """The sticks' setpoint in FLY, DRIVE, SAIL when they ask for one, else guidance's."""
        manual = self.manual
        if manual.heard_s is not None:  # no input ever heard: guidance's (manual.setpoint's None)
            sp = manual.setpoint(self)
            if sp is not None:
                return sp
        return Guidance.setpoint(self)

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

    def land(self) -> Outcome:
        """Descend onto what is below; on touchdown switch to DRIVE or SAIL."""
        if not self.airborne:
            return Outcome(Result.DENIED, "not airborne")
        self._begin_land(self.xe[ix.N], self.xe[ix.E])
        self._set_mode(Mode.LAND)
        return ACCEPTED

    def return_to_launch(self) -> Outcome:
        """Return home: on the surface if home is reachable there, else by air, and land."""
        if not self.armed:
            return Outcome(Result.DENIED, "disarmed")
        self._return_home = True
        self._set_mode(Mode.RTL)
        self._rtl_begin()
        return ACCEPTED

    def goto(self, n_m: float, e_m: float, d_m: float | None = None) -> Outcome:
        """Guided go-to (DO_REPOSITION, SET_POSITION_TARGET_*) in FLY, DRIVE or SAIL."""
        if not all(math.isfinite(v) for v in (n_m, e_m)):
            return Outcome(Result.DENIED, "target is not finite")
        if self.mode in (Mode.HOLD, Mode.AUTO, Mode.RTL):
            self._set_mode(Mode.FLY if self.airborne else self._surface_mode())
        if self.mode not in (Mode.FLY, Mode.DRIVE, Mode.SAIL):
            return Outcome(Result.TEMPORARILY_REJECTED, f"busy in {self.mode.name}")
        xe = self.xe
        d = xe[ix.D] if d_m is None or not math.isfinite(d_m) or not self.airborne else d_m
        self._target = np.array([n_m, e_m, d, xe[ix.YAW]])
        self.say(f"Going to {n_m:.1f} N {e_m:.1f} E")
        return ACCEPTED

    def set_speed(self, speed_m_s: float, speed_type: float = 1.0) -> Outcome:
        """DO_CHANGE_SPEED: set the horizontal (type 0/1), climb (2) or descent (3) speed
        (m/s) for this and later legs; -1 no change, -2 or 0 the default; above its limit
        clamped, said in a STATUSTEXT (:class:`amsim.autopilot.speed.Speeds`)."""
        outcome, text = self.speeds.change(speed_type, speed_m_s, self.params, self.env)
        if text:
            self.say(text, Severity.WARNING if " above " in text or " outside " in text
                     else Severity.INFO)
        return outcome

    def set_home(self, home: Home) -> None:
        """Move home (DO_SET_HOME); the local frame stays where it is."""
        self.home = replace(home)
        self.say(f"Home set to {home.lat_deg:.7f}, {home.lon_deg:.7f}, {home.alt_m:.1f} m")

    def set_mission(self, items: tuple[MissionItem, ...]) -> None:
        """Replace the mission (already validated and complete)."""
        self.executor.load(items)
        if self.mode is Mode.AUTO and not self.mission:
            self._set_mode(Mode.FLY if self.airborne else self._surface_mode())
            self._hold_here()

    def set_mission_current(self, seq: int) -> Outcome:
        if not 0 <= seq < max(len(self.mission), 1):
            return Outcome(Result.DENIED, f"no mission item {seq}")
        ex = self.executor
        ex.seq, ex.done, ex.phase = seq, False, ItemPhase.START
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
        ex = self.executor
        if ex.done:
            ex.seq, ex.done = 0, False
        ex.phase, ex.jumps_left, ex.paused = ItemPhase.START, {}, False
        self._set_mode(Mode.AUTO)
        return ACCEPTED

    def pause_mission(self, pause: bool) -> Outcome:
        """DO_PAUSE_CONTINUE: ``pause`` holds where the vehicle is, staying in AUTO with the
        current item waiting; otherwise the current item starts again from here."""
        ex = self.executor
        if self.mode is not Mode.AUTO:
            return Outcome(Result.DENIED, "not in AUTO")
        if pause and not ex.paused:
            ex.paused = True
            self._hold_here()
            self.say(f"Mission paused at item #{ex.seq}")
        elif not pause and ex.paused:
            ex.paused, ex.phase = False, ItemPhase.START
            self.say(f"Mission resumed at item #{ex.seq}")
        return ACCEPTED

    def land_start(self) -> Outcome:
        """MAV_CMD_DO_LAND_START: run the mission from its DO_LAND_START marker (AUTO)."""
        seq = self.executor.land_start_seq()
        if seq is None:
            self.say("Land start refused: no DO_LAND_START in the mission", Severity.WARNING)
            return Outcome(Result.DENIED, "no DO_LAND_START in the mission")
        out = self.start_mission(seq)
        if out.ok:
            self.say(f"Landing sequence from item #{seq}")
        return out

    def _air_update(self, contact: Contact) -> None:
        """After a flying step: takeoff done, the end of a return by air, and whether the
        robot is down (the plant's contact signal and the land detector)."""
        nav = self.params.nav
        on_surface = contact.on_surface
        landed = self.landed_state
        if landed is _TAKEOFF and contact.agl_m > 0.5 * nav.takeoff_alt_m:
            self.landed_state = landed = _IN_AIR
        if self.mode is _TAKEOFF_MODE and abs(self.xe[ix.D] - self._target[2]) < nav.arrive_alt_m:
            self.landed_state = landed = _IN_AIR
            self.say("Takeoff complete")
            self._set_mode(Mode.FLY)
        if (self._return_home and landed is not _LANDING
                and self._home_dist_m() < nav.wp_radius_m):
            hn, he, _ = self.home_ned
            self._begin_land(hn, he)
        if not on_surface:  # in the air: not resting (the land detector's update says so)
            self._land_detector.reset()
            return
        cause = (Touchdown.FALL if not self.armed else Touchdown.LANDING
                 if self.landed_state is LandedState.LANDING else Touchdown.DETECTED)
        rested = self._land_detector.update(self.time_s, on_surface, contact.climb_m_s,
                                            nav.land_detect_s)
        if on_surface and (cause is not Touchdown.DETECTED or rested):
            self._touchdown(contact.kind, cause)

    def _touchdown(self, kind: SurfaceKind, cause: Touchdown) -> None:
        """On the surface: the environment below takes over (its mode, or AUTO goes on after
        a landing); ``cause`` words the report (:mod:`amsim.autopilot.land_detector`)."""
        speed = self.plant.touch_down(kind)
        self.landed_state = LandedState.ON_GROUND
        where = "water" if kind is SurfaceKind.WATER else "ground"
        energy_J = 0.5 * self.params.air.mass_kg * speed ** 2
        hard = speed > self.params.nav.hard_landing_m_s
        self._return_home = False
        self._land_detector.reset()
        planned, shortfall = cause is Touchdown.LANDING, lift_shortfall(self.params)
        if cause is Touchdown.DETECTED and shortfall:
            self.say(f"No lift: {shortfall}", Severity.WARNING)
        if self.mode is not Mode.AUTO or not planned:  # an unplanned touchdown ends AUTO
            self._set_mode(self._surface_mode())
        if planned:  # NAV_DISARM_DLY counts from here (the mode decides in _auto_disarm)
            self._landed_at = (self.time_s, float(self.xe[ix.N]), float(self.xe[ix.E]))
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

