"""Speed of the Gymnasium environment (amsim/learning.py, docs/learning.md).

Per sensor set-up (data-sheet sensors with the estimator; perfect sensors): the CPU time of
one ``reset`` (the flight to the start point) and of 1 000 ``step`` calls with random sticks in
FLY (0.1 s of sim time each), against the same sim advanced with ``Simulation.step`` and
``Vehicle.manual_input`` alone (the environment's own overhead). ``time.process_time``.

Run: ``.venv/bin/python benchmarks/learning_env.py`` (not part of ``make bench``).
"""

from __future__ import annotations

import time

import numpy as np

from amsim.autopilot.manual import Sticks
from amsim.learning import AmsimEnv, EnvConfig

STEPS = 1000
# no goal to reach and no time limit inside the timed steps: always flying
CONFIG = EnvConfig(goal_ne_m=(500.0, 500.0), goal_environment=None, time_limit_s=1e9)


def _actions(seed: int) -> np.ndarray:
    actions = np.random.default_rng(seed).uniform(-1, 1, size=(STEPS, 5)).astype(np.float32)
    actions[:, 4] = -1.0  # never land
    return actions


def measure(perfect: bool) -> str:
    env = AmsimEnv(CONFIG, perfect_sensors=perfect)
    t = time.process_time()
    env.reset(seed=1)
    reset_s = time.process_time() - t
    actions = _actions(0)
    t = time.process_time()
    for a in actions:
        env.step(a)
    env_s = time.process_time() - t
    env.reset(seed=1)
    sim = env.sim
    t = time.process_time()
    for a in actions:
        sim.vehicle.manual_input(Sticks(*(float(v) for v in a[:4])))
        sim.step(CONFIG.periods_per_step)
    raw_s = time.process_time() - t
    sim_s = STEPS * CONFIG.periods_per_step * 0.02
    return (f"perfect_sensors={perfect}: reset {reset_s:.2f} CPU s; {STEPS / env_s:.0f} steps "
            f"per CPU s ({sim_s / env_s:.0f}x real time); bare Simulation.step "
            f"{STEPS / raw_s:.0f} per CPU s (env overhead {100 * (env_s / raw_s - 1):.0f} %)")


if __name__ == "__main__":
    for perfect in (False, True):
        print(measure(perfect))
