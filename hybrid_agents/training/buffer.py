"""Replay buffer on the training device, filled with batches from vector envs.

Each row is (s, a_c, a_d, r, s', terminated, m). Only true terminations are stored as
"done": a time-limit truncation keeps the bootstrap (s' is the real final observation
that the env adapter recovers from the autoreset). Observations are stored raw and are
normalised at sampling time. ``m`` is the discrete output the mode was chosen from, in
[0, 1]^K: one-hot(a_d) unless the algorithm records its own (PASAC's probability vector,
PA-DDPG's mode scores), because a critic that takes that output as its input must be fitted
where the actor later queries it, not only at the one-hot corners.
"""

from __future__ import annotations

from typing import NamedTuple

import torch


class ReplayBufferSamples(NamedTuple):
    """A sampled batch; field names follow Stable-Baselines3's `ReplayBufferSamples`."""

    observations: torch.Tensor  # [B, D] float32
    actions_continuous: torch.Tensor  # [B, C] float32 in [-1, 1]
    actions_discrete: torch.Tensor  # [B] int64
    rewards: torch.Tensor  # [B] float32
    next_observations: torch.Tensor  # [B, D] float32
    terminations: torch.Tensor  # [B] float32, 1 only for true terminations
    mode_inputs: torch.Tensor | None = None  # [B, K] float32 in [0, 1]; None = one-hot(a_d)


def one_hot_modes(a_d: torch.Tensor, num_modes: int) -> torch.Tensor:
    """[N, K] float32 one-hot rows of the modes taken: the discrete output of every algorithm
    whose critic takes the mode itself (and of demonstrations, and of buffers saved before the
    outputs were recorded)."""
    return torch.nn.functional.one_hot(a_d.long(), num_modes).float()


def mode_inputs_of(batch: ReplayBufferSamples, num_modes: int) -> torch.Tensor:
    """The batch's recorded discrete outputs, or one-hot(a_d) for a batch built without them."""
    if batch.mode_inputs is not None:
        return batch.mode_inputs
    return one_hot_modes(batch.actions_discrete, num_modes)


class ReplayBuffer:
    """A ring buffer of fixed capacity; the oldest rows are overwritten first."""

    def __init__(
        self,
        capacity: int,
        obs_dim: int,
        continuous_dim: int,
        num_modes: int,
        device: torch.device | str = "cpu",
    ) -> None:
        self.capacity, self.device = int(capacity), torch.device(device)
        self.observations = torch.zeros(capacity, obs_dim, device=self.device)
        self.next_observations = torch.zeros(capacity, obs_dim, device=self.device)
        self.actions_continuous = torch.zeros(capacity, continuous_dim, device=self.device)
        self.actions_discrete = torch.zeros(capacity, dtype=torch.long, device=self.device)
        self.rewards = torch.zeros(capacity, device=self.device)
        self.terminations = torch.zeros(capacity, device=self.device)
        self.num_modes = int(num_modes)
        self.mode_inputs = torch.zeros(capacity, self.num_modes, device=self.device)
        self.position, self.size = 0, 0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: torch.Tensor,
        a_c: torch.Tensor,
        a_d: torch.Tensor,
        reward: torch.Tensor,
        next_obs: torch.Tensor,
        terminated: torch.Tensor,
        mode_inputs: torch.Tensor | None = None,
    ) -> None:
        """Append a batch of N transitions (one per env); ``mode_inputs`` None = one-hot(a_d)."""
        n = obs.shape[0]
        idx = (torch.arange(n, device=self.device) + self.position) % self.capacity
        self.observations[idx] = obs.to(self.device, torch.float32)
        self.next_observations[idx] = next_obs.to(self.device, torch.float32)
        self.actions_continuous[idx] = a_c.to(self.device, torch.float32)
        self.actions_discrete[idx] = a_d.to(self.device, torch.long)
        self.rewards[idx] = reward.to(self.device, torch.float32)
        self.terminations[idx] = terminated.to(self.device, torch.float32)
        if mode_inputs is None:
            mode_inputs = one_hot_modes(a_d, self.num_modes)
        self.mode_inputs[idx] = mode_inputs.to(self.device, torch.float32)
        self.position = (self.position + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(
        self, batch_size: int, generator: torch.Generator | None = None
    ) -> ReplayBufferSamples:
        """Uniform sample with replacement (raw observations)."""
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        idx = torch.randint(self.size, (batch_size,), device=self.device, generator=generator)
        # index_select: the same rows as x[idx]; 13 vs 30 us for 256 of 75 floats in a one-off CPU timing.
        return ReplayBufferSamples(
            *(getattr(self, name).index_select(0, idx) for name in ReplayBufferSamples._fields)
        )

    def state_dict(self) -> dict:
        """The filled rows only, on the CPU, so a saved buffer is as small as its content."""
        n = self.size
        return {
            "capacity": self.capacity,
            "position": self.position,
            "size": n,
            **{name: getattr(self, name)[:n].cpu() for name in ReplayBufferSamples._fields},
        }

    def load_state_dict(self, state: dict) -> None:
        if (
            state["capacity"] != self.capacity
            or state["observations"].shape[1:] != self.observations.shape[1:]
            or state.get("mode_inputs", self.mode_inputs).shape[1:] != self.mode_inputs.shape[1:]
        ):
            raise ValueError(
                f"saved buffer (capacity {state['capacity']}, rows {tuple(state['observations'].shape[1:])}) does not fit "
                f"this buffer (capacity {self.capacity}, rows {tuple(self.observations.shape[1:])})"
            )
        n = state["size"]
        for name in ReplayBufferSamples._fields:
            if name == "mode_inputs" and name not in state:  # saved before they were recorded
                self.mode_inputs[:n] = one_hot_modes(state["actions_discrete"], self.num_modes).to(
                    self.device
                )
                continue
            getattr(self, name)[:n] = state[name].to(self.device)
        self.position, self.size = state["position"], n
