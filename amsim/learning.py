"""A Gymnasium environment on the Python API (docs/learning.md; optional extra ``learning``).

:class:`AmsimEnv` wraps one :class:`amsim.api.Simulation`: the observation is the estimate
(optionally with the truth), the action is the sticks of the manual modes (FLY, DRIVE, SAIL:
``amsim.autopilot.manual``, which turn them into the active environment's controller
setpoint) plus a land switch, the reward a documented default (progress toward a goal, less
the energy spent) that a callable replaces. Everything runs on sim time: the same seed and the
same actions give the same observations, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from amsim.api import Environment, Mode, Simulation, State, SurfaceKind
from amsim.autopilot.manual import Sticks

__all__ = ["ACTION_NAMES", "OBSERVATION_NAMES", "STATE_NAMES", "AmsimEnv", "EnvConfig", "StepInfo",
           "default_reward"]

STATE_NAMES = ("north_m", "east_m", "down_m", "v_north_m_s", "v_east_m_s", "v_down_m_s",
               "roll_rad", "pitch_rad", "yaw_rad", "p_rad_s", "q_rad_s", "r_rad_s",
               "height_above_surface_m")
"""One state's entries in the observation (local NED from home, body rates)."""

OBSERVATION_NAMES = (*STATE_NAMES, "env_air", "env_ground", "env_water", "battery_fraction",
                     "goal_north_m", "goal_east_m")
"""The estimate's observation, in order; with ``observe_truth`` the truth's
:data:`STATE_NAMES` follow (prefixed ``truth_``). ``goal_*`` is the goal minus the estimate."""

ACTION_NAMES = ("stick_forward", "stick_right", "stick_throttle", "stick_yaw", "land")
"""The action, each in −1..1 (``amsim.autopilot.manual``): FLY flies x/y as a velocity up
to NAV_FLY_SPD, throttle as a climb rate up to NAV_CLIMB_SPD and yaw as a turn rate up to
MAN_YAW_RATE; DRIVE and SAIL take throttle (above centre) as forward speed up to
LIM_DRV_SPD / LIM_SAIL_SPD and yaw as a turn rate. ``land`` > 0.5 in FLY in the air starts
a landing (LAND: down onto what is below, then DRIVE or SAIL)."""

_ENVS = (Environment.AIR, Environment.GROUND, Environment.WATER)


@dataclass(frozen=True)
class EnvConfig:
    """What an episode is.

    Attributes
    ----------
    start_ne_m, start_alt_m : the point (m north, east of home; m above home) the robot
        takes off to and reaches before the first step (the default: over the default
        world's lake, which spans 20–100 m east of home).
    goal_ne_m, goal_radius_m : the goal (m from home) and how near counts (m, horizontal).
    goal_environment : the environment the goal must be reached in (None: any).
    periods_per_step : control periods (20 ms of sim time each) per :meth:`AmsimEnv.step`.
    time_limit_s : sim time after the start point at which the episode is truncated.
    energy_weight_per_wh, goal_bonus, crash_penalty : the default reward's terms.
    """

    start_ne_m: tuple[float, float] = (0.0, 26.0)
    start_alt_m: float = 3.0
    goal_ne_m: tuple[float, float] = (0.0, 40.0)
    goal_radius_m: float = 5.0
    goal_environment: Environment | None = Environment.WATER
    periods_per_step: int = 5
    time_limit_s: float = 30.0
    energy_weight_per_wh: float = 1.0
    goal_bonus: float = 10.0
    crash_penalty: float = 10.0


@dataclass(frozen=True)
class StepInfo:
    """What one step did, for a reward: distances to the goal before and after (m), the
    energy the battery gave (Wh), and the outcome flags."""

    distance_before_m: float
    distance_after_m: float
    energy_wh: float
    at_goal: bool
    crashed: bool
    disarmed: bool


def default_reward(info: StepInfo, config: EnvConfig) -> float:
    """Progress toward the goal (m) − ``energy_weight_per_wh`` × energy (Wh), plus
    ``goal_bonus`` at the goal, minus ``crash_penalty`` on a crash or a disarm."""
    r = info.distance_before_m - info.distance_after_m - config.energy_weight_per_wh * info.energy_wh
    if info.at_goal:
        r += config.goal_bonus
    if info.crashed or info.disarmed:
        r -= config.crash_penalty
    return float(r)


def _state_vector(s: State) -> list[float]:
    p, v, a = s.position, s.velocity, s.attitude
    h = s.height_above_surface_m
    return [p.north_m, p.east_m, p.down_m, v.north_m_s, v.east_m_s, v.down_m_s,
            math.radians(a.roll_deg), math.radians(a.pitch_deg), math.radians(a.yaw_deg),
            *s.angular_velocity_rad_s, h if math.isfinite(h) else 0.0]


class AmsimEnv(gym.Env):
    """The robot as a Gymnasium environment (docs/learning.md).

    Parameters
    ----------
    config : EnvConfig, optional
        Start, goal, step length, time limit, reward weights.
    observe_truth : bool
        Append the truth's :data:`STATE_NAMES` to the observation.
    reward_fn : callable (StepInfo, EnvConfig) -> float, optional
        Replaces :func:`default_reward`.
    **simulation : keyword arguments of :class:`amsim.api.Simulation` (``params``,
        ``world``, ``home``, ``perfect_sensors``), not ``seed``: that comes from ``reset``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, config: EnvConfig | None = None, *, observe_truth: bool = False,
                 reward_fn: Callable[[StepInfo, EnvConfig], float] | None = None,
                 **simulation: Any) -> None:
        self.config = config or EnvConfig()
        self.observe_truth = bool(observe_truth)
        self.reward_fn = reward_fn or default_reward
        self._sim_kwargs = simulation
        self.sim: Simulation | None = None
        size = len(OBSERVATION_NAMES) + (len(STATE_NAMES) if observe_truth else 0)
        low = np.full(size, -np.inf)
        high = np.full(size, np.inf)
        k = len(STATE_NAMES)
        low[k:k + 4], high[k:k + 4] = 0.0, 1.0  # environment one-hot, battery fraction
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(len(ACTION_NAMES),), dtype=np.float32)
        self._t0_s = 0.0
        self._energy_wh = 0.0

    # ----------------------------------------------------------------- gymnasium
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new simulation seeded from ``seed`` (via ``np_random``), armed and flown to the
        start point; the episode's clock starts there."""
        super().reset(seed=seed)
        sim_seed = int(self.np_random.integers(0, 2**31 - 1))
        if self.sim is None:
            self.sim = Simulation(seed=sim_seed, **self._sim_kwargs)
        else:
            self.sim.reset(seed=sim_seed)
        self._fly_to_start(self.sim)
        self._t0_s = self.sim.time_s
        self._energy_wh = self._energy_used_wh()
        return self._observation(), self._info()

    def step(self, action):
        sim, cfg = self.sim, self.config
        if sim is None:
            raise RuntimeError("step before reset")
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        before = self._goal_distance_m(sim.estimate)
        if a[4] > 0.5 and sim.mode is Mode.FLY and sim.truth.height_above_surface_m > 0.05:
            sim.land()
        sim.vehicle.manual_input(Sticks(float(a[0]), float(a[1]), float(a[2]), float(a[3])))
        first = len(sim.events)
        sim.step(cfg.periods_per_step)
        est, used = sim.estimate, self._energy_used_wh()
        crashed = any("hard touchdown" in e.text.lower() for e in sim.events[first:])
        after = self._goal_distance_m(est)
        at_goal = after <= cfg.goal_radius_m and cfg.goal_environment in (None, est.environment)
        info = StepInfo(before, after, used - self._energy_wh, at_goal, crashed, not sim.armed)
        self._energy_wh = used
        reward = float(self.reward_fn(info, cfg))
        terminated = info.at_goal or info.crashed or info.disarmed
        truncated = not terminated and sim.time_s - self._t0_s >= cfg.time_limit_s - 1e-9
        return self._observation(est), reward, terminated, truncated, self._info(info)

    # ----------------------------------------------------------------- helpers
    def _fly_to_start(self, sim: Simulation) -> None:
        cfg = self.config
        sim.arm()
        sim.takeoff(cfg.start_alt_m)
        sim.run_until(lambda s: s.mode is Mode.FLY, timeout_s=30.0)
        n, e = cfg.start_ne_m
        sim.goto(n, e, down_m=-cfg.start_alt_m)

        def there(s: Simulation) -> bool:
            p = s.estimate.position
            return math.hypot(p.north_m - n, p.east_m - e) < 1.0
        sim.run_until(there, timeout_s=120.0)

    def _energy_used_wh(self) -> float:
        return float(sum(leg.energy_wh for leg in self.sim.legs))

    def _goal_distance_m(self, est: State) -> float:
        gn, ge = self.config.goal_ne_m
        return math.hypot(gn - est.position.north_m, ge - est.position.east_m)

    def _observation(self, est: State | None = None) -> np.ndarray:
        est = self.sim.estimate if est is None else est
        gn, ge = self.config.goal_ne_m
        obs = _state_vector(est)
        obs += [1.0 if est.environment is env else 0.0 for env in _ENVS]
        obs.append(min(1.0, max(0.0, est.battery.remaining_percent / 100.0)))
        obs += [gn - est.position.north_m, ge - est.position.east_m]
        if self.observe_truth:
            obs += _state_vector(self.sim.truth)
        return np.asarray(obs, dtype=np.float64)

    def _info(self, step: StepInfo | None = None) -> dict[str, Any]:
        sim = self.sim
        surface = sim.truth.surface
        info: dict[str, Any] = {"time_s": sim.time_s, "mode": sim.mode.name,
                                "environment": sim.environment.name, "surface": surface.name,
                                "over_water": surface is SurfaceKind.WATER}
        if step is not None:
            info["energy_wh"] = step.energy_wh
            info["at_goal"], info["crashed"] = step.at_goal, step.crashed
        return info
