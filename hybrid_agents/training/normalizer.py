"""Running observation normalisation with Welford statistics (the paper's state section).

x_hat = (x - mu) / (sigma + eps), eps = 1e-7, sigma^2 = M2 / n (population variance).
Batches are merged with Chan et al.'s parallel form of Welford's update, which equals the
paper's one-sample-at-a-time recursion up to rounding. Statistics are float64 so that
millions of updates do not drift.

The replay buffer stores raw observations and normalises them when sampled, so every
update sees one consistent set of statistics. The shift and scale are derived once per change
of the statistics (the loop normalises three batches per env step: the acting observation and
the sampled s and s'), in the dtype of the input, and without reading the count back from the
device (no GPU sync per call).
"""

from __future__ import annotations

import torch


class RunningNormalizer:
    """Welford mean/variance of a flat observation vector, saved in checkpoints."""

    def __init__(
        self,
        dim: int,
        eps: float = 1e-7,
        clip: float | None = 10.0,
        std_floor: float = 0.0,
        device: torch.device | str = "cpu",
    ) -> None:
        if std_floor < 0:
            raise ValueError(f"std_floor must be >= 0, got {std_floor}")
        self.eps, self.clip, self.std_floor = eps, clip, float(std_floor)
        self.count = torch.zeros((), dtype=torch.float64, device=device)
        self.mean = torch.zeros(dim, dtype=torch.float64, device=device)
        self.m2 = torch.zeros(dim, dtype=torch.float64, device=device)
        self._affine: dict[torch.dtype, tuple[torch.Tensor, torch.Tensor]] = {}
        self._seen_data = False

    @property
    def var(self) -> torch.Tensor:
        return self.m2 / self.count.clamp(min=1.0)

    @property
    def std(self) -> torch.Tensor:
        return self.var.sqrt()

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge a batch [N, D] into the running statistics."""
        x = x.reshape(-1, self.mean.shape[0]).to(torch.float64)
        n_b = float(x.shape[0])
        if n_b == 0:
            return
        mean_b = x.mean(0)
        m2_b = ((x - mean_b) ** 2).sum(0)
        n_a = self.count
        total = n_a + n_b
        delta = mean_b - self.mean
        self.mean += delta * (n_b / total)
        self.m2 += m2_b + delta**2 * (n_a * n_b / total)
        self.count = total
        self._affine.clear()
        self._seen_data = True

    def _shift_scale(self, dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor]:
        """(mu, 1 / (max(sigma, floor) + eps)) in `dtype`, cached until the next update."""
        if dtype not in self._affine:
            std = self.std.clamp(min=self.std_floor)  # a floor of 0 changes nothing: sigma >= 0
            self._affine[dtype] = (self.mean.to(dtype), (1.0 / (std + self.eps)).to(dtype))
        return self._affine[dtype]

    @torch.no_grad()
    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        """Standardise x with the current statistics (identity before the first update).

        A feature that has been constant so far has sigma = 0, so a later change would be
        divided by 1e-7; `clip` bounds the result (10 by default, None to disable).
        `std_floor` > 0 divides by max(sigma, floor) + eps instead, so that a feature which barely
        varies is not blown up to unit scale (0, the paper's formula, by default).
        """
        if not self._seen_data:
            return x
        shift, scale = self._shift_scale(x.dtype)
        out = (x - shift) * scale
        return out.clamp(-self.clip, self.clip) if self.clip is not None else out

    def state_dict(self) -> dict[str, torch.Tensor | float | None]:
        return {
            "count": self.count.clone(),
            "mean": self.mean.clone(),
            "m2": self.m2.clone(),
            "eps": self.eps,
            "clip": self.clip,
            "std_floor": self.std_floor,
        }

    def load_state_dict(self, state: dict) -> None:
        if state["mean"].shape != self.mean.shape:
            raise ValueError(
                f"normalizer of dimension {tuple(state['mean'].shape)} does not fit observations of dimension {tuple(self.mean.shape)}"
            )
        device = self.mean.device
        self.count = state["count"].to(device, torch.float64)
        self.mean = state["mean"].to(device, torch.float64)
        self.m2 = state["m2"].to(device, torch.float64)
        self._affine.clear()
        self._seen_data = bool(self.count.item() > 0)
        self.eps, self.clip = float(state["eps"]), state["clip"]
        self.std_floor = float(state.get("std_floor", 0.0))  # absent from older checkpoints
