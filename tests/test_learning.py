"""The Gymnasium environment (amsim/learning.py, docs/learning.md)."""

from __future__ import annotations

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


def test_land_action_ends_on_water_and_the_goal_terminates():
    env = AmsimEnv()
    env.reset(seed=2)
    land = np.array([0, 0, 0, 0, 1], dtype=np.float32)
    sail_east = np.array([0, 0, 1, 0, -1], dtype=np.float32)
    info = {}
    for k in range(300):
        _, reward, terminated, truncated, info = env.step(land if k < 100 and info.get(
            "environment") != "WATER" else sail_east)
        if terminated or truncated:
            break
    assert terminated and info["at_goal"] and info["environment"] == "WATER"
    assert info["mode"] == "SAIL"


def test_random_policy_example_goes_from_air_to_water(capsys):
    module = runpy.run_path(str(ROOT / "examples" / "random_policy.py"))
    environments = module["main"]()
    assert environments[0] == "AIR" and "WATER" in environments
    assert "AIR -> WATER" in capsys.readouterr().out
