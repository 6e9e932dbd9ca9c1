"""HyTQC: TQC (Kuznetsov et al. 2020, truncated quantile critics) for hybrid actions.

M critics (num_quantile_critics) of N quantile atoms each (num_quantiles), Z_m^(i)(s, a_c, k)
for every mode k (`QuantileCriticEnsemble`), and HySAC's policy and temperatures: a
categorical p_d, a squashed-Gaussian p_c, alpha_c and alpha_d tuned towards their targets.
Target atoms, with a_c' ~ p_c(.|s') one reparameterised sample and d = dropped_atoms_per_critic:
    z_m^(i)(s') = sum_k p_d(k|s') Z_m'^(i)(s', a_c', k)       (each atom marginalised over k),
    z_(1) <= ... <= z_(MN): the M N atoms pooled over the critics and sorted,
    y_j = r + gamma (1 - terminated) (z_(j) - alpha_c log p_c(a_c'|s')
                                      + alpha_d H(p_d(.|s'))),     j = 1 .. M (N - d),
so the top M d atoms are dropped, and the entropy of both action parts enters as in HySAC
(the expectation of -alpha_d log p_d(a_d'|s') over a_d' is alpha_d H(p_d)).
Critic loss, the quantile Huber loss of every atom against every target atom (kappa = 1):
    L = mean_{b, m, i, j} |tau_i - 1{y_j - Z_m^(i) < 0}| huber(y_j - Z_m^(i)),
    tau_i = (2 i - 1) / (2 N),    Z_m^(i) = Z_m^(i)(s, a_c, a_d) at the replayed action.
Actor loss, the mean of all M N atoms in place of min_i Q_i:
    L = E_s[ sum_k p_d(k|s) (alpha_c log p_c(a_c|s) + alpha_d log p_d(k|s)
                             - mean_{m, i} Z_m^(i)(s, a_c, k)) ].
`predict_q` gives each critic's mean over its atoms.

Departures and choices. The paper's table writes the target as the mean of the kept atoms
and a squared loss to it; we keep TQC's distributional target and quantile Huber loss (whose
fixed point has that mean). The table leaves open how the target treats a_d'; we marginalise
each atom over the modes with p_d, the paper's weighted target applied atom by atom
(mixing the K distributions and truncating the mixture would be another reading). TQC's
reference code (SamsungLabs/tqc_pytorch) has one temperature, 3 x 512 critics and lr 3e-4;
here hidden_sizes and the learning rates come from the config. Everything is updated at
every step, as in TQC and `hybrid_sac`.
"""

from __future__ import annotations

import torch

from hybrid_agents.algorithms.hybrid_sac import HybridSAC, PolicyLoss
from hybrid_agents.algorithms.networks import QuantileCriticEnsemble
from hybrid_agents.training.buffer import ReplayBufferSamples


def truncated_atoms(atoms: torch.Tensor, kept: int) -> torch.Tensor:
    """[M, B, N] atoms -> the lowest `kept` of the M N pooled atoms of each row, sorted: [B, kept]."""
    pooled = atoms.permute(1, 0, 2).reshape(atoms.shape[1], -1)
    return pooled.sort(-1).values[:, :kept]


def quantile_huber_loss(atoms: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Atoms [M, B, N] at tau_i = (2 i - 1) / (2 N) against target atoms [B, J]: the mean over
    all (m, b, i, j) of |tau_i - 1{u < 0}| huber(u), u = y_j - Z_m^(i), huber threshold 1.

    The targets carry no gradient (they are computed under no_grad)."""
    return _QuantileHuber.apply(atoms, targets.detach())


class _QuantileHuber(torch.autograd.Function):
    """The loss and its gradient in one pass over the [M, B, N, J] differences.

    d huber(u) / du = clip(u, -1, 1), so d loss / d Z_m^(i) = -mean-weight x sum_j w clip(u):
    computed with the loss, it saves autograd's five [M, B, N, J] intermediates (about 3x
    faster at the default M = 5, N = 25, batch 256; benchmarks/update_throughput.py)."""

    @staticmethod
    def forward(ctx, atoms: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        n = atoms.shape[-1]
        tau = ((torch.arange(n, device=atoms.device, dtype=atoms.dtype) + 0.5) / n)[:, None]
        u = targets[None, :, None, :] - atoms[..., None]  # [M, B, N, J]
        clipped = u.clamp(-1.0, 1.0)
        weighted = torch.where(u < 0, 1.0 - tau, tau) * clipped
        # huber(u) = clip(u) (u - clip(u) / 2): 0.5 u^2 inside [-1, 1], |u| - 0.5 outside.
        loss = (weighted * (u - 0.5 * clipped)).mean()
        ctx.save_for_backward(weighted.sum(-1) / -u.numel())
        return loss

    @staticmethod
    def backward(ctx, grad_output: torch.Tensor):
        (grad_atoms,) = ctx.saved_tensors
        return grad_output * grad_atoms, None


class HyTQC(HybridSAC):
    """HySAC's policy with M truncated quantile critics."""

    name = "hytqc"
    mode_masked_entropy = False  # log p_c of the whole a_c, as HySAC

    @property
    def kept_atoms(self) -> int:
        """M (N - d): the pooled target atoms kept."""
        c = self.config
        return c.num_quantile_critics * (c.num_quantiles - c.dropped_atoms_per_critic)

    def build_critic(self, obs_dim: int) -> QuantileCriticEnsemble:
        spec, config = self.spec, self.config
        per_mode = not spec.shared_parameters and config.mask_inactive_parameters
        mask = torch.as_tensor(spec.mode_mask()) if per_mode else None
        return QuantileCriticEnsemble(
            obs_dim, spec.num_modes, spec.continuous_dim, config.hidden_sizes,
            config.num_quantile_critics, config.num_quantiles, mask,
            mode_heads=config.critic_mode_heads and mask is None,
            layer_norm=config.critic_layer_norm,
        )  # fmt: skip

    def q_values(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        """Each critic's mean over its atoms: [M, B]."""
        return self.critic(obs, a_c, a_d).mean(-1)

    def target_value(self, next_obs: torch.Tensor) -> torch.Tensor:
        """The kept atoms less the entropy terms (module docstring): [B, M (N - d)]."""
        alpha_c, alpha_d = self.alphas
        pi = self.policy(next_obs)
        atoms = self.critic_target.all_modes(next_obs, pi.a_c)  # [M, B, K, N]
        marginal = torch.einsum("bk,mbkn->mbn", pi.probs, atoms)
        neg_entropy_d = (pi.probs * pi.log_probs).sum(-1)
        entropy_terms = alpha_c * pi.log_prob_c.sum(-1) + alpha_d * neg_entropy_d
        return truncated_atoms(marginal, self.kept_atoms) - entropy_terms[:, None]

    def critic_target_values(self, batch: ReplayBufferSamples) -> torch.Tensor:
        """y_j = r + gamma (1 - terminated) (kept atom j - entropy terms): [B, M (N - d)]."""
        with torch.no_grad():
            bootstrap = self.config.gamma * (1.0 - batch.terminations)
            return batch.rewards[:, None] + bootstrap[:, None] * self.target_value(
                batch.next_observations
            )

    def critic_loss(
        self, batch: ReplayBufferSamples
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        y = self.critic_target_values(batch)
        atoms = self.critic(batch.observations, batch.actions_continuous, batch.actions_discrete)
        return quantile_huber_loss(atoms, y), atoms, y

    def actor_loss(self, batch: ReplayBufferSamples) -> PolicyLoss:
        """E_s sum_k p_d(k|s) (alpha_c log p_c + alpha_d log p_d(k) - mean atom of mode k)."""
        alpha_c, alpha_d = self.alphas
        obs = batch.observations
        pi = self.policy(obs)
        q = self.critic.all_modes(obs, pi.a_c).mean((0, 3))  # [B, K]
        log_prob_c = pi.log_prob_c.sum(-1)
        loss = alpha_c * log_prob_c + (pi.probs * (alpha_d * pi.log_probs - q)).sum(-1)
        return PolicyLoss(loss.mean(), log_prob_c, (pi.probs * pi.log_probs).sum(-1))
