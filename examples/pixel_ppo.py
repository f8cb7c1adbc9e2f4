"""Train PPO from Stable-Baselines3 on images and the state vector (needs the rl extra) and evaluate it.

    python examples/pixel_ppo.py --steps 200000

The env observes ``obs_mode="state+rgb"``: a Dict of the 23-value state and the wrist camera's 64x64 RGB
image, which SB3's ``MultiInputPolicy`` reads with a CNN (the image) beside an MLP (the state). The wrist
camera sees the hole where it really is, so a pixel policy may learn the hidden offset from the image
before contact: that is a different benchmark from the state leaderboard (docs/env.md, "Image
observations"). A step with a camera costs a few times a state step on a CPU (docs/benchmarks.md).
"""

import argparse

import gymnasium as gym
from stable_baselines3 import PPO

import connector_envs  # noqa: F401  (registers the Connector/* ids)

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--steps", type=int, default=200_000)
parser.add_argument("--episodes", type=int, default=5, help="evaluation episodes (seeds below 10 000)")
args = parser.parse_args()

env = gym.make("Connector/Plane-v0", operation=1, obs_mode="state+rgb", cameras=["wrist"])
model = PPO("MultiInputPolicy", env, n_steps=256, batch_size=64, seed=0, verbose=0)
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
print(f"pixel PPO after {args.steps} steps: {wins}/{args.episodes} successes")
