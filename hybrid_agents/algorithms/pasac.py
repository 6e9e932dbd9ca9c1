"""PASAC (Lin et al. 2024): SAC for parameterized actions with a critic of the mode distribution.

As in PA-DDPG, the critic takes the whole discrete output: Q_i(s, p, a_c) with p = pi_d(.|s)
the probability vector, one scalar per critic; the mode is then read off p (argmax, or a sample
while exploring). With p', a_c' ~ pi(.|s') from the current actor (there is no target actor):
    V(s') = min_i Q_i'(s', p', a_c') - alpha_c log pi_c(a_c'|s') - alpha_d sum_k p'_k log p'_k,
    y = r + gamma (1 - terminated) V(s'),
    L_Q = sum_i E[(Q_i(s, p_b, a_c) - y)^2]  on replayed (s, p_b, a_c, r, s'),
    L = E_s[ alpha_c log pi_c(a_c|s) + alpha_d sum_k p_k log p_k - min_i Q_i(s, p, a_c) ],
the gradient reaching pi_d through the critic's input p (reparameterised a_c as in SAC). The
replay buffer records p_b, the probability vector the executed mode was sampled from
(`act_with_mode_inputs`; uniform for the warm-up's random modes, one-hot for demonstrations),
so the critic is fitted at the inputs the target and the actor query. The temperatures are
Hybrid SAC's, with log pi_c of the whole a_c (the critic sees every parameter).

Departures from the public reference code (RL-matchplangeneration, sac_mlp.py and models.py):
- The Gaussian noise is drawn per sample and dimension; there one scalar N(0, 1) is drawn for
  the whole batch (`Normal(0, 1).sample()`), a defect.
- Each temperature has its own optimiser step; there alpha_c's gradient is never cleared
  (`alpha_optimizer_d.zero_grad()` before alpha_c's step), a defect. Targets come from the
  config (there -2 for both, alpha_d starting at 0.2 and alpha_c at 1).
- No gradient clipping (there 5), no LayerNorm in the actor, the critic's LayerNorm only with
  `critic_layer_norm` (there after every hidden layer of a three-layer critic), one learning
  rate per network.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

from hybrid_agents.algorithms.hybrid_sac import HybridSAC, PolicyLoss
from hybrid_agents.algorithms.networks import CriticEnsemble
from hybrid_agents.training.buffer import ReplayBufferSamples, mode_inputs_of


class PASAC(HybridSAC):
    """Hybrid SAC with a critic that takes the mode probabilities as an input."""

    name = "pasac"
    mode_masked_entropy = False

    def build_critic(self, obs_dim: int) -> CriticEnsemble:
        """One-hot layout without a mode mask: the probability vector fills the one-hot slot."""
        spec, config = self.spec, self.config
        return CriticEnsemble(
            obs_dim, spec.num_modes, spec.continuous_dim, config.hidden_sizes, self.num_critics,
            layer_norm=config.critic_layer_norm,
        )  # fmt: skip

    def q_values(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        """Q_i(s, one_hot(a_d), a_c): [E, B], the value of committing to mode a_d (the
        deterministic policy's p, hence the estimation bias's query)."""
        one_hot = F.one_hot(a_d.long(), self.spec.num_modes)
        return self.critic.relaxed(obs, a_c, one_hot)

    def replayed_q(self, batch: ReplayBufferSamples) -> torch.Tensor:
        """Q_i(s, p_b, a_c) at the recorded probability vectors: [E, B]."""
        p_b = mode_inputs_of(batch, self.spec.num_modes)
        return self.critic.relaxed(batch.observations, batch.actions_continuous, p_b)

    @torch.no_grad()
    def act_with_mode_inputs(
        self, obs: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The exploring action, a_d ~ p and a_c ~ pi_c, with p itself for the replay buffer."""
        return self._explore(obs)

    def warmup_mode_inputs(self, a_d: torch.Tensor) -> torch.Tensor:
        """The warm-up draws its modes uniformly: p_b = 1/K."""
        return torch.full(
            (len(a_d), self.spec.num_modes), 1.0 / self.spec.num_modes, device=a_d.device
        )

    def target_value(self, next_obs: torch.Tensor) -> torch.Tensor:
        alpha_c, alpha_d = self.alphas
        pi = self.policy(next_obs)
        q_min = self.critic_target.relaxed(next_obs, pi.a_c, pi.probs).min(0).values
        entropy_terms = alpha_c * pi.log_prob_c.sum(-1) + alpha_d * (pi.probs * pi.log_probs).sum(
            -1
        )
        return q_min - entropy_terms

    def actor_loss(self, batch: ReplayBufferSamples) -> PolicyLoss:
        alpha_c, alpha_d = self.alphas
        obs = batch.observations
        pi = self.policy(obs)
        q_min = self.critic.relaxed(obs, pi.a_c, pi.probs).min(0).values
        log_prob_c = pi.log_prob_c.sum(-1)
        log_prob_d = (pi.probs * pi.log_probs).sum(-1)
        loss = alpha_c * log_prob_c + alpha_d * log_prob_d - q_min
        return PolicyLoss(loss.mean(), log_prob_c, log_prob_d)
