"""The paper's off-policy comparison algorithms (HySAC, HyDATD3, HyDARC, HyTQC, HyACC): their
targets and losses against numpy, ACC's beta rule, checkpoint round trips, the training loop
and toy learning.

Expected numbers are computed in float64 numpy from the network weights and from a copy of the
algorithm's noise generator, independently of the library's forward passes.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hybrid_agents.algorithms import (
    AlgorithmConfig,
    HyACC,
    HybridSAC,
    HyDARC,
    HyDATD3,
    HySAC,
    HyTQC,
)
from hybrid_agents.algorithms.hyacc import acc_beta_step
from hybrid_agents.algorithms.hytqc import quantile_huber_loss, truncated_atoms
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.off_policy import train

from .helpers import restore_and_compare, tiny_config, train_through_the_loop
from .test_dedicated_algorithms import (
    ALPHAS,
    batch_for,
    bootstrap,
    critic_mask,
    make,
    next_gaussian_noise,
    np_q_all,
    np_sac_policy,
    numpy_of,
)
from .test_formulas import GAMMA, OBS_DIM, SPACES, make_batch, np_actor, np_critic, smoothing_noise
from .test_learning import random_success_rate

ALL = (HySAC, HyDATD3, HyDARC, HyTQC, HyACC)
DOUBLE_ACTORS = (HyDATD3, HyDARC)
QUANTILE = (HyTQC, HyACC)
SMALL_QUANTILES = dict(
    num_quantile_critics=3, num_quantiles=4, dropped_atoms_per_critic=1, acc_beta_max=3.0
)
"""12 atoms, 9 kept by HyTQC, 4 by HyACC at beta = 2.5 (round(7.5) = 8 dropped): small enough
to check by hand, large enough that the sorting matters."""
CASES = [(space, heads) for space in SPACES for heads in (True, False)]
CASE_IDS = [f"{s}-{'heads' if h else 'one_hot'}" for s, h in CASES]


# -- HySAC ------------------------------------------------------------------------------------


@pytest.mark.parametrize("space_name", list(SPACES))
def test_hysac_target_and_actor_loss(space_name: str) -> None:
    """y = r + g (1-d) sum_k p_k [min_i Q_i'(s', a_c', k) - a_c log p_c(a_c'|s') - a_d log p_k],
    L = mean_s sum_k p_k (a_c log p_c(a_c|s) + a_d log p_k - min_i Q_i(s, a_c, k)), log p_c of
    the whole a_c even with per-mode blocks."""
    algo = make(HySAC, space_name)
    batch = make_batch(algo.spec)
    alpha_c, alpha_d = ALPHAS
    for states, check in (("next_observations", "target"), ("observations", "actor")):
        s = numpy_of(getattr(batch, states))
        noise = next_gaussian_noise(algo, (len(s), algo.spec.continuous_dim))
        p, log_p, a_c, log_pc = np_sac_policy(algo, s, noise)
        critic = algo.critic_target if check == "target" else algo.critic
        q_min = np_q_all(algo, critic, s, a_c, critic_mask(algo)).min(0)
        inner = q_min - alpha_c * log_pc.sum(1, keepdims=True) - alpha_d * log_p
        if check == "target":
            np.testing.assert_allclose(
                algo.critic_target_values(batch).numpy(),
                bootstrap(batch, (p * inner).sum(1)),
                rtol=1e-5,
                atol=1e-5,
            )
        else:
            expected = -(p * inner).sum(1).mean()
            assert algo.actor_loss(batch).loss.item() == pytest.approx(expected, rel=1e-5)


def test_hysac_is_hybrid_sac_with_a_shared_block_and_differs_per_mode() -> None:
    for space_name, same in (("K2_dict", True), ("K3_per_mode", False)):
        spec = HybridActionSpec.from_space(SPACES[space_name])
        config = AlgorithmConfig(hidden_sizes=(8, 8))
        ours, theirs = HySAC(OBS_DIM, spec, config), HybridSAC(OBS_DIM, spec, config)
        batches = [batch_for(spec, i) for i in range(3)]
        results = [(ours.update(b), theirs.update(b)) for b in batches]
        assert all(a == b for a, b in results) == same, space_name
    assert ours.target_entropy_continuous == -spec.continuous_dim  # -C, not the mean block


# -- HyDATD3 and HyDARC -------------------------------------------------------------------------


def make_double(cls, space_name: str, heads: bool = True, **config):
    spec = HybridActionSpec.from_space(SPACES[space_name])
    algo = cls(
        OBS_DIM, spec, AlgorithmConfig(gamma=GAMMA, hidden_sizes=(8, 8), critic_mode_heads=heads, **config),
        "cpu", 0,
    )  # fmt: skip
    with torch.no_grad():
        for pair in algo.pairs:  # sharper logits, targets that differ from the online networks
            pair.actor.discrete_head.weight.mul_(5.0)
            pair.actor_target.discrete_head.weight.mul_(5.0)
            for p in list(pair.actor_target.parameters()) + list(pair.critic_target.parameters()):
                p.add_(0.1 * torch.randn_like(p))
    return algo


def np_modes(algo, critic, s: np.ndarray, a_c: np.ndarray) -> np.ndarray:
    """Q(s, a_c, k) of a one-member critic for every mode: [B, K]."""
    mask = critic_mask(algo)
    return np.stack([np_critic(critic, 0, s, a_c, k, mask) for k in range(algo.spec.num_modes)], 1)


def np_double_target(algo, batch) -> np.ndarray:
    """r + g (1-d) (nu min(T_1, T_2) + (1 - nu) max(T_1, T_2)), one noise for both actors."""
    s2 = numpy_of(batch.next_observations)
    noise = smoothing_noise(algo, (len(s2), algo.spec.continuous_dim))
    values = []
    for pair in algo.pairs:
        p, mu = np_actor(pair.actor_target, s2)
        a_c = np.clip(mu + noise, -1.0, 1.0)
        q_min = np.minimum(*(np_modes(algo, other.critic_target, s2, a_c) for other in algo.pairs))
        values.append((p * q_min).sum(1))
    nu = algo.config.darc_nu
    return bootstrap(batch, nu * np.minimum(*values) + (1 - nu) * np.maximum(*values))


@pytest.mark.parametrize(("space_name", "heads"), CASES, ids=CASE_IDS)
@pytest.mark.parametrize("cls", DOUBLE_ACTORS, ids=[c.name for c in DOUBLE_ACTORS])
def test_double_actor_target(cls, space_name: str, heads: bool) -> None:
    """HyDATD3: max(T_1, T_2); HyDARC: nu min + (1 - nu) max, here with nu = 0.3."""
    algo = make_double(
        cls, space_name, heads, darc_nu=0.3, target_noise=0.3, target_noise_clip=0.25
    )
    assert algo.config.darc_nu == (0.0 if cls is HyDATD3 else 0.3)
    assert algo.config.darc_critic_regularization == (0.0 if cls is HyDATD3 else 0.005)
    expected = np_double_target(algo, make_batch(algo.spec))
    actual = algo.critic_target_values(make_batch(algo.spec)).numpy()
    np.testing.assert_allclose(actual, expected, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("cls", DOUBLE_ACTORS, ids=[c.name for c in DOUBLE_ACTORS])
def test_double_actor_cross_update(cls) -> None:
    """Half-step j: mean (Q_j - y)^2 + lambda mean (Q_j - Q_other)^2, then the actor loss
    -mean sum_k pi_dj(k) Q_j(s, mu_j, k) on the updated critic j; the other pair is untouched."""
    algo = make_double(cls, "K3_tuple", darc_critic_regularization=0.5)
    batch = make_batch(algo.spec)
    s, a_c = numpy_of(batch.observations), numpy_of(batch.actions_continuous)
    a_d = batch.actions_discrete.numpy()
    rows = np.arange(len(s))
    q = [np_modes(algo, pair.critic, s, a_c)[rows, a_d] for pair in algo.pairs]
    y = np_double_target(algo, batch)
    lam = 0.0 if cls is HyDATD3 else 0.5
    actor_before = [p.detach().clone() for p in algo.actor.parameters()]
    second_before = [p.detach().clone() for p in algo.pairs[1].critic.parameters()]
    second_before += [p.detach().clone() for p in algo.actor_2.parameters()]
    stats = algo._update_pair(0, batch)
    assert stats["losses/critic_loss"].item() == pytest.approx(
        np.mean((q[0] - y) ** 2) + lam * np.mean((q[0] - q[1]) ** 2), rel=1e-5
    )
    assert stats["losses/critic_regularization"].item() == pytest.approx(
        np.mean((q[0] - q[1]) ** 2), rel=1e-5
    )
    with torch.no_grad():
        new_params = [p.detach().clone() for p in algo.actor.parameters()]
        for p, old in zip(algo.actor.parameters(), actor_before, strict=True):
            p.copy_(old)
        p_d, mu = np_actor(algo.actor, s)
        for p, new in zip(algo.actor.parameters(), new_params, strict=True):
            p.copy_(new)
    expected_actor = -(p_d * np_modes(algo, algo.critic, s, mu)).sum(1).mean()
    assert stats["losses/actor_loss"].item() == pytest.approx(expected_actor, rel=1e-5, abs=1e-6)
    after = list(algo.pairs[1].critic.parameters()) + list(algo.actor_2.parameters())
    assert all(torch.equal(a, b) for a, b in zip(after, second_before, strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(algo.actor.parameters(), actor_before))
    stats = algo.update(batch)  # both halves
    assert not all(torch.equal(a, b) for a, b in zip(after, second_before, strict=True))
    assert algo.num_updates == 1 and np.isfinite(list(stats.values())).all()


def test_acting_picks_the_actor_its_critic_values_more() -> None:
    algo = make_double(HyDARC, "K3_tuple")
    obs = torch.randn(64, OBS_DIM)
    s = numpy_of(obs)
    outputs = [np_actor(pair.actor, s) for pair in algo.pairs]
    values = [(p * np_modes(algo, pair.critic, s, mu)).sum(1) for (p, mu), pair in zip(outputs, algo.pairs)]  # fmt: skip
    first = values[0] >= values[1]
    a_d, a_c = algo.act(obs, deterministic=True)
    expected_mu = np.where(first[:, None], outputs[0][1], outputs[1][1])
    expected_mode = np.where(first, outputs[0][0].argmax(1), outputs[1][0].argmax(1))
    np.testing.assert_allclose(numpy_of(a_c), expected_mu, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(a_d.numpy(), expected_mode)
    with torch.no_grad():  # critic 2 values everything far more: actor 2 acts everywhere
        algo.critic_2.layers[-1].bias.add_(100.0)
    _, a_c = algo.act(obs, deterministic=True)
    np.testing.assert_allclose(numpy_of(a_c), outputs[1][1], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(
        algo.predict_q(obs, a_c, a_d),
        torch.cat([algo.critic(obs, a_c, a_d), algo.critic_2(obs, a_c, a_d)]),
    )


# -- HyTQC and HyACC ----------------------------------------------------------------------------


def np_atoms(algo, critic, s: np.ndarray, a_c: np.ndarray) -> np.ndarray:
    """Z_m^(i)(s, a_c, k) for every critic, mode and atom: [M, B, K, N]."""
    assert not len(critic.norms)
    k_modes, n = algo.spec.num_modes, critic.num_quantiles
    mask = critic_mask(algo)
    out = np.zeros((critic.num_critics, len(s), k_modes, n))
    for m in range(critic.num_critics):
        for k in range(k_modes):
            if critic.mode_heads:
                h = np.concatenate([s, a_c], 1)
            else:
                h = np.concatenate([s, a_c * mask[k], np.eye(k_modes)[[k] * len(s)]], 1)
            for i, layer in enumerate(critic.layers):
                h = h @ numpy_of(layer.weight[m]) + numpy_of(layer.bias[m, 0])
                h = np.maximum(h, 0.0) if i < len(critic.layers) - 1 else h
            out[m, :, k] = h.reshape(len(s), k_modes, n)[:, k] if critic.mode_heads else h
    return out


def np_quantile_target(algo, batch) -> np.ndarray:
    """r + g (1-d) (lowest kept of the pooled p_d-marginalised atoms - a_c log p_c + a_d H)."""
    s2 = numpy_of(batch.next_observations)
    noise = next_gaussian_noise(algo, (len(s2), algo.spec.continuous_dim))
    p, log_p, a_c, log_pc = np_sac_policy(algo, s2, noise)
    marginal = np.einsum("bk,mbkn->bmn", p, np_atoms(algo, algo.critic_target, s2, a_c))
    kept = np.sort(marginal.reshape(len(s2), -1), axis=1)[:, : algo.kept_atoms]
    alpha_c, alpha_d = ALPHAS
    shift = alpha_c * log_pc.sum(1) + alpha_d * (p * log_p).sum(1)
    r, term = numpy_of(batch.rewards), numpy_of(batch.terminations)
    return r[:, None] + GAMMA * (1 - term)[:, None] * (kept - shift[:, None])


def np_quantile_huber(atoms: np.ndarray, targets: np.ndarray) -> float:
    """Loops over (m, b, i, j): |tau_i - 1{u < 0}| huber(u), u = y_j - Z_m^(i), averaged."""
    m_critics, batch, n = atoms.shape
    total, count = 0.0, 0
    for m in range(m_critics):
        for b in range(batch):
            for i in range(n):
                tau = (2 * i + 1) / (2 * n)
                for y in targets[b]:
                    u = y - atoms[m, b, i]
                    huber = 0.5 * u * u if abs(u) <= 1 else abs(u) - 0.5
                    total += abs(tau - (u < 0)) * huber
                    count += 1
    return total / count


@pytest.mark.parametrize(("space_name", "heads"), CASES, ids=CASE_IDS)
@pytest.mark.parametrize("cls", QUANTILE, ids=[c.name for c in QUANTILE])
def test_quantile_target_atoms(cls, space_name: str, heads: bool) -> None:
    algo = make(cls, space_name, critic_mode_heads=heads, **SMALL_QUANTILES)
    assert algo.critic.mode_heads == (heads and algo.spec.shared_parameters)
    assert algo.kept_atoms == (9 if cls is HyTQC else 4)
    batch = make_batch(algo.spec)
    expected = np_quantile_target(algo, batch)
    actual = algo.critic_target_values(batch).numpy()
    assert actual.shape == (len(batch.rewards), algo.kept_atoms)
    np.testing.assert_allclose(actual, expected, rtol=1e-5, atol=1e-5)


def test_truncation_and_quantile_huber_loss_against_numpy() -> None:
    g = torch.Generator().manual_seed(0)
    atoms = 2.0 * torch.randn(3, 5, 4, generator=g)  # |u| on both sides of the Huber threshold
    pooled = np.sort(numpy_of(atoms).transpose(1, 0, 2).reshape(5, 12), axis=1)
    np.testing.assert_allclose(numpy_of(truncated_atoms(atoms, 7)), pooled[:, :7])
    targets = 2.0 * torch.randn(5, 7, generator=g)
    assert quantile_huber_loss(atoms, targets).item() == pytest.approx(
        np_quantile_huber(numpy_of(atoms), numpy_of(targets)), rel=1e-5
    )
    # one atom, one target: below the target the weight is tau, above it 1 - tau
    for target, weight in ((0.5, 1 / 8), (-0.5, 7 / 8)):  # N = 4, atom 0: tau = 1/8
        atom = torch.zeros(1, 1, 4)
        atom[0, 0, 1:] = target  # the other atoms sit on the target: u = 0, no loss
        loss = quantile_huber_loss(atom, torch.tensor([[target]]))
        assert loss.item() == pytest.approx(weight * 0.5 * 0.25 / 4)


def test_quantile_huber_gradient_is_the_formula_s() -> None:
    """The one-pass gradient equals autograd's through the plain formula (and numerically)."""
    g = torch.Generator().manual_seed(1)
    atoms = (2.0 * torch.randn(3, 5, 4, generator=g, dtype=torch.float64)).requires_grad_()
    targets = 2.0 * torch.randn(5, 7, generator=g, dtype=torch.float64)
    u = targets[None, :, None, :] - atoms[..., None]
    tau = (torch.arange(4, dtype=torch.float64) + 0.5) / 4
    huber = torch.where(u.abs() <= 1.0, 0.5 * u**2, u.abs() - 0.5)
    plain = ((tau[:, None] - (u < 0).double()).abs() * huber).mean()
    (expected,) = torch.autograd.grad(plain, atoms)
    (actual,) = torch.autograd.grad(quantile_huber_loss(atoms, targets), atoms)
    torch.testing.assert_close(actual, expected)
    assert torch.autograd.gradcheck(lambda a: quantile_huber_loss(a, targets), (atoms,))


@pytest.mark.parametrize("cls", QUANTILE, ids=[c.name for c in QUANTILE])
def test_quantile_critic_and_actor_losses(cls) -> None:
    algo = make(cls, "K3_per_mode", **SMALL_QUANTILES)
    batch = make_batch(algo.spec)
    s, a_c = numpy_of(batch.observations), numpy_of(batch.actions_continuous)
    taken = np_atoms(algo, algo.critic, s, a_c)[
        :, np.arange(len(s)), batch.actions_discrete.numpy()
    ]
    expected = np_quantile_huber(taken, np_quantile_target(algo, batch))
    loss, atoms, _ = algo.critic_loss(batch)
    assert loss.item() == pytest.approx(expected, rel=1e-5)
    np.testing.assert_allclose(numpy_of(algo.predict_q(batch.observations, batch.actions_continuous, batch.actions_discrete)), taken.mean(-1), rtol=1e-5, atol=1e-6)  # fmt: skip
    # actor: E_s sum_k p_k (a_c log p_c + a_d log p_k - mean over critics and atoms of Z(s, a_c, k))
    noise = next_gaussian_noise(algo, (len(s), algo.spec.continuous_dim))
    p, log_p, a_pi, log_pc = np_sac_policy(algo, s, noise)
    q = np_atoms(algo, algo.critic, s, a_pi).mean((0, 3))
    alpha_c, alpha_d = ALPHAS
    expected = (alpha_c * log_pc.sum(1) + (p * (alpha_d * log_p - q)).sum(1)).mean()
    assert algo.actor_loss(batch).loss.item() == pytest.approx(expected, rel=1e-5, abs=1e-6)


def test_acc_beta_rule_on_hand_made_numbers() -> None:
    """beta <- clip(beta - lr gap / |gap|_avg, 0, max), |gap|_avg: |gap| first, then an EMA."""
    beta, average = acc_beta_step(2.5, 4.0, None, lr=0.1, beta_max=5.0, average_coef=0.05)
    assert (beta, average) == pytest.approx((2.4, 4.0))  # returns above Q: drop fewer atoms
    beta, average = acc_beta_step(beta, -2.0, average, lr=0.1, beta_max=5.0, average_coef=0.05)
    assert average == pytest.approx(0.95 * 4.0 + 0.05 * 2.0)
    assert beta == pytest.approx(2.4 + 0.1 * 2.0 / 3.9)
    assert acc_beta_step(0.3, 1.0, 1.0, lr=1.0, beta_max=5.0, average_coef=0.05)[0] == 0.0
    assert acc_beta_step(4.8, -1.0, 1.0, lr=1.0, beta_max=5.0, average_coef=0.05)[0] == 5.0
    g = np.random.default_rng(0)
    beta, average = 2.5, None
    for gap in 10.0 * g.standard_normal(500):
        beta, average = acc_beta_step(beta, gap, average, 0.5, 5.0, 0.05)
        assert 0.0 <= beta <= 5.0


def test_hyacc_adapts_beta_from_returns_and_keeps_it_fixed_when_told() -> None:
    spec = HybridActionSpec.from_space(SPACES["K2_dict"])
    g = torch.Generator().manual_seed(0)
    obs, a_c = torch.randn(50, OBS_DIM, generator=g), torch.rand(50, 3, generator=g) * 2 - 1
    a_d = torch.randint(2, (50,), generator=g)
    algo = HyACC(OBS_DIM, spec, AlgorithmConfig(hidden_sizes=(8, 8)))
    assert (algo.beta, algo.kept_atoms, HyTQC(OBS_DIM, spec, AlgorithmConfig()).kept_atoms) == (
        2.5, 125 - 12, 115,
    )  # fmt: skip
    mean_q = algo.predict_q(obs, a_c, a_d).mean().item()
    stats = algo.adapt_beta(obs, a_c, a_d, torch.full((50,), mean_q + 3.0))  # underestimation
    assert stats["losses/acc_gap"] == pytest.approx(3.0, rel=1e-5)
    assert algo.beta == pytest.approx(2.4) and algo.gap_average == pytest.approx(3.0, rel=1e-5)
    algo.adapt_beta(obs, a_c, a_d, torch.full((50,), mean_q - 3.0))  # overestimation
    assert algo.beta == pytest.approx(2.5) and algo.beta_updates == 2
    assert algo.update(batch_for(spec, 0))["losses/acc_beta"] == pytest.approx(2.5)
    fixed = HyACC(
        OBS_DIM, spec, AlgorithmConfig(hidden_sizes=(8, 8), acc_adaptive=False, acc_beta=3.0)
    )
    assert fixed.adapt_beta(obs, a_c, a_d, torch.zeros(50)) == {}
    assert fixed.beta == 3.0 and fixed.kept_atoms == 125 - 15
    with pytest.raises(ValueError, match="drop every atom"):
        HyACC(OBS_DIM, spec, AlgorithmConfig(num_quantiles=5, acc_beta_max=5.0))


# -- every algorithm ----------------------------------------------------------------------------


@pytest.mark.parametrize("cls", ALL, ids=[c.name for c in ALL])
def test_checkpoint_round_trip_continues_exactly(cls) -> None:
    """state_dict -> a new instance (other seed) -> the same actions and the same next update."""
    spec = HybridActionSpec.from_space(SPACES["K3_per_mode"])
    config = AlgorithmConfig(hidden_sizes=(8, 8), alpha_lr=0.01, **SMALL_QUANTILES)
    original = cls(OBS_DIM, spec, config, "cpu", seed=0)
    for i in range(3):
        original.update(batch_for(spec, i))
    if cls is HyACC:
        obs = torch.randn(8, OBS_DIM)
        original.adapt_beta(obs, *original.act(obs)[::-1], torch.ones(8))
    restore_and_compare(
        original, lambda: cls(OBS_DIM, spec, config, "cpu", seed=7), batch_for(spec, 99)
    )


FORMS = ("dict", "tuple_per_mode")
LOOP_CASES = [(cls.name, form) for cls in ALL for form in FORMS]


@pytest.mark.parametrize(("algorithm", "form"), LOOP_CASES, ids=[f"{a}-{f}" for a, f in LOOP_CASES])
def test_trains_through_the_off_policy_loop(tmp_path, algorithm: str, form: str) -> None:
    logged = train_through_the_loop(tmp_path / "run", algorithm, form)
    assert "losses/critic_loss" in logged and "losses/discrete_entropy" in logged


# -- learning -------------------------------------------------------------------------------
# Two representatives, one per family: the double actors and the quantile critics. At 4000
# toy steps (deterministic eval, 50 episodes), seeds 1, 2, 3 gave hydarc 0.84 / 0.32 / 0.42
# (31-34 s on a busy two-core machine) and hytqc with 2 critics x 10 atoms 0.46 / 0.62 / 0.54
# (21 s; the default 5 x 25 gave 0.80 on seed 2 but took 150 s); random actions: below 0.1.
# HySAC is Hybrid SAC on this "dict" form (tested there), HyDATD3 and HyACC are one or two
# settings away from these two.

LEARNING_CASES = {
    "hydarc": (1, AlgorithmConfig(hidden_sizes=(64, 64))),
    "hytqc": (
        2,
        AlgorithmConfig(
            hidden_sizes=(64, 64),
            num_quantile_critics=2,
            num_quantiles=10,
            dropped_atoms_per_critic=1,
        ),  # fmt: skip
    ),
}


@pytest.mark.parametrize("algorithm", list(LEARNING_CASES))
def test_bias_variant_learns_toy_reach(tmp_path, algorithm: str) -> None:
    seed, algo = LEARNING_CASES[algorithm]
    config = tiny_config(
        tmp_path / "run", algorithm=algorithm, seed=seed, total_env_steps=4_000,
        learning_starts=500, batch_size=128, buffer_size=10_000, eval_episodes=50,
        checkpoint_interval=10_000, log_interval=1_000, algo=algo,
    )  # fmt: skip
    summary = train(config)
    baseline = random_success_rate()
    assert baseline < 0.1
    assert summary["eval/success_rate"] >= 0.3, summary  # deterministic policy, 50 episodes
    assert summary["eval/success_ci_low"] > baseline + 0.1
