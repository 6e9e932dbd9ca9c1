"""P-DQN (Xiong et al. 2018): a Q-network over all modes' parameters and a parameter actor.

A deterministic actor x(s) proposes the parameters of every mode at once (the flat a_c);
one Q-network maps (s, x) to K values Q(s, k, x), one per mode.
Q target:        y = r + gamma (1 - terminated) max_k Q'(s', k, x'(s'))
Q loss:          (Q(s, a_d, a_c) - y)^2 on replayed (s, a_d, a_c)
Parameter actor: L = -E_s[ sum_k Q(s, k, x(s)) ]   (the Q-network held fixed)
Acting: a_d = argmax_k Q(s, k, x(s)), epsilon-greedy with epsilon falling linearly from
epsilon_start to epsilon_end over epsilon_decay_updates updates; a_c = x(s) + N(0, sigma^2),
sigma and its correlation over steps as Hybrid TD3's (`exploration.ContinuousNoise`).
Bounds: with `inverting_gradients` the actor's output is linear and the actor gradient is
inverted at +-1 (Hausknecht & Stone 2016; see `pamdp`); without, a tanh bounds it. Both
networks are updated every step, then Polyak-averaged into their targets.

The Q-network sees every mode's parameters, so Q_k also depends on parameters mode k never
uses; MP-DQN (`mpdqn`) removes that dependence. ``mask_inactive_parameters`` is therefore
not read here: feeding all parameters is the method.

Departures from the public reference code (cycraig/MP-DQN agents/pdqn.py), none of them
part of the method: epsilon decays per gradient update (there: per episode); exploring
adds Gaussian noise to every parameter (there: uniform random parameters on a random mode);
one tau and the config's two learning rates (there: tau 0.01 / 0.001 and lr 1e-4 / 1e-5
for Q / actor); PyTorch's default output initialisation (there: zero output weights and a
frozen all-zero "passthrough" layer, which adds nothing); targets and acting use parameters
clamped to [-1, 1], the values the env executes (there: the raw outputs in the target).
Kept: MSE loss, gradient norms clipped to `max_grad_norm` = 10, the actor step after the Q
step on the same batch.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import replace
from typing import ClassVar

import torch
from torch import nn
from torch.nn import functional as F

from hybrid_agents.algorithms.common import AlgorithmConfig
from hybrid_agents.algorithms.exploration import ContinuousNoise
from hybrid_agents.algorithms.hybrid_td3 import make_adam
from hybrid_agents.algorithms.networks import mlp
from hybrid_agents.algorithms.pamdp import (
    BoundedMLP,
    ParameterizedActorCritic,
    critic_then_actor_update,
    with_inverted_gradients,
)
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.buffer import ReplayBufferSamples


class QNetwork(nn.Module):
    """(s, x_all) -> Q(s, k, x_all) for every mode k: [B, K] from one MLP pass."""

    def __init__(self, obs_dim: int, mode_mask: torch.Tensor, hidden_sizes: Sequence[int]) -> None:
        super().__init__()
        num_modes, continuous_dim = mode_mask.shape
        self.net = mlp([obs_dim + continuous_dim, *hidden_sizes, num_modes])
        self.register_buffer("mode_mask", mode_mask)  # used by the multi-pass variant

    def forward(self, obs: torch.Tensor, params: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, params], dim=-1))


class PDQN(ParameterizedActorCritic):
    """Q-network over all parameters, deterministic parameter actor, epsilon-greedy modes."""

    name: ClassVar[str] = "pdqn"
    networks = ("actor", "q_network", "actor_target", "q_target")
    optimizers = {"actor_optimizer": "actor_lr", "q_optimizer": "critic_lr"}
    q_network_class: ClassVar[type[QNetwork]] = QNetwork
    max_grad_norm: ClassVar[float] = 10.0
    """Gradient-norm clip of both networks (the reference code's 10; 0 turns it off)."""

    def __init__(
        self,
        obs_dim: int,
        spec: HybridActionSpec,
        config: AlgorithmConfig,
        device: torch.device | str = "cpu",
        seed: int = 0,
    ) -> None:
        self.config, self.spec, self.device = replace(config), spec, torch.device(device)
        self.generator = torch.Generator(self.device)
        self.generator.manual_seed(seed)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            hidden, mask = config.hidden_sizes, torch.as_tensor(spec.mode_mask())
            self.actor = BoundedMLP(
                obs_dim, spec.continuous_dim, hidden, squash=not config.inverting_gradients
            ).to(self.device)
            self.q_network = self.q_network_class(obs_dim, mask, hidden).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.q_target = copy.deepcopy(self.q_network).requires_grad_(False)
        self.actor_optimizer = make_adam(self.actor.parameters(), config.actor_lr)
        self.q_optimizer = make_adam(self.q_network.parameters(), config.critic_lr)
        self.num_updates = 0
        self.noise = ContinuousNoise(self.config, self.generator, self.device)

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Greedy: (argmax_k Q(s, k, x(s)), x(s)). Exploring: epsilon-greedy modes, x + noise."""
        params = self.actor(obs).clamp(-1.0, 1.0)
        greedy = self.q_network(obs, params).argmax(-1)
        if deterministic:
            return greedy, params
        return self._explore(greedy, params)

    @torch.no_grad()
    def predict_q(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        return self.q_network(obs, a_c).gather(-1, a_d.long().view(-1, 1)).view(1, -1)

    def critic_target_values(self, batch: ReplayBufferSamples) -> torch.Tensor:
        """y = r + gamma (1 - terminated) max_k Q'(s', k, x'(s')): [B]."""
        with torch.no_grad():
            next_params = self.actor_target(batch.next_observations).clamp(-1.0, 1.0)
            next_value = self.q_target(batch.next_observations, next_params).max(-1).values
            return batch.rewards + self.config.gamma * (1.0 - batch.terminations) * next_value

    def actor_loss(self, obs: torch.Tensor) -> torch.Tensor:
        """-E[sum_k Q(s, k, x(s))]; the gradient reaching x is inverted at +-1 if enabled."""
        params = self.actor(obs)
        if self.config.inverting_gradients:
            params = with_inverted_gradients(params)
        return -self.q_network(obs, params).sum(-1).mean()

    def update(self, batch: ReplayBufferSamples) -> dict[str, float]:
        y = self.critic_target_values(batch)
        q_all = self.q_network(batch.observations, batch.actions_continuous)
        q = q_all.gather(-1, batch.actions_discrete.long().view(-1, 1)).squeeze(-1)
        q_loss = F.mse_loss(q, y)
        return critic_then_actor_update(
            self, self.q_network, self.q_target, self.q_optimizer, q_loss, batch.observations, q, y
        )
