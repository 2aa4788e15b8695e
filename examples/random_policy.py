"""A random policy through a transition, air → water (docs/learning.md).

The robot starts flying 3 m above the default world's lake; random sticks steer it and a
random land switch brings it down onto the water, where it sails on. Trains nothing.
Run from the repository's root: ``python examples/random_policy.py``.
"""

from __future__ import annotations

from amsim.learning import AmsimEnv


def main(seed: int = 3, max_steps: int = 300) -> list[str]:
    env = AmsimEnv()
    env.action_space.seed(seed)
    _, info = env.reset(seed=seed)
    environments = [info["environment"]]
    total = 0.0
    for _ in range(max_steps):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        total += reward
        if info["environment"] != environments[-1]:
            environments.append(info["environment"])
        if terminated or truncated:
            break
    print(" -> ".join(environments), f"at {info['time_s']:.1f} s of sim time,",
          f"return {total:.2f}, {'at the goal' if info['at_goal'] else 'not at the goal'}")
    return environments


if __name__ == "__main__":
    main()
