"""Train PPO from Stable-Baselines3 on one operation (needs the rl extra) and evaluate it.

    python examples/sb3_training.py --steps 200000

A few hundred thousand steps are needed for a useful policy (docs/rl.md); `connector-envs train` adds
observation normalisation, a curriculum, residual bases and checkpoint selection on validation seeds.
"""

import argparse

import gymnasium as gym
from stable_baselines3 import PPO

import connector_envs  # noqa: F401  (registers the Connector/* ids)

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--steps", type=int, default=200_000)
parser.add_argument("--episodes", type=int, default=5, help="evaluation episodes (seeds below 10 000)")
args = parser.parse_args()

env = gym.make("Connector/Plane-v0", operation=1)  # a dowel into the landing gear
model = PPO("MlpPolicy", env, n_steps=256, batch_size=64, seed=0, verbose=0)
model.learn(total_timesteps=args.steps)
wins = 0
for seed in range(args.episodes):
    obs, info = env.reset(seed=seed)
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    wins += info["is_success"]
print(f"PPO after {args.steps} steps: {wins}/{args.episodes} successes")
