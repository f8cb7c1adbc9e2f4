"""Asymmetric actor-critic (``privileged_critic: true`` in a hyperparameter file): during training the
critic also sees ground truth the actor never does — the hidden offset and the held part's true position
and rotation errors — the standard of Factory / IndustReal-style insertion training (Pinto et al.,
"Asymmetric Actor Critic for Image-Based Robot Learning", 2018). A better value estimate lowers the
variance of the actor's gradient; the actor still has to find the offset by touching.

The training envs' observation is ``[policy input | privileged features]``
(:class:`~connector_envs.rl.inputs.PolicyInputWrapper`); :class:`AsymmetricActorCriticPolicy` gives its
actor only the first ``actor_inputs`` columns and its critic all of them. A saved policy is evaluated by
rebuilding its actor alone (:func:`connector_envs.strategies.policy_files.load_actor`), whose input is the
policy input: nothing privileged can reach it, and nothing here is imported at evaluation.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

#: The ground-truth ``info`` entries the critic sees (each a 3-vector), in this order.
PRIVILEGED_KEYS: tuple[str, ...] = ("hidden_offset", "held_attachment_error", "held_rotation_error")
PRIVILEGED_SIZE = 3 * len(PRIVILEGED_KEYS)
#: Privileged features are clipped to this (translations are in units of the perturbation bound).
CLIP = 10.0


def privileged_features(info: Mapping[str, Any]) -> np.ndarray:
    """The critic's extra inputs from an env's full ``info``: the hidden offset and the held attachment's
    true position error in units of the perturbation bound, its true rotation error in radians."""
    scale = 1.0 / max(float(info.get("perturbation", 0.003)), 1e-4)
    parts = [
        np.asarray(info["hidden_offset"], dtype=np.float64) * scale,
        np.asarray(info["held_attachment_error"], dtype=np.float64) * scale,
        np.asarray(info["held_rotation_error"], dtype=np.float64),
    ]
    return np.clip(np.concatenate(parts), -CLIP, CLIP).astype(np.float32)


def privileged_space(space: gym.spaces.Box) -> gym.spaces.Box:
    """``space`` extended by the privileged features."""
    bound = np.full(PRIVILEGED_SIZE, CLIP, np.float32)
    return gym.spaces.Box(
        np.concatenate([space.low, -bound]), np.concatenate([space.high, bound]), dtype=np.float32
    )


def asymmetric_policy_class() -> type:
    """:class:`AsymmetricActorCriticPolicy` (built on first use: SB3 and torch are imported only here)."""
    global _POLICY
    if _POLICY is None:
        _POLICY = _build_policy_class()
    return _POLICY


_POLICY: type | None = None


def _build_policy_class() -> type:
    import torch as th
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, MlpExtractor
    from torch import nn

    class ActorInputs(BaseFeaturesExtractor):
        """The first ``n`` columns of the observation: the policy input, without privileged features."""

        def __init__(self, observation_space: gym.spaces.Box, n: int):
            super().__init__(observation_space, n)
            self.n = n

        def forward(self, observations: th.Tensor) -> th.Tensor:
            return observations[..., : self.n]

    class SplitMlpExtractor(nn.Module):
        """SB3's policy and value MLPs (same layers, same parameter names) on inputs of different size."""

        def __init__(self, actor_dim: int, critic_dim: int, net_arch: Any, activation_fn: type, device: Any):
            super().__init__()
            pi = net_arch.get("pi", []) if isinstance(net_arch, dict) else net_arch
            vf = net_arch.get("vf", []) if isinstance(net_arch, dict) else net_arch
            actor = MlpExtractor(actor_dim, {"pi": pi, "vf": []}, activation_fn, device)
            critic = MlpExtractor(critic_dim, {"pi": [], "vf": vf}, activation_fn, device)
            self.policy_net, self.value_net = actor.policy_net, critic.value_net
            self.latent_dim_pi, self.latent_dim_vf = actor.latent_dim_pi, critic.latent_dim_vf

        def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
            raise RuntimeError("the asymmetric policy's actor and critic take different features")

        def forward_actor(self, features: th.Tensor) -> th.Tensor:
            return self.policy_net(features)

        def forward_critic(self, features: th.Tensor) -> th.Tensor:
            return self.value_net(features)

    class AsymmetricActorCriticPolicy(ActorCriticPolicy):
        """PPO's MLP policy with an actor that sees the first ``actor_inputs`` observation columns and a
        critic that sees every column (see the module docstring)."""

        def __init__(self, observation_space: gym.spaces.Box, action_space: Any, lr_schedule: Any, **kw: Any):
            self.actor_inputs = int(kw.pop("actor_inputs"))
            if not 0 < self.actor_inputs < observation_space.shape[0]:
                raise ValueError(
                    f"actor_inputs must be in (0, {observation_space.shape[0]}), got {self.actor_inputs}"
                )
            kw["share_features_extractor"] = False
            super().__init__(observation_space, action_space, lr_schedule, **kw)

        def _build_mlp_extractor(self) -> None:
            # called by _build, after the base class made two flatten extractors: the actor's is replaced
            self.pi_features_extractor = self.features_extractor = ActorInputs(
                self.observation_space, self.actor_inputs
            )
            self.mlp_extractor = SplitMlpExtractor(
                self.actor_inputs,
                self.vf_features_extractor.features_dim,
                self.net_arch,
                self.activation_fn,
                self.device,
            )

        def _get_constructor_parameters(self) -> dict[str, Any]:
            return {**super()._get_constructor_parameters(), "actor_inputs": self.actor_inputs}

    return AsymmetricActorCriticPolicy
