"""The critic target and the actor loss equal the paper's formulas on hand-built batches.

Expected numbers are computed here in float64 numpy straight from the network weights,
independently of the library's forward passes.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium import spaces

from hybrid_agents.algorithms import DDPG, AlgorithmConfig, HybridTD3, HyDARC, TD3Greedy
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.buffer import ReplayBufferSamples

OBS_DIM, GAMMA = 4, 0.9

SPACES = {
    "K2_dict": spaces.Dict({"suction": spaces.Discrete(2), "joint_vel": spaces.Box(-1, 1, (3,))}),
    "K3_tuple": spaces.Tuple((spaces.Discrete(3), spaces.Box(-1, 1, (2,)))),
    "K3_per_mode": spaces.Tuple(
        (
            spaces.Discrete(3),
            spaces.Tuple(
                (spaces.Box(-1, 1, (2,)), spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (2,)))
            ),
        )
    ),
}


def np_linear_layers(module: torch.nn.Module) -> list[tuple[np.ndarray, np.ndarray]]:
    return [
        (m.weight.detach().double().numpy(), m.bias.detach().double().numpy())
        for m in module.modules()
        if isinstance(m, torch.nn.Linear)
    ]


def np_actor(actor: torch.nn.Module, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(pi_d [B, K], mu [B, C]): ReLU trunk, softmax of bounded logits, tanh head."""
    h = obs
    for w, b in np_linear_layers(actor.trunk):
        h = np.maximum(h @ w.T + b, 0.0)
    (wd, bd), (wc, bc) = (
        np_linear_layers(actor.discrete_head)[0],
        np_linear_layers(actor.continuous_head)[0],
    )
    logits = h @ wd.T + bd
    if actor.logit_bound is not None:
        logits = actor.logit_bound * np.tanh(logits / actor.logit_bound)
    probs = np.exp(logits - logits.max(1, keepdims=True))
    return probs / probs.sum(1, keepdims=True), np.tanh(h @ wc.T + bc)


def np_critic(
    critic: torch.nn.Module,
    member: int,
    obs: np.ndarray,
    a_c: np.ndarray,
    mode: int,
    mask: np.ndarray,
) -> np.ndarray:
    """Q_member(s, a_c, mode) [B]; per-mode blocks see only the parameters of `mode`.

    Two layouts: mode heads (input (s, a_c), output k is Q(s, a_c, k)) and one-hot (the mode
    is an input, the output is Q)."""
    if critic.mode_heads:
        h = np.concatenate([obs, a_c], axis=1)
    else:
        one_hot = np.zeros((obs.shape[0], mask.shape[0]))
        one_hot[:, mode] = 1.0
        h = np.concatenate([obs, a_c * mask[mode], one_hot], axis=1)
    layers = list(critic.layers)
    for i, layer in enumerate(layers):
        h = (
            h @ layer.weight[member].detach().double().numpy()
            + layer.bias[member, 0].detach().double().numpy()
        )
        if i < len(layers) - 1:
            if len(critic.norms):
                norm = critic.norms[i]
                h = (h - h.mean(1, keepdims=True)) / np.sqrt(h.var(1, keepdims=True) + norm.eps)
                h = (
                    h * norm.weight[member, 0].detach().double().numpy()
                    + norm.bias[member, 0].detach().double().numpy()
                )
            h = np.maximum(h, 0.0)
    return h[:, mode] if critic.mode_heads else h[:, 0]


def make_algorithm(cls: type[HybridTD3], space: spaces.Space, **config) -> HybridTD3:
    spec = HybridActionSpec.from_space(space)
    algo = cls(
        OBS_DIM, spec, AlgorithmConfig(gamma=GAMMA, hidden_sizes=(8, 8), **config), "cpu", seed=0
    )
    with torch.no_grad():  # sharper logits, so pi_d is far from uniform and the weights matter
        for actor in (algo.actor, algo.actor_target):
            actor.discrete_head.weight.mul_(5.0)
        # targets that differ from the online networks, so mixing them up would show
        for p in list(algo.actor_target.parameters()) + list(algo.critic_target.parameters()):
            p.add_(0.1 * torch.randn_like(p))
    return algo


def make_batch(spec: HybridActionSpec, batch: int = 6) -> ReplayBufferSamples:
    g = torch.Generator().manual_seed(1)
    return ReplayBufferSamples(
        observations=torch.randn(batch, OBS_DIM, generator=g),
        actions_continuous=torch.rand(batch, spec.continuous_dim, generator=g) * 2 - 1,
        actions_discrete=torch.randint(spec.num_modes, (batch,), generator=g),
        rewards=torch.randn(batch, generator=g),
        next_observations=torch.randn(batch, OBS_DIM, generator=g),
        terminations=torch.tensor([0.0, 1.0, 0.0, 0.0, 1.0, 0.0])[:batch],
    )


def smoothing_noise(algo: HybridTD3, shape: tuple[int, int]) -> np.ndarray:
    """The noise the next target computation will draw, from a copy of its generator."""
    g = torch.Generator().manual_seed(0)
    g.set_state(algo.generator.get_state())
    noise = torch.randn(shape, generator=g) * algo.config.target_noise
    return (
        noise.clamp(-algo.config.target_noise_clip, algo.config.target_noise_clip).double().numpy()
    )


def np_q_min(
    algo: HybridTD3, critic: torch.nn.Module, s: np.ndarray, a_c: np.ndarray
) -> np.ndarray:
    """min_i Q_i(s, a_c, k) for every mode k: [B, K]."""
    mask = algo.spec.mode_mask().astype(np.float64)
    return np.stack([
        np.minimum(np_critic(critic, 0, s, a_c, k, mask), np_critic(critic, 1, s, a_c, k, mask))
        for k in range(algo.spec.num_modes)
    ], axis=1)  # fmt: skip


def assert_weighted_clipped_target(algo: HybridTD3) -> None:
    """y = r + gamma (1 - term) sum_k pi_d'(k|s') min_i Q_i'(s', clip(mu'(s') + noise), k)."""
    batch = make_batch(algo.spec)
    s2 = batch.next_observations.double().numpy()
    noise = smoothing_noise(algo, (s2.shape[0], algo.spec.continuous_dim))
    probs, mu = np_actor(algo.actor_target, s2)
    q_min = np_q_min(algo, algo.critic_target, s2, np.clip(mu + noise, -1.0, 1.0))
    expected = batch.rewards.double().numpy() + GAMMA * (
        1 - batch.terminations.double().numpy()
    ) * (probs * q_min).sum(1)
    np.testing.assert_allclose(
        algo.critic_target_values(batch).numpy(), expected, rtol=1e-5, atol=1e-5
    )


def assert_actor_loss(algo: HybridTD3) -> None:
    """L = -mean_s sum_k pi_d(k|s) min_i Q_i(s, mu(s), k)."""
    obs = make_batch(algo.spec).observations
    s = obs.double().numpy()
    probs, mu = np_actor(algo.actor, s)
    expected = -(probs * np_q_min(algo, algo.critic, s, mu)).sum(1).mean()
    loss, _ = algo.actor_loss(obs)
    assert loss.item() == pytest.approx(expected, rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("mode_heads", [True, False], ids=["mode_heads", "one_hot"])
@pytest.mark.parametrize("space_name", list(SPACES))
def test_weighted_clipped_target(space_name: str, mode_heads: bool) -> None:
    algo = make_algorithm(HybridTD3, SPACES[space_name], critic_mode_heads=mode_heads)
    assert algo.critic.mode_heads == (mode_heads and algo.spec.shared_parameters)
    assert_weighted_clipped_target(algo)


@pytest.mark.parametrize("mode_heads", [True, False], ids=["mode_heads", "one_hot"])
@pytest.mark.parametrize("space_name", list(SPACES))
def test_actor_loss(space_name: str, mode_heads: bool) -> None:
    assert_actor_loss(make_algorithm(HybridTD3, SPACES[space_name], critic_mode_heads=mode_heads))


def test_critic_loss_is_the_sum_of_both_critics_mse() -> None:
    algo = make_algorithm(HybridTD3, SPACES["K3_tuple"])
    batch = make_batch(algo.spec)
    with torch.no_grad():
        state = algo.generator.get_state()
        y = algo.critic_target_values(batch).double().numpy()
        algo.generator.set_state(state)  # the update draws the same smoothing noise
        s, a_c = batch.observations.double().numpy(), batch.actions_continuous.double().numpy()
        mask = algo.spec.mode_mask().astype(np.float64)
        q = np.stack(
            [
                [
                    np_critic(
                        algo.critic,
                        i,
                        s[b : b + 1],
                        a_c[b : b + 1],
                        int(batch.actions_discrete[b]),
                        mask,
                    )[0]
                    for b in range(len(s))
                ]
                for i in range(2)
            ]
        )
    expected = ((q - y) ** 2).mean(1).sum()
    stats = algo.update(batch)
    assert stats["losses/critic_loss"] == pytest.approx(expected, rel=1e-5)


def test_target_noise_touches_only_the_continuous_part() -> None:
    algo = make_algorithm(HybridTD3, SPACES["K3_tuple"], target_noise=0.3, target_noise_clip=0.25)
    s2 = make_batch(algo.spec).next_observations
    with torch.no_grad():
        logits, mu = algo.actor_target(s2)
        probs, a_c = algo.target_policy(s2)
    torch.testing.assert_close(
        probs, torch.softmax(logits, -1), rtol=0, atol=0
    )  # discrete part untouched
    difference = a_c - mu
    assert difference.abs().max() > 0  # noise was added ...
    assert difference.abs().max() <= 0.25 + 1e-6  # ... clipped to target_noise_clip ...
    assert a_c.abs().max() <= 1.0  # ... and a_c' stays in the action range


def test_termination_zeroes_the_bootstrap_and_truncation_does_not() -> None:
    """A truncated transition is stored with terminations = 0, so it keeps gamma * V(s')."""
    algo = make_algorithm(HybridTD3, SPACES["K2_dict"], target_noise=0.0)
    batch = make_batch(algo.spec, batch=2)._replace(
        rewards=torch.tensor([1.0, 1.0]), terminations=torch.tensor([1.0, 0.0])
    )
    same_state = batch.next_observations[:1].repeat(2, 1)
    batch = batch._replace(next_observations=same_state)
    with torch.no_grad():
        value = algo.target_value(same_state[:1]).item()
        y = algo.critic_target_values(batch)
    assert y[0].item() == pytest.approx(1.0)
    assert y[1].item() == pytest.approx(1.0 + GAMMA * value, rel=1e-6)


def test_greedy_variants_use_argmax_mode() -> None:
    for cls, n_critics in ((TD3Greedy, 2), (DDPG, 1)):
        algo = make_algorithm(
            cls, SPACES["K3_tuple"], target_noise=0.0 if cls is TD3Greedy else 0.2
        )
        assert algo.critic.num_critics == n_critics
        batch = make_batch(algo.spec)
        s2 = batch.next_observations.double().numpy()
        probs, mu = np_actor(algo.actor_target, s2)  # ddpg pins target_noise to 0
        mask = algo.spec.mode_mask().astype(np.float64)
        greedy = probs.argmax(1)
        q = np.stack(
            [
                [
                    np_critic(
                        algo.critic_target, i, s2[b : b + 1], mu[b : b + 1], int(greedy[b]), mask
                    )[0]
                    for b in range(len(s2))
                ]
                for i in range(n_critics)
            ]
        )
        expected = batch.rewards.numpy() + GAMMA * (1 - batch.terminations.numpy()) * q.min(0)
        np.testing.assert_allclose(
            algo.critic_target_values(batch).numpy(), expected, rtol=1e-5, atol=1e-5
        )
    assert (
        DDPG(
            OBS_DIM,
            HybridActionSpec.from_space(SPACES["K2_dict"]),
            AlgorithmConfig(policy_delay=3),
            "cpu",
            0,
        ).config.policy_delay
        == 1
    )


def test_delayed_actor_update_and_polyak_averaging() -> None:
    algo = make_algorithm(HybridTD3, SPACES["K2_dict"], policy_delay=2, tau=0.1)
    batch = make_batch(algo.spec)

    def flat(module: torch.nn.Module) -> torch.Tensor:
        return torch.cat([p.detach().reshape(-1).clone() for p in module.parameters()])

    actor0, actor_target0, critic_target0 = (
        flat(algo.actor),
        flat(algo.actor_target),
        flat(algo.critic_target),
    )
    stats = algo.update(batch)
    assert "losses/actor_loss" not in stats
    torch.testing.assert_close(flat(algo.actor), actor0, rtol=0, atol=0)
    torch.testing.assert_close(flat(algo.critic_target), critic_target0, rtol=0, atol=0)
    stats = algo.update(batch)
    assert "losses/actor_loss" in stats
    assert not torch.equal(flat(algo.actor), actor0)
    torch.testing.assert_close(
        flat(algo.actor_target), 0.9 * actor_target0 + 0.1 * flat(algo.actor)
    )
    torch.testing.assert_close(
        flat(algo.critic_target), 0.9 * critic_target0 + 0.1 * flat(algo.critic)
    )


def test_exploration_samples_modes_and_adds_noise() -> None:
    algo = make_algorithm(
        HybridTD3, SPACES["K3_tuple"], exploration_noise=0.2, discrete_epsilon=1.0
    )
    obs = torch.randn(2000, OBS_DIM)
    a_d, a_c = algo.act(obs)
    greedy_d, mu = algo.act(obs, deterministic=True)
    counts = torch.bincount(a_d, minlength=3).float() / len(a_d)
    torch.testing.assert_close(
        counts, torch.full((3,), 1 / 3), atol=0.05, rtol=0
    )  # epsilon = 1: uniform modes
    noise = (a_c - mu)[mu.abs() < 0.5]
    assert 0.15 < noise.std().item() < 0.25 and a_c.abs().max() <= 1.0
    torch.testing.assert_close(greedy_d, algo.actor(obs)[0].argmax(-1))


@pytest.mark.parametrize("space_name", list(SPACES))
def test_layer_norm_critics_follow_the_formulas(space_name: str) -> None:
    """With --algo.critic-layer-norm the target and the actor loss are still the paper's."""
    algo = make_algorithm(HybridTD3, SPACES[space_name], critic_layer_norm=True)
    assert len(algo.critic.norms) == 2
    with torch.no_grad():  # gains and biases away from (1, 0), so a skipped affine would show
        for p in algo.critic.norms.parameters():
            p.add_(0.3 * torch.randn_like(p))
    assert_weighted_clipped_target(algo)
    assert_actor_loss(algo)


@pytest.mark.parametrize("num_modes", [2, 3, 5])
def test_bounded_logits_keep_every_mode_explored(num_modes: int) -> None:
    """However far the head is pushed, a dominant mode reaches 1 - (K - 1) p and every other
    mode keeps at least 1 / (1 + (K - 1) e^{2B})."""
    p = 0.02
    space = spaces.Tuple((spaces.Discrete(num_modes), spaces.Box(-1, 1, (2,), np.float32)))
    algo = make_algorithm(HybridTD3, space, min_mode_probability=p)
    bound = algo.actor.logit_bound
    with torch.no_grad():
        algo.actor.discrete_head.weight.mul_(1e4)  # a saturated head
        logits, _ = algo.actor(torch.randn(256, OBS_DIM))
    probs = torch.softmax(logits, -1)
    assert logits.abs().max().item() <= bound + 1e-5
    assert probs.min().item() >= 1 / (1 + (num_modes - 1) * np.exp(2 * bound)) - 1e-6
    dominant = torch.softmax(torch.tensor([bound] + [-bound] * (num_modes - 1)), -1)
    torch.testing.assert_close(dominant[0], torch.tensor(1 - (num_modes - 1) * p))
    assert make_algorithm(HybridTD3, space, min_mode_probability=None).actor.logit_bound is None


def test_logit_saturation_is_the_excess_beyond_three_times_the_bound() -> None:
    space = spaces.Tuple((spaces.Discrete(2), spaces.Box(-1, 1, (2,), np.float32)))
    actor = make_algorithm(HybridTD3, space).actor
    bound = actor.logit_bound
    with torch.no_grad():
        actor.discrete_head.weight.zero_()
        actor.discrete_head.bias.copy_(torch.tensor([5.0 * bound, -2.5 * bound]))
    excess = actor.logit_saturation(torch.randn(3, OBS_DIM))
    torch.testing.assert_close(excess, torch.tensor([[2.0, 0.0]] * 3))
    unbounded = make_algorithm(HybridTD3, space, min_mode_probability=None).actor
    with pytest.raises(ValueError, match="bounded head"):
        unbounded.logit_saturation(torch.randn(3, OBS_DIM))


@pytest.mark.parametrize("cls", [HybridTD3, HyDARC])
def test_saturation_penalty_brings_a_saturated_head_back(cls) -> None:
    """A head pushed to z = 10 B barely moves under the actor loss alone (tanh's slope there is
    ~1e-8); with the penalty its logits return towards the range where it can learn."""
    space = spaces.Tuple((spaces.Discrete(2), spaces.Box(-1, 1, (2,), np.float32)))

    def saturation_after(penalty: float) -> tuple[float, float]:
        algo = make_algorithm(
            cls, space, logit_saturation_penalty=penalty, policy_delay=1, actor_lr=0.05
        )
        actors = [algo.actor] + ([algo.actor_2] if hasattr(algo, "actor_2") else [])
        for actor in actors:
            with torch.no_grad():
                actor.discrete_head.weight.zero_()
                actor.discrete_head.bias.copy_(torch.tensor([10.0, -10.0]) * actor.logit_bound)
        batch = make_batch(algo.spec)
        stats = {}
        for _ in range(50):
            stats = algo.update(batch)
        return actors[0].logit_saturation(batch.observations).max().item(), stats[
            "losses/logit_saturated"
        ]

    stuck, share_stuck = saturation_after(0.0)
    freed, _ = saturation_after(1.0)
    assert stuck > 6.9 and share_stuck == 1.0  # Adam alone: still ~7 B past the range
    assert freed < stuck - 1.0


def test_min_mode_probability_must_fit_the_modes() -> None:
    space = spaces.Tuple((spaces.Discrete(3), spaces.Box(-1, 1, (2,), np.float32)))
    with pytest.raises(ValueError, match=r"min_mode_probability 0.4 must lie in \(0, 1/K\)"):
        make_algorithm(HybridTD3, space, min_mode_probability=0.4)


def _same_mode_fraction(algo: HybridTD3, obs: torch.Tensor, steps: int) -> float:
    modes = torch.stack([algo.act(obs)[0] for _ in range(steps)])  # [T, N]
    return (modes[1:] == modes[:-1]).float().mean().item()


def test_held_exploration_comes_in_runs_and_resumes_exactly() -> None:
    """mode_hold_steps N: an exploratory mode is kept for 1..N steps in its env (ez-greedy)."""
    obs = torch.randn(64, OBS_DIM)
    iid = make_algorithm(HybridTD3, SPACES["K3_tuple"], discrete_epsilon=1.0)
    held = make_algorithm(HybridTD3, SPACES["K3_tuple"], discrete_epsilon=1.0, mode_hold_steps=4)
    assert _same_mode_fraction(iid, obs, 50) < 0.4  # uniform draws: 1/3 repeat
    assert _same_mode_fraction(held, obs, 50) > 0.6  # runs of mean length 2.5
    # The runs in progress are part of the checkpoint: a restored copy acts the same.
    twin = make_algorithm(HybridTD3, SPACES["K3_tuple"], discrete_epsilon=1.0, mode_hold_steps=4)
    twin.load_state_dict(held.state_dict())
    for _ in range(5):
        torch.testing.assert_close(twin.act(obs)[0], held.act(obs)[0], rtol=0, atol=0)


@pytest.mark.parametrize("cls", [HybridTD3, HyDARC])
def test_correlated_exploration_noise_is_ar1_with_the_same_std_and_resumes(cls) -> None:
    """exploration_noise_correlation rho: a_c noise e_t = rho e_(t-1) + sqrt(1 - rho^2) sigma xi_t,
    so its std stays sigma while its lag-1 correlation is rho (white noise: about 0)."""
    n, sigma, rho = 4096, 0.1, 0.8
    obs = torch.zeros(n, OBS_DIM)

    def noise_series(**kwargs) -> tuple[HybridTD3, torch.Tensor]:
        algo = make_algorithm(cls, SPACES["K3_tuple"], exploration_noise=sigma, **kwargs)
        mean = algo.act(obs, deterministic=True)[1]
        series = torch.stack([algo.act(obs)[1] - mean for _ in range(12)])
        return algo, series

    def lag1(series: torch.Tensor) -> float:
        a, b = series[:-1].flatten(), series[1:].flatten()
        return float(torch.corrcoef(torch.stack([a, b]))[0, 1])

    # The actor's mean sits well inside [-1, 1] at obs 0, so the clamp hardly touches the noise.
    algo, series = noise_series(exploration_noise_correlation=rho)
    assert abs(float(series.std()) - sigma) < 0.01
    assert abs(lag1(series) - rho) < 0.03
    assert abs(lag1(noise_series()[1])) < 0.03
    twin = make_algorithm(
        cls, SPACES["K3_tuple"], exploration_noise=sigma, exploration_noise_correlation=rho
    )
    twin.load_state_dict(algo.state_dict())
    torch.testing.assert_close(twin.act(obs)[1], algo.act(obs)[1], rtol=0, atol=0)


def test_exploration_std_falls_linearly_over_updates_and_resumes() -> None:
    """exploration_noise_end: the std goes from exploration_noise to the end value over
    exploration_noise_decay_updates updates, keyed on the checkpointed update count."""
    n = 4096
    obs = torch.zeros(n, OBS_DIM)
    schedule = dict(
        exploration_noise=0.3, exploration_noise_end=0.1, exploration_noise_decay_updates=100
    )
    algo = make_algorithm(HybridTD3, SPACES["K3_tuple"], **schedule)
    mean = algo.act(obs, deterministic=True)[1]

    def measured_std() -> float:
        return float((algo.act(obs)[1] - mean).std())

    assert abs(measured_std() - 0.3) < 0.01
    algo.num_updates = 50
    assert algo.exploration_std() == pytest.approx(0.2)
    assert abs(measured_std() - 0.2) < 0.01
    algo.num_updates = 1000  # past the span: the end value from then on
    assert abs(measured_std() - 0.1) < 0.01
    twin = make_algorithm(HybridTD3, SPACES["K3_tuple"], **schedule)
    twin.load_state_dict(algo.state_dict())
    assert twin.exploration_std() == pytest.approx(0.1)
    constant = make_algorithm(HybridTD3, SPACES["K3_tuple"], exploration_noise=0.3)
    constant.num_updates = 10**6
    assert constant.exploration_std() == 0.3


def test_mode_epsilon_falls_linearly_over_updates_and_resumes() -> None:
    """discrete_epsilon_end: the rate at which exploratory mode runs start goes from
    discrete_epsilon to the end value over discrete_epsilon_decay_updates updates, keyed on
    the checkpointed update count; without an end value it stays put."""
    n = 20_000
    schedule = dict(
        discrete_epsilon=0.4, discrete_epsilon_end=0.1, discrete_epsilon_decay_updates=100,
        mode_hold_steps=5,
    )  # fmt: skip
    algo = make_algorithm(HybridTD3, SPACES["K3_tuple"], **schedule)
    logits = torch.zeros(n, 3)

    def measured_start_rate() -> float:
        algo._held_steps = None  # every env free to start a run, as at the first step
        algo._explore_modes(logits)
        return float(algo._exploring.float().mean())

    assert abs(measured_start_rate() - 0.4) < 0.02
    algo.num_updates = 50
    assert algo.mode_epsilon() == pytest.approx(0.25)
    assert abs(measured_start_rate() - 0.25) < 0.02
    algo.num_updates = 1000  # past the span: the end value from then on
    assert abs(measured_start_rate() - 0.1) < 0.02
    twin = make_algorithm(HybridTD3, SPACES["K3_tuple"], **schedule)
    twin.load_state_dict(algo.state_dict())
    assert twin.mode_epsilon() == pytest.approx(0.1)
    constant = make_algorithm(HybridTD3, SPACES["K3_tuple"], discrete_epsilon=0.4)
    constant.num_updates = 10**6
    assert constant.mode_epsilon() == 0.4


def test_a_rising_flag_extends_the_exploratory_run_it_happened_in() -> None:
    """hold_extension_steps M: the envs whose flag rose during an exploratory run keep that
    mode for 1..M more steps; a flag that stays up does not extend again, and an episode's
    end drops the run."""
    n = 64
    obs = torch.randn(n, OBS_DIM)
    algo = make_algorithm(
        HybridTD3, SPACES["K3_tuple"], discrete_epsilon=1.0, mode_hold_steps=2,
        hold_extension_steps=40,
    )  # fmt: skip
    first = algo.act(obs)[0]
    flag = torch.arange(n) < n // 2
    algo.extend_holds(flag, torch.zeros(n, dtype=torch.bool))
    kept = torch.stack([algo.act(obs)[0] == first for _ in range(8)]).float().mean(0)
    assert kept[flag].mean() > 0.85  # extended by ~20 steps on average
    assert kept[~flag].mean() < 0.5  # runs of 1..2 steps, then fresh uniform draws
    steps = algo._held_steps.clone()
    algo.extend_holds(flag, torch.zeros(n, dtype=torch.bool))  # still up: no second extension
    assert (algo._held_steps <= steps).all()
    algo.extend_holds(flag, torch.ones(n, dtype=torch.bool))  # every episode ended
    assert (algo._held_steps == 0).all() and not algo._flag.any()
