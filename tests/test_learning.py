"""The Gymnasium environment (amsim/learning.py, docs/learning.md)."""

from __future__ import annotations

import math
import re
import runpy
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from amsim.learning import ACTION_NAMES, OBSERVATION_NAMES, STATE_NAMES, AmsimEnv, EnvConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SHORT = EnvConfig(time_limit_s=2.0)


def test_passes_gymnasiums_env_checker():
    env = AmsimEnv(SHORT, observe_truth=True)
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (len(OBSERVATION_NAMES) + len(STATE_NAMES),)
    assert env.action_space.shape == (len(ACTION_NAMES),)


def _rollout(seed: int, steps: int = 30):
    env = AmsimEnv(SHORT)
    actions = np.random.default_rng(11).uniform(-1, 1, size=(steps, 5)).astype(np.float32)
    actions[:, 4] = -1.0  # no landing: stay in the air the whole rollout
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        out.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return out


def test_same_seed_same_actions_same_observations_bit_for_bit():
    first, again, other = _rollout(4), _rollout(4), _rollout(5)
    assert len(first) == len(again)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(first, again, strict=True))
    assert any(a.tobytes() != b.tobytes() for a, b in zip(first, other, strict=False))


def test_starts_flying_over_the_lake_and_truncates_at_the_time_limit():
    env = AmsimEnv(SHORT)
    obs, info = env.reset(seed=1)
    assert info["environment"] == "AIR" and info["over_water"]
    assert obs[STATE_NAMES.index("height_above_surface_m")] > 2.0
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.array([0, 0, 0, 0, -1], dtype=np.float32))
        assert not terminated
        steps += 1
    assert steps == 20  # 2 s of sim time, 0.1 s a step


def _steer_to_goal(obs):
    """Land, then sail toward the goal: yaw stick on the bearing error, throttle when aligned."""
    if obs[OBSERVATION_NAMES.index("env_water")] < 0.5:
        return np.array([0, 0, 0, 0, 1], dtype=np.float32)
    dn, de = obs[OBSERVATION_NAMES.index("goal_north_m")], obs[OBSERVATION_NAMES.index("goal_east_m")]
    error = (math.atan2(de, dn) - obs[STATE_NAMES.index("yaw_rad")] + math.pi) % (2 * math.pi) - math.pi
    return np.array([0, 0, 1.0 if abs(error) < 0.5 else 0.2, np.clip(2 * error, -1, 1), -1],
                    dtype=np.float32)


def test_land_action_ends_on_water_and_a_steered_boat_reaches_the_goal():
    env = AmsimEnv(EnvConfig(goal_ne_m=(0.0, 34.0), time_limit_s=60.0))
    obs, info = env.reset(seed=2)
    environments, total = [info["environment"]], 0.0
    for _ in range(600):
        obs, reward, terminated, truncated, info = env.step(_steer_to_goal(obs))
        total += reward
        if info["environment"] != environments[-1]:
            environments.append(info["environment"])
        if terminated or truncated:
            break
    assert terminated and not truncated and info["at_goal"] and not info["crashed"]
    assert environments == ["AIR", "WATER"] and info["mode"] == "SAIL"
    assert total > 10.0  # the goal bonus, plus progress, minus the energy


def test_random_policy_example_goes_from_air_to_water(capsys):
    module = runpy.run_path(str(ROOT / "examples" / "random_policy.py"))
    environments = module["main"]()
    assert environments[0] == "AIR" and "WATER" in environments
    assert "AIR -> WATER" in capsys.readouterr().out


def test_the_docs_example_prints_what_the_docs_say(capsys):
    text = (ROOT / "docs" / "learning.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    expected = re.search(r"prints\n\n```text\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "docs/learning.md", "exec"), {})
    assert capsys.readouterr().out == expected


def test_a_disarm_in_the_air_terminates_with_the_crash_penalty():
    def custom(info, config):
        return -100.0 * info.disarmed

    for reward_fn, penalty in ((None, -SHORT.crash_penalty), (custom, -100.0)):
        env = AmsimEnv(SHORT, reward_fn=reward_fn)
        env.reset(seed=6)
        env.sim.disarm(force=True)  # the rotors stop: it falls toward the lake
        _, reward, terminated, truncated, _ = env.step(np.zeros(5, dtype=np.float32))
        assert terminated and not truncated and not env.sim.armed
        assert reward == pytest.approx(penalty, abs=0.5)


def test_the_truth_follows_the_estimate_and_equals_it_with_perfect_sensors():
    k, m = len(STATE_NAMES), len(OBSERVATION_NAMES)
    for perfect in (True, False):
        env = AmsimEnv(SHORT, observe_truth=True, perfect_sensors=perfect)
        obs, _ = env.reset(seed=8)
        obs, *_ = env.step(np.array([0.5, 0, 0, 0, -1], dtype=np.float32))
        estimate, truth = obs[:k], obs[m:]
        assert truth.shape == estimate.shape
        assert np.array_equal(estimate, truth) == perfect
        assert np.allclose(estimate[:3], truth[:3], atol=2.0)  # the estimator is within metres
