"""Pieces shared by the parameterized-action algorithms (P-DQN, MP-DQN, PA-DDPG).

- Epsilon-greedy over modes with a linear schedule in gradient updates. The schedule ends at
  ``epsilon_end`` and stays there, so the modes the greedy policy avoids keep being tried.
- Inverting gradients (Hausknecht & Stone 2016, Eq. 9): bound an unsquashed output p to
  [p_min, p_max] by scaling the critic's gradient dQ/dp with the room left in the direction
  it pushes,
      dQ/dp <- dQ/dp (p_max - p) / (p_max - p_min)   if dQ/dp > 0 (p should grow),
      dQ/dp <- dQ/dp (p - p_min) / (p_max - p_min)   otherwise,
  which shrinks the step as p nears a bound and reverses it once p is past one. Actions are
  stored scaled to [-1, 1], so the bounds are -1 and 1 for every output.
- A ReLU MLP with an optional tanh: tanh bounds the output when inverting gradients are off.
- Polyak averaging, a clipped optimiser step and the checkpoint state, the same for all three;
  `ParameterizedActorCritic` gives P-DQN and PA-DDPG the members that differ only in which
  networks and optimisers they hold (epsilon, exploring, compile, checkpoint state).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import torch
from torch import nn

from hybrid_agents.algorithms.common import AlgorithmConfig, linear_schedule
from hybrid_agents.algorithms.exploration import ContinuousNoise
from hybrid_agents.algorithms.networks import mlp


def linear_epsilon(config: AlgorithmConfig, num_updates: int) -> float:
    """epsilon_start -> epsilon_end linearly over epsilon_decay_updates updates, then constant."""
    return linear_schedule(
        config.epsilon_start, config.epsilon_end, config.epsilon_decay_updates, num_updates
    )


def epsilon_greedy(
    greedy: torch.Tensor, epsilon: float, num_modes: int, generator: torch.Generator
) -> torch.Tensor:
    """Each entry of `greedy` [N] replaced by a uniform mode with probability epsilon."""
    shape, device = greedy.shape, greedy.device
    explore = torch.rand(shape, generator=generator, device=device) < epsilon
    uniform = torch.randint(num_modes, shape, generator=generator, device=device)
    return torch.where(explore, uniform, greedy)


def explore(
    greedy: torch.Tensor,
    params: torch.Tensor,
    epsilon: float,
    num_modes: int,
    noise: ContinuousNoise,
    num_updates: int,
) -> tuple[torch.Tensor, torch.Tensor]:
    """(epsilon-greedy modes [N], parameters [N, C] + the exploration noise, clamped to [-1, 1]).
    The modes are drawn first, then the noise, from the noise's generator."""
    a_d = epsilon_greedy(greedy, epsilon, num_modes, noise.generator)
    return a_d, (params + noise.sample(params.shape, num_updates)).clamp(-1.0, 1.0)


def invert_gradients(
    grad: torch.Tensor, values: torch.Tensor, low: float = -1.0, high: float = 1.0
) -> torch.Tensor:
    """The rule above: `grad` is dQ/dp (the ascent direction) at the outputs `values`."""
    room = torch.where(grad > 0, high - values, values - low)
    return grad * room / (high - low)


class _InvertGradients(torch.autograd.Function):
    """Identity forward; backward applies the rule to the loss gradient (= -dQ/dp)."""

    @staticmethod
    def forward(ctx, values: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(values)
        return values.view_as(values)

    @staticmethod
    def backward(ctx, grad_loss: torch.Tensor) -> torch.Tensor:
        (values,) = ctx.saved_tensors
        return -invert_gradients(-grad_loss, values)


def with_inverted_gradients(values: torch.Tensor) -> torch.Tensor:
    """`values` unchanged, but gradients flowing back through it are inverted at +-1."""
    return _InvertGradients.apply(values)


class BoundedMLP(nn.Module):
    """s -> outputs in [-1, 1]: tanh-squashed, or linear when inverting gradients bound them
    (then only in training; callers clamp what they act on)."""

    def __init__(
        self, n_in: int, n_out: int, hidden_sizes: Sequence[int], squash: bool = True
    ) -> None:
        super().__init__()
        self.net = mlp([n_in, *hidden_sizes, n_out])
        self.squash = squash

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.net(x)
        return torch.tanh(out) if self.squash else out


@torch.no_grad()
def polyak_update(online: nn.Module, target: nn.Module, tau: float) -> None:
    """target <- (1 - tau) target + tau online."""
    torch._foreach_lerp_(list(target.parameters()), list(online.parameters()), tau)


def clipped_step(
    optimizer: torch.optim.Optimizer, loss: torch.Tensor, module: nn.Module, max_norm: float
) -> None:
    """One optimiser step on `loss`, the gradient norm of `module` clipped to `max_norm` (0: off)."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    if max_norm > 0:
        nn.utils.clip_grad_norm_(module.parameters(), max_norm)
    optimizer.step()


def critic_then_actor_update(
    algo: Any,
    critic: nn.Module,
    critic_target: nn.Module,
    critic_optimizer: torch.optim.Optimizer,
    critic_loss: torch.Tensor,
    batch_obs: torch.Tensor,
    q: torch.Tensor,
    y: torch.Tensor,
) -> dict[str, float]:
    """The step P-DQN and PA-DDPG share after their critic loss: the critic step, the actor
    step with the critic frozen (`algo.actor_loss`), both Polyak averages, the statistics."""
    clipped_step(critic_optimizer, critic_loss, critic, algo.max_grad_norm)
    critic.requires_grad_(False)  # the actor step needs no critic gradients
    actor_loss = algo.actor_loss(batch_obs)
    clipped_step(algo.actor_optimizer, actor_loss, algo.actor, algo.max_grad_norm)
    critic.requires_grad_(True)
    polyak_update(algo.actor, algo.actor_target, algo.config.tau)
    polyak_update(critic, critic_target, algo.config.tau)
    algo.num_updates += 1
    stats = {
        "losses/critic_loss": critic_loss,
        "losses/actor_loss": actor_loss,
        "losses/q_mean": q.mean(),
        "losses/target_mean": y.mean(),
    }
    logged = {name: float(value.detach()) for name, value in stats.items()}
    logged["losses/epsilon"] = algo.epsilon
    if algo.config.exploration_noise_end is not None:  # the std of the time, as Hybrid TD3 logs it
        logged["exploration/noise_std"] = algo.noise.std(algo.num_updates)
    return logged


def algorithm_state(algo: Any, names: Sequence[str]) -> dict[str, Any]:
    """The named networks and optimisers of `algo`, its noise generator and update count,
    and the state of its exploration noise (`algo.noise`)."""
    return (
        {name: getattr(algo, name).state_dict() for name in names}
        | algo.noise.state_dict()
        | {
            "generator": algo.generator.get_state(),
            "num_updates": algo.num_updates,
        }
    )


def load_algorithm_state(
    algo: Any, state: dict[str, Any], names: Sequence[str], learning_rates: dict[str, float]
) -> None:
    """Inverse of `algorithm_state`; `learning_rates` (optimiser name -> the config's rate)
    win over the saved ones, so the config decides the learning rates of a resumed run."""
    for name in names:
        getattr(algo, name).load_state_dict(state[name])
    algo.generator.set_state(state["generator"].cpu())
    algo.num_updates = int(state["num_updates"])
    algo.noise.load_state_dict(state)
    for name, lr in learning_rates.items():
        for group in getattr(algo, name).param_groups:
            group["lr"] = lr


class ParameterizedActorCritic:
    """What P-DQN and PA-DDPG share beyond their update: the epsilon schedule, exploring
    around a greedy action, `torch.compile`, and the checkpoint state. A subclass names its
    networks in `networks` and its optimisers in `optimizers`, each with the config field of
    its learning rate; `config`, `spec`, `generator`, `num_updates` and `noise` (an
    `exploration.ContinuousNoise`) are set by its init."""

    networks: ClassVar[tuple[str, ...]]
    optimizers: ClassVar[dict[str, str]]
    """Optimiser attribute -> the AlgorithmConfig field of its learning rate."""

    @property
    def epsilon(self) -> float:
        return linear_epsilon(self.config, self.num_updates)

    def _explore(
        self, greedy: torch.Tensor, params: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Epsilon-greedy modes around `greedy`, `params` + Gaussian noise (clamped)."""
        return explore(
            greedy, params, self.epsilon, self.spec.num_modes, self.noise, self.num_updates
        )

    def compile(self) -> None:
        """torch.compile the network forwards; parameter names (and checkpoints) stay the same."""
        for name in self.networks:
            net = getattr(self, name)
            net.forward = torch.compile(net.forward)

    def state_dict(self) -> dict[str, Any]:
        return algorithm_state(self, (*self.networks, *self.optimizers))

    def load_state_dict(self, state: dict[str, Any]) -> None:
        rates = {name: getattr(self.config, field) for name, field in self.optimizers.items()}
        load_algorithm_state(self, state, (*self.networks, *self.optimizers), rates)
