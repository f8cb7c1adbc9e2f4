"""The ten-line Gymnasium loop: one operation of the plane, a random policy, what the env reports.

python examples/gymnasium_loop.py
"""

import gymnasium as gym

import connector_envs  # noqa: F401  (registers the Connector/* ids)

env = gym.make("Connector/Plane-v0", operation=9)  # a mortise-tenon joint, 3 mm hidden offset
obs, info = env.reset(seed=0)
done, steps = False, 0
while not done:
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    done, steps = terminated or truncated, steps + 1
print(f"{steps} steps (limit {env.spec.max_episode_steps}), success: {info['is_success']}")
env.close()
