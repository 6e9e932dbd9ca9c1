"""HyDARC: DARC (Lyu et al. 2022, double actors, regularised critics) for hybrid actions.

Two actor-critic pairs (pi_1, Q_1), (pi_2, Q_2), each actor a `HybridActor` (softmax pi_dj,
tanh mu_j) and each critic its own network and optimiser. The paper's target (appendix
"Estimation Bias Variants"), one smoothing noise draw shared by both target actors as in DARC:
    a_cj' = clip(mu_j'(s') + clip(N(0, sigma^2), -c, c), -1, 1),                   j = 1, 2,
    T_j = sum_k pi_dj'(k|s') min_i Q_i'(s', a_cj', k),
    y = r + gamma (1 - terminated) (nu min(T_1, T_2) + (1 - nu) max(T_1, T_2)).
Each T_j marginalises over the modes with the pi_d of the actor that proposed a_cj' (the
paper writes one p_d: with two actors it must be one of theirs). Critic j's loss, with DARC's
regulariser towards the other critic (lambda = darc_critic_regularization):
    L_Q_j = mean (Q_j(s, a_c, a_d) - y)^2 + lambda mean (Q_j(s, a_c, a_d) - Q_other(s, a_c, a_d))^2.
Actor j against its own critic (the paper's alternating actor loss):
    L_pi_j = -mean_s sum_k pi_dj(k|s) Q_j(s, mu_j(s), k).
Each update runs DARC's cross-update: critic 1, actor 1 and their targets (Polyak), then a
fresh target and critic 2, actor 2 and theirs; no delayed actor (policy_delay is pinned to 1).
Acting uses the actor whose own critic values its action more, sum_k pi_dj(k|s) Q_j(s, mu_j, k)
(DARC compares Q_1(s, a_1) with Q_2(s, a_2)); exploration is then Hybrid TD3's.

Departures from the public code (dmksjfl/DARC, DARC.py): the two sub-steps share the update's
batch (there each samples its own: here the loop hands one batch per update); the acting value
marginalises over the chosen actor's modes. The paper's appendix calls the min weight lambda;
here it is nu (darc_nu, 0.1 as in the DARC class; its run script uses 0.05-0.4 per env).
"""

from __future__ import annotations

import copy
from typing import Any, NamedTuple

import torch
from torch.nn import functional as F

from hybrid_agents.algorithms.common import AlgorithmConfig
from hybrid_agents.algorithms.hybrid_td3 import HybridTD3, make_adam
from hybrid_agents.algorithms.networks import CriticEnsemble, HybridActor
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.buffer import ReplayBufferSamples

PAIR = ("actor", "critic", "actor_target", "critic_target", "actor_optimizer", "critic_optimizer")
"""The attributes of the first actor-critic pair; the second pair's end in "_2"."""


class ActorCritic(NamedTuple):
    actor: HybridActor
    critic: CriticEnsemble  # of one member
    actor_target: HybridActor
    critic_target: CriticEnsemble
    actor_optimizer: torch.optim.Optimizer
    critic_optimizer: torch.optim.Optimizer


class HyDARC(HybridTD3):
    """Two actors, two critics, the nu-weighted min/max target and the critic regulariser."""

    name = "hydarc"
    num_critics = 1  # per pair: each critic has its own optimiser (and Adam moments)
    fixed_hyperparameters = {"policy_delay": 1}

    def __init__(
        self,
        obs_dim: int,
        spec: HybridActionSpec,
        config: AlgorithmConfig,
        device: torch.device | str = "cpu",
        seed: int = 0,
    ) -> None:
        super().__init__(obs_dim, spec, config, device, seed)
        # The second pair: the first one's architecture, initialised from a seed of its own.
        pair_seed = int(torch.randint(2**62, (1,), generator=self.generator, device=self.device))
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(pair_seed)
            k, c, hidden = spec.num_modes, spec.continuous_dim, self.config.hidden_sizes
            heads = self.critic.mode_heads
            actor = HybridActor(obs_dim, k, c, hidden, logit_bound=self.actor.logit_bound)
            critic = CriticEnsemble(
                obs_dim, k, c, hidden, 1, None if heads else self.critic.mode_mask.cpu(),
                mode_heads=heads, layer_norm=len(self.critic.norms) > 0,
            )  # fmt: skip
        self.actor_2, self.critic_2 = actor.to(self.device), critic.to(self.device)
        self.actor_target_2 = copy.deepcopy(self.actor_2).requires_grad_(False)
        self.critic_target_2 = copy.deepcopy(self.critic_2).requires_grad_(False)
        self.actor_optimizer_2 = make_adam(self.actor_2.parameters(), self.config.actor_lr)
        self.critic_optimizer_2 = make_adam(self.critic_2.parameters(), self.config.critic_lr)
        self.pairs = tuple(
            ActorCritic(*(getattr(self, name + suffix) for name in PAIR)) for suffix in ("", "_2")
        )

    @staticmethod
    def marginal_value(
        critic: CriticEnsemble, obs: torch.Tensor, logits: torch.Tensor, a_c: torch.Tensor
    ) -> torch.Tensor:
        """sum_k pi_d(k|s) Q(s, a_c, k) of a one-member critic: [B]."""
        return (F.softmax(logits, -1) * critic.all_modes(obs, a_c)[0]).sum(-1)

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The action of the actor its own critic values more; exploring as Hybrid TD3."""
        (logits_1, mu_1), (logits_2, mu_2) = (pair.actor(obs) for pair in self.pairs)
        first = (
            self.marginal_value(self.critic, obs, logits_1, mu_1)
            >= self.marginal_value(self.critic_2, obs, logits_2, mu_2)
        ).unsqueeze(-1)
        logits, a_c = torch.where(first, logits_1, logits_2), torch.where(first, mu_1, mu_2)
        if deterministic:
            return logits.argmax(-1), a_c
        noise = self._exploration_noise(a_c.shape)  # drawn before the modes, as it always was
        return self._explore_modes(logits), (a_c + noise).clamp(-1.0, 1.0)

    @torch.no_grad()
    def predict_q(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        return torch.cat([pair.critic(obs, a_c, a_d) for pair in self.pairs])

    def target_value(self, next_obs: torch.Tensor) -> torch.Tensor:
        """nu min(T_1, T_2) + (1 - nu) max(T_1, T_2) of the module docstring: [B]."""
        batch, clip = next_obs.shape[0], self.config.target_noise_clip
        noise = (self._randn((batch, self.spec.continuous_dim)) * self.config.target_noise).clamp(
            -clip, clip
        )
        (logits_1, mu_1), (logits_2, mu_2) = (pair.actor_target(next_obs) for pair in self.pairs)
        obs = next_obs.repeat(2, 1)
        a_c = (torch.cat([mu_1, mu_2]) + noise.repeat(2, 1)).clamp(-1.0, 1.0)
        q = torch.cat([pair.critic_target.all_modes(obs, a_c) for pair in self.pairs])
        q_min = q.min(0).values.view(2, batch, -1)  # [actor j, B, K]
        probs = F.softmax(torch.stack([logits_1, logits_2]), -1)
        values = (probs * q_min).sum(-1)  # T_1, T_2
        nu = self.config.darc_nu
        return nu * values.min(0).values + (1.0 - nu) * values.max(0).values

    def update(self, batch: ReplayBufferSamples) -> dict[str, float]:
        steps = [self._update_pair(j, batch) for j in range(2)]
        self.num_updates += 1
        # critic_loss sums the two critics' losses (as Hybrid TD3's); the rest are means
        return {
            name: float(sum(s[name] for s in steps) / (1 if name == "losses/critic_loss" else 2))
            for name in steps[0]
        }

    def _update_pair(self, j: int, batch: ReplayBufferSamples) -> dict[str, torch.Tensor]:
        """One half of DARC's cross-update: critic j, then actor j, then their targets."""
        pair, obs = self.pairs[j], batch.observations
        a_c, a_d = batch.actions_continuous, batch.actions_discrete
        y = self.critic_target_values(batch)
        q = pair.critic(obs, a_c, a_d)[0]
        with torch.no_grad():
            q_other = self.pairs[1 - j].critic(obs, a_c, a_d)[0]
        regularizer = ((q - q_other) ** 2).mean()
        critic_loss = ((q - y) ** 2).mean() + self.config.darc_critic_regularization * regularizer
        pair.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        pair.critic_optimizer.step()

        pair.critic.requires_grad_(False)  # the actor step must not spend time on critic grads
        logits, mu = pair.actor(obs)
        actor_loss = -self.marginal_value(pair.critic, obs, logits, mu).mean()
        penalty, saturation = self._saturation_penalty(pair.actor, obs)
        actor_loss = actor_loss + penalty
        pair.actor_optimizer.zero_grad(set_to_none=True)
        actor_loss.backward()
        pair.actor_optimizer.step()
        pair.critic.requires_grad_(True)
        with torch.no_grad():
            for online, target in zip(pair[:2], pair[2:4], strict=True):  # Polyak averaging
                torch._foreach_lerp_(
                    list(target.parameters()), list(online.parameters()), self.config.tau
                )
            probs = F.softmax(logits, -1)
            entropy = -(probs * F.log_softmax(logits, -1)).sum(-1).mean()
        stats = {
            "critic_loss": critic_loss, "q_mean": q.mean(), "target_mean": y.mean(),
            "actor_loss": actor_loss, "critic_regularization": regularizer,
            "discrete_entropy": entropy,
        }  # fmt: skip
        return {f"losses/{name}": value.detach() for name, value in stats.items()} | saturation

    def compile(self) -> None:
        super().compile()
        for name in PAIR[:4]:
            net = getattr(self, name + "_2")
            net.forward = torch.compile(net.forward)

    def state_dict(self) -> dict[str, Any]:
        second = {name + "_2": getattr(self, name + "_2").state_dict() for name in PAIR}
        return super().state_dict() | second

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)  # the first pair, the RNG, the counters
        for name in PAIR:
            getattr(self, name + "_2").load_state_dict(state[name + "_2"])
        second = self.pairs[1]
        for optimizer, lr in (
            (second.actor_optimizer, self.config.actor_lr),
            (second.critic_optimizer, self.config.critic_lr),
        ):
            for group in optimizer.param_groups:
                group["lr"] = lr
