"""Reinforcement learning baselines with stable-baselines3 (the ``rl`` extra): training, evaluation under
the leaderboard protocol, and trained policies as leaderboard strategies."""
