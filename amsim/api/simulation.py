"""The robot scripted in Python, without sockets: :class:`Simulation`.

One :class:`Simulation` is one vehicle (``amsim.vehicle.Vehicle``: the plant, the modes, the
mission, the sensors and estimator) in one world, advanced in control periods of 20 ms of
sim time (8 physics steps at 400 Hz) by the same stepper ``amsim run`` uses for each of its
vehicles (:class:`amsim.simulation.Simulation`), but with no link, no wall clock and no
state store. Commands are method calls; what the vehicle refuses raises
:class:`~amsim.api.SimulationError` with its :class:`~amsim.autopilot.types.Result` and
reason. The same inputs (parameters, world, home, seed, plan, commands, disturbances at the
same sim times) give the same trajectory, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from amsim.actuators import Environment
from amsim.api.setup import (
    CheckedPlan,
    HomeSource,
    ParamsSource,
    PlanSource,
    WorldSource,
    build_world,
    check_plan,
    check_seed,
    finite,
    resolve_home,
    resolve_params,
)
from amsim.api.types import (
    BatteryState,
    EulerAngle,
    MissionOutcome,
    MissionProgress,
    MissionResult,
    Position,
    RunResult,
    SimulationError,
    State,
    Stop,
    VelocityNed,
)
from amsim.disturbance import Gust, Push
from amsim.failures import Kind, Unit
from amsim.geo import Home
from amsim.legs import Leg, LegLog
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params, ParamsError, flatten, with_values
from amsim.sensors import SensorConfig
from amsim.simulation import CONTROL_PERIOD_S
from amsim.simulation import Simulation as Stepper
from amsim.vehicle import Outcome, StatusText, Vehicle

__all__ = ["CONTROL_PERIOD_S", "Simulation"]

#: Sim time of one :meth:`Simulation.step` (s): 8 physics steps at 400 Hz.


def _periods(seconds: float, what: str) -> int:
    """Whole control periods in ``seconds`` of sim time (at least the time asked)."""
    s = finite(seconds, what)
    if s < 0.0:
        raise SimulationError(f"{what}: {s:g} s is negative")
    return math.ceil(s / CONTROL_PERIOD_S - 1e-9)


class Simulation:
    """One robot in one world, on sim time.

    Parameters
    ----------
    params : Params, str, Path or mapping, optional
        The paper's parameters (default), a :class:`~amsim.params.Params`, a TOML file
        (``amsim run --params``'s format) or overrides by MAVLink name over the paper's
        (``{"NAV_SPEED": 1.5}``); every value checked as PARAM_SET checks it.
    world : World, str or Path, optional
        The shipped default world (a lake east of the default home, calm), a world file
        (``docs/world.md``) or a :class:`~amsim.world.World` (copied, drawn anew with ``seed``).
    seed : int
        Seeds the world's gusts and waves and the sensor noise (``amsim run --seed``).
    home : Home or (lat_deg, lon_deg, alt_m[, heading_deg]), optional
        Where the robot starts (default: the world's origin, else Zurich as PX4's SITL).
    perfect_sensors : bool
        Noise-free sensors, the estimate equal to the truth (the paper's assumption;
        ``--perfect-sensors``). Default: the data-sheet sensors and the estimator.
    plan : str, Path or MissionPlan, optional
        A mission plan loaded at once (:meth:`load_plan`).

    Attributes
    ----------
    vehicle : Vehicle
        The vehicle driven (``amsim.vehicle.Vehicle``), for what this API does not cover;
        a new one at each :meth:`reset`.
    seed : int
        The seed in force.

    Notes
    -----
    :meth:`reset` comes back to the start: time 0, the parameters given here, the plan
    loaded last, no disturbance, no events, no legs.
    """

    def __init__(self, params: ParamsSource = None, world: WorldSource = None, *, seed: int = 0,
                 home: HomeSource = None, perfect_sensors: bool = False,
                 plan: PlanSource | None = None) -> None:
        self._base_params = resolve_params(params)
        self._home = resolve_home(home, world)
        self._world_source = world
        self._perfect = bool(perfect_sensors)
        self._plan: CheckedPlan | None = None if plan is None else check_plan(plan)
        self.seed = check_seed(seed)
        self.reset(seed)

    # ----------------------------------------------------------------- set-up
    def reset(self, seed: int | None = None) -> None:
        """Start again at time 0 with ``seed`` (default: the same seed): the creation's
        parameters, world and home, the plan loaded last; disturbances, events and legs
        cleared. A reset run is the same, bit for bit, as a new simulation's."""
        self.seed = self.seed if seed is None else check_seed(seed)
        world = build_world(self._world_source, self._home, self.seed)
        self._stepper = Stepper(self._base_params, self._home, world,
                                sensors=SensorConfig(seed=self.seed, perfect=self._perfect))
        self.vehicle: Vehicle = self._stepper.vehicle
        self._events: list[StatusText] = []
        self._taken = 0  # events handed out by take_events
        self._reached: list[int] = []
        self._legs = LegLog()
        self._legs.clock(0.0)
        self._last_ne = (float(self.vehicle.x[0]), float(self.vehicle.x[1]))
        self._last_used_ah = self.vehicle.battery.used_ah
        # the current leg's end, distance and energy, summed in floats period by period (as
        # LegLog.add sums them) and written to the log when it is read (_legs_now)
        self._leg_env: Environment | None = None
        self._leg_sum: list[float] | None = None  # end_s, distance_m, energy_wh
        self._rally: tuple[MissionItem, ...] = ()
        if self._plan is not None:
            self._use_plan(self._plan)
        self._collect()

    def load_plan(self, plan: PlanSource) -> None:
        """Load a mission plan: a ``.plan`` or ``QGC WPL 110`` file, or a
        :class:`~amsim.mission_files.MissionPlan`; its mission, geofence and rally points
        replace the vehicle's, each checked as an upload is (the planned home is ignored:
        home is the simulation's). Kept across :meth:`reset`."""
        checked = check_plan(plan)
        self._use_plan(checked)
        self._plan = checked
        self._collect()

    def _use_plan(self, checked: CheckedPlan) -> None:
        v = self.vehicle
        v.set_mission(checked.mission)
        v.set_fence(checked.fence)
        self._rally = checked.rally
        v.say(f"Mission of {len(checked.mission)} items stored" if checked.mission else "Mission cleared")

    # ----------------------------------------------------------------- parameters
    @property
    def params(self) -> Params:
        """The parameters in force."""
        return self.vehicle.params

    def get_param(self, name: str) -> float:
        """A parameter's value by its MAVLink name (``"NAV_SPEED"``)."""
        values = flatten(self.vehicle.params)
        if name not in values:
            raise SimulationError(f"unknown parameter {name!r}")
        return values[name]

    def set_param(self, name: str, value: float) -> None:
        """Set one parameter by MAVLink name, checked as PARAM_SET is (range, whole numbers);
        in force from the next step."""
        self.set_params({name: value})

    def set_params(self, values: Mapping[str, float]) -> None:
        """Set several parameters at once: all or none (each checked as PARAM_SET is)."""
        try:
            params = with_values(self.vehicle.params, dict(values))
        except ParamsError as exc:
            raise SimulationError(f"parameters: {exc}") from None
        self.vehicle.set_params(params)

    # ----------------------------------------------------------------- commands
    def _do(self, what: str, outcome: Outcome) -> None:
        if not outcome.ok:
            raise SimulationError(f"{what} refused: {outcome.reason or outcome.result.name}",
                                  outcome.result, outcome.reason)

    def arm(self, force: bool = False) -> None:
        """Arm, after the pre-arm checks (``force`` skips them, as MAV_CMD 400 p2 21196)."""
        self._do("arm", self.vehicle.arm(force))

    def disarm(self, force: bool = False) -> None:
        """Disarm; refused in the air unless ``force`` (the rotors stop: it falls)."""
        self._do("disarm", self.vehicle.disarm(force))

    def set_mode(self, mode: Mode | str) -> None:
        """Switch mode (a :class:`~amsim.mavlink.modes.Mode` or its name: ``"HOLD"``);
        refused when it does not fit the environment."""
        found = mode if isinstance(mode, Mode) else Mode.from_name(str(mode))
        if found is None:
            raise SimulationError(f"unknown mode {mode!r}; known: {', '.join(m.name for m in Mode)}")
        self._do(f"mode {found.name}", self.vehicle.set_mode(found))

    def takeoff(self, altitude_m: float | None = None) -> None:
        """Climb to ``altitude_m`` above the surface (default ``NAV_TKO_ALT``), then FLY."""
        alt = None if altitude_m is None else finite(altitude_m, "takeoff altitude")
        self._do("takeoff", self.vehicle.takeoff(alt))

    def land(self) -> None:
        """Descend onto what is below; DRIVE or SAIL at the touchdown."""
        self._do("land", self.vehicle.land())

    def inject_failure(self, unit: Unit | int | str, kind: Kind | int | str = Kind.OFF,
                       instance: int = 0) -> None:
        """Break a part (docs/failures.md): ``unit`` a :class:`~amsim.failures.Unit` or its
        name (``"GPS"``, ``"MOTOR"``), ``kind`` a :class:`~amsim.failures.Kind` or its name
        (``"OFF"``, ``"OK"`` clears), ``instance`` 0 all (motors 1..8 = actuators A..H)."""
        u = Unit[unit.upper()] if isinstance(unit, str) else Unit(int(unit))
        k = Kind[kind.upper()] if isinstance(kind, str) else Kind(int(kind))
        self._do(f"failure {u.name} {k.name}", self.vehicle.inject_failure(u, k, instance))

    def return_to_launch(self) -> None:
        """Return home (on the surface when it can, else by air) and land there."""
        self._do("return to launch", self.vehicle.return_to_launch())

    def goto(self, north_m: float, east_m: float, down_m: float | None = None) -> None:
        """Go to a point of the local frame (m from the start; ``down_m`` only in the air,
        default the altitude now), in FLY, DRIVE or SAIL (from HOLD, AUTO or RTL too)."""
        d = None if down_m is None else finite(down_m, "down")
        self._do("goto", self.vehicle.goto(finite(north_m, "north"), finite(east_m, "east"), d))

    def goto_location(self, latitude_deg: float, longitude_deg: float,
                      relative_altitude_m: float | None = None) -> None:
        """Go to a latitude/longitude (and, in the air, an altitude above home)."""
        lat, lon = finite(latitude_deg, "latitude"), finite(longitude_deg, "longitude")
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            raise SimulationError(f"goto: latitude/longitude out of range: {lat}, {lon}")
        origin = self.vehicle.origin
        n, e, _ = origin.ned_from_lla(lat, lon, origin.alt_m)
        d = (None if relative_altitude_m is None
             else self.vehicle.home_ned[2] - finite(relative_altitude_m, "relative altitude"))
        self.goto(n, e, d)

    def set_speed(self, speed_m_s: float, speed_type: int = 1) -> None:
        """Set the speed as DO_CHANGE_SPEED: ``speed_type`` 0/1 horizontal (flying up to
        NAV_FLY_SPD_MAX, driving up to LIM_DRV_SPD, sailing up to LIM_SAIL_SPD), 2 climb,
        3 descent (m/s; -2 or 0 back to the default, -1 no change)."""
        self._do("speed", self.vehicle.set_speed(finite(speed_m_s, "speed"), speed_type))

    def start_mission(self, first: int | None = None) -> None:
        """Run the mission (AUTO) from item ``first`` (default: the current one)."""
        self._do("mission start", self.vehicle.start_mission(first))

    # ----------------------------------------------------------------- disturbances
    def gust(self, wind_ned_m_s: Sequence[float], duration_s: float,
             start_s: float | None = None) -> Gust:
        """Add a wind (the air's velocity, m/s, NED) for ``duration_s`` of sim time from
        ``start_s`` (default: now) on top of the world's: it moves a flying robot and pushes
        a hull (wind drag, eq. 33); a rover does not feel it."""
        return self._disturb(Gust, wind_ned_m_s, duration_s, start_s)

    def push(self, force_ne_N: Sequence[float], duration_s: float,
             start_s: float | None = None) -> Push:
        """Add a horizontal force (N, north and east) on the hull for ``duration_s`` of sim
        time from ``start_s`` (default: now): felt while sailing (eq. 33)."""
        return self._disturb(Push, force_ne_N, duration_s, start_s)

    def _disturb(self, kind: type[Gust] | type[Push], vector: Sequence[float], duration_s: float,
                 start_s: float | None) -> Gust | Push:
        start = self.time_s if start_s is None else start_s
        try:
            extra = kind(tuple(vector), float(start), float(duration_s))
        except (TypeError, ValueError) as exc:
            raise SimulationError(f"{kind.__name__.lower()}: {exc}") from None
        world = self.vehicle.world
        world.extra = world.extra.after(self.time_s).plus(extra)
        return extra

    # ----------------------------------------------------------------- running
    def step(self, periods: int = 1) -> None:
        """Advance ``periods`` control periods (20 ms of sim time each)."""
        if isinstance(periods, bool) or not isinstance(periods, int) or periods < 0:
            raise SimulationError(f"step: periods must be a non-negative integer, got {periods!r}")
        for _ in range(periods):
            self._period()

    def run_for(self, seconds: float) -> None:
        """Advance ``seconds`` of sim time (rounded up to whole control periods)."""
        self.step(_periods(seconds, "run_for"))

    def run_until(self, predicate: Callable[[Simulation], bool], timeout_s: float) -> RunResult:
        """Advance period by period until ``predicate(self)`` is true (checked first, then
        after each period) or ``timeout_s`` of sim time has passed."""
        limit, start = _periods(timeout_s, "timeout"), self.time_s
        for k in range(limit + 1):
            if predicate(self):
                return RunResult(Stop.CONDITION, self.time_s, self.time_s - start)
            if k < limit:
                self._period()
        return RunResult(Stop.TIMEOUT, self.time_s, self.time_s - start)

    def run_mission(self, timeout_s: float = 1800.0) -> MissionOutcome:
        """Advance until the mission running (AUTO, :meth:`start_mission`) ends: complete, a
        failsafe, a disarm, another mode, or ``timeout_s`` of sim time."""
        v = self.vehicle
        if v.mode is not Mode.AUTO and not v.mission_done:
            raise SimulationError(f"no mission running (mode {v.mode.name}): start_mission() first")
        first, start = len(self._events), self.time_s
        self.run_until(self._mission_over(), timeout_s)
        verdict = self._mission_verdict(first)
        if verdict is None:
            verdict = (MissionResult.TIMEOUT, f"mission not complete after {timeout_s:g} s")
        return MissionOutcome(verdict[0], verdict[1], self.time_s, self.time_s - start,
                              self.legs, tuple(self._events[first:]))

    def _mission_over(self) -> Callable[[Simulation], bool]:
        """Whether :meth:`_mission_verdict` has a verdict (the same tests, on the vehicle's
        autopilot and executor directly: it is asked after every period)."""
        ap, auto = self.vehicle.autopilot, Mode.AUTO
        ex = ap.executor

        def over(sim: Simulation) -> bool:
            return ex.done or not ap.armed or ap.failsafe_active or ap.mode is not auto

        return over

    def _mission_verdict(self, first_event: int) -> tuple[MissionResult, str] | None:
        v = self.vehicle
        if v.mission_done:
            return MissionResult.COMPLETE, "mission complete"
        if not v.armed:
            return MissionResult.DISARMED, "the vehicle disarmed before the mission completed"
        if v.failsafe_active:
            texts = [e.text for e in self._events[first_event:] if e.text.startswith("Failsafe")]
            return MissionResult.FAILSAFE, texts[-1] if texts else "a failsafe is active"
        if v.mode is not Mode.AUTO:
            return MissionResult.INTERRUPTED, f"left AUTO for {v.mode.name}"
        return None

    def _period(self) -> None:
        v = self.vehicle
        if self._leg_env is None and not self._legs.legs:
            self._legs.start(v.env.name.lower(), v.mode.name)
        self._stepper.step()  # the SITL's own step of each vehicle (amsim.sitl)
        self._account()
        ap = v.autopilot
        if ap.events or ap.reached:
            self._collect()

    def _account(self) -> None:
        """The legs, from the truth: horizontal distance and the battery's energy (the
        sums :meth:`LegLog.add` makes, in floats, written to the log when read)."""
        plant = self.vehicle.plant
        env = plant.env
        if env is not self._leg_env:
            self._new_leg_sum(env, plant.time_s)
        x, battery = plant.x, plant.battery
        n, e = float(x[0]), float(x[1])
        last_n, last_e = self._last_ne
        used = battery.used_ah
        acc = self._leg_sum
        acc[0] = plant.time_s
        acc[1] += math.hypot(n - last_n, e - last_e)
        acc[2] += (used - self._last_used_ah) * battery.voltage_v
        self._last_ne, self._last_used_ah = (n, e), used

    def _new_leg_sum(self, env: Environment, t: float) -> None:
        """Another environment: the sums of the leg in it (a new leg if the log's last is
        of another environment)."""
        log = self._legs_now()
        log.clock(t)
        name = env.name.lower()
        if log.current is None or log.current.environment != name:
            log.start(name, self.vehicle.mode.name)
        leg = log.current
        self._leg_env, self._leg_sum = env, [leg.end_s, leg.distance_m, leg.energy_wh]

    def _legs_now(self) -> LegLog:
        """The leg log with the current leg's sums written in."""
        log, acc = self._legs, self._leg_sum
        if acc is not None:
            leg = log.legs[-1]
            log.clock(acc[0])
            log.legs[-1] = Leg(leg.number, leg.environment, leg.mode, leg.start_s, acc[0],
                               acc[1], acc[2])
            self._leg_env = self._leg_sum = None
        return log

    def _collect(self) -> None:
        v = self.vehicle
        while v.events:
            self._events.append(v.events.popleft())
        while v.reached:
            self._reached.append(v.reached.popleft().seq)

    # ----------------------------------------------------------------- reading
    @property
    def time_s(self) -> float:
        """Sim time (s) since the start (or the last reset)."""
        return self.vehicle.time_s

    @property
    def home(self) -> Home:
        """Where RTL returns (the start, unless DO_SET_HOME moved it)."""
        return self.vehicle.home

    @property
    def mode(self) -> Mode:
        return self.vehicle.mode

    @property
    def environment(self) -> Environment:
        return self.vehicle.env

    @property
    def armed(self) -> bool:
        return self.vehicle.armed

    @property
    def truth(self) -> State:
        """The robot as the physics has it now."""
        v = self.vehicle
        return self._state(v.x, v.velocity_ned_m_s)

    @property
    def estimate(self) -> State:
        """The robot as the vehicle believes it is now (its estimator; the truth with
        ``perfect_sensors``). Navigation and the controllers use this."""
        v = self.vehicle
        return self._state(v.xe, v.nav.velocity_ned_m_s)

    def _state(self, x, v_ned) -> State:
        v = self.vehicle
        n, e, d = float(x[0]), float(x[1]), float(x[2])
        lat, lon, alt = v.origin.lla_from_ned(n, e, d)
        kind, surface_d = v.world.surface_at(n, e)
        p, q, r = float(x[9]), float(x[10]), float(x[11])
        return State(
            time_s=v.time_s,
            position=Position(n, e, d, lat, lon, alt, alt - v.home.alt_m),
            velocity=VelocityNed(float(v_ned[0]), float(v_ned[1]), float(v_ned[2])),
            attitude=EulerAngle(math.degrees(float(x[3])), math.degrees(float(x[4])),
                                math.degrees(math.remainder(float(x[5]), 2.0 * math.pi))),
            angular_velocity_rad_s=(p, q, r), environment=v.env, mode=v.mode, armed=v.armed,
            landed_state=v.landed_state, surface=kind, height_above_surface_m=float(surface_d) - d,
            battery=self.battery)

    @property
    def battery(self) -> BatteryState:
        b = self.vehicle.battery
        return BatteryState(b.remaining_pct, b.voltage_v, b.current_a, b.used_ah)

    @property
    def wind_ned_m_s(self) -> tuple[float, float, float]:
        """The air's velocity at sim time now (m/s, NED): the world's wind and any gust."""
        w = self.vehicle.world.wind_ned(self.time_s)
        return float(w[0]), float(w[1]), float(w[2])

    @property
    def events(self) -> tuple[StatusText, ...]:
        """Every STATUSTEXT of the vehicle since the start (or the last reset)."""
        self._collect()
        return tuple(self._events)

    def take_events(self) -> tuple[StatusText, ...]:
        """The STATUSTEXTs not taken yet (each handed out once)."""
        self._collect()
        new = tuple(self._events[self._taken:])
        self._taken = len(self._events)
        return new

    @property
    def mission(self) -> tuple[MissionItem, ...]:
        return self.vehicle.mission

    @property
    def rally_points(self) -> tuple[MissionItem, ...]:
        """The plan's rally points (kept, as the vehicle keeps them; none of its modes uses them)."""
        return self._rally

    @property
    def mission_progress(self) -> MissionProgress:
        v = self.vehicle
        self._collect()
        total = len(v.mission)
        return MissionProgress(total if v.mission_done else min(v.mission_seq, total), total,
                               v.mission_done, tuple(self._reached))

    @property
    def legs(self) -> tuple[Leg, ...]:
        """The legs so far (``amsim.legs``), from the truth: one per stretch in an
        environment, with duration, horizontal distance and battery energy."""
        return tuple(self._legs_now().legs)

    def __repr__(self) -> str:
        return (f"Simulation(t={self.time_s:.2f} s, seed={self.seed}, {self.vehicle.env.name}, "
                f"{self.vehicle.mode.name}, {'armed' if self.vehicle.armed else 'disarmed'})")
