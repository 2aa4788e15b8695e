"""The plant: the robot's truth, stepped by the environment it is in (Table 1)."""

from __future__ import annotations

import math

import numpy as np

from amsim import closed_loop
from amsim.actuators import Environment
from amsim.battery import Battery
from amsim.compiled import compiled as _compiled
from amsim.control import drive as drive_ctl
from amsim.control import fly as fly_ctl
from amsim.control import sail as sail_ctl
from amsim.failures import Failures
from amsim.geo import Home
from amsim.params import Params
from amsim.physics import air as air_model
from amsim.physics import ground as ground_model
from amsim.physics import state as ix
from amsim.physics import water as water_model
from amsim.physics.frames import R_BE
from amsim.plant import air, ground, water
from amsim.plant.core import PlantStep, Setpoint, environment_on
from amsim.world import SurfaceKind, World

PHYSICS_RATE_HZ = 400.0
CONTROL_TICKS = 8  # physics steps per vehicle update: 400 Hz / 8 = 50 Hz

_MODELS = {Environment.AIR: air, Environment.GROUND: ground, Environment.WATER: water}


class Plant:
    """The truth: state, environment, actuators, battery and contact.

    Parameters
    ----------
    params : Params
        Every parameter (replace with :meth:`set_params`).
    origin : Home
        The local NED frame's origin; the robot starts there, on the surface, level.
    world : World
        What is under the robot (ground height, water) and the weather.

    Attributes
    ----------
    x : ndarray
        The true 16-vector (:mod:`amsim.physics.state`). On the ground the rover model
        moves ``n, e, psi`` (eq. 18) with ``u``, ``r`` from the wheels; on water the vessel
        model moves ``n, e, psi, u, v, r`` (eq. 36); the other components stay level and still.
    env : Environment
        Which model runs (only that environment's actuators move).
    touching : bool
        Flying: the last step ended resting on the surface.
    """

    def __init__(self, params: Params, origin: Home, world: World) -> None:
        self.origin = origin
        self.world = world
        self.time_s = 0.0
        self.x = np.zeros(ix.N_STATE)
        self.x[ix.YAW] = math.radians(origin.heading_deg)
        kind, height_d = self.world.surface_at(0.0, 0.0)
        self.x[ix.D] = height_d
        self.env = environment_on(kind)
        self.actuators = np.zeros(8)
        self.commands = np.zeros(8)  # raw commands A-H of the last step (rad/s, rad/s, N)
        self.battery = Battery()
        self.failures = Failures()  # the vehicle's, shared with navigation (amsim.failures)
        self.last_touchdown_speed_m_s = 0.0
        self.max_touchdown_speed_m_s = 0.0  # largest touchdown speed of the run (m/s)
        self.touching = True
        self.heave_m = 0.0  # depth below the floating rest (m, down), after a splash-down
        self.heave_rate_m_s = 0.0
        self.at_shore = False  # stopped at a shoreline (NAV_SHORE = 0)
        self.ctrl_fly = np.zeros(fly_ctl.N_CTRL)
        self.ctrl_drive = np.zeros(drive_ctl.N_CTRL)
        self.ctrl_sail = np.zeros(sail_ctl.N_CTRL)
        # the compiled loops' own arrays: their work space and the last step's history row
        self.loop_work = {env: np.zeros((closed_loop.WORK_ROWS, n)) for env, n in
                          ((Environment.AIR, ix.N_STATE), (Environment.GROUND, 3),
                           (Environment.WATER, 6))}
        self.loop_row = {Environment.AIR: np.zeros((1, closed_loop.FLY_COLUMNS)),
                         Environment.GROUND: np.zeros((1, closed_loop.DRIVE_COLUMNS)),
                         Environment.WATER: np.zeros((1, closed_loop.SAIL_COLUMNS))}
        self.set_params(params)

    def set_params(self, params: Params) -> None:
        """Use ``params`` from the next tick on."""
        self.params = params
        self._entry: dict = {}  # compiled entry points per numba function (amsim.compiled)
        a = params.air
        # the compiled loops' parameter arrays (amsim.closed_loop), built once per parameters
        self.loop_params = {
            "air": air_model.params_array(a), "fly": fly_ctl.params_array(params.fly, params.limits),
            "ground": ground_model.params_array(params.ground),
            "drive": drive_ctl.params_array(params.drive, params.limits),
            "water": water_model.params_array(params.water, a.mass_kg, a.Izz_kg_m2),
            "sail": sail_ctl.params_array(params.sail, params.limits, params.water),
        }

    def run(self, dispatcher, *args):
        """``dispatcher(*args)`` through its compiled entry point (:func:`amsim.compiled.compiled`)."""
        fn = self._entry.get(dispatcher)
        if fn is None:
            fn = self._entry[dispatcher] = _compiled(dispatcher, args)
        return fn(*args)

    # ----------------------------------------------------------------- stepping
    def advance(self, setpoint: Setpoint, estimate: np.ndarray, armed: bool,
                ticks: int = CONTROL_TICKS) -> PlantStep:
        """Run ``ticks`` physics steps of the active environment's closed loop toward
        ``setpoint``; the controller sees the truth plus the estimator's error
        (``estimate - x``), held over the ticks. The clock is the caller's (:attr:`time_s`)."""
        estimate = np.ascontiguousarray(estimate, dtype=np.float64)  # compiled code reads it
        return _MODELS[self.env].advance(self, setpoint, estimate, armed, ticks,
                                         1.0 / PHYSICS_RATE_HZ)

    def estimate_error(self, estimate: np.ndarray) -> np.ndarray:
        """Estimate minus truth (16), the heading wrapped to [-pi, pi)."""
        err = estimate - self.x
        err[ix.YAW] = (err[ix.YAW] + math.pi) % (2.0 * math.pi) - math.pi
        return err

    def lift_off(self) -> None:
        """Start flying from the surface: the rotors take over from the wheels or pumps."""
        self.env = Environment.AIR
        self.ctrl_fly[:] = 0.0
        self.x[ix.MOTION] = 0.0
        self.heave_m = self.heave_rate_m_s = 0.0
        self.at_shore = False
        self.actuators = np.zeros(8)  # wheels or pumps stop; the rotors spin up next

    def touch_down(self, kind: SurfaceKind) -> float:
        """Come to rest on a surface of ``kind``: its environment takes over, level and
        still; on water the hull dips with the touchdown speed. Returns that speed (m/s)."""
        speed = self.last_touchdown_speed_m_s
        self.max_touchdown_speed_m_s = max(self.max_touchdown_speed_m_s, speed)
        self.env = environment_on(kind)
        self.x[ix.TILT] = 0.0
        self.x[ix.STILL] = 0.0
        self.actuators = np.zeros(8)  # rotors off; wheels or pumps from the next update
        self.ctrl_drive[:] = 0.0
        self.ctrl_sail[:] = 0.0
        if kind is SurfaceKind.WATER:
            # buoyancy and water drag take over: the hull dips with the touchdown speed
            self.heave_m, self.heave_rate_m_s = 0.0, speed
        self.last_touchdown_speed_m_s = 0.0
        return speed

    # ----------------------------------------------------------------- signals
    @property
    def airborne(self) -> bool:
        return self.env is Environment.AIR

    @property
    def in_contact(self) -> bool:
        """Resting on the surface (the estimator's ground-contact constraint applies)."""
        return self.touching or not self.airborne

    @property
    def surface(self) -> tuple[SurfaceKind, float]:
        """What is below the robot now, and its height (NED down, m)."""
        return self.surface_under(float(self.x[ix.N]), float(self.x[ix.E]))

    def surface_under(self, n_m: float, e_m: float) -> tuple[SurfaceKind, float]:
        """``World.surface_at(n, e)``, remembering the last point asked (an update asks for
        its new position twice: the shoreline check and the truth the sensors sample)."""
        memo = self.__dict__.get("_surface_memo")
        if memo is not None and memo[0] == n_m and memo[1] == e_m and memo[2] is self.world:
            return memo[3]
        out = self.world.surface_at(n_m, e_m)
        self._surface_memo = (n_m, e_m, self.world, out)
        return out

    def surface_d_est(self, estimate_d_m: float) -> float:
        """The surface below in the estimator's frame (NED down, m): the map's height under
        the true position shifted by the estimate's altitude error — the height above the
        surface a range-finder would measure, added to the estimate (a plant -> autopilot
        signal, docs/architecture.md)."""
        return float(self.surface[1] + (estimate_d_m - self.x[ix.D]))

    @property
    def velocity_ned_m_s(self) -> np.ndarray:
        """True velocity in NED (m/s)."""
        x = self.x
        if self.env is Environment.AIR:
            return R_BE(x[ix.ROLL], x[ix.PITCH], x[ix.YAW]) @ x[ix.VEL_B]
        c, s = math.cos(x[ix.YAW]), math.sin(x[ix.YAW])
        u, v = x[ix.U], x[ix.V]
        return np.array([c * u - s * v, s * u + c * v, 0.0])

    @property
    def height_above_surface_m(self) -> float:
        return float(self.surface[1] - self.x[ix.D])

    def hull_disturbance(self) -> np.ndarray:
        """Current, wind and wave forces on the hull now (``World.water_disturbance``) for
        the live parameters: the mass a PARAM_SET gave, the added masses, the air density."""
        x = self.x
        return self.world.water_disturbance(self.time_s, float(x[ix.YAW]), float(x[ix.N]),
                                            float(x[ix.E]), params=self.params)
