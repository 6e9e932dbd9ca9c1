"""Estimation bias of the five hybrid Bellman targets under the paper's Gaussian error model.

The paper (appendix "Estimation Analysis and Proof of Theorem 1") models every target-critic
error as an independent N(mu, sigma^2) draw and derives closed forms for the bias of the
Hybrid TD3, HyDATD3, HyDARC, HyTQC and HyACC targets. Some of those forms are approximations,
so this module computes each bias three ways and lets the numbers speak:

* ``exact``: the model's true expectation, by one-dimensional numerical integration.
  - Hybrid TD3: E[sum_k p_d(k) min(e1_k, e2_k)] = mu + sigma E[W], W = min of two iid N(0, 1),
    E[W] integrated with ``scipy.integrate.quad`` (equals -1/sqrt(pi)).
  - HyDATD3 / HyDARC: eta_j = sum_k p_d(k) W_{j,k} is a weighted sum of independent mins, not a
    Gaussian. E[max(eta_1, eta_2)] = E[eta] + E|eta_1 - eta_2| / 2 (and min with a minus), and
    E|D| for the symmetric D = eta_1 - eta_2 is (2 / pi) int_0^inf (1 - phi_D(t)) / t^2 dt,
    with phi_D(t) = prod_k |phi_W(sigma p_k t)|^2 and the closed-form characteristic function
    phi_W(u) = exp(-u^2 / 2) - i (2 / sqrt(pi)) exp(-u^2 / 4) F(u / 2) (F = Dawson's integral,
    from the moment generating function 2 exp(s^2 / 2) Phi(-s / sqrt 2) of W).
  - HyTQC / HyACC: the mean of the lowest kN (or kN - beta) of NM iid N(mu, sigma^2) atoms, from
    the exact expected order statistics of NM standard normals, each integrated from the
    order-statistic density with ``quad``.
* ``closed_form``: the paper's formulas: mu - sigma/sqrt(pi) for Hybrid TD3, Lemma 1 applied to a
  Gaussian eta with tau^2 = sigma^2 (1 - 1/pi) sum_k p_d(k)^2 for HyDATD3 / HyDARC, and the Blom
  approximation E[Z_(i)] ~ Phi^-1((i - 0.375) / (NM + 0.25)) for HyTQC / HyACC.
* ``monte_carlo``: a direct simulation of the targets with a seeded ``numpy`` Generator, with
  its standard error.

Convention for TQC/ACC (as in the TQC paper and the paper's table): N critics with M atoms each,
NM atoms in all; k is the number of atoms kept *per critic* (1 <= k <= M), so kN atoms are kept
(kN - beta for HyACC). The appendix text swaps the words "critics" and "atoms"; only NM matters.

Run ``python -m hybrid_agents.analysis.theory`` for the variant table, the paper's TQC/ACC table
(k = 20..24), the greedy-vs-marginalized TD3 comparison and where the claimed ordering holds;
``--json`` prints the same rows as JSON.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from typing import NoReturn

import numpy as np
import tyro
from scipy import integrate, special, stats

SQRT_PI = math.sqrt(math.pi)
VARIANTS = ("Hybrid TD3", "HyDATD3", "HyDARC", "HyTQC", "HyACC")
CLAIMED_ORDER = "Hybrid TD3 < HyACC ~ HyTQC < HyDARC < HyDATD3"
# Table "Bias coefficients" of the paper (N=5, M=25, beta=2, sigma=1, mu=0): k -> (TQC, ACC).
PAPER_TABLE = {
    20: (-0.3460, -0.3702),
    21: (-0.2865, -0.3107),
    22: (-0.2245, -0.2496),
    23: (-0.1591, -0.1858),
    24: (-0.0877, -0.1173),
}
# p_d entries must sum to 1 within this (so hand-typed thirds still pass).
P_D_TOLERANCE = 1e-6
# Monte Carlo samples are drawn in chunks of this many rows to bound memory.
MC_CHUNK = 20_000


@dataclass(frozen=True)
class BiasParams:
    """One point of the paper's error model; validated on construction."""

    sigma: float = 1.0
    """Std of every target-critic error (and of every TQC/ACC atom)."""
    mu: float = 0.0
    """Mean of every error (the paper's synchronized bias shift)."""
    p_d: tuple[float, ...] = (0.5, 0.5)
    """Target discrete policy p_d(k | s'); the paper's tasks have a binary suction mode."""
    darc_lambda: float = 0.25
    """HyDARC weight on min(S1, S2), in [0, 1]; the paper gives no value."""
    n_critics: int = 5
    """N: critics in the TQC/ACC ensemble."""
    n_atoms: int = 25
    """M: quantile atoms per TQC/ACC critic."""
    k: int = 23
    """Atoms kept per critic by TQC (kN kept in all), 1 <= k <= M."""
    beta: int = 2
    """Extra atoms HyACC drops beyond TQC's truncation, 0 <= beta < kN."""

    def __post_init__(self) -> None:
        # A list from a caller would break hashing (exact values are cached per p_d).
        object.__setattr__(self, "p_d", tuple(float(x) for x in self.p_d))
        check_params(self)

    @property
    def total_atoms(self) -> int:
        return self.n_critics * self.n_atoms

    @property
    def kept_tqc(self) -> int:
        return self.k * self.n_critics

    @property
    def kept_acc(self) -> int:
        return self.kept_tqc - self.beta


def _fail(name: str, value: object, allowed: str) -> NoReturn:
    raise ValueError(f"{name}={value!r} is out of range; allowed: {allowed}")


def check_params(p: BiasParams) -> None:
    """Reject parameters the model has no meaning for, naming the value and the allowed range."""
    if not (math.isfinite(p.sigma) and p.sigma > 0):
        _fail("sigma", p.sigma, "a finite number > 0")
    if not math.isfinite(p.mu):
        _fail("mu", p.mu, "a finite number")
    if len(p.p_d) == 0:
        _fail("p_d", p.p_d, "a non-empty tuple of probabilities")
    if any(not (math.isfinite(x) and 0.0 <= x <= 1.0) for x in p.p_d):
        _fail("p_d", p.p_d, "entries in [0, 1] that sum to 1")
    total = math.fsum(p.p_d)
    if abs(total - 1.0) > P_D_TOLERANCE:
        raise ValueError(
            f"p_d={p.p_d!r} sums to {total!r}; allowed: entries in [0, 1] that sum to 1 "
            f"(within {P_D_TOLERANCE:g})"
        )
    if not (0.0 <= p.darc_lambda <= 1.0):
        _fail("darc_lambda", p.darc_lambda, "[0, 1]")
    if p.n_critics < 1:
        _fail("n_critics (N)", p.n_critics, "an integer >= 1")
    if p.n_atoms < 1:
        _fail("n_atoms (M)", p.n_atoms, "an integer >= 1")
    if not (1 <= p.k <= p.n_atoms):
        raise ValueError(
            f"k={p.k!r} keeps k*N={p.k * p.n_critics} of N*M={p.total_atoms} atoms; "
            f"allowed: 1 <= k <= M={p.n_atoms} (so 1 <= k*N <= N*M)"
        )
    if not (0 <= p.beta < p.kept_tqc):
        _fail("beta", p.beta, f"an integer in [0, k*N - 1] = [0, {p.kept_tqc - 1}]")


# --- Min of two iid standard normals: W = min(X, Y) -------------------------------------------


def _min_of_two_pdf(w: float) -> float:
    return 2.0 * stats.norm.pdf(w) * stats.norm.sf(w)


def _min_of_two_cdf(w: float) -> float:
    return 1.0 - stats.norm.sf(w) ** 2


@lru_cache(maxsize=1)
def min_of_two_moments() -> tuple[float, float]:
    """(E[W], Var[W]) by quadrature; the identities say (-1/sqrt(pi), 1 - 1/pi)."""
    mean = integrate.quad(lambda w: w * _min_of_two_pdf(w), -np.inf, np.inf, epsabs=1e-13)[0]
    second = integrate.quad(lambda w: w * w * _min_of_two_pdf(w), -np.inf, np.inf, epsabs=1e-13)[0]
    return mean, second - mean * mean


def log_abs_charfn_sq_min_of_two(u: np.ndarray | float) -> np.ndarray:
    """log |phi_W(u)|^2, the log characteristic function of W_a - W_b, stable for all u.

    |phi_W(u)|^2 = exp(-u^2) + (4/pi) exp(-u^2/2) F(u/2)^2; written as -u^2/2 + log1p(...) so
    that both tiny u (where 1 - |phi|^2 ~ (1 - 1/pi) u^2 must keep its digits) and large u
    (where exp underflows) are accurate.
    """
    u = np.asarray(u, dtype=float)
    return -0.5 * u * u + np.log1p(
        np.expm1(-0.5 * u * u) + (4.0 / np.pi) * special.dawsn(0.5 * u) ** 2
    )


@lru_cache(maxsize=64)
def mean_abs_eta_difference(p_d: tuple[float, ...]) -> float:
    """E|eta_1 - eta_2| for sigma = 1, eta_j = sum_k p_d(k) W_{j,k}, by characteristic function.

    E|D| = (2/pi) int_0^inf (1 - phi_D(t)) / t^2 dt. The integral is cut at T where phi_D is
    below 1e-300; beyond T, (1 - phi_D) / t^2 = 1 / t^2 to machine precision, adding 1 / T.
    """
    weights = np.array([x for x in p_d if x > 0.0], dtype=float)
    var_d = 2.0 * (1.0 - 1.0 / math.pi) * float(np.sum(weights**2))

    def integrand(t: float) -> float:
        if t == 0.0:
            return 0.5 * var_d
        log_phi = float(np.sum(log_abs_charfn_sq_min_of_two(weights * t)))
        return -math.expm1(log_phi) / (t * t)

    # |phi_W(u)|^2 <= (4/pi) exp(-u^2/2) F(u/2)^2 + exp(-u^2) < 1e-300 once u >= 38.
    t_max = 38.0 / float(weights.max())
    breaks = sorted({min(b / w, t_max) for w in weights for b in (1.0, 3.0, 10.0)} - {t_max})
    body = integrate.quad(
        integrand, 0.0, t_max, points=breaks, limit=500, epsabs=1e-13, epsrel=1e-11
    )
    return (2.0 / math.pi) * (body[0] + 1.0 / t_max)


# --- Order statistics of n iid standard normals -----------------------------------------------


@lru_cache(maxsize=32)
def expected_normal_order_stats(n: int) -> np.ndarray:
    """E[Z_(i)], i = 1..n, integrating z times the density of the i-th order statistic.

    f_(i)(z) = n! / ((i-1)! (n-i)!) Phi(z)^(i-1) (1 - Phi(z))^(n-i) phi(z), evaluated in logs;
    the upper half comes from the symmetry E[Z_(i)] = -E[Z_(n+1-i)].
    """
    if n < 1:
        raise ValueError(f"n={n!r} is out of range; allowed: an integer >= 1")
    out = np.zeros(n)
    blom = blom_normal_order_stats(n)
    for i in range(1, n // 2 + 1):
        log_coef = special.gammaln(n + 1) - special.gammaln(i) - special.gammaln(n - i + 1)

        def integrand(z: float, i: int = i, log_coef: float = log_coef) -> float:
            log_f = (
                log_coef
                + (i - 1) * special.log_ndtr(z)
                + (n - i) * special.log_ndtr(-z)
                - 0.5 * z * z
                - 0.5 * math.log(2.0 * math.pi)
            )
            return z * math.exp(log_f)

        # Beyond |z| = 12 the density is below n * Phi(-12) ~ 1e-31 n: negligible.
        value = integrate.quad(
            integrand, -12.0, 12.0, points=[blom[i - 1]], limit=200, epsabs=1e-14, epsrel=1e-12
        )[0]
        out[i - 1] = value
        out[n - i] = -value
    return out


def blom_normal_order_stats(n: int) -> np.ndarray:
    """Blom's approximation E[Z_(i)] ~ Phi^-1((i - 0.375) / (n + 0.25)), the paper's choice."""
    i = np.arange(1, n + 1)
    return stats.norm.ppf((i - 0.375) / (n + 0.25))


def truncated_mean_coefficient(n_total: int, kept: int, exact: bool = True) -> float:
    """E[mean of the lowest `kept` of `n_total` iid N(0, 1)]."""
    if not (1 <= kept <= n_total):
        raise ValueError(f"kept={kept!r} is out of range; allowed: 1 <= kept <= {n_total}")
    z = expected_normal_order_stats(n_total) if exact else blom_normal_order_stats(n_total)
    return float(np.mean(z[:kept]))


# --- The three estimates per variant ----------------------------------------------------------


def exact_bias(p: BiasParams) -> dict[str, float]:
    """The model's true bias of each target, by numerical integration (see module docstring)."""
    mean_w, _ = min_of_two_moments()
    half_gap = 0.5 * p.sigma * mean_abs_eta_difference(p.p_d)
    td3 = p.mu + p.sigma * mean_w
    n = p.total_atoms
    return {
        "Hybrid TD3": td3,
        "HyDATD3": td3 + half_gap,
        "HyDARC": td3 + (1.0 - 2.0 * p.darc_lambda) * half_gap,
        "HyTQC": p.mu + p.sigma * truncated_mean_coefficient(n, p.kept_tqc, exact=True),
        "HyACC": p.mu + p.sigma * truncated_mean_coefficient(n, p.kept_acc, exact=True),
    }


def eta_std_closed_form(p: BiasParams) -> float:
    """The paper's tau = sigma sqrt((1 - 1/pi) sum_k p_d(k)^2), the std of eta_j (exact)."""
    return p.sigma * math.sqrt((1.0 - 1.0 / math.pi) * math.fsum(x * x for x in p.p_d))


def closed_form_bias(p: BiasParams) -> dict[str, float]:
    """The paper's formulas (a)-(e): Lemma 1 on a Gaussian eta, Blom for the order statistics."""
    tau = eta_std_closed_form(p)
    td3 = p.mu - p.sigma / SQRT_PI
    n = p.total_atoms
    return {
        "Hybrid TD3": td3,
        "HyDATD3": td3 + tau / SQRT_PI,
        "HyDARC": td3 + (1.0 - 2.0 * p.darc_lambda) * tau / SQRT_PI,
        "HyTQC": p.mu + p.sigma * truncated_mean_coefficient(n, p.kept_tqc, exact=False),
        "HyACC": p.mu + p.sigma * truncated_mean_coefficient(n, p.kept_acc, exact=False),
    }


@dataclass(frozen=True)
class McEstimate:
    """A Monte Carlo mean and its standard error."""

    mean: float
    se: float


def _mc(samples: np.ndarray) -> McEstimate:
    return McEstimate(float(samples.mean()), float(samples.std(ddof=1) / math.sqrt(samples.size)))


def sample_eta_pairs(p: BiasParams, n_samples: int, rng: np.random.Generator) -> np.ndarray:
    """(n_samples, 2) draws of (eta_1, eta_2) - Q^pi: the marginalized clipped target per sample j.

    Errors are independent across the two continuous samples j, the discrete modes k and the
    two critics, as Assumption 1 states.
    """
    weights = np.asarray(p.p_d, dtype=float)
    errors = p.mu + p.sigma * rng.standard_normal((n_samples, 2, weights.size, 2))
    return errors.min(axis=-1) @ weights


def sample_truncated_means(
    n_total: int,
    kept: Sequence[int],
    n_samples: int,
    rng: np.random.Generator,
    mu: float = 0.0,
    sigma: float = 1.0,
) -> dict[int, McEstimate]:
    """Monte Carlo of the mean of the lowest `kept[i]` of `n_total` iid N(mu, sigma^2) atoms.

    All counts share the same draws (one sort per draw), so differences between them are paired.
    Sums are accumulated for standard normals (the mean is then mu + sigma * that), which keeps
    the chunked sum-of-squares variance free of cancellation when mu is large.
    """
    if n_samples < 2:
        _fail("n_samples", n_samples, "an integer >= 2")
    sums = {r: 0.0 for r in kept}
    squares = {r: 0.0 for r in kept}
    done = 0
    while done < n_samples:
        rows = min(MC_CHUNK, n_samples - done)
        csum = np.cumsum(np.sort(rng.standard_normal((rows, n_total)), axis=1), axis=1)
        for r in kept:
            means = csum[:, r - 1] / r
            sums[r] += float(means.sum())
            squares[r] += float(np.square(means).sum())
        done += rows
    out = {}
    for r in kept:
        mean = sums[r] / n_samples
        var = max(squares[r] / n_samples - mean * mean, 0.0) * n_samples / (n_samples - 1)
        out[r] = McEstimate(mu + sigma * mean, sigma * math.sqrt(var / n_samples))
    return out


def monte_carlo_bias(
    p: BiasParams, n_samples: int, rng: np.random.Generator
) -> dict[str, McEstimate]:
    """Simulate every target directly; eta pairs for the twin-critic ones, sorted atoms for TQC/ACC."""
    if n_samples < 2:
        _fail("n_samples", n_samples, "an integer >= 2")
    eta = sample_eta_pairs(p, n_samples, rng)
    low, high = eta.min(axis=1), eta.max(axis=1)
    atoms = sample_truncated_means(
        p.total_atoms, [p.kept_tqc, p.kept_acc], n_samples, rng, p.mu, p.sigma
    )
    return {
        "Hybrid TD3": _mc(eta[:, 0]),
        "HyDATD3": _mc(high),
        "HyDARC": _mc(p.darc_lambda * low + (1.0 - p.darc_lambda) * high),
        "HyTQC": atoms[p.kept_tqc],
        "HyACC": atoms[p.kept_acc],
    }


@dataclass(frozen=True)
class Row:
    """One printed/JSON row: a quantity computed three ways."""

    section: str
    variant: str
    params: dict[str, object]
    exact: float | None
    closed_form: float | None
    monte_carlo: float | None
    monte_carlo_se: float | None
    extra: dict[str, object] = field(default_factory=dict)

    def to_json(self) -> dict[str, object]:
        out = asdict(self)
        out.update(out.pop("extra"))
        return out


def _variant_params(p: BiasParams, variant: str) -> dict[str, object]:
    base: dict[str, object] = {"sigma": p.sigma, "mu": p.mu}
    if variant in ("Hybrid TD3", "HyDATD3", "HyDARC"):
        base["p_d"] = list(p.p_d)
    if variant == "HyDARC":
        base["lambda"] = p.darc_lambda
    if variant in ("HyTQC", "HyACC"):
        base.update(N=p.n_critics, M=p.n_atoms, k=p.k)
        base["kept"] = p.kept_tqc if variant == "HyTQC" else p.kept_acc
    if variant == "HyACC":
        base["beta"] = p.beta
    return base


def variant_rows(p: BiasParams, n_samples: int, rng: np.random.Generator) -> list[Row]:
    """The five variants at one parameter point."""
    exact, closed, mc = exact_bias(p), closed_form_bias(p), monte_carlo_bias(p, n_samples, rng)
    return [
        Row("variants", v, _variant_params(p, v), exact[v], closed[v], mc[v].mean, mc[v].se)
        for v in VARIANTS
    ]


def paper_table_rows(
    p: BiasParams, ks: Sequence[int], n_samples: int, rng: np.random.Generator
) -> list[Row]:
    """HyTQC and HyACC at each k (the paper's table uses k = 20..24, N = 5, M = 25, beta = 2)."""
    points = [replace(p, k=k) for k in ks]
    n = p.total_atoms
    kept = sorted({q.kept_tqc for q in points} | {q.kept_acc for q in points})
    mc = sample_truncated_means(n, kept, n_samples, rng, p.mu, p.sigma)
    paper_applies = (p.n_critics, p.n_atoms, p.beta) == (5, 25, 2)
    rows = []
    for q in points:
        for variant, count, col in (("HyTQC", q.kept_tqc, 0), ("HyACC", q.kept_acc, 1)):
            paper = PAPER_TABLE.get(q.k) if paper_applies else None
            rows.append(
                Row(
                    "paper_table",
                    variant,
                    _variant_params(q, variant),
                    p.mu + p.sigma * truncated_mean_coefficient(n, count, exact=True),
                    p.mu + p.sigma * truncated_mean_coefficient(n, count, exact=False),
                    mc[count].mean,
                    mc[count].se,
                    {"paper": None if paper is None else p.mu + p.sigma * paper[col]},
                )
            )
    return rows


# --- Greedy TD3 target: the discrete action chosen by the noisy target critics -----------------

GREEDY_RULES = ("marginalized", "policy_argmax", "argmax_min_critic", "argmax_critic1")


def greedy_exact(p: BiasParams, q_true: Sequence[float], rule: str) -> tuple[float, float]:
    """(E[y - Q(a*)], E[y] - max_k Q(k)) for the TD3 target y = min_i Q'_i(a*) under `rule`.

    Rules: ``marginalized`` is Hybrid TD3's sum_k p_d(k) min_i Q'_i(k) (reference sum_k p_d Q);
    ``policy_argmax`` picks a* = argmax_k p_d(k), independent of the noise (the paper's standard
    TD3 target); ``argmax_min_critic`` picks a* = argmax_k min_i Q'_i(k), so y = max_k min_i Q'_i;
    ``argmax_critic1`` picks a* = argmax_k Q'_1(k) and evaluates it with min_i Q'_i(a*).
    Integrals run over the selecting variable; d_kj = (Q(k) - Q(j)) / sigma.
    """
    q = np.asarray(q_true, dtype=float)
    mean_w, _ = min_of_two_moments()
    if rule == "marginalized":
        value = p.mu + p.sigma * mean_w
        return value, value + float(np.dot(p.p_d, q)) - float(q.max())
    if rule == "policy_argmax":
        value = p.mu + p.sigma * mean_w
        return value, value + float(q[int(np.argmax(p.p_d))]) - float(q.max())
    if rule not in GREEDY_RULES:
        _fail("rule", rule, f"one of {GREEDY_RULES}")
    prob, excess = [], []  # P(a* = k) and E[(y - Q(a*) - mu) / sigma; a* = k]
    for k in range(q.size):
        gaps = (q[k] - np.delete(q, k)) / p.sigma
        if rule == "argmax_min_critic":

            def weight(w: float, gaps: np.ndarray = gaps) -> float:
                return _min_of_two_pdf(w) * float(np.prod([_min_of_two_cdf(w + g) for g in gaps]))

            def value_given(w: float) -> float:
                return w

        else:

            def weight(w: float, gaps: np.ndarray = gaps) -> float:
                return float(stats.norm.pdf(w) * np.prod(stats.norm.cdf(w + gaps)))

            def value_given(w: float) -> float:
                # E[min(w, V)] for V ~ N(0, 1): the second critic's independent error.
                return w * stats.norm.sf(w) - stats.norm.pdf(w)

        prob.append(integrate.quad(weight, -12.0, 12.0, limit=200, epsabs=1e-13)[0])
        excess.append(
            integrate.quad(
                lambda w, f=weight, g=value_given: g(w) * f(w), -12.0, 12.0, limit=200, epsabs=1e-13
            )[0]
        )
    vs_selected = p.mu + p.sigma * float(np.sum(excess))
    expected_q_selected = float(np.dot(prob, q))
    return vs_selected, vs_selected + expected_q_selected - float(q.max())


def greedy_monte_carlo(
    p: BiasParams, q_true: Sequence[float], rule: str, n_samples: int, rng: np.random.Generator
) -> tuple[McEstimate, McEstimate]:
    """Simulate the TD3 target under `rule` (see `greedy_exact`); returns both references."""
    q = np.asarray(q_true, dtype=float)
    weights = np.asarray(p.p_d, dtype=float)
    estimates = q[:, None] + p.mu + p.sigma * rng.standard_normal((n_samples, q.size, 2))
    clipped = estimates.min(axis=-1)  # min_i Q'_i(k), shape (n, K)
    if rule == "marginalized":
        y = clipped @ weights
        reference = np.full(n_samples, float(np.dot(weights, q)))
    else:
        if rule == "policy_argmax":
            chosen = np.full(n_samples, int(np.argmax(weights)))
        elif rule == "argmax_min_critic":
            chosen = clipped.argmax(axis=1)
        elif rule == "argmax_critic1":
            chosen = estimates[..., 0].argmax(axis=1)
        else:
            _fail("rule", rule, f"one of {GREEDY_RULES}")
        y = np.take_along_axis(clipped, chosen[:, None], axis=1)[:, 0]
        reference = q[chosen]
    return _mc(y - reference), _mc(y - q.max())


def greedy_rows(
    p: BiasParams, q_true: Sequence[float], n_samples: int, rng: np.random.Generator
) -> list[Row]:
    """Bias of the marginalized Hybrid TD3 target beside the greedy TD3 targets."""
    closed_td3 = p.mu - p.sigma / SQRT_PI
    rows = []
    for rule in GREEDY_RULES:
        exact, exact_best = greedy_exact(p, q_true, rule)
        mc, mc_best = greedy_monte_carlo(p, q_true, rule, n_samples, rng)
        closed = closed_td3 if rule in ("marginalized", "policy_argmax") else None
        params = {"sigma": p.sigma, "mu": p.mu, "p_d": list(p.p_d), "q_true": list(q_true)}
        extra = {
            "reference": "sum_k p_d(k) Q(k)"
            if rule == "marginalized"
            else "Q(a*) of the chosen mode",
            "exact_vs_best_mode": exact_best,
            "monte_carlo_vs_best_mode": mc_best.mean,
            "monte_carlo_vs_best_mode_se": mc_best.se,
        }
        rows.append(Row("greedy", rule, params, exact, closed, mc.mean, mc.se, extra))
    return rows


# --- Where the claimed ordering holds ----------------------------------------------------------

# The theorem's chain, piece by piece (left, right): each piece claims delta_left < delta_right.
# ACC <= TQC is the paper's "approx": removing beta more top atoms can only lower the mean.
# Hybrid TD3 < HyDARC is the paper's part (c), implied by the chain.
ORDERING_PIECES = (
    ("Hybrid TD3", "HyACC"),
    ("HyACC", "HyTQC"),
    ("HyTQC", "HyDARC"),
    ("HyDARC", "HyDATD3"),
    ("Hybrid TD3", "HyDARC"),
)
CHAIN_PIECES = ORDERING_PIECES[:4]


def _piece_name(left: str, right: str) -> str:
    return f"{left} {'<=' if (left, right) == ('HyACC', 'HyTQC') else '<'} {right}"


def _piece_holds(left: str, right: str, margin: float) -> bool:
    return margin >= 0 if (left, right) == ("HyACC", "HyTQC") else margin > 0


def ordering_rows(
    p: BiasParams,
    lambdas: Sequence[float],
    ks: Sequence[int],
    n_samples: int,
    rng: np.random.Generator,
) -> list[Row]:
    """One row per (lambda, k): the margin of the full chain and of each piece, three ways.

    A margin is delta_right - delta_left, so > 0 means the claimed inequality holds; the chain's
    margin is the smallest margin of its four pieces. Monte Carlo reuses one set of eta pairs
    and one set of sorted atoms for the whole grid; a margin's se treats its sides as independent
    (conservative where both sides come from the same draws).
    """
    eta = sample_eta_pairs(p, n_samples, rng)
    low, high = eta.min(axis=1), eta.max(axis=1)
    kept = sorted({c for k in ks for c in (k * p.n_critics, k * p.n_critics - p.beta)})
    atoms = sample_truncated_means(p.total_atoms, kept, n_samples, rng, p.mu, p.sigma)
    rows = []
    for lam in lambdas:
        for k in ks:
            q = replace(p, darc_lambda=lam, k=k)
            exact, closed = exact_bias(q), closed_form_bias(q)
            mc = {
                "Hybrid TD3": _mc(eta[:, 0]),
                "HyDATD3": _mc(high),
                "HyDARC": _mc(lam * low + (1.0 - lam) * high),
                "HyTQC": atoms[q.kept_tqc],
                "HyACC": atoms[q.kept_acc],
            }
            extra: dict[str, object] = {}
            for how, values in (("exact", exact), ("closed_form", closed)):
                margins = {_piece_name(a, b): values[b] - values[a] for a, b in ORDERING_PIECES}
                extra[f"margins_{how}"] = margins
                extra[f"holds_{how}"] = {
                    _piece_name(a, b): _piece_holds(a, b, margins[_piece_name(a, b)])
                    for a, b in ORDERING_PIECES
                }
            extra["margins_monte_carlo"] = {
                _piece_name(a, b): [mc[b].mean - mc[a].mean, math.hypot(mc[a].se, mc[b].se)]
                for a, b in ORDERING_PIECES
            }
            chain = [_piece_name(a, b) for a, b in CHAIN_PIECES]
            for how in ("exact", "closed_form"):
                extra[f"chain_holds_{how}"] = all(extra[f"holds_{how}"][c] for c in chain)
            binding = min(chain, key=lambda c: extra["margins_monte_carlo"][c][0])
            params = {"p_d": list(p.p_d), "lambda": lam, "N": p.n_critics, "M": p.n_atoms}
            rows.append(
                Row(
                    "ordering",
                    CLAIMED_ORDER,
                    {**params, "k": k, "beta": p.beta},
                    min(extra["margins_exact"][c] for c in chain),
                    min(extra["margins_closed_form"][c] for c in chain),
                    *extra["margins_monte_carlo"][binding],
                    extra,
                )
            )
    return rows


def td3_acc_sigma_ratio(p: BiasParams) -> float:
    """Largest sigma_atom / sigma_critic for which Hybrid TD3 < HyACC still holds.

    The paper gives TQC atoms the same sigma as the twin critics; the ordering against TD3 is a
    statement about that scaling: mu + sigma_atom c_ACC(k) > mu - sigma / sqrt(pi) iff
    sigma_atom / sigma < (1 / sqrt(pi)) / |c_ACC(k)| when c_ACC(k) < 0.
    """
    c = truncated_mean_coefficient(p.total_atoms, p.kept_acc, exact=True)
    return math.inf if c >= 0 else (1.0 / SQRT_PI) / -c


# --- CLI -------------------------------------------------------------------------------------


@dataclass
class Args:
    """Bias of the hybrid Bellman targets three ways: exact, the paper's closed form, Monte Carlo."""

    sigma: float = 1.0
    """Std of every target-critic error / TQC atom."""
    mu: float = 0.0
    """Mean of every error."""
    p_d: tuple[float, ...] = (0.5, 0.5)
    """Target discrete policy p_d(k | s'), summing to 1."""
    darc_lambda: float = 0.25
    """HyDARC weight on min(S1, S2) in [0, 1] for the variant table."""
    n_critics: int = 5
    """N: TQC/ACC critics."""
    n_atoms: int = 25
    """M: atoms per TQC/ACC critic."""
    k: int = 23
    """Atoms kept per critic by HyTQC in the variant table (kN in all), 1 <= k <= M."""
    beta: int = 2
    """Extra atoms dropped by HyACC."""
    table_k: tuple[int, ...] = (20, 21, 22, 23, 24)
    """k values of the TQC/ACC table (the paper's)."""
    q_true: tuple[float, ...] | None = None
    """True Q per discrete mode for the greedy comparison (default: all equal, 0)."""
    lambda_grid: tuple[float, ...] = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
    """lambda values of the ordering scan."""
    k_grid: tuple[int, ...] | None = None
    """k values of the ordering scan (default: every k with kN - beta >= 1, up to M)."""
    mc_samples: int = 200_000
    """Monte Carlo draws per estimate."""
    seed: int = 0
    """Seed of the numpy Generator."""
    json: bool = False
    """Print the rows as JSON instead of tables."""

    def params(self) -> BiasParams:
        return BiasParams(
            sigma=self.sigma,
            mu=self.mu,
            p_d=tuple(self.p_d),
            darc_lambda=self.darc_lambda,
            n_critics=self.n_critics,
            n_atoms=self.n_atoms,
            k=self.k,
            beta=self.beta,
        )

    def ordering_ks(self) -> tuple[int, ...]:
        if self.k_grid is not None:
            return tuple(self.k_grid)
        return tuple(k for k in range(1, self.n_atoms + 1) if k * self.n_critics > self.beta)


def compute_rows(args: Args) -> list[Row]:
    """Everything the CLI prints, as rows; every parameter is validated before any work."""
    p = args.params()
    q_true = tuple(args.q_true) if args.q_true is not None else (0.0,) * len(p.p_d)
    if len(q_true) != len(p.p_d) or not all(math.isfinite(x) for x in q_true):
        _fail("q_true", q_true, f"{len(p.p_d)} finite values, one per discrete mode")
    if args.mc_samples < 2:
        _fail("mc_samples", args.mc_samples, "an integer >= 2")
    for lam in args.lambda_grid:
        replace(p, darc_lambda=lam)
    for k in (*args.ordering_ks(), *args.table_k):
        replace(p, k=k)
    rng = np.random.default_rng(args.seed)
    return [
        *variant_rows(p, args.mc_samples, rng),
        *paper_table_rows(p, args.table_k, args.mc_samples, rng),
        *greedy_rows(p, q_true, args.mc_samples, rng),
        *ordering_rows(p, args.lambda_grid, args.ordering_ks(), args.mc_samples, rng),
    ]


def _fmt(x: object, width: int = 9) -> str:
    return f"{'-':>{width}}" if x is None else f"{x:>{width}.4f}"


def _mc_fmt(mean: float | None, se: float | None) -> str:
    return f"{'-':>18}" if mean is None else f"{mean:>9.4f} +- {se:.4f}"


def _k_ranges(ks: Sequence[int]) -> str:
    """'17-20, 23' style list of k values."""
    parts: list[str] = []
    for k in sorted(ks):
        if parts and k == int(parts[-1].split("-")[-1]) + 1:
            parts[-1] = f"{parts[-1].split('-')[0]}-{k}"
        else:
            parts.append(str(k))
    return ", ".join(parts) or "none"


def render_text(args: Args, rows: list[Row]) -> str:
    """The tables the CLI prints."""
    p = args.params()
    by_section: dict[str, list[Row]] = {}
    for r in rows:
        by_section.setdefault(r.section, []).append(r)
    out = [
        f"Bias of the Bellman target (sigma={p.sigma}, mu={p.mu}, p_d={p.p_d}, "
        f"lambda={p.darc_lambda}, N={p.n_critics}, M={p.n_atoms}, k={p.k} -> kN={p.kept_tqc} "
        f"of NM={p.total_atoms}, beta={p.beta}; MC {args.mc_samples} draws, seed {args.seed})",
        f"{'variant':<12} {'exact':>9} {'closed':>9} {'monte carlo +- se':>18}",
    ]
    for r in by_section["variants"]:
        out.append(
            f"{r.variant:<12} {_fmt(r.exact)} {_fmt(r.closed_form)} "
            f"{_mc_fmt(r.monte_carlo, r.monte_carlo_se)}"
        )

    out += [
        "",
        f"HyTQC / HyACC table: exact order statistics, Blom approximation, Monte Carlo, and the "
        f"paper's Table 'Bias coefficients' (N={p.n_critics}, M={p.n_atoms}, beta={p.beta})",
        f"{'k':>3} {'kN':>4} | {'TQC exact':>9} {'TQC Blom':>9} {'TQC MC +- se':>18} "
        f"{'paper':>8} | {'ACC exact':>9} {'ACC Blom':>9} {'ACC MC +- se':>18} {'paper':>8}",
    ]
    table = by_section["paper_table"]
    for tqc, acc in zip(table[::2], table[1::2], strict=True):
        cells = [
            f"{_fmt(r.exact)} {_fmt(r.closed_form)} {_mc_fmt(r.monte_carlo, r.monte_carlo_se)} "
            f"{_fmt(r.extra['paper'], 8)}"
            for r in (tqc, acc)
        ]
        out.append(f"{tqc.params['k']:>3} {tqc.params['kept']:>4} | {cells[0]} | {cells[1]}")

    greedy = by_section["greedy"]
    out += [
        "",
        f"TD3 target, marginalized vs greedy discrete action (q_true={greedy[0].params['q_true']}):"
        " bias = E[y - Q(chosen mode)] (marginalized: E[y] - sum_k p_d Q), and E[y] - max_k Q",
        f"{'rule':<18} {'exact':>9} {'closed':>9} {'monte carlo +- se':>18} | "
        f"{'vs best exact':>13} {'vs best MC +- se':>18}",
    ]
    for r in greedy:
        out.append(
            f"{r.variant:<18} {_fmt(r.exact)} {_fmt(r.closed_form)} "
            f"{_mc_fmt(r.monte_carlo, r.monte_carlo_se)} | {_fmt(r.extra['exact_vs_best_mode'], 13)} "
            f"{_mc_fmt(r.extra['monte_carlo_vs_best_mode'], r.extra['monte_carlo_vs_best_mode_se'])}"
        )

    order = by_section["ordering"]
    first_lambda = [r for r in order if r.params["lambda"] == args.lambda_grid[0]]
    first_k = [r for r in order if r.params["k"] == first_lambda[0].params["k"]]

    def ks_where(rs: list[Row], piece: str, how: str = "exact") -> str:
        return _k_ranges([int(r.params["k"]) for r in rs if r.extra[f"holds_{how}"][piece]])

    def lambdas_where(piece: str) -> list[float]:
        return [float(r.params["lambda"]) for r in first_k if r.extra["holds_exact"][piece]]

    acc_gap = ", ".join(
        f"k={r.params['k']}: {r.extra['margins_exact']['HyACC <= HyTQC']:.4f}"
        for r in first_lambda
        if r.params["k"] in args.table_k
    )
    out += [
        "",
        f"Ordering claimed by the paper: {CLAIMED_ORDER} (p_d={p.p_d}, N={p.n_critics}, "
        f"M={p.n_atoms}, beta={p.beta}); k scanned: {_k_ranges(args.ordering_ks())}",
        f"  Hybrid TD3 < HyACC   holds for k in {ks_where(first_lambda, 'Hybrid TD3 < HyACC')} "
        f"(exact), {ks_where(first_lambda, 'Hybrid TD3 < HyACC', 'closed_form')} (Blom); "
        "for every lambda and p_d",
        f"  HyACC <= HyTQC       holds for k in {ks_where(first_lambda, 'HyACC <= HyTQC')}; "
        f"gap TQC - ACC: {acc_gap}",
        f"  Hybrid TD3 < HyDARC  holds for lambda in {lambdas_where('Hybrid TD3 < HyDARC')} "
        "(exact); the paper's part (c) says lambda < 0.5",
        f"  HyDARC < HyDATD3     holds for lambda in {lambdas_where('HyDARC < HyDATD3')} (exact)",
        f"  {'lambda':>6} {'DARC exact':>10} {'DARC closed':>11} | "
        f"{'k: HyTQC < HyDARC':<18} {'k: chain (exact)':<17} {'k: chain (closed)':<17}",
    ]
    for lam in args.lambda_grid:
        at_lam = [r for r in order if r.params["lambda"] == lam]
        q = replace(p, darc_lambda=lam)
        chain_exact = [int(r.params["k"]) for r in at_lam if r.extra["chain_holds_exact"]]
        chain_closed = [int(r.params["k"]) for r in at_lam if r.extra["chain_holds_closed_form"]]
        out.append(
            f"  {lam:>6.2f} {exact_bias(q)['HyDARC']:>10.4f} {closed_form_bias(q)['HyDARC']:>11.4f} | "
            f"{ks_where(at_lam, 'HyTQC < HyDARC'):<18} {_k_ranges(chain_exact):<17} "
            f"{_k_ranges(chain_closed):<17}"
        )
    ratios = ", ".join(f"k={k}: {td3_acc_sigma_ratio(replace(p, k=k)):.3f}" for k in args.table_k)
    out.append(
        "  Hybrid TD3 < HyACC takes the TQC atoms' sigma equal to the critics' sigma; it holds "
        f"only while sigma_atom / sigma_critic < {ratios}"
    )
    return "\n".join(line.rstrip() for line in out)


def main(args: Args) -> None:
    rows = compute_rows(args)
    if args.json:
        print(json.dumps([r.to_json() for r in rows], indent=1))
    else:
        print(render_text(args, rows))


if __name__ == "__main__":
    main(tyro.cli(Args))
