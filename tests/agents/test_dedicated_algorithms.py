"""The dedicated hybrid-action algorithms: their formulas against numpy, their temperatures and
epsilon schedules, checkpoint round trips, the training loop and toy learning.

Expected numbers are computed in float64 numpy from the network weights and from a copy of the
algorithm's noise generator, independently of the library's forward passes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from hybrid_agents.algorithms import (
    ADSAC,
    PASAC,
    TD3AQ,
    TSMPDQN,
    AlgorithmConfig,
    HybridSAC,
)
from hybrid_agents.algorithms.networks import LOG_STD_MAX, LOG_STD_MIN
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.off_policy import train

from .helpers import restore_and_compare, tiny_config, train_through_the_loop
from .test_formulas import (
    GAMMA,
    OBS_DIM,
    SPACES,
    make_batch,
    np_actor,
    np_critic,
    np_linear_layers,
    smoothing_noise,
)
from .test_learning import random_success_rate

SAC_FAMILY = (HybridSAC, PASAC, ADSAC)
Q_OVER_MODES = (TD3AQ, TSMPDQN)
ALL = SAC_FAMILY + Q_OVER_MODES
ALPHAS = (0.3, 0.7)  # (alpha_c, alpha_d): different, so swapping them would show


def make(cls, space_name: str, **config):
    spec = HybridActionSpec.from_space(SPACES[space_name])
    algo = cls(OBS_DIM, spec, AlgorithmConfig(gamma=GAMMA, hidden_sizes=(8, 8), **config), "cpu", 0)
    with torch.no_grad():  # sharper logits, so pi_d is far from uniform and the weights matter
        algo.actor.discrete_head.weight.mul_(5.0)
        # targets that differ from the online networks, so mixing them up would show
        targets = list(algo.critic_target.parameters())
        if hasattr(algo, "actor_target"):
            targets += list(algo.actor_target.parameters())
        for p in targets:
            p.add_(0.1 * torch.randn_like(p))
        if hasattr(algo, "log_alpha"):
            algo.log_alpha.copy_(torch.tensor(ALPHAS).log())
    return algo


def numpy_of(x: torch.Tensor) -> np.ndarray:
    return x.detach().double().numpy()


# -- numpy references -------------------------------------------------------------------------


def np_relu_chain(module: torch.nn.Module, h: np.ndarray) -> np.ndarray:
    for w, b in np_linear_layers(module):
        h = np.maximum(h @ w.T + b, 0.0)
    return h


def np_sac_policy(algo, obs: np.ndarray, noise: np.ndarray):
    """(pi_d, log pi_d, a_c, log pi_c per dimension) of a StochasticHybridActor."""
    actor = algo.actor
    h = np_relu_chain(actor.trunk, obs)
    hc = h if actor.continuous_trunk is None else np_relu_chain(actor.continuous_trunk, obs)
    (wd, bd), (wm, bm), (ws, bs) = (
        np_linear_layers(head)[0]
        for head in (actor.discrete_head, actor.mean_head, actor.log_std_head)
    )
    logits = h @ wd.T + bd
    log_probs = logits - logits.max(1, keepdims=True)
    log_probs -= np.log(np.exp(log_probs).sum(1, keepdims=True))
    mean = hc @ wm.T + bm
    log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (np.tanh(hc @ ws.T + bs) + 1)
    u = mean + np.exp(log_std) * noise
    a_c = np.tanh(u)
    gaussian = -0.5 * ((u - mean) / np.exp(log_std)) ** 2 - log_std - 0.5 * np.log(2 * np.pi)
    return np.exp(log_probs), log_probs, a_c, gaussian - np.log(1.0 - a_c**2)


def next_gaussian_noise(algo, shape: tuple[int, int]) -> np.ndarray:
    """The N(0, 1) noise the algorithm's next draw will give, from a copy of its generator."""
    g = torch.Generator().manual_seed(0)
    g.set_state(algo.generator.get_state())
    return torch.randn(shape, generator=g).double().numpy()


def np_q_all(algo, critic, s: np.ndarray, a_c: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Q_i(s, a_c, k) of both critics for every mode: [2, B, K] (mask: the blocks mode k sees)."""
    return np.stack([
        np.stack([np_critic(critic, i, s, a_c, k, mask) for k in range(algo.spec.num_modes)], 1)
        for i in range(2)
    ])  # fmt: skip


def np_relaxed_q(critic, member: int, s: np.ndarray, a_c: np.ndarray, p: np.ndarray) -> np.ndarray:
    """PASAC's Q_member(s, p, a_c): the one-hot layout with probabilities in the one-hot slot."""
    h = np.concatenate([s, a_c, p], axis=1)
    layers = list(critic.layers)
    for i, layer in enumerate(layers):
        h = h @ numpy_of(layer.weight[member]) + numpy_of(layer.bias[member, 0])
        if i < len(layers) - 1:
            h = np.maximum(h, 0.0)
    return h[:, 0]


def critic_mask(algo) -> np.ndarray:
    """The blocks the algorithm's critic lets mode k see ([K, C])."""
    mask = algo.critic.mode_mask.double().numpy()
    return mask if not algo.critic.mode_heads else np.ones_like(mask)


def bootstrap(batch, value: np.ndarray) -> np.ndarray:
    return numpy_of(batch.rewards) + GAMMA * (1 - numpy_of(batch.terminations)) * value


def entropy_mask(algo, masked: bool) -> np.ndarray:
    mask = algo.spec.mode_mask().astype(np.float64)
    return mask if masked else np.ones_like(mask)


# -- the SAC family ---------------------------------------------------------------------------

SAC_CASES = [
    (cls, space, heads)
    for cls in (HybridSAC, ADSAC)
    for space in SPACES
    for heads in ((True,) if space == "K3_per_mode" else (True, False))  # per mode: masked
] + [(PASAC, space, False) for space in SPACES]
SAC_IDS = [
    f"{c.name}-{s}-{'masked' if s == 'K3_per_mode' else 'heads' if h else 'one_hot'}"
    for c, s, h in SAC_CASES
]


@pytest.mark.parametrize(("cls", "space_name", "mode_heads"), SAC_CASES, ids=SAC_IDS)
def test_sac_family_critic_target(cls, space_name: str, mode_heads: bool) -> None:
    """Hybrid SAC / ADSAC: y = r + g (1-d) sum_k p_k [min_i Q_i' - a_c log pi_c^k - a_d log p_k];
    PASAC: y = r + g (1-d) [min_i Q_i'(s', p', a_c') - a_c log pi_c - a_d sum_k p_k log p_k]."""
    algo = make(cls, space_name, critic_mode_heads=mode_heads)
    batch = make_batch(algo.spec)
    s2 = numpy_of(batch.next_observations)
    noise = next_gaussian_noise(algo, (len(s2), algo.spec.continuous_dim))
    p, log_p, a_c, log_pc = np_sac_policy(algo, s2, noise)
    alpha_c, alpha_d = ALPHAS
    if cls is PASAC:
        q = np.minimum(*(np_relaxed_q(algo.critic_target, i, s2, a_c, p) for i in range(2)))
        value = q - alpha_c * log_pc.sum(1) - alpha_d * (p * log_p).sum(1)
    else:
        q_min = np_q_all(algo, algo.critic_target, s2, a_c, critic_mask(algo)).min(0)
        log_pc_k = log_pc @ entropy_mask(algo, masked=cls is HybridSAC).T
        value = (p * (q_min - alpha_c * log_pc_k - alpha_d * log_p)).sum(1)
    np.testing.assert_allclose(
        algo.critic_target_values(batch).numpy(), bootstrap(batch, value), rtol=1e-5, atol=1e-5
    )


@pytest.mark.parametrize("space_name", list(SPACES))
@pytest.mark.parametrize("cls", SAC_FAMILY, ids=[c.name for c in SAC_FAMILY])
def test_sac_family_actor_loss(cls, space_name: str) -> None:
    algo = make(cls, space_name)
    batch = make_batch(algo.spec)
    s = numpy_of(batch.observations)
    noise = next_gaussian_noise(algo, (len(s), algo.spec.continuous_dim))
    p, log_p, a_c, log_pc = np_sac_policy(algo, s, noise)
    alpha_c, alpha_d = ALPHAS
    if cls is HybridSAC:  # E_s sum_k p_k (a_d log p_k + a_c log pi_c^k - min_i Q_i(s, a_c, k))
        q_min = np_q_all(algo, algo.critic, s, a_c, critic_mask(algo)).min(0)
        log_pc_k = log_pc @ entropy_mask(algo, masked=True).T
        expected = (p * (alpha_d * log_p + alpha_c * log_pc_k - q_min)).sum(1).mean()
    elif cls is PASAC:  # E_s [a_c log pi_c + a_d sum_k p_k log p_k - min_i Q_i(s, p, a_c)]
        q = np.minimum(*(np_relaxed_q(algo.critic, i, s, a_c, p) for i in range(2)))
        expected = (alpha_c * log_pc.sum(1) + alpha_d * (p * log_p).sum(1) - q).mean()
    else:  # ADSAC: each agent against the other's buffered action
        mask = critic_mask(algo)
        a_d_buffer = batch.actions_discrete.numpy()
        q_c = np.stack([
            [np_critic(algo.critic, i, s[b : b + 1], a_c[b : b + 1], int(a_d_buffer[b]), mask)[0]
             for b in range(len(s))]
            for i in range(2)
        ]).min(0)  # fmt: skip
        q_d = np_q_all(algo, algo.critic, s, numpy_of(batch.actions_continuous), mask).min(0)
        loss_c = alpha_c * log_pc.sum(1) - q_c
        loss_d = (p * (alpha_d * log_p - q_d)).sum(1)
        expected = (loss_c + loss_d).mean()
    assert algo.actor_loss(batch).loss.item() == pytest.approx(expected, rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("recorded", [False, True], ids=["one_hot", "recorded_p"])
def test_pasac_critic_loss_is_fitted_at_the_recorded_probabilities(recorded: bool) -> None:
    """L_Q = sum_i mean_b (Q_i(s, p_b, a_c) - y)^2 with p_b the replayed probability vector
    (one-hot(a_d) for a batch without them), where the target and the actor query Q."""
    algo = make(PASAC, "K3_tuple")
    batch = make_batch(algo.spec)
    if recorded:
        g = torch.Generator().manual_seed(4)
        p_b = torch.softmax(torch.randn(len(batch.rewards), 3, generator=g), -1)
        batch = batch._replace(mode_inputs=p_b)
    s, a_c = numpy_of(batch.observations), numpy_of(batch.actions_continuous)
    p_b = numpy_of(batch.mode_inputs) if recorded else np.eye(3)[batch.actions_discrete.numpy()]
    loss, q, y = algo.critic_loss(batch)  # y: the target draws a_c', so take the loss's own
    expected_q = np.stack([np_relaxed_q(algo.critic, i, s, a_c, p_b) for i in range(2)])
    np.testing.assert_allclose(numpy_of(q), expected_q, rtol=1e-5, atol=1e-6)
    assert loss.item() == pytest.approx(((expected_q - numpy_of(y)) ** 2).mean(1).sum(), rel=1e-5)


def test_pasac_records_the_probability_vector_it_sampled_from() -> None:
    algo = make(PASAC, "K3_tuple")
    obs = make_batch(algo.spec).observations
    a_d, a_c, p = algo.act_with_mode_inputs(obs)
    torch.testing.assert_close(p, torch.softmax(algo.actor(obs)[0], -1))
    assert a_d.shape == (len(obs),) and a_c.shape == (len(obs), algo.spec.continuous_dim)
    torch.testing.assert_close(algo.warmup_mode_inputs(a_d), torch.full((len(obs), 3), 1 / 3))


def test_adsac_agents_are_decoupled() -> None:
    """The discrete and the continuous agent share no parameter, and the loss trains both."""
    algo = make(ADSAC, "K2_dict")
    discrete = set(algo.actor.trunk.parameters()) | set(algo.actor.discrete_head.parameters())
    continuous = set(algo.actor.parameters()) - discrete
    assert continuous and not discrete & continuous
    obs = make_batch(algo.spec).observations
    logits = algo.actor(obs)[0].detach()
    with torch.no_grad():
        for p in continuous:
            p.add_(1.0)
    torch.testing.assert_close(algo.actor(obs)[0], logits, rtol=0, atol=0)
    algo.actor_loss(make_batch(algo.spec)).loss.backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in algo.actor.parameters())


@pytest.mark.parametrize("cls", SAC_FAMILY, ids=[c.name for c in SAC_FAMILY])
def test_temperatures_move_towards_the_target_entropies(cls) -> None:
    """Entropy below its target -> the temperature grows; above -> it shrinks; off -> fixed."""
    batch = make_batch(HybridActionSpec.from_space(SPACES["K3_tuple"]))
    for target_c, scale, grows in ((50.0, 1.0, True), (-50.0, 0.0, False)):
        algo = make(
            cls, "K3_tuple", alpha_lr=0.1, target_entropy_continuous=target_c,
            target_entropy_discrete_scale=scale,
        )  # fmt: skip
        before = algo.alphas.clone()
        stats = algo.update(batch)
        after = algo.alphas
        assert ((after > before) if grows else (after < before)).all(), (before, after)
        assert stats["losses/alpha_d"] == pytest.approx(after[1].item())
        assert stats["losses/discrete_entropy"] > 0
    frozen = make(cls, "K3_tuple", alpha_lr=0.1, autotune_alpha=False)
    frozen.update(batch)
    torch.testing.assert_close(frozen.alphas, torch.tensor(ALPHAS))


@pytest.mark.parametrize("cls", SAC_FAMILY, ids=[c.name for c in SAC_FAMILY])
def test_discrete_entropy_does_not_collapse_when_one_mode_wins(cls) -> None:
    """Mode 0 earns 10, the others 0: a fixed tiny temperature lets pi_d collapse onto mode 0,
    the tuned one (from the default 0.2) holds the mode entropy near its target (0.5 log K)."""
    spec = HybridActionSpec.from_space(SPACES["K3_tuple"])
    batch = batch_for(spec, 0, size=64)
    batch = batch._replace(
        rewards=10.0 * (batch.actions_discrete == 0).float(), terminations=torch.ones(64)
    )
    entropies = {}
    for autotune in (True, False):
        config = AlgorithmConfig(
            hidden_sizes=(16, 16), actor_lr=3e-3, critic_lr=3e-3, alpha_lr=0.03,
            initial_alpha=0.2 if autotune else 1e-3, autotune_alpha=autotune,
        )  # fmt: skip
        algo = cls(OBS_DIM, spec, config, "cpu", 0)
        for _ in range(400):
            stats = algo.update(batch)
        entropies[autotune] = stats["losses/discrete_entropy"]
    target = 0.5 * math.log(3)
    assert entropies[False] < 0.2 * target < 0.5 * target < entropies[True], entropies


def test_target_entropies_default_to_the_sac_heuristics() -> None:
    shared = make(HybridSAC, "K3_tuple")  # C = 2, K = 3
    assert shared.target_entropy_continuous == -2.0
    assert shared.target_entropy_discrete == pytest.approx(0.5 * math.log(3))
    per_mode = make(HybridSAC, "K3_per_mode")  # blocks of 2, 1, 2: each mode pays for its own
    assert per_mode.target_entropy_continuous == pytest.approx(-5 / 3)
    assert make(ADSAC, "K3_per_mode").target_entropy_continuous == -5.0  # the whole a_c


# -- Q over modes: TD3AQ and TS-MP-DQN -------------------------------------------------------


@pytest.mark.parametrize("space_name", list(SPACES))
@pytest.mark.parametrize("cls", Q_OVER_MODES, ids=[c.name for c in Q_OVER_MODES])
def test_min_after_max_target(cls, space_name: str) -> None:
    """y = r + g (1 - d) min_i max_k Q_i'(s', clip(mu'(s') + clip(noise)), k)."""
    algo = make(cls, space_name, target_noise=0.3, target_noise_clip=0.25)
    if cls is TD3AQ:  # P-DQN's Q-network: every mode sees every parameter
        assert algo.critic.mode_heads
    else:  # multi-pass: per-mode blocks are masked
        assert algo.critic.mode_heads == algo.spec.shared_parameters
    batch = make_batch(algo.spec)
    s2 = numpy_of(batch.next_observations)
    noise = smoothing_noise(algo, (len(s2), algo.spec.continuous_dim))
    _, mu = np_actor(algo.actor_target, s2)
    q = np_q_all(algo, algo.critic_target, s2, np.clip(mu + noise, -1, 1), critic_mask(algo))
    expected = bootstrap(batch, q.max(2).min(0))
    np.testing.assert_allclose(
        algo.critic_target_values(batch).numpy(), expected, rtol=1e-5, atol=1e-5
    )


@pytest.mark.parametrize("cls", Q_OVER_MODES, ids=[c.name for c in Q_OVER_MODES])
def test_the_max_over_modes_comes_before_the_min(cls, monkeypatch) -> None:
    """Q_1' = (0, 1), Q_2' = (1, 0) over two modes: min_i max_k = 1, max_k min_i would be 0."""
    algo = make(cls, "K2_dict")
    q = torch.tensor([[[0.0, 1.0]], [[1.0, 0.0]]])  # [critics, batch, modes]
    monkeypatch.setattr(algo.critic_target, "all_modes", lambda obs, a_c: q)
    assert algo.target_value(torch.zeros(1, OBS_DIM)).item() == 1.0


@pytest.mark.parametrize("space_name", list(SPACES))
@pytest.mark.parametrize("cls", Q_OVER_MODES, ids=[c.name for c in Q_OVER_MODES])
def test_q_over_modes_actor_loss(cls, space_name: str) -> None:
    """TD3AQ: -mean max_k Q_1(s, mu(s), k); TS-MP-DQN: -mean sum_k Q_1(s, k, x(s))."""
    algo = make(cls, space_name)
    obs = make_batch(algo.spec).observations
    s = numpy_of(obs)
    _, mu = np_actor(algo.actor, s)
    q_first = np_q_all(algo, algo.critic, s, mu, critic_mask(algo))[0]
    expected = -(q_first.max(1) if cls is TD3AQ else q_first.sum(1)).mean()
    loss, _ = algo.actor_loss(obs)
    assert loss.item() == pytest.approx(expected, rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("cls", Q_OVER_MODES, ids=[c.name for c in Q_OVER_MODES])
def test_epsilon_schedule_ends_above_zero(cls) -> None:
    algo = make(cls, "K3_tuple", epsilon_start=1.0, epsilon_end=0.1, epsilon_decay_updates=4)
    batch = make_batch(algo.spec)
    assert algo.epsilon == 1.0
    epsilons = [algo.update(batch)["losses/epsilon"] for _ in range(6)]
    np.testing.assert_allclose(epsilons, [0.775, 0.55, 0.325, 0.1, 0.1, 0.1])
    obs = torch.randn(4000, OBS_DIM)
    greedy, mu = algo.act(obs, deterministic=True)
    a_d, _ = algo.act(obs)
    _, q_mu = np_actor(algo.actor, numpy_of(obs))
    np.testing.assert_allclose(numpy_of(mu), q_mu, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(greedy, algo.critic.all_modes(obs, mu)[0].argmax(-1))
    changed = (a_d != greedy).float().mean().item()  # a uniform mode replaces eps of them
    assert changed == pytest.approx(0.1 * 2 / 3, abs=0.02)


# -- every algorithm ----------------------------------------------------------------------


def batch_for(spec: HybridActionSpec, seed: int, size: int = 16):
    g = torch.Generator().manual_seed(seed)
    batch = make_batch(spec, batch=6)
    return batch._replace(
        observations=torch.randn(size, OBS_DIM, generator=g),
        actions_continuous=torch.rand(size, spec.continuous_dim, generator=g) * 2 - 1,
        actions_discrete=torch.randint(spec.num_modes, (size,), generator=g),
        rewards=torch.randn(size, generator=g),
        next_observations=torch.randn(size, OBS_DIM, generator=g),
        terminations=(torch.rand(size, generator=g) < 0.2).float(),
    )


@pytest.mark.parametrize("cls", ALL, ids=[c.name for c in ALL])
def test_checkpoint_round_trip_continues_exactly(cls) -> None:
    """state_dict -> a new instance (other seed) -> the same actions and the same next update."""
    spec = HybridActionSpec.from_space(SPACES["K3_per_mode"])
    config = AlgorithmConfig(hidden_sizes=(8, 8), epsilon_decay_updates=10, alpha_lr=0.01)
    original = cls(OBS_DIM, spec, config, "cpu", seed=0)
    for i in range(3):
        original.update(batch_for(spec, i))
    restore_and_compare(
        original, lambda: cls(OBS_DIM, spec, config, "cpu", seed=7), batch_for(spec, 99)
    )


FORMS = ("dict", "tuple_per_mode")
LOOP_CASES = [(cls.name, form) for cls in ALL for form in FORMS]


@pytest.mark.parametrize(("algorithm", "form"), LOOP_CASES, ids=[f"{a}-{f}" for a, f in LOOP_CASES])
def test_trains_through_the_off_policy_loop(tmp_path, algorithm: str, form: str) -> None:
    logged = train_through_the_loop(tmp_path / "run", algorithm, form)
    assert (
        "losses/epsilon" if algorithm in ("td3aq", "tsmpdqn") else "losses/discrete_entropy"
    ) in logged


# -- learning -------------------------------------------------------------------------------
# Two representatives, one per family, as the other learning tests cost 15-50 s each on a busy
# two-core machine. At 4000 toy steps (deterministic eval, 50 episodes), seeds 1, 2, 3 gave:
# hybrid_sac 0.42 / 0.90 / 0.76, td3aq 0.56 / 0.82 / 0.96, pasac 0.74 / 0.98 / 0.72,
# tsmpdqn 0.86 / 0.94 / 0.90, adsac 0.80 (seed 1); random actions: below 0.1.

LEARNING_CASES = {
    # alpha 0.2 makes the entropy bonus (alpha H per step, for 1 / (1 - gamma) steps) worth
    # more than the +5 that ends an episode, so pressing never pays on this toy; 0.02 does not.
    "hybrid_sac": AlgorithmConfig(hidden_sizes=(64, 64), initial_alpha=0.02),
    # the default epsilon decays over 50k updates, far longer than this test
    "td3aq": AlgorithmConfig(hidden_sizes=(64, 64), epsilon_decay_updates=2_000),
}


@pytest.mark.parametrize("algorithm", list(LEARNING_CASES))
def test_learns_toy_reach(tmp_path, algorithm: str) -> None:
    config = tiny_config(
        tmp_path / "run", algorithm=algorithm, seed=2, total_env_steps=4_000,
        learning_starts=500, batch_size=128, buffer_size=10_000, eval_episodes=50,
        checkpoint_interval=10_000, log_interval=1_000, algo=LEARNING_CASES[algorithm],
    )  # fmt: skip
    summary = train(config)
    baseline = random_success_rate()
    assert baseline < 0.1
    assert summary["eval/success_rate"] >= 0.3, summary  # deterministic policy, 50 episodes
    assert summary["eval/success_ci_low"] > baseline + 0.1
