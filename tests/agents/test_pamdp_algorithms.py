"""P-DQN, MP-DQN and PA-DDPG: targets and actor losses against numpy, inverting gradients,
the multi-pass Q-network, epsilon-greedy exploration, checkpoints, and learning the toy task.

Expected numbers are computed in float64 numpy straight from the network weights.
"""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
import torch
from gymnasium import spaces

from hybrid_agents.algorithms import MPDQN, PADDPG, PDQN, AlgorithmConfig, get_algorithm
from hybrid_agents.algorithms.mpdqn import MultiPassQNetwork
from hybrid_agents.algorithms.pamdp import (
    invert_gradients,
    linear_epsilon,
    with_inverted_gradients,
)
from hybrid_agents.algorithms.pdqn import QNetwork
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.buffer import ReplayBufferSamples
from hybrid_agents.training.off_policy import train

from .helpers import tiny_config
from .test_learning import random_success_rate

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
BOUNDS = {"inverting_gradients": True, "tanh": False}


# -- numpy references ------------------------------------------------------------------------


def np_mlp(net: torch.nn.Module, x: np.ndarray) -> np.ndarray:
    """A ReLU MLP (linear last layer) evaluated in float64."""
    linears = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
    for i, layer in enumerate(linears):
        x = x @ layer.weight.detach().double().numpy().T + layer.bias.detach().double().numpy()
        if i < len(linears) - 1:
            x = np.maximum(x, 0.0)
    return x


def np_actor(algo: PDQN | PADDPG, actor: torch.nn.Module, obs: np.ndarray) -> np.ndarray:
    """Raw actor output: linear when inverting gradients bound it, else tanh."""
    out = np_mlp(actor.net, obs)
    return out if algo.config.inverting_gradients else np.tanh(out)


def np_q_all(algo: PDQN, net: QNetwork, obs: np.ndarray, params: np.ndarray) -> np.ndarray:
    """P-DQN: Q(s, x)[k]; MP-DQN: Q(s, x * mask_k)[k]. [B, K]."""
    if not isinstance(net, MultiPassQNetwork):
        return np_mlp(net.net, np.concatenate([obs, params], 1))
    mask = algo.spec.mode_mask().astype(np.float64)
    return np.stack(
        [
            np_mlp(net.net, np.concatenate([obs, params * mask[k]], 1))[:, k]
            for k in range(algo.spec.num_modes)
        ],
        axis=1,
    )


def np_code(modes: np.ndarray, num_modes: int) -> np.ndarray:
    return 2.0 * np.eye(num_modes)[modes] - 1.0


def np_paddpg_q(critic, obs: np.ndarray, scores: np.ndarray, params: np.ndarray) -> np.ndarray:
    return np_mlp(critic, np.concatenate([obs, scores, params], 1))[:, 0]


# -- fixtures --------------------------------------------------------------------------------


def make_algorithm(cls: type, space: spaces.Space, **config) -> PDQN | PADDPG:
    spec = HybridActionSpec.from_space(space)
    algo = cls(
        OBS_DIM, spec, AlgorithmConfig(gamma=GAMMA, hidden_sizes=(8, 8), **config), "cpu", seed=0
    )
    critic = algo.q_network if isinstance(algo, PDQN) else algo.critic
    critic_target = algo.q_target if isinstance(algo, PDQN) else algo.critic_target
    with torch.no_grad():
        # large outputs, so that some parameters leave [-1, 1] and the clamps matter
        for actor in (algo.actor, algo.actor_target):
            actor.net[-1].weight.mul_(8.0)
        # targets that differ from the online networks, so mixing them up would show
        for p in [*algo.actor_target.parameters(), *critic_target.parameters()]:
            p.add_(0.1 * torch.randn_like(p))
        for p in critic.parameters():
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


def as_np(batch: ReplayBufferSamples) -> dict[str, np.ndarray]:
    return {k: v.double().numpy() for k, v in batch._asdict().items() if v is not None}


# -- P-DQN and MP-DQN ------------------------------------------------------------------------


@pytest.mark.parametrize("bounds", list(BOUNDS))
@pytest.mark.parametrize("space_name", list(SPACES))
@pytest.mark.parametrize("cls", [PDQN, MPDQN])
def test_pdqn_target(cls: type[PDQN], space_name: str, bounds: str) -> None:
    """y = r + gamma (1 - term) max_k Q'(s', k, clip(x'(s')))."""
    algo = make_algorithm(cls, SPACES[space_name], inverting_gradients=BOUNDS[bounds])
    batch = make_batch(algo.spec)
    b = as_np(batch)
    next_params = np.clip(np_actor(algo, algo.actor_target, b["next_observations"]), -1, 1)
    q_next = np_q_all(algo, algo.q_target, b["next_observations"], next_params)
    expected = b["rewards"] + GAMMA * (1 - b["terminations"]) * q_next.max(1)
    np.testing.assert_allclose(algo.critic_target_values(batch).numpy(), expected, rtol=1e-5)


@pytest.mark.parametrize("bounds", list(BOUNDS))
@pytest.mark.parametrize("space_name", list(SPACES))
@pytest.mark.parametrize("cls", [PDQN, MPDQN])
def test_pdqn_actor_loss(cls: type[PDQN], space_name: str, bounds: str) -> None:
    """L = -mean_s sum_k Q(s, k, x(s)) at the unclamped actor output."""
    algo = make_algorithm(cls, SPACES[space_name], inverting_gradients=BOUNDS[bounds])
    obs = make_batch(algo.spec).observations
    s = obs.double().numpy()
    expected = -np_q_all(algo, algo.q_network, s, np_actor(algo, algo.actor, s)).sum(1).mean()
    assert algo.actor_loss(obs).item() == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("cls", [PDQN, MPDQN])
def test_pdqn_q_loss_and_predict_q(cls: type[PDQN]) -> None:
    """Q loss = mean_b (Q(s, a_d, a_c) - y)^2; predict_q gives [1, N] of the same Q."""
    algo = make_algorithm(cls, SPACES["K3_per_mode"])
    batch = make_batch(algo.spec)
    b = as_np(batch)
    with torch.no_grad():
        y = algo.critic_target_values(batch).double().numpy()
        predicted = algo.predict_q(
            batch.observations, batch.actions_continuous, batch.actions_discrete
        )
    q_all = np_q_all(algo, algo.q_network, b["observations"], b["actions_continuous"])
    q = q_all[np.arange(len(y)), batch.actions_discrete.numpy()]
    assert predicted.shape == (1, len(y))
    np.testing.assert_allclose(predicted[0].numpy(), q, rtol=1e-5)
    stats = algo.update(batch)
    assert stats["losses/critic_loss"] == pytest.approx(((q - y) ** 2).mean(), rel=1e-5)
    assert {"losses/actor_loss", "losses/q_mean", "losses/epsilon"} <= stats.keys()


def test_multipass_equals_per_mode_masked_evaluation() -> None:
    """Q_k = Q(s, x with every block but mode k's zeroed)[k], independent of the other blocks."""
    spec = HybridActionSpec.from_space(SPACES["K3_per_mode"])
    mask = torch.as_tensor(spec.mode_mask())
    torch.manual_seed(0)
    net = MultiPassQNetwork(OBS_DIM, mask, (8, 8))
    single = QNetwork(OBS_DIM, mask, (8, 8))
    single.load_state_dict(net.state_dict())
    obs, params = torch.randn(5, OBS_DIM), torch.rand(5, spec.continuous_dim) * 2 - 1
    q = net(obs, params)
    assert q.shape == (5, spec.num_modes)
    other = params + 0.5 * (1 - mask[0])  # changes only blocks that mode 0 does not use
    for k in range(spec.num_modes):
        expected = net.net(torch.cat([obs, params * mask[k]], dim=1))[:, k]
        torch.testing.assert_close(q[:, k], expected)
    torch.testing.assert_close(net(obs, other)[:, 0], q[:, 0])
    assert not torch.allclose(single(obs, other)[:, 0], single(obs, params)[:, 0])

    shared = HybridActionSpec.from_space(SPACES["K3_tuple"])
    net = MultiPassQNetwork(OBS_DIM, torch.as_tensor(shared.mode_mask()), (8, 8))
    obs, params = torch.randn(5, OBS_DIM), torch.rand(5, shared.continuous_dim) * 2 - 1
    assert net.single_pass  # one shared block: every pass is the same
    torch.testing.assert_close(net(obs, params), net.net(torch.cat([obs, params], dim=1)))


# -- PA-DDPG ---------------------------------------------------------------------------------


@pytest.mark.parametrize("bounds", list(BOUNDS))
@pytest.mark.parametrize("space_name", list(SPACES))
def test_paddpg_target(space_name: str, bounds: str) -> None:
    """y = r + gamma (1 - term) Q'(s', clip(d'(s')), clip(x'(s'))): the target actor's own scores."""
    algo = make_algorithm(PADDPG, SPACES[space_name], inverting_gradients=BOUNDS[bounds])
    batch = make_batch(algo.spec)
    b, k = as_np(batch), algo.spec.num_modes
    out = np.clip(np_actor(algo, algo.actor_target, b["next_observations"]), -1, 1)
    assert not np.isin(out[:, :k], (-1.0, 1.0)).all()  # the scores are not corners
    q_next = np_paddpg_q(algo.critic_target, b["next_observations"], out[:, :k], out[:, k:])
    expected = b["rewards"] + GAMMA * (1 - b["terminations"]) * q_next
    np.testing.assert_allclose(algo.critic_target_values(batch).numpy(), expected, rtol=1e-5)


@pytest.mark.parametrize("bounds", list(BOUNDS))
@pytest.mark.parametrize("space_name", list(SPACES))
def test_paddpg_actor_loss(space_name: str, bounds: str) -> None:
    """L = -mean_s Q(s, d(s), x(s)) at the raw scores and parameters."""
    algo = make_algorithm(PADDPG, SPACES[space_name], inverting_gradients=BOUNDS[bounds])
    obs = make_batch(algo.spec).observations
    s, k = obs.double().numpy(), algo.spec.num_modes
    out = np_actor(algo, algo.actor, s)
    expected = -np_paddpg_q(algo.critic, s, out[:, :k], out[:, k:]).mean()
    assert algo.actor_loss(obs).item() == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("recorded", [False, True], ids=["one_hot", "recorded_scores"])
def test_paddpg_critic_loss_and_predict_q(recorded: bool) -> None:
    """Critic loss = mean_b (Q(s, d_b, a_c) - y)^2 at the recorded scores d_b = 2 m - 1 (the
    corner code(a_d) for a batch without them); predict_q gives Q(s, code(a_d), a_c), [1, N]."""
    algo = make_algorithm(PADDPG, SPACES["K3_tuple"])
    batch = make_batch(algo.spec)
    if recorded:
        m = torch.rand(
            len(batch.rewards), algo.spec.num_modes, generator=torch.Generator().manual_seed(3)
        )
        batch = batch._replace(mode_inputs=m)
    b = as_np(batch)
    with torch.no_grad():
        y = algo.critic_target_values(batch).double().numpy()
        predicted = algo.predict_q(
            batch.observations, batch.actions_continuous, batch.actions_discrete
        )
    code = np_code(batch.actions_discrete.numpy(), algo.spec.num_modes)
    q_code = np_paddpg_q(algo.critic, b["observations"], code, b["actions_continuous"])
    np.testing.assert_allclose(predicted.numpy(), q_code[None], rtol=1e-5)
    scores = 2 * b["mode_inputs"] - 1 if recorded else code
    q = np_paddpg_q(algo.critic, b["observations"], scores, b["actions_continuous"])
    stats = algo.update(batch)
    assert stats["losses/critic_loss"] == pytest.approx(((q - y) ** 2).mean(), rel=1e-5)


def test_paddpg_records_the_scores_its_mode_came_from() -> None:
    """Greedy steps store the actor's clamped scores as (d + 1) / 2; explored and warm-up modes
    store uniform scores whose argmax is the executed mode."""
    algo = make_algorithm(PADDPG, SPACES["K3_tuple"], epsilon_start=0.5, epsilon_end=0.5)
    obs = torch.randn(4000, OBS_DIM)
    a_d, a_c, m = algo.act_with_mode_inputs(obs)
    scores = algo._split(algo.actor(obs))[0].detach()
    greedy = a_d == scores.argmax(-1)
    assert 0.55 < greedy.float().mean() < 0.75  # 1 - 0.5 (K - 1) / K = 0.67
    torch.testing.assert_close(m[greedy], (scores[greedy].clamp(-1, 1) + 1) / 2)
    assert (m.argmax(-1) == a_d).all() and ((m >= 0) & (m <= 1)).all()
    explored = m[~greedy].max(-1).values
    assert 0.7 < explored.mean() < 0.8  # the largest of 3 uniforms: mean 3/4
    warm_d = torch.randint(3, (4000,), generator=torch.Generator().manual_seed(2))
    warm = algo.warmup_mode_inputs(warm_d)
    assert (warm.argmax(-1) == warm_d).all()
    assert warm.sort(-1).values.mean(0).numpy() == pytest.approx([0.25, 0.5, 0.75], abs=0.02)


# -- inverting gradients ---------------------------------------------------------------------


def test_inverting_gradients_rule() -> None:
    """dQ/dp (p_max - p)/(p_max - p_min) when growing p, (p - p_min)/(...) otherwise."""
    values = torch.tensor([-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, -1.5])
    ascent = torch.tensor([2.0, 2.0, -2.0, 2.0, -2.0, 2.0, 2.0, -2.0])
    # past a bound the step is reversed (1.5 with +2 -> -0.5; -1.5 with -2 -> +0.5)
    expected = torch.tensor([2.5, 2.0, -0.5, 1.0, -1.5, 0.0, -0.5, 0.5])
    torch.testing.assert_close(invert_gradients(ascent, values), expected)
    # through autograd: a loss -sum(g p) has dQ/dp = g, and the loss gradient is -inverted
    p = values.clone().requires_grad_(True)
    (-(ascent * with_inverted_gradients(p)).sum()).backward()
    torch.testing.assert_close(p.grad, -expected)


@pytest.mark.parametrize("cls", [PDQN, MPDQN, PADDPG])
def test_inverting_gradients_reach_the_actor(cls: type) -> None:
    """The actor's output-bias gradient is the batch sum of the inverted loss gradients."""
    algo = make_algorithm(cls, SPACES["K3_per_mode"], inverting_gradients=True)
    obs = make_batch(algo.spec).observations
    out = algo.actor(obs).detach().requires_grad_(True)
    if cls is PADDPG:
        loss = -algo._q(algo.critic, obs, *algo._split(out)).mean()
    else:
        loss = -algo.q_network(obs, out).sum(-1).mean()
    (grad_loss,) = torch.autograd.grad(loss, out)
    assert ((out.abs() > 1) & (grad_loss != 0)).any()  # some outputs are out of bounds
    expected = -invert_gradients(-grad_loss, out.detach()).sum(0)
    algo.actor.zero_grad()
    algo.actor_loss(obs).backward()
    torch.testing.assert_close(algo.actor.net[-1].bias.grad, expected)


# -- exploration -----------------------------------------------------------------------------


def test_epsilon_schedule_falls_linearly_to_its_floor() -> None:
    config = AlgorithmConfig(epsilon_start=1.0, epsilon_end=0.1, epsilon_decay_updates=10)
    assert [round(linear_epsilon(config, n), 6) for n in (0, 5, 10, 1000)] == [1.0, 0.55, 0.1, 0.1]
    algo = make_algorithm(
        PDQN, SPACES["K2_dict"], epsilon_start=1.0, epsilon_end=0.1, epsilon_decay_updates=4
    )
    batch = make_batch(algo.spec)
    logged = [algo.update(batch)["losses/epsilon"] for _ in range(6)]
    np.testing.assert_allclose(logged, [0.775, 0.55, 0.325, 0.1, 0.1, 0.1])


@pytest.mark.parametrize("cls", [PDQN, PADDPG])
def test_updates_log_the_falling_noise_std(cls: type) -> None:
    """With exploration_noise_end set, each update logs the std of the time, as Hybrid TD3's do."""
    fall = dict(exploration_noise=0.3, exploration_noise_end=0.1, exploration_noise_decay_updates=4)
    algo = make_algorithm(cls, SPACES["K2_dict"], **fall)
    batch = make_batch(algo.spec)
    logged = [algo.update(batch)["exploration/noise_std"] for _ in range(5)]
    np.testing.assert_allclose(logged, [0.25, 0.2, 0.15, 0.1, 0.1], rtol=1e-6)
    assert "exploration/noise_std" not in make_algorithm(cls, SPACES["K2_dict"]).update(batch)


@pytest.mark.parametrize("cls", [PDQN, MPDQN, PADDPG])
def test_exploration_is_epsilon_greedy_with_parameter_noise(cls: type) -> None:
    obs = torch.randn(3000, OBS_DIM)
    uniform = make_algorithm(
        cls, SPACES["K3_tuple"], epsilon_start=1.0, epsilon_end=1.0, exploration_noise=0.2
    )
    a_d, a_c = uniform.act(obs)
    greedy, params = uniform.act(obs, deterministic=True)
    counts = torch.bincount(a_d, minlength=3).float() / len(a_d)
    torch.testing.assert_close(counts, torch.full((3,), 1 / 3), atol=0.04, rtol=0)
    noise = (a_c - params)[params.abs() < 0.5]
    assert 0.17 < noise.std().item() < 0.23 and a_c.abs().max() <= 1.0
    assert params.abs().max() <= 1.0  # acting clamps what inverting gradients leave unbounded
    greedy_only = make_algorithm(cls, SPACES["K3_tuple"], epsilon_start=0.0, epsilon_end=0.0)
    torch.testing.assert_close(greedy_only.act(obs)[0], greedy_only.act(obs, True)[0])


# -- checkpoints and registry ----------------------------------------------------------------


@pytest.mark.parametrize("cls", [PDQN, MPDQN, PADDPG])
def test_checkpoint_round_trip(cls: type) -> None:
    """state_dict -> a fresh instance (another seed): same actions and the same next update."""
    algo = make_algorithm(cls, SPACES["K3_per_mode"], epsilon_decay_updates=10)
    batch = make_batch(algo.spec)
    for _ in range(3):
        algo.update(batch)
    buffer = io.BytesIO()
    torch.save(algo.state_dict(), buffer)
    buffer.seek(0)
    restored = cls(OBS_DIM, algo.spec, algo.config, "cpu", seed=99)
    restored.load_state_dict(torch.load(buffer, weights_only=False))
    obs = torch.randn(16, OBS_DIM)
    for deterministic in (True, False):
        for a, b in zip(algo.act(obs, deterministic), restored.act(obs, deterministic)):
            torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert algo.update(batch) == restored.update(batch)
    for a, b in zip(algo.state_dict()["actor"].values(), restored.state_dict()["actor"].values()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


@pytest.mark.parametrize(("cls", "critic"), [(PDQN, "q"), (MPDQN, "q"), (PADDPG, "critic")])
def test_checkpoint_keys(cls: type, critic: str) -> None:
    """The checkpoint's keys, so that runs saved by earlier versions still load."""
    algo = make_algorithm(cls, SPACES["K3_per_mode"])
    net = "q_network" if critic == "q" else "critic"
    assert set(algo.state_dict()) == {
        "actor", net, "actor_target", f"{critic}_target", "actor_optimizer",
        f"{critic}_optimizer", "generator", "num_updates",
    }  # fmt: skip


def test_registered_names() -> None:
    assert (get_algorithm("pdqn"), get_algorithm("mpdqn"), get_algorithm("paddpg")) == (
        PDQN,
        MPDQN,
        PADDPG,
    )


# -- learning the toy task -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("algorithm", "action_form", "min_success"),
    [("pdqn", "tuple_per_mode", 0.5), ("mpdqn", "tuple_per_mode", 0.5), ("paddpg", "dict", 0.2)],
)
def test_learns_toy_reach(tmp_path, algorithm: str, action_form: str, min_success: float) -> None:
    """4000 toy steps (about 20-30 s on a busy CPU). gamma 0.9 widens the margin between
    pressing now and moving on (see the toy's docstring), which these max-based targets
    overestimate at 0.99. Seeds 1-3 gave pdqn 0.70-0.86, mpdqn 1.0, paddpg 0.28-0.92."""
    config = tiny_config(
        tmp_path / "run", algorithm=algorithm, seed=1, total_env_steps=4_000,
        learning_starts=500, batch_size=128, buffer_size=10_000, eval_episodes=50,
        checkpoint_interval=10_000, log_interval=1_000,
        env_kwargs=json.dumps({"action_form": action_form}),
        algo=AlgorithmConfig(hidden_sizes=(64, 64), gamma=0.9, epsilon_decay_updates=2_000),
    )  # fmt: skip
    summary = train(config)
    baseline = random_success_rate()
    assert baseline < 0.1
    assert summary["eval/success_rate"] >= min_success, summary
    assert summary["eval/success_ci_low"] > baseline + 0.1
