"""The vehicle: one robot, three environments — the plant, its navigation and its autopilot.

:class:`Vehicle` composes :class:`amsim.plant.Plant` (the truth: state, environment,
actuators, battery, contact), :class:`amsim.navigation.Navigation` (sensors sampled from
that truth, the estimator) and :class:`amsim.autopilot.Autopilot` (modes, commands,
mission, failsafes, on the estimate). One :meth:`Vehicle.advance` is one control period:
the autopilot's setpoint → the plant's ticks → the autopilot reads the plant's events →
the clock → navigation → failsafes and mission. It does no I/O; the attributes and
commands the MAVLink side, the SITL and the tests use are forwarded to the part owning them.
"""

from __future__ import annotations

import functools
import operator

import numpy as np

from amsim.autopilot import Autopilot
from amsim.autopilot.mission import (  # noqa: F401  (the MAV_CMD numbers, importable from here)
    DO_CHANGE_SPEED,
    DO_JUMP,
    DO_LAND_START,
    DO_SET_HOME,
    DO_SET_MODE,
    FRAME_GLOBAL,
    FRAME_GLOBAL_INT,
    FRAME_GLOBAL_REL,
    FRAME_GLOBAL_REL_INT,
    FRAME_MISSION,
    NAV_DELAY,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_TURNS,
    NAV_LOITER_UNLIM,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
)
from amsim.autopilot.types import (  # noqa: F401  (re-exported)
    ACCEPTED,
    LandedState,
    MissionEvent,
    Outcome,
    Result,
    Severity,
    StatusText,
)
from amsim.failures import SUPPORTED, Failures, Kind, Unit, kind_of, unit_of
from amsim.geo import Home
from amsim.mavlink.modes import Mode
from amsim.navigation import Navigation
from amsim.params import Params
from amsim.physics import state as ix
from amsim.plant import CONTROL_TICKS, PHYSICS_RATE_HZ, Plant
from amsim.sensors import SensorConfig, Truth
from amsim.world import World


def _forward(part: str, name: str) -> property:
    """A property reading (``operator.attrgetter``: the telemetry reads these often) and
    writing ``self.<part>.<name>``."""
    def put(self, value) -> None:
        setattr(getattr(self, part), name, value)

    return property(operator.attrgetter(f"{part}.{name}"), put, doc=f"``{part}.{name}``")


def _command(name: str):
    """A method calling ``self.autopilot.<name>`` (its signature and docstring)."""
    @functools.wraps(getattr(Autopilot, name))
    def call(self, *args, **kwargs):
        return getattr(self.autopilot, name)(*args, **kwargs)

    return call


_PLANT = ("x", "env", "world", "time_s", "actuators", "battery", "last_touchdown_speed_m_s",
          "max_touchdown_speed_m_s", "surface", "velocity_ned_m_s", "height_above_surface_m")
_AUTOPILOT = ("home", "armed", "mode", "landed_state", "events", "reached", "fence",
              "fence_breach", "speeds", "_target", "failsafe_active", "home_ned",
              "failure_emergency", "failure_critical")
_MISSION = (("mission", "items"), ("mission_seq", "seq"), ("mission_done", "done"))
_COMMANDS = ("say", "arm", "disarm", "prearm_failure", "set_mode", "takeoff", "land",
             "return_to_launch", "goto", "set_speed", "set_home", "set_mission",
             "set_mission_current", "start_mission", "set_fence", "failsafe_action",
             "manual_input", "pause_mission", "land_start")


class Vehicle:
    """The robot: plant + navigation + autopilot; advance it with :meth:`advance`.

    Parameters
    ----------
    params : Params
        Every parameter; replace with :meth:`set_params` (takes effect at the next tick).
    home : Home
        Start position; the vehicle starts there, on the surface, disarmed, in DRIVE (SAIL
        on water).
    world : World
        What is under the vehicle (ground height, water); default flat ground.
    sensors : SensorConfig
        The sensors' seed and specs; default perfect (the estimate is the truth).
    """

    def __init__(self, params: Params, home: Home, world: World | None = None,
                 sensors: SensorConfig | None = None) -> None:
        self.origin = home  # the local NED frame's origin; fixed for the run
        self.plant = Plant(params, home, world or World.flat(home))
        self.nav = Navigation(sensors or SensorConfig(perfect=True), params)
        self.failures = self.plant.failures = self.nav.failures = Failures(self.nav.config.seed)
        self.failures.motor_slow = params.sim.motor_slow
        self.nav.set_params(params)
        self._scheduled_done = False
        self._none_scheduled: Params | None = None  # parameters known to schedule no failure
        self.nav.update(Truth.of_plant(self.plant, None, 0.0))
        self.autopilot = Autopilot(params, home, home, self.plant, self.nav)
        self.executor = self.autopilot.executor
        self.params = params

    def set_params(self, params: Params) -> None:
        """Use ``params`` from the next tick on (a gain change changes the response)."""
        self.params = self.autopilot.params = params
        self.plant.set_params(params)
        self.nav.set_params(params)
        self.failures.motor_slow = params.sim.motor_slow

    @property
    def xe(self) -> np.ndarray:
        """What the vehicle believes its state is: the estimator's 16-vector (the truth
        with perfect sensors). The autopilot and the controllers use it; contact and the
        environment follow the truth :attr:`x`."""
        return self.nav.estimate

    @property
    def airborne(self) -> bool:
        return self.plant.airborne

    def surface_under(self, n_m: float, e_m: float):
        return self.plant.surface_under(n_m, e_m)

    def hull_disturbance(self) -> np.ndarray:
        return self.plant.hull_disturbance()

    def advance(self, ticks: int = CONTROL_TICKS) -> None:
        """Run ``ticks`` physics steps with the current commands, then update the modes."""
        ap, plant = self.autopilot, self.plant
        period_s = ticks * (1.0 / PHYSICS_RATE_HZ)
        ap.on_plant_step(plant.advance(ap.setpoint(), self.nav.estimate, ap.armed, ticks))
        plant.time_s += period_s
        self.nav.step(plant, period_s)
        if not self._scheduled_done and self.params is not self._none_scheduled:
            self._scheduled_failure()
        ap.after_navigation()

    # ------------------------------------------------------------------ failures
    def inject_failure(self, unit_value: float, type_value: float, instance: float = 0.0,
                       guard: bool = True) -> Outcome:
        """MAV_CMD_INJECT_FAILURE: FAILURE_UNIT, FAILURE_TYPE, instance (0 all; motors 1..8
        = actuators A..H); FAILURE_TYPE_OK clears. ``guard``: refused (DENIED) while
        SIM_FAIL_EN is 0. The autopilot reacts at the next update (docs/failures.md)."""
        if guard and not self.params.sim.fail_enable:
            return Outcome(Result.DENIED, "failure injection disabled (SIM_FAIL_EN = 0)")
        unit, kind = unit_of(unit_value), kind_of(type_value)
        if unit is None or kind is None or (kind is not Kind.OK and kind not in SUPPORTED[unit]):
            return Outcome(Result.UNSUPPORTED, "failure unit or type not simulated")
        count = 8 if unit is Unit.MOTOR else 1
        inst = int(instance) if np.isfinite(instance) else -1
        if not 0 <= inst <= count:
            return Outcome(Result.DENIED, f"instance must be 0..{count}")
        commands = np.concatenate((self.plant.x[ix.ROTORS], self.plant.commands[4:8]))
        self.failures.set(unit, kind, inst, commands)
        self._apply_at_once(unit, kind)
        return ACCEPTED

    def _apply_at_once(self, unit: Unit, kind: Kind) -> None:
        """The failures that are an event: the battery's drop, the link's silence."""
        if kind is Kind.OK:
            if unit is Unit.LINK:
                self.failures.link_off_until_s = -np.inf
            return
        if unit is Unit.BATTERY:
            b = self.plant.battery
            b.used_ah = min(b.capacity_ah,
                            b.used_ah + self.params.sim.battery_drop_pct / 100.0 * b.capacity_ah)
            self.failures.active.pop((Unit.BATTERY, 1), None)  # an event, not a state
        elif unit is Unit.LINK:
            self.failures.link_off_until_s = self.time_s + self.params.sim.link_off_s
            self.failures.active.pop((Unit.LINK, 1), None)

    def _scheduled_failure(self) -> None:
        """SIM_FAIL_UNIT/TYPE/INST at SIM_FAIL_T_S, or once the mission runs item
        SIM_FAIL_ITEM (or a later one) in AUTO, whichever comes first (once; not guarded by
        SIM_FAIL_EN)."""
        sim = self.params.sim
        if self._scheduled_done:
            return
        if sim.fail_unit < 0 or (sim.fail_time_s < 0 and sim.fail_item < 0):
            self._none_scheduled = self.params  # (frozen) no schedule in these parameters
            return
        if ((0 <= sim.fail_time_s <= self.time_s)
                or (0 <= sim.fail_item <= self.executor.seq and self.autopilot.mode is Mode.AUTO)):
            self._scheduled_done = True
            out = self.inject_failure(sim.fail_unit, sim.fail_type, sim.fail_instance, guard=False)
            if out.result is not Result.ACCEPTED:
                self.say(f"Scheduled failure not injected: {out.reason}", Severity.WARNING)

    def position_lla(self) -> tuple[float, float, float]:
        """Latitude, longitude (deg), altitude AMSL (m)."""
        x = self.plant.x
        return self.origin.lla_from_ned(float(x[ix.N]), float(x[ix.E]), float(x[ix.D]))


for _name in _PLANT:
    setattr(Vehicle, _name, _forward("plant", _name))
for _name in _AUTOPILOT:
    setattr(Vehicle, _name, _forward("autopilot", _name))
for _name, _attr in _MISSION:
    setattr(Vehicle, _name, _forward("executor", _attr))
for _name in _COMMANDS:
    setattr(Vehicle, _name, _command(_name))
del _name, _attr
