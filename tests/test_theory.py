"""Checks of hybrid_agents.analysis.theory: identities, exact vs Monte Carlo, closed forms, bad input.

Monte Carlo runs are small (at most a few 1e5 normal draws each) and seeded, so the file stays
fast and deterministic; "within 4 se" uses the standard error the estimator reports.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import tyro
from scipy import integrate

from hybrid_agents.analysis import theory
from hybrid_agents.analysis.theory import BiasParams

SQRT_PI = math.sqrt(math.pi)


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


# --- Identities -------------------------------------------------------------------------------


def test_min_of_two_moments_match_known_identities() -> None:
    mean, var = theory.min_of_two_moments()
    assert mean == pytest.approx(-1.0 / SQRT_PI, abs=1e-10)
    assert var == pytest.approx(1.0 - 1.0 / math.pi, abs=1e-10)


def test_min_of_two_moments_match_monte_carlo() -> None:
    w = rng().standard_normal((200_000, 2)).min(axis=1)
    se_mean = w.std(ddof=1) / math.sqrt(w.size)
    assert abs(w.mean() + 1.0 / SQRT_PI) < 4 * se_mean
    # se of the sample variance: sqrt((m4 - var^2) / n).
    centered = w - w.mean()
    se_var = math.sqrt((np.mean(centered**4) - np.var(centered) ** 2) / w.size)
    assert abs(w.var(ddof=1) - (1.0 - 1.0 / math.pi)) < 4 * se_var


def test_expected_order_stats_known_values() -> None:
    assert theory.expected_normal_order_stats(2) == pytest.approx(
        [-1 / SQRT_PI, 1 / SQRT_PI], abs=1e-10
    )
    # E[max of 3] = 3 / (2 sqrt(pi)); E[max of 5] = 1.16296447 (Harter's tables).
    assert theory.expected_normal_order_stats(3)[-1] == pytest.approx(1.5 / SQRT_PI, abs=1e-10)
    assert theory.expected_normal_order_stats(5)[-1] == pytest.approx(1.1629644736, abs=1e-9)
    z = theory.expected_normal_order_stats(125)
    assert abs(z.sum()) < 1e-9
    assert np.all(np.diff(z) > 0)
    assert theory.expected_normal_order_stats(125)[62] == 0.0  # the median, by symmetry


def test_exact_order_stats_agree_with_high_sample_monte_carlo() -> None:
    n = 125
    draws = np.sort(rng(1).standard_normal((40_000, n)), axis=1)
    exact = theory.expected_normal_order_stats(n)
    for i in (0, 10, 50, 99, 114, 124):
        se = draws[:, i].std(ddof=1) / math.sqrt(draws.shape[0])
        assert abs(draws[:, i].mean() - exact[i]) < 4 * se, i
    # And the truncated means the table uses (same draws, all k at once).
    mc = theory.sample_truncated_means(n, [100, 98, 120, 118], 40_000, rng(2))
    for kept, est in mc.items():
        assert abs(est.mean - exact[:kept].mean()) < 4 * est.se, kept


def test_blom_is_close_to_but_not_equal_to_exact() -> None:
    exact = theory.expected_normal_order_stats(125)
    blom = theory.blom_normal_order_stats(125)
    assert np.max(np.abs(blom - exact)) < 1.5e-2  # worst at the extremes (~0.0098)
    assert abs(blom[:100].mean() - exact[:100].mean()) > 3e-4  # a real, visible difference


def test_mean_abs_eta_difference_single_mode_matches_cdf_integral() -> None:
    # For iid A, B: E|A - B| = 2 int F (1 - F) dx; an independent route for p_d = (1,).
    cdf = theory._min_of_two_cdf
    direct = 2 * integrate.quad(lambda x: cdf(x) * (1 - cdf(x)), -np.inf, np.inf)[0]
    assert theory.mean_abs_eta_difference((1.0,)) == pytest.approx(direct, abs=1e-9)


@pytest.mark.parametrize("p_d", [(1.0,), (0.5, 0.5), (0.9, 0.1), (0.1, 0.2, 0.3, 0.4)])
def test_mean_abs_eta_difference_matches_monte_carlo(p_d: tuple[float, ...]) -> None:
    eta = theory.sample_eta_pairs(BiasParams(p_d=p_d), 100_000, rng(3))
    gap = np.abs(eta[:, 0] - eta[:, 1])
    se = gap.std(ddof=1) / math.sqrt(gap.size)
    assert abs(gap.mean() - theory.mean_abs_eta_difference(p_d)) < 4 * se


def test_mean_abs_eta_difference_tends_to_gaussian_value_for_many_modes() -> None:
    # eta is a sum of many small independent terms: Lemma 1's Gaussian value becomes exact.
    p_d = (1 / 40,) * 40
    tau = theory.eta_std_closed_form(BiasParams(p_d=p_d))
    exact = theory.mean_abs_eta_difference(p_d)
    assert exact == pytest.approx(2 * tau / SQRT_PI, rel=1e-4)
    # ... while for one mode eta = min(X, Y) is skewed and the Gaussian value is off.
    tau1 = theory.eta_std_closed_form(BiasParams(p_d=(1.0,)))
    assert abs(theory.mean_abs_eta_difference((1.0,)) - 2 * tau1 / SQRT_PI) > 1e-3


# --- The five variants ------------------------------------------------------------------------

POINTS = [
    BiasParams(),
    BiasParams(sigma=2.5, mu=-0.3, p_d=(0.7, 0.2, 0.1), darc_lambda=0.8, k=20, beta=3),
    BiasParams(sigma=0.4, mu=1.0, p_d=(1.0,), darc_lambda=0.0, n_critics=2, n_atoms=10, k=7),
]


@pytest.mark.parametrize("p", POINTS)
def test_closed_forms_agree_with_monte_carlo(p: BiasParams) -> None:
    # The closed forms are approximations (Gaussian eta, Blom); at this sample size their
    # error is below 4 se, which is what the paper's use of them needs.
    closed = theory.closed_form_bias(p)
    mc = theory.monte_carlo_bias(p, 20_000, rng(4))
    for v in theory.VARIANTS:
        assert abs(closed[v] - mc[v].mean) < 4 * mc[v].se, v


@pytest.mark.parametrize("p", POINTS)
def test_exact_agrees_with_monte_carlo(p: BiasParams) -> None:
    exact = theory.exact_bias(p)
    mc = theory.monte_carlo_bias(p, 200_000, rng(5))
    for v in theory.VARIANTS:
        assert abs(exact[v] - mc[v].mean) < 4 * mc[v].se, v


def test_bias_is_affine_in_mu_and_sigma() -> None:
    base = theory.exact_bias(BiasParams())
    moved = theory.exact_bias(BiasParams(sigma=3.0, mu=0.5))
    for v in theory.VARIANTS:
        assert moved[v] == pytest.approx(0.5 + 3.0 * base[v], abs=1e-9)


def test_closed_forms_are_the_papers_formulas() -> None:
    p = BiasParams(p_d=(0.6, 0.4), darc_lambda=0.3)
    tau = math.sqrt((1 - 1 / math.pi) * (0.36 + 0.16))
    closed = theory.closed_form_bias(p)
    assert closed["Hybrid TD3"] == pytest.approx(-1 / SQRT_PI)
    assert closed["HyDATD3"] == pytest.approx(-1 / SQRT_PI + tau / SQRT_PI)
    assert closed["HyDARC"] == pytest.approx(-1 / SQRT_PI + tau / SQRT_PI * (1 - 2 * 0.3))


def test_paper_table_is_blom_except_one_cell() -> None:
    # The paper's Table "Bias coefficients" is the Blom approximation rounded to 4 places,
    # except k=20 HyTQC (paper -0.3460, Blom -0.3465, exact -0.3471).
    for k, (tqc, acc) in theory.PAPER_TABLE.items():
        p = BiasParams(k=k)
        blom = theory.closed_form_bias(p)
        assert abs(blom["HyACC"] - acc) <= 5e-5 + 1e-12, k
        if k == 20:
            assert abs(blom["HyTQC"] - tqc) == pytest.approx(5.4e-4, abs=1e-4)
        else:
            assert abs(blom["HyTQC"] - tqc) <= 5e-5 + 1e-12, k


# --- Greedy TD3 target ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("p_d", "q_true"),
    [
        ((0.5, 0.5), (0.0, 0.0)),
        ((0.7, 0.3), (1.0, 0.0)),
        ((0.1, 0.2, 0.3, 0.4), (0.3, 0, -0.2, 0.1)),
    ],
)
@pytest.mark.parametrize("rule", theory.GREEDY_RULES)
def test_greedy_exact_agrees_with_monte_carlo(
    p_d: tuple[float, ...], q_true: tuple[float, ...], rule: str
) -> None:
    p = BiasParams(sigma=0.5, mu=0.1, p_d=p_d)
    exact, exact_best = theory.greedy_exact(p, q_true, rule)
    mc, mc_best = theory.greedy_monte_carlo(p, q_true, rule, 50_000, rng(6))
    assert abs(exact - mc.mean) < 4 * mc.se
    assert abs(exact_best - mc_best.mean) < 4 * mc_best.se


def test_greedy_selection_by_the_noisy_critics_raises_the_target() -> None:
    p = BiasParams(p_d=(0.5, 0.5))
    marginalized, _ = theory.greedy_exact(p, (0.0, 0.0), "marginalized")
    by_min, _ = theory.greedy_exact(p, (0.0, 0.0), "argmax_min_critic")
    by_q1, _ = theory.greedy_exact(p, (0.0, 0.0), "argmax_critic1")
    assert marginalized == pytest.approx(-1 / SQRT_PI)
    # With two equal modes, max of two independent mins = HyDATD3 with one mode.
    assert by_min == pytest.approx(theory.exact_bias(BiasParams(p_d=(1.0,)))["HyDATD3"])
    assert marginalized < by_q1 < by_min


# --- Ordering ---------------------------------------------------------------------------------


def test_ordering_pieces_follow_their_exact_conditions() -> None:
    p = BiasParams()
    rows = theory.ordering_rows(p, (0.0, 0.1, 0.5, 0.9), (10, 17, 20, 23), 2_000, rng(7))
    for r in rows:
        lam, k = r.params["lambda"], r.params["k"]
        holds = r.extra["holds_exact"]
        assert holds["Hybrid TD3 < HyDARC"] == (lam < 0.5)
        assert holds["HyDARC < HyDATD3"] == (lam > 0)
        assert holds["Hybrid TD3 < HyACC"] == (k >= 17)
        assert holds["HyACC <= HyTQC"]
    chain = {(r.params["lambda"], r.params["k"]): r.extra["chain_holds_exact"] for r in rows}
    assert chain[(0.1, 20)] and chain[(0.1, 17)]
    assert not chain[(0.1, 23)]  # HyTQC at k=23 is above HyDARC
    assert not any(chain[(lam, k)] for lam in (0.0, 0.5, 0.9) for k in (10, 17, 20, 23))


# --- Bad parameters ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"k": 26}, r"k=26 .*k\*N=130 of N\*M=125.*1 <= k <= M=25"),
        ({"k": 0}, r"k=0 .*1 <= k <= M=25"),
        ({"sigma": -1.0}, r"sigma=-1\.0 .*> 0"),
        ({"sigma": float("nan")}, r"sigma=nan"),
        ({"p_d": (0.5, 0.6)}, r"p_d=\(0\.5, 0\.6\) sums to 1\.1.*sum to 1"),
        ({"p_d": (1.5, -0.5)}, r"p_d=\(1\.5, -0\.5\).*\[0, 1\]"),
        ({"p_d": ()}, r"p_d=\(\).*non-empty"),
        ({"darc_lambda": 1.5}, r"darc_lambda=1\.5 .*\[0, 1\]"),
        ({"beta": 115}, r"beta=115 .*\[0, 114\]"),
        ({"beta": -1}, r"beta=-1 "),
        ({"n_critics": 0}, r"n_critics \(N\)=0 .*>= 1"),
    ],
)
def test_bad_parameters_raise_clear_errors(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        BiasParams(**kwargs)


def test_cli_rejects_bad_q_true_and_grid() -> None:
    with pytest.raises(ValueError, match=r"q_true=\(1\.0,\).*2 finite values"):
        theory.compute_rows(theory.Args(q_true=(1.0,), mc_samples=10))
    with pytest.raises(ValueError, match=r"k=30 .*1 <= k <= M=25"):
        theory.compute_rows(theory.Args(table_k=(30,), mc_samples=10))
    with pytest.raises(ValueError, match=r"darc_lambda=-0\.1 .*\[0, 1\]"):
        theory.compute_rows(theory.Args(lambda_grid=(-0.1,), mc_samples=10))


# --- CLI ---------------------------------------------------------------------------------------


def test_cli_json_rows(capsys: pytest.CaptureFixture[str]) -> None:
    args = tyro.cli(
        theory.Args,
        args=[
            "--json",
            "--mc-samples",
            "3000",
            "--k-grid",
            "20",
            "23",
            "--lambda-grid",
            "0.1",
            "0.5",
        ],
    )
    theory.main(args)
    rows = json.loads(capsys.readouterr().out)
    sections = [r["section"] for r in rows]
    assert sections.count("variants") == 5
    assert sections.count("paper_table") == 10
    assert sections.count("greedy") == len(theory.GREEDY_RULES)
    assert sections.count("ordering") == 4
    for r in rows:
        assert {
            "variant",
            "params",
            "exact",
            "closed_form",
            "monte_carlo",
            "monte_carlo_se",
        } <= r.keys()
    table = [r for r in rows if r["section"] == "paper_table"]
    assert table[0]["variant"] == "HyTQC" and table[0]["params"]["kept"] == 100
    assert table[0]["paper"] == -0.3460


def test_cli_text_mentions_every_section() -> None:
    args = theory.Args(mc_samples=2000, k_grid=(20, 23), lambda_grid=(0.1,))
    text = theory.render_text(args, theory.compute_rows(args))
    for needle in ("HyDATD3", "Blom", "argmax_min_critic", theory.CLAIMED_ORDER, "sigma_atom"):
        assert needle in text
