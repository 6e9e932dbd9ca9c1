"""Hybrid SAC (Delalleau et al. 2019): SAC with a categorical mode and squashed-Gaussian parameters.

The policy factorises as pi(k, a_c|s) = pi_d(k|s) pi_c(a_c|s) (one trunk, `StochasticHybridActor`);
twin critics map (s, a_c) to one value per mode (the paper's critic with K outputs), so the
expectations over k below are exact sums. The formulas are SAC's for that factorised policy,
with a temperature per part as in the paper:
    V(s') = sum_k pi_d(k|s') [ min_i Q_i'(s', a_c', k) - alpha_c log pi_c^k(a_c'|s')
                               - alpha_d log pi_d(k|s') ],    a_c' ~ pi_c(.|s'),
    y = r + gamma (1 - terminated) V(s').
Actor loss (reparameterised a_c ~ pi_c(.|s)):
    L = E_s[ sum_k pi_d(k|s) ( alpha_d log pi_d(k|s) + alpha_c log pi_c^k(a_c|s)
                                - min_i Q_i(s, a_c, k) ) ].
Temperatures (SAC's dual step, one per part, towards the target entropies H_c, H_d):
    J(alpha_c) = -log alpha_c (E[sum_k pi_d(k|s) log pi_c^k] + H_c),
    J(alpha_d) = -log alpha_d (E[sum_k pi_d(k|s) log pi_d(k|s)] + H_d),
so a part whose entropy falls below its target gets a larger temperature. H_d =
target_entropy_discrete_scale * log K keeps the mode distribution from collapsing.

log pi_c^k is the log density of the parameters mode k uses (mode_mask). With one shared
block it is log pi_c(a_c|s) for every k. With per-mode blocks (the actor still outputs every
block) a mode pays only for its own block, since the others are not executed; this choice is
ours, the port below weights the per-mode densities by pi_d. H_c defaults to -(mean block
size), which is SAC's -C when the block is shared.

Departures from the public port (nisheeth-golakiya/hybrid-sac, hybrid_sac_platform.py), which
is not the authors' code: there alpha_c multiplies pi_d(k)^2 log pi_c (pi_d twice) in the target
and actor loss; its targets H_c = -0.25, H_d = +0.25 are per-environment settings, here they
come from the config. As in SAC, the actor, the temperatures and the target critics are updated
every step and there is no target actor; policy_delay and the TD3 noise fields are not read.
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from typing import Any, ClassVar, NamedTuple

import torch
from torch.nn import functional as F

from hybrid_agents.algorithms.common import AlgorithmConfig
from hybrid_agents.algorithms.hybrid_td3 import make_adam
from hybrid_agents.algorithms.networks import (
    CriticEnsemble,
    StochasticHybridActor,
    squashed_gaussian,
)
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.buffer import ReplayBufferSamples


class PolicySample(NamedTuple):
    """One reparameterised draw of the policy at a batch of states."""

    probs: torch.Tensor  # pi_d(k|s) [B, K]
    log_probs: torch.Tensor  # log pi_d(k|s) [B, K]
    a_c: torch.Tensor  # a_c ~ pi_c(.|s) [B, C]
    log_prob_c: torch.Tensor  # log pi_c(a_c|s) per dimension [B, C]


class PolicyLoss(NamedTuple):
    """An actor loss and the log-probabilities the temperature step needs (both [B])."""

    loss: torch.Tensor
    continuous_log_prob: torch.Tensor
    discrete_log_prob: torch.Tensor


class HybridSAC:
    """Twin soft critics over modes, a factorised stochastic actor, two tuned temperatures."""

    name: ClassVar[str] = "hybrid_sac"
    num_critics: ClassVar[int] = 2
    decoupled_actor: ClassVar[bool] = False
    """ADSAC: the continuous part gets a network of its own."""
    mode_masked_entropy: ClassVar[bool] = True
    """log pi_c^k counts only the parameters of mode k (False: the whole a_c for every k)."""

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
        mask = torch.as_tensor(spec.mode_mask(), device=self.device)
        self.entropy_mask = mask if self.mode_masked_entropy else torch.ones_like(mask)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.actor = StochasticHybridActor(
                obs_dim, spec.num_modes, spec.continuous_dim, config.hidden_sizes,
                decoupled=self.decoupled_actor,
            ).to(self.device)  # fmt: skip
            self.critic = self.build_critic(obs_dim).to(self.device)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_optimizer = make_adam(self.actor.parameters(), config.actor_lr)
        self.critic_optimizer = make_adam(self.critic.parameters(), config.critic_lr)
        # log alpha_c, log alpha_d in one tensor: Adam treats its entries independently.
        start = math.log(max(config.initial_alpha, 1e-12))
        self.log_alpha = torch.full((2,), start, device=self.device, requires_grad=True)
        self.alpha_optimizer = torch.optim.Adam([self.log_alpha], lr=config.alpha_lr)
        self.target_entropy_continuous = (
            config.target_entropy_continuous
            if config.target_entropy_continuous is not None
            else -float(self.entropy_mask.sum(1).mean())
        )
        self.target_entropy_discrete = config.target_entropy_discrete_scale * math.log(
            spec.num_modes
        )
        self.num_updates = 0

    def build_critic(self, obs_dim: int) -> CriticEnsemble:
        """Mode heads with one shared block; one-hot + masked inactive blocks per mode."""
        spec, config = self.spec, self.config
        per_mode = not spec.shared_parameters and config.mask_inactive_parameters
        mask = torch.as_tensor(spec.mode_mask()) if per_mode else None
        return CriticEnsemble(
            obs_dim, spec.num_modes, spec.continuous_dim, config.hidden_sizes, self.num_critics,
            mask, mode_heads=config.critic_mode_heads and mask is None,
            layer_norm=config.critic_layer_norm,
        )  # fmt: skip

    # -- acting ---------------------------------------------------------------------------

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Deterministic: (argmax pi_d, tanh(mean)). Exploring: a sample of the policy."""
        if deterministic:
            logits, mean, _ = self.actor(obs)
            return logits.argmax(-1), torch.tanh(mean)
        a_d, a_c, _ = self._explore(obs)
        return a_d, a_c

    def _explore(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """A sample of the policy, a_d ~ pi_d and a_c ~ pi_c, with pi_d(.|s) itself [N, K]."""
        logits, mean, log_std = self.actor(obs)
        probs = F.softmax(logits, -1)
        a_d = torch.multinomial(probs, 1, generator=self.generator).squeeze(-1)
        a_c, _ = squashed_gaussian(mean, log_std, self._randn(mean.shape))
        return a_d, a_c, probs

    def q_values(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        """Q_i(s, a_c, a_d) of every critic: [E, B]."""
        return self.critic(obs, a_c, a_d)

    @torch.no_grad()
    def predict_q(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        return self.q_values(obs, a_c, a_d)

    def _randn(self, shape: torch.Size) -> torch.Tensor:
        return torch.randn(shape, generator=self.generator, device=self.device)

    def policy(self, obs: torch.Tensor) -> PolicySample:
        logits, mean, log_std = self.actor(obs)
        a_c, log_prob_c = squashed_gaussian(mean, log_std, self._randn(mean.shape))
        return PolicySample(F.softmax(logits, -1), F.log_softmax(logits, -1), a_c, log_prob_c)

    def mode_log_prob_c(self, log_prob_c: torch.Tensor) -> torch.Tensor:
        """log pi_c^k(a_c|s) for every mode k: [B, K]."""
        return log_prob_c @ self.entropy_mask.T

    @property
    def alphas(self) -> torch.Tensor:
        """(alpha_c, alpha_d), detached."""
        return self.log_alpha.detach().exp()

    # -- the formulas a variant changes ---------------------------------------------------

    def target_value(self, next_obs: torch.Tensor) -> torch.Tensor:
        """The soft value V(s') of the module docstring: [B]."""
        alpha_c, alpha_d = self.alphas
        pi = self.policy(next_obs)
        q_min = self.critic_target.all_modes(next_obs, pi.a_c).min(0).values
        soft_q = q_min - alpha_c * self.mode_log_prob_c(pi.log_prob_c) - alpha_d * pi.log_probs
        return (pi.probs * soft_q).sum(-1)

    def actor_loss(self, batch: ReplayBufferSamples) -> PolicyLoss:
        """E_s sum_k pi_d(k|s) (alpha_d log pi_d + alpha_c log pi_c^k - min_i Q_i(s, a_c, k))."""
        alpha_c, alpha_d = self.alphas
        obs = batch.observations
        pi = self.policy(obs)
        q_min = self.critic.all_modes(obs, pi.a_c).min(0).values
        log_prob_c = self.mode_log_prob_c(pi.log_prob_c)
        loss = (pi.probs * (alpha_d * pi.log_probs + alpha_c * log_prob_c - q_min)).sum(-1)
        return PolicyLoss(
            loss.mean(), (pi.probs * log_prob_c).sum(-1), (pi.probs * pi.log_probs).sum(-1)
        )

    # -- learning -------------------------------------------------------------------------

    def critic_target_values(self, batch: ReplayBufferSamples) -> torch.Tensor:
        """y = r + gamma (1 - terminated) V(s'); truncations were stored as not terminated."""
        with torch.no_grad():
            return batch.rewards + self.config.gamma * (
                1.0 - batch.terminations
            ) * self.target_value(batch.next_observations)

    def critic_loss(
        self, batch: ReplayBufferSamples
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(loss, critic estimates, targets); the loss sums each critic's MSE to y."""
        y = self.critic_target_values(batch)
        q = self.replayed_q(batch)
        return ((q - y) ** 2).mean(1).sum(), q, y

    def replayed_q(self, batch: ReplayBufferSamples) -> torch.Tensor:
        """Q_i of the replayed actions, [E, B]: the critic loss's estimates."""
        return self.q_values(batch.observations, batch.actions_continuous, batch.actions_discrete)

    def update(self, batch: ReplayBufferSamples) -> dict[str, float]:
        critic_loss, q, y = self.critic_loss(batch)
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()

        self.critic.requires_grad_(False)  # the actor step must not spend time on critic grads
        policy = self.actor_loss(batch)
        self.actor_optimizer.zero_grad(set_to_none=True)
        policy.loss.backward()
        self.actor_optimizer.step()
        self.critic.requires_grad_(True)

        log_prob_c = policy.continuous_log_prob.detach().mean()
        log_prob_d = policy.discrete_log_prob.detach().mean()
        alpha_loss = -(
            self.log_alpha[0] * (log_prob_c + self.target_entropy_continuous)
            + self.log_alpha[1] * (log_prob_d + self.target_entropy_discrete)
        )
        if self.config.autotune_alpha:
            self.alpha_optimizer.zero_grad(set_to_none=True)
            alpha_loss.backward()
            self.alpha_optimizer.step()
        with torch.no_grad():
            torch._foreach_lerp_(
                list(self.critic_target.parameters()),
                list(self.critic.parameters()),
                self.config.tau,
            )
        self.num_updates += 1
        alpha_c, alpha_d = self.alphas
        stats = {
            "losses/critic_loss": critic_loss,
            "losses/q_mean": q.mean(),
            "losses/target_mean": y.mean(),
            "losses/actor_loss": policy.loss,
            "losses/alpha_loss": alpha_loss,
            "losses/alpha_c": alpha_c,
            "losses/alpha_d": alpha_d,
            "losses/continuous_entropy": -log_prob_c,
            "losses/discrete_entropy": -log_prob_d,
        }
        return {name: float(value.detach()) for name, value in stats.items()}

    def compile(self) -> None:
        """torch.compile the network forwards; parameter names (and checkpoints) stay the same."""
        for net in (self.actor, self.critic, self.critic_target):
            net.forward = torch.compile(net.forward)

    # -- checkpoints ----------------------------------------------------------------------

    _MODULES: ClassVar[tuple[str, ...]] = (
        "actor",
        "critic",
        "critic_target",
        "actor_optimizer",
        "critic_optimizer",
        "alpha_optimizer",
    )

    def state_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name).state_dict() for name in self._MODULES} | {
            "log_alpha": self.log_alpha.detach().clone(),
            "generator": self.generator.get_state(),
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for name in self._MODULES:
            getattr(self, name).load_state_dict(state[name])
        with torch.no_grad():  # in place: the optimiser holds this tensor
            self.log_alpha.copy_(state["log_alpha"])
        self.generator.set_state(state["generator"].cpu())
        self.num_updates = int(state["num_updates"])
        # The config, not the saved optimiser state, decides the learning rates of a resumed run.
        for optimizer, lr in (
            (self.actor_optimizer, self.config.actor_lr),
            (self.critic_optimizer, self.config.critic_lr),
            (self.alpha_optimizer, self.config.alpha_lr),
        ):
            for group in optimizer.param_groups:
                group["lr"] = lr
