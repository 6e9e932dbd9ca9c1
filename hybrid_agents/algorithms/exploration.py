"""The continuous exploration noise of every deterministic-actor algorithm.

Hybrid TD3 and its variants, TD3AQ, TSMPDQN, P-DQN, MP-DQN and PA-DDPG all explore by adding
noise to a deterministic a_c. They share this one process, so the noise settings of a task
preset mean the same thing for every algorithm that a comparison runs:
- the std: ``exploration_noise``, falling linearly to ``exploration_noise_end`` over
  ``exploration_noise_decay_updates`` gradient updates when an end is set;
- white draws, or with ``exploration_noise_correlation`` rho > 0 an AR(1) process per env,
  e_t = rho e_(t-1) + sqrt(1 - rho^2) N(0, sigma_t^2). This is a discretised
  Ornstein-Uhlenbeck process with the same stationary std.
The AR(1) state is part of the checkpoint, so a resumed run draws what it would have drawn.
"""

from __future__ import annotations

import math
from typing import Any

import torch

from hybrid_agents.algorithms.common import AlgorithmConfig, linear_schedule

STATE_KEY = "exploration_noise"
"""The checkpoint key of the AR(1) state (absent while there is none)."""


class ContinuousNoise:
    """Draws a_c noise from the config's schedule and correlation, with `generator`."""

    def __init__(
        self, config: AlgorithmConfig, generator: torch.Generator, device: torch.device
    ) -> None:
        self.config, self.generator, self.device = config, generator, device
        self.state: torch.Tensor | None = None
        """The last correlated draw of each env (None until the first draw, or while white)."""

    def std(self, num_updates: int) -> float:
        """The std after `num_updates` gradient updates."""
        c = self.config
        return linear_schedule(
            c.exploration_noise, c.exploration_noise_end, c.exploration_noise_decay_updates,
            num_updates,
        )  # fmt: skip

    def sample(self, shape: torch.Size, num_updates: int) -> torch.Tensor:
        """One step's noise [N, C]: white, or the next value of each env's AR(1) process."""
        white = torch.randn(shape, generator=self.generator, device=self.device)
        white = white * self.std(num_updates)
        rho = self.config.exploration_noise_correlation
        if rho <= 0.0:
            return white
        if self.state is None or self.state.shape != white.shape:
            self.state = white  # start from the stationary law
        else:
            self.state = rho * self.state + math.sqrt(1.0 - rho * rho) * white
        return self.state

    def state_dict(self) -> dict[str, Any]:
        return {STATE_KEY: self.state} if self.state is not None else {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if STATE_KEY in state:
            self.state = state[STATE_KEY].to(self.device)
