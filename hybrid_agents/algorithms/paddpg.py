"""PA-DDPG (Hausknecht & Stone 2016): DDPG over mode scores and all parameters.

The actor outputs K mode scores d(s) and every mode's parameters x(s); the env executes
mode argmax_k d_k(s) with the parameters x(s). One critic Q(s, d, x) scores the whole output.
Critic target:  y = r + gamma (1 - terminated) Q'(s', d'(s'), x'(s'))
Critic loss:    (Q(s, d_b, a_c) - y)^2 on replayed (s, d_b, a_c)
Actor loss:     L = -E_s[ Q(s, d(s), x(s)) ]   (the critic held fixed)
where d_b are the scores the executed mode was chosen from, recorded in the replay buffer
(`act_with_mode_inputs`, stored as (d_b + 1) / 2 in [0, 1]^K): the actor's own scores when it
chose the mode, uniform random scores whose argmax is the mode when the mode was explored or
drawn in the warm-up (the reference's random action), the corner 2 onehot(k) - 1 for a
demonstration. So the critic is fitted at the scores the actor's gradient is taken at.
Bounds: with `inverting_gradients` both outputs are linear and the actor gradient is
inverted at +-1 on the scores and on the parameters (see `pamdp`); without, a tanh bounds
them. Acting: epsilon-greedy over argmax_k d_k(s) (the `pdqn` schedule), a_c = x(s) +
N(0, sigma^2) as in Hybrid TD3 (`exploration.ContinuousNoise`). Actor and critic are updated
every step, then Polyak-averaged.

Departures from the public reference code (cycraig/MP-DQN agents/paddpg.py):
- Exploring: epsilon-greedy modes per gradient update and Gaussian parameter noise (there:
  per-episode epsilon with uniform random scores and parameters), one tau for both
  networks (there: 0.001 each), PyTorch's default initialisation (there: N(0, 0.01^2)
  weights, leaky ReLU, Adam betas (0.95, 0.999), a frozen all-zero passthrough layer).
- Scores and parameters are clamped to [-1, 1] where they are stored and in the target
  (there: the raw outputs in the target).
Kept: MSE loss, gradient norms clipped to `max_grad_norm` = 10.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from typing import ClassVar

import torch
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
from hybrid_agents.training.buffer import ReplayBufferSamples, mode_inputs_of


def mode_code(a_d: torch.Tensor, num_modes: int) -> torch.Tensor:
    """2 onehot(a_d) - 1: [N, K] scores whose argmax is a_d."""
    return 2.0 * F.one_hot(a_d.long(), num_modes).float() - 1.0


def random_scores_choosing(
    a_d: torch.Tensor, num_modes: int, generator: torch.Generator
) -> torch.Tensor:
    """Uniform scores in [0, 1]^K with their largest entry moved to a_d: [N, K]. The same law as
    drawing uniform scores and executing their argmax, conditioned on the argmax being a_d."""
    rows = torch.arange(len(a_d), device=a_d.device)
    u = torch.rand((len(a_d), num_modes), generator=generator, device=a_d.device)
    top = u.argmax(-1)
    u_top, u_mode = u[rows, top], u[rows, a_d]
    u[rows, top], u[rows, a_d] = u_mode, u_top
    return u


class PADDPG(ParameterizedActorCritic):
    """Scores + parameters actor, one critic Q(s, scores, parameters), DDPG updates."""

    name: ClassVar[str] = "paddpg"
    networks = ("actor", "critic", "actor_target", "critic_target")
    optimizers = {"actor_optimizer": "actor_lr", "critic_optimizer": "critic_lr"}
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
        k, c, hidden = spec.num_modes, spec.continuous_dim, config.hidden_sizes
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            squash = not config.inverting_gradients
            self.actor = BoundedMLP(obs_dim, k + c, hidden, squash).to(self.device)
            self.critic = mlp([obs_dim + k + c, *hidden, 1]).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_optimizer = make_adam(self.actor.parameters(), config.actor_lr)
        self.critic_optimizer = make_adam(self.critic.parameters(), config.critic_lr)
        self.num_updates = 0
        self.noise = ContinuousNoise(self.config, self.generator, self.device)

    def _split(self, out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Actor output [B, K + C] -> (scores [B, K], parameters [B, C])."""
        return out[:, : self.spec.num_modes], out[:, self.spec.num_modes :]

    @staticmethod
    def _q(critic, obs: torch.Tensor, scores: torch.Tensor, params: torch.Tensor) -> torch.Tensor:
        return critic(torch.cat([obs, scores, params], dim=-1)).squeeze(-1)

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Greedy: (argmax d(s), x(s)). Exploring: epsilon-greedy modes, x + noise."""
        scores, params = self._split(self.actor(obs))
        greedy, params = scores.argmax(-1), params.clamp(-1.0, 1.0)
        if deterministic:
            return greedy, params
        return self._explore(greedy, params)

    @torch.no_grad()
    def act_with_mode_inputs(
        self, obs: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The exploring action and the scores it came from, as (d + 1) / 2 in [0, 1]^K."""
        scores, params = self._split(self.actor(obs))
        greedy = scores.argmax(-1)
        a_d, a_c = self._explore(greedy, params.clamp(-1.0, 1.0))
        own = (scores.clamp(-1.0, 1.0) + 1.0) / 2.0
        explored = random_scores_choosing(a_d, self.spec.num_modes, self.generator)
        return a_d, a_c, torch.where((a_d == greedy)[:, None], own, explored)

    def warmup_mode_inputs(self, a_d: torch.Tensor) -> torch.Tensor:
        """The warm-up's uniformly drawn modes: uniform random scores with that argmax."""
        return random_scores_choosing(a_d, self.spec.num_modes, self.generator)

    @torch.no_grad()
    def predict_q(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        code = mode_code(a_d, self.spec.num_modes).to(obs.dtype)
        return self._q(self.critic, obs, code, a_c).unsqueeze(0)

    def critic_target_values(self, batch: ReplayBufferSamples) -> torch.Tensor:
        """y = r + gamma (1 - terminated) Q'(s', d'(s'), x'(s')): [B]."""
        with torch.no_grad():
            s2 = batch.next_observations
            scores, params = self._split(self.actor_target(s2))
            next_value = self._q(
                self.critic_target, s2, scores.clamp(-1.0, 1.0), params.clamp(-1.0, 1.0)
            )
            return batch.rewards + self.config.gamma * (1.0 - batch.terminations) * next_value

    def actor_loss(self, obs: torch.Tensor) -> torch.Tensor:
        """-E[Q(s, d(s), x(s))]; the gradient reaching d and x is inverted at +-1 if enabled."""
        out = self.actor(obs)
        if self.config.inverting_gradients:
            out = with_inverted_gradients(out)
        return -self._q(self.critic, obs, *self._split(out)).mean()

    def update(self, batch: ReplayBufferSamples) -> dict[str, float]:
        y = self.critic_target_values(batch)
        scores = 2.0 * mode_inputs_of(batch, self.spec.num_modes).to(y.dtype) - 1.0
        q = self._q(self.critic, batch.observations, scores, batch.actions_continuous)
        critic_loss = F.mse_loss(q, y)
        return critic_then_actor_update(
            self, self.critic, self.critic_target, self.critic_optimizer, critic_loss,
            batch.observations, q, y,
        )  # fmt: skip
