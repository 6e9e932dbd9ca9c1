"""Actor and critic networks for hybrid actions.

The actor is the paper's factorised policy: a shared trunk, a softmax head pi_d over the K
modes and a deterministic tanh head for the continuous parameters. The critics are an
ensemble of independent MLPs Q_i(s, a_c, a_d) evaluated in one batched matrix product, so
twin critics cost one pass instead of two and the weighted target's sum over K modes is a
single [E, B*K] evaluation. The SAC family's `StochasticHybridActor` is the same factorised
policy made stochastic: a categorical pi_d and a tanh-squashed Gaussian pi_c. `QuantileCriticEnsemble`
gives each critic N quantile atoms instead of one value (TQC's distributional critics).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn
from torch.nn import functional as F


def mlp(sizes: Sequence[int], activate_last: bool = False) -> nn.Sequential:
    """ReLU MLP through `sizes`; the last layer is linear unless `activate_last`."""
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(nn.Linear(n_in, n_out))
        if i < len(sizes) - 2 or activate_last:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def logit_bound(num_modes: int, min_probability: float) -> float:
    """The bound B on the logits for which a dominant mode (logit B, the others -B) leaves
    each other mode exactly ``min_probability``: B = ln((1 - (K - 1) p) / p) / 2. No mode can
    fall below 1 / (1 + (K - 1) e^{2B}) in any configuration (p itself for K = 2)."""
    if not 0.0 < min_probability < 1.0 / num_modes:
        raise ValueError(
            f"min_mode_probability {min_probability!r} must lie in (0, 1/K) = (0, {1 / num_modes:.4g})"
        )
    return 0.5 * math.log((1.0 - (num_modes - 1) * min_probability) / min_probability)


SATURATION_RANGE = 3.0
"""Pre-bound logits up to 3 B: tanh's slope there is still 1% of its slope at 0 (far above
what Adam resolves) while the floor of the bounded head moves only from 1% to 1.03%."""


class HybridActor(nn.Module):
    """s -> (logits of pi_d [B, K], a_c in [-1, 1] [B, C]) from one shared trunk.

    With ``logit_bound`` B the logits are B tanh(z / B): pi_d keeps every mode's probability
    above a floor, so exploration over modes never dies out. The gradient can still vanish,
    in tanh instead of the softmax (``logit_saturation``)."""

    def __init__(
        self,
        obs_dim: int,
        num_modes: int,
        continuous_dim: int,
        hidden_sizes: Sequence[int],
        logit_bound: float | None = None,
    ) -> None:
        super().__init__()
        self.trunk = mlp([obs_dim, *hidden_sizes], activate_last=True)
        self.discrete_head = nn.Linear(hidden_sizes[-1], num_modes)
        self.continuous_head = nn.Linear(hidden_sizes[-1], continuous_dim)
        self.logit_bound = logit_bound

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        features = self.trunk(obs)
        logits = self.discrete_head(features)
        if self.logit_bound is not None:
            logits = self.logit_bound * torch.tanh(logits / self.logit_bound)
        return logits, torch.tanh(self.continuous_head(features))

    def logit_saturation(self, obs: torch.Tensor) -> torch.Tensor:
        """[B, K] how far each pre-bound logit z lies beyond SATURATION_RANGE x B (0 inside).

        The bound keeps every mode's probability above its floor, but not its gradient: Adam
        moves z at its learning rate whatever the gradient's size, so a small steady preference
        drives z far past the bound, where tanh's slope (~4 e^(-2|z|/B)) is too small for a
        later preference to bring the mode back (seen on Pick: |z1 - z0| at 10-24 B, the
        suction never switched on). A penalty on this keeps z where tanh still responds. The
        trunk's features are detached: the penalty reshapes the mode head only, not the
        features the continuous head shares (through them it distorted the whole policy)."""
        if self.logit_bound is None:
            raise ValueError("logit_saturation needs a bounded head (min_mode_probability set)")
        z = self.discrete_head(self.trunk(obs).detach())
        return F.relu(z.abs() / self.logit_bound - SATURATION_RANGE)


class EnsembleLinear(nn.Module):
    """E independent linear layers applied to [E, B, in] with one batched matmul."""

    def __init__(self, ensemble_size: int, n_in: int, n_out: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(ensemble_size, n_in, n_out))
        self.bias = nn.Parameter(torch.empty(ensemble_size, 1, n_out))
        # Same initialisation as nn.Linear, member by member.
        bound = 1.0 / math.sqrt(n_in)
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


class EnsembleLayerNorm(nn.Module):
    """LayerNorm over the features of [E, B, H] with a gain and bias per ensemble member."""

    def __init__(self, ensemble_size: int, features: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.eps = eps
        self.weight = nn.Parameter(torch.ones(ensemble_size, 1, features))
        self.bias = nn.Parameter(torch.zeros(ensemble_size, 1, features))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.addcmul(self.bias, F.layer_norm(x, x.shape[-1:], eps=self.eps), self.weight)


class CriticEnsemble(nn.Module):
    """E critics Q_i(s, a_c, a_d), in one of two layouts.

    - ``mode_heads`` (the default when all modes share one parameter block): an MLP of
      (s, a_c) with K outputs, Q_i(s, a_c, k) = output k. The sums over the K modes in the
      weighted target and in the actor loss then cost one pass instead of K.
    - one-hot (per-mode parameter blocks): the mode enters as a one-hot vector and
      `mode_mask` [K, C] zeroes the blocks of the modes not taken (the MP-DQN idea), so
      Q(s, a_c, k) depends only on the parameters mode k uses; all modes cost K passes.
    """

    def __init__(
        self,
        obs_dim: int,
        num_modes: int,
        continuous_dim: int,
        hidden_sizes: Sequence[int],
        num_critics: int = 2,
        mode_mask: torch.Tensor | None = None,
        mode_heads: bool = False,
        layer_norm: bool = False,
    ) -> None:
        super().__init__()
        if mode_heads and mode_mask is not None:
            raise ValueError("mode_heads needs one shared parameter block (no per-mode mask)")
        self.num_modes, self.num_critics, self.mode_heads = num_modes, num_critics, mode_heads
        if mode_heads:
            sizes = [obs_dim + continuous_dim, *hidden_sizes, num_modes]
        else:
            sizes = [obs_dim + continuous_dim + num_modes, *hidden_sizes, 1]
        self.layers = nn.ModuleList(
            EnsembleLinear(num_critics, n_in, n_out)
            for n_in, n_out in zip(sizes[:-1], sizes[1:], strict=True)
        )
        self.norms = nn.ModuleList(
            EnsembleLayerNorm(num_critics, width) for width in hidden_sizes if layer_norm
        )
        self.register_buffer(
            "mode_mask",
            mode_mask if mode_mask is not None else torch.ones(num_modes, continuous_dim),
        )

    def _mlp(self, x: torch.Tensor) -> torch.Tensor:
        """[B, in] -> [E, B, out] through every member."""
        x = x.unsqueeze(0).expand(self.num_critics, *x.shape)
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if i < len(self.layers) - 1:
                if self.norms:
                    x = self.norms[i](x)
                x = F.relu(x)
        return x

    def forward(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        """Q values of the given modes: [E, B]."""
        if self.mode_heads:
            q = self._mlp(torch.cat([obs, a_c], dim=-1))
            index = a_d.long().view(1, -1, 1).expand(self.num_critics, -1, 1)
            return q.gather(-1, index).squeeze(-1)
        one_hot = F.one_hot(a_d.long(), self.num_modes).to(obs.dtype)
        x = torch.cat([obs, a_c * self.mode_mask[a_d.long()], one_hot], dim=-1)
        return self._mlp(x).squeeze(-1)

    def all_modes(self, obs: torch.Tensor, a_c: torch.Tensor) -> torch.Tensor:
        """Q(s, a_c, k) for every mode k at the same a_c: [E, B, K]."""
        if self.mode_heads:
            return self._mlp(torch.cat([obs, a_c], dim=-1))
        batch, k = obs.shape[0], self.num_modes
        modes = torch.arange(k, device=obs.device).repeat(batch)
        q = self.forward(obs.repeat_interleave(k, 0), a_c.repeat_interleave(k, 0), modes)
        return q.view(self.num_critics, batch, k)

    def relaxed(
        self, obs: torch.Tensor, a_c: torch.Tensor, mode_probs: torch.Tensor
    ) -> torch.Tensor:
        """Q_i(s, p, a_c) with a probability vector p [B, K] in the one-hot slot: [E, B].

        For critics that take the mode distribution as an input (PA-DDPG, PASAC); needs the
        one-hot layout. The mode mask is not applied: such a critic sees every parameter.
        ``relaxed(s, a_c, one_hot(k))`` equals ``forward(s, a_c, k)`` without a mask."""
        if self.mode_heads:
            raise ValueError("relaxed() needs the one-hot layout (mode_heads=False)")
        return self._mlp(torch.cat([obs, a_c, mode_probs.to(obs.dtype)], dim=-1)).squeeze(-1)


LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
"""Bounds of the Gaussian's log std (CleanRL's SAC), reached smoothly through a tanh."""


class StochasticHybridActor(nn.Module):
    """s -> (logits of pi_d [B, K], mean [B, C], log std [B, C]) of the SAC-family policies.

    pi_d is categorical; pi_c is a Gaussian squashed by tanh into [-1, 1] (`squashed_gaussian`).
    One trunk feeds both heads; ``decoupled`` gives the continuous heads a trunk of their own,
    so the two parts are two independent networks (ADSAC's two agents).
    """

    def __init__(
        self,
        obs_dim: int,
        num_modes: int,
        continuous_dim: int,
        hidden_sizes: Sequence[int],
        decoupled: bool = False,
    ) -> None:
        super().__init__()
        self.trunk = mlp([obs_dim, *hidden_sizes], activate_last=True)
        self.continuous_trunk = (
            mlp([obs_dim, *hidden_sizes], activate_last=True) if decoupled else None
        )
        self.discrete_head = nn.Linear(hidden_sizes[-1], num_modes)
        self.mean_head = nn.Linear(hidden_sizes[-1], continuous_dim)
        self.log_std_head = nn.Linear(hidden_sizes[-1], continuous_dim)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        features = self.trunk(obs)
        continuous = features if self.continuous_trunk is None else self.continuous_trunk(obs)
        unit = torch.tanh(self.log_std_head(continuous))
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (unit + 1.0)
        return self.discrete_head(features), self.mean_head(continuous), log_std


def squashed_gaussian(
    mean: torch.Tensor, log_std: torch.Tensor, noise: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """a_c = tanh(mean + std * noise) (reparameterised) and log pi_c(a_c|s) per dimension [B, C].

    log pi_c = log N(u; mean, std) - log(1 - tanh(u)^2), the tanh correction written as
    2 (log 2 - u - softplus(-2u)) so that it stays finite where tanh(u) rounds to +-1."""
    u = mean + log_std.exp() * noise
    gaussian = -0.5 * noise.pow(2) - log_std - 0.5 * math.log(2.0 * math.pi)
    correction = 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))
    return torch.tanh(u), gaussian - correction


class QuantileCriticEnsemble(CriticEnsemble):
    """E distributional critics Z_i(s, a_c, a_d), N quantile atoms each (TQC's critics).

    The two layouts of `CriticEnsemble` with N outputs where it has one: mode heads map
    (s, a_c) to K x N atoms, the one-hot layout maps (s, masked a_c, one_hot(a_d)) to N.
    Atom j (0-based) estimates the quantile of the return at tau_j = (2 j + 1) / (2 N).
    """

    def __init__(
        self,
        obs_dim: int,
        num_modes: int,
        continuous_dim: int,
        hidden_sizes: Sequence[int],
        num_critics: int,
        num_quantiles: int,
        mode_mask: torch.Tensor | None = None,
        mode_heads: bool = False,
        layer_norm: bool = False,
    ) -> None:
        super().__init__(
            obs_dim, num_modes, continuous_dim, hidden_sizes, num_critics, mode_mask,
            mode_heads, layer_norm,
        )  # fmt: skip
        self.num_quantiles = num_quantiles
        # The parent's output layer (one value per mode, or one) becomes N atoms per value.
        outputs = num_modes * num_quantiles if mode_heads else num_quantiles
        self.layers[-1] = EnsembleLinear(num_critics, hidden_sizes[-1], outputs)

    def forward(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        """Atoms of the given modes: [E, B, N]."""
        if self.mode_heads:
            index = a_d.long().view(1, -1, 1, 1)
            index = index.expand(self.num_critics, -1, 1, self.num_quantiles)
            return self.all_modes(obs, a_c).gather(2, index).squeeze(2)
        one_hot = F.one_hot(a_d.long(), self.num_modes).to(obs.dtype)
        return self._mlp(torch.cat([obs, a_c * self.mode_mask[a_d.long()], one_hot], dim=-1))

    def all_modes(self, obs: torch.Tensor, a_c: torch.Tensor) -> torch.Tensor:
        """Atoms of every mode k at the same a_c: [E, B, K, N]."""
        batch, k = obs.shape[0], self.num_modes
        if self.mode_heads:
            z = self._mlp(torch.cat([obs, a_c], dim=-1))
        else:
            modes = torch.arange(k, device=obs.device).repeat(batch)
            z = self.forward(obs.repeat_interleave(k, 0), a_c.repeat_interleave(k, 0), modes)
        return z.view(self.num_critics, batch, k, self.num_quantiles)

    def relaxed(
        self, obs: torch.Tensor, a_c: torch.Tensor, mode_probs: torch.Tensor
    ) -> torch.Tensor:
        raise NotImplementedError("quantile critics take the mode as a one-hot or a head index")
