"""Every hybrid-action algorithm beside Hybrid TD3 at equal env steps, several seeds.

    python benchmarks/compare_algorithms.py --env-id HybridToySequence-v0 --seeds 1 2 \
        --total-env-steps 20000 --out runs/compare_toy_sequence
    python benchmarks/compare_algorithms.py --env-id HybridReach-v1 --robot uf850 --seeds 1 2 \
        --total-env-steps 30000 --eval-interval 5000 --out runs/compare_reach
    python benchmarks/compare_algorithms.py --env-id HybridPick-v1 --robot uf850 --seeds 1 2 \
        --total-env-steps 500000 --num-envs 64 --device cuda --jobs 1 --out runs/compare_pick

Each (algorithm, seed) is one ordinary training run folder under ``--out``
(``{algorithm}/seed{N}``): rerunning the same command resumes unfinished runs and skips
finished ones. A finished run's last checkpoint is evaluated over ``--final-episodes``
deterministic episodes. Written into ``--out``: ``curves.png`` (evaluation success, return and
the mode-exploration statistic, discrete entropy or epsilon, over env steps, mean over seeds),
``final_returns.png`` (the paper's boxplot of final episode returns, pooled over seeds and
evaluation episodes), the paper's two comparison figures where their algorithms ran
(``paper_baselines.png``: HyTD3 beside HySAC, HyPPO and HyDDPG; ``paper_bias.png``: the
estimation bias of Hybrid TD3 and its bias-mitigation variants), ``final.csv`` and
``summary.json``; the tables are printed as markdown. Each finished run's final numbers are
written to ``result.json`` in its folder as soon as it finishes, so a cut sweep keeps them and
``--report-only`` rebuilds the tables and figures from whatever finished. ``--export DIR`` copies
the finished runs' results and curves (not their checkpoints) into DIR, so a sweep too long for
one machine or session is run in parts and reported together with ``--report-only --out DIR``.

The bias table sets the final estimation bias of Hybrid TD3 and its variants (mean over seeds
of the evaluation's Q minus the discounted return) beside the bias coefficient that
``hybrid_agents.analysis.theory`` predicts for the same settings (DARC's weight on the min,
the quantile critics, atoms and drops of the run), and names the pairs whose order differs.
"""

from __future__ import annotations

import csv
import io
import json
import multiprocessing as mp
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hybrid_agents.algorithms import ALGORITHMS
from hybrid_agents.algorithms.common import AlgorithmConfig
from hybrid_agents.training.checkpoint import atomic_write_text
from hybrid_agents.training.config import Preset, TrainConfig
from hybrid_agents.training.logger import CSV_NAME, read_metrics
from hybrid_agents.training.presets import benchmark_cli, task_defaults
from hybrid_agents.training.validation import validate_train_config

EXPLORATION_METRICS = ("losses/discrete_entropy", "losses/epsilon")
"""What each algorithm logs about its exploration over modes (the first one found is drawn)."""
DRAWN_METRICS = (*EXPLORATION_METRICS, "time/env_steps_per_s")
"""Training metrics an exported run keeps beside its evaluations (eval/...)."""
RESULT_NAME = "result.json"
"""A finished run's final numbers, in its run folder."""
PAPER_BASELINES = ("td3_greedy", "hysac", "hyppo", "ddpg")
"""The paper's baseline figure: HyTD3 beside HySAC, HyPPO and HyDDPG."""
BIAS_VARIANTS = {
    "hybrid_td3": "Hybrid TD3",
    "hydatd3": "HyDATD3",
    "hydarc": "HyDARC",
    "hytqc": "HyTQC",
    "hyacc": "HyACC",
}
"""The paper's estimation-bias figure: algorithm -> its name in ``hybrid_agents.analysis.theory``."""


@dataclass
class Args:
    env_id: str = "HybridToySequence-v0"
    robot: str | None = None
    """Robot uid for the robot tasks (None: not passed)."""
    preset: Preset = "task"
    """The trainer's --preset: task (the task's defaults) or none (the class defaults)."""
    algorithms: tuple[str, ...] = tuple(ALGORITHMS)
    seeds: tuple[int, ...] = (1, 2)
    total_env_steps: int = 20_000
    learning_starts: int = 1_000
    eval_interval: int = 2_000
    eval_episodes: int = 20
    final_episodes: int = 100
    """Deterministic episodes of the final evaluation (the paper reports 100 trials)."""
    hidden_sizes: tuple[int, ...] = (256, 256)
    jobs: int = 2
    """Runs trained in parallel (processes, one torch thread each)."""
    num_envs: int = 1
    """Parallel envs of each run (on a GPU, ManiSkill's batched physx_cuda envs)."""
    device: str = "auto"
    """Torch device of each run: auto (cuda if available), cpu, cuda, cuda:1, ..."""
    out: Path = Path("runs/compare_algorithms")
    report_only: bool = False
    """Train nothing: build the tables and figures from the finished runs (a finished run
    without a result.json gets its final evaluation first); unfinished runs are left out."""
    export: Path | None = None
    """Also copy each finished run's result.json, config.json and the metrics.csv rows that
    the report draws into this folder ({algorithm}/seed{N}), beside what it already holds, so
    a sweep split over machines or sessions is reported in one place by ``--report-only
    --out`` there; checkpoints and buffers stay behind."""
    save_buffer: bool = True
    """Off-policy runs keep their replay buffer in ``last.pt``, so a run cut with its sweep
    resumes as if it had not stopped (without it a resumed run refills an empty buffer)."""
    algo: AlgorithmConfig = field(default_factory=AlgorithmConfig)
    """Shared hyperparameters (each algorithm reads the ones it uses)."""


def train_config(args: Args, algorithm: str, seed: int) -> TrainConfig:
    """The task's defaults (hybrid_agents/training/presets.py) with this sweep's settings."""
    algo = AlgorithmConfig(**{**vars(args.algo), "hidden_sizes": tuple(args.hidden_sizes)})
    return task_defaults(
        args.env_id, args.preset, robot=args.robot, algorithm=algorithm, seed=seed,
        total_env_steps=args.total_env_steps, learning_starts=args.learning_starts,
        run_dir=str(args.out / algorithm / f"seed{seed}"), eval_interval=args.eval_interval,
        eval_episodes=args.eval_episodes, checkpoint_interval=args.eval_interval,
        progress_bar=False, torch_threads=1, algo=algo, num_envs=args.num_envs, device=args.device,
        object_split="train" if args.robot else None,
        save_buffer=args.save_buffer and not getattr(ALGORITHMS[algorithm], "on_policy", False),
    )  # fmt: skip


def run_one(args: Args, algorithm: str, seed: int) -> dict:
    import torch

    from hybrid_agents.evaluate import EvaluateConfig, run_evaluation
    from hybrid_agents.training.off_policy import train

    torch.set_num_threads(1)
    config = train_config(args, algorithm, seed)
    cached = read_result(args, algorithm, seed)
    if cached is not None:
        print(f"{algorithm} seed {seed}: finished before ({RESULT_NAME})")
        return cached
    # A run trained before this call (by an earlier, cut sweep) has no wall time here.
    wall = None
    if trained_steps(args, algorithm, seed) < args.total_env_steps:
        started = time.time()
        train(config)
        wall = time.time() - started
    report = run_evaluation(
        EvaluateConfig(
            checkpoint=str(Path(config.run_dir) / "checkpoints" / "last.pt"),
            num_trials=args.final_episodes,
        )
    )
    result = {
        "algorithm": algorithm,
        "seed": seed,
        "env_steps": trained_steps(args, algorithm, seed),
        "train_wall_s": wall,
        "success_rate": report["success_rate"],
        "mean_return": report["mean_return"],
        "returns": [e["return"] for e in report["episodes"]],
        "estimation_bias": report["bias"].get("estimation_bias"),
        "final_episodes": args.final_episodes,
        "env_steps_per_s": _training_speed(Path(config.run_dir), args.learning_starts),
    }
    atomic_write_text(Path(config.run_dir) / RESULT_NAME, json.dumps(result) + "\n")
    success = "-" if result["success_rate"] is None else f"{result['success_rate']:.0%}"
    print(f"{algorithm} seed {seed}: success {success}, return {result['mean_return']:.2f}")
    return result


def read_result(args: Args, algorithm: str, seed: int) -> dict | None:
    """The run's result.json if it finished these settings (env steps, final episodes)."""
    path = args.out / algorithm / f"seed{seed}" / RESULT_NAME
    if not path.exists():
        return None
    result = json.loads(path.read_text())
    if (result["env_steps"], result.get("final_episodes")) != (
        args.total_env_steps,
        args.final_episodes,
    ):
        return None
    return result


def is_finished(args: Args, algorithm: str, seed: int) -> bool:
    """Trained to the sweep's budget here, or finished with these settings where it came from."""
    return (
        read_result(args, algorithm, seed) is not None
        or trained_steps(args, algorithm, seed) >= args.total_env_steps
    )


def export_run(args: Args, algorithm: str, seed: int, dest: Path) -> None:
    """A finished run's result and the curves the report draws, without its checkpoints."""
    source, target = (root / algorithm / f"seed{seed}" for root in (args.out, dest))
    if source.resolve() == target.resolve():
        return
    target.mkdir(parents=True, exist_ok=True)
    for name in (RESULT_NAME, "config.json"):
        if (source / name).exists():
            atomic_write_text(target / name, (source / name).read_text())
    with open(source / CSV_NAME, newline="") as f:
        rows = list(csv.reader(f))
    drawn = [row for row in rows[1:] if row[1].startswith("eval/") or row[1] in DRAWN_METRICS]
    text = io.StringIO()
    csv.writer(text, lineterminator="\n").writerows([rows[0], *drawn])
    atomic_write_text(target / CSV_NAME, text.getvalue())


def trained_steps(args: Args, algorithm: str, seed: int) -> int:
    """Env steps in the run's last checkpoint (0 if it has none)."""
    from hybrid_agents.training.checkpoint import load_checkpoint

    path = args.out / algorithm / f"seed{seed}" / "checkpoints" / "last.pt"
    return load_checkpoint(path)["counters"]["env_steps"] if path.exists() else 0


def _training_speed(run_dir: Path, learning_starts: int) -> float | None:
    """Mean logged env steps/s after the warm-up (a resumed run's pieces included)."""
    series = read_metrics(run_dir / CSV_NAME).get("time/env_steps_per_s")
    if series is None:
        return None
    steps, values = series
    learning = [v for st, v in zip(steps, values, strict=True) if st > learning_starts] or values
    return float(np.mean(learning))


def _curves(args: Args, algorithm: str, metric: str) -> tuple[np.ndarray, np.ndarray] | None:
    """[steps] and [seeds, steps] of a metric at the steps every seed that logged it logged."""
    curves = []
    runs = [args.out / algorithm / f"seed{seed}" for seed in args.seeds]
    finished = [run for run in runs if (run / RESULT_NAME).exists()]
    for run in finished or runs:  # an unfinished seed would cut the curve at its last step
        path = run / CSV_NAME
        if path.exists() and metric in (series := read_metrics(path)):
            curves.append(dict(zip(*series[metric], strict=True)))
    if not curves:
        return None
    steps = sorted(set.intersection(*(set(c) for c in curves)))
    return np.array(steps), np.array([[c[s] for s in steps] for c in curves])


def _draw(ax, args: Args, algorithm: str, metric: str, color, label: str | None = None) -> bool:
    """Mean over seeds, with the seeds' range shaded; False when nothing was logged."""
    found = _curves(args, algorithm, metric)
    if found is None:
        return False
    steps, values = found
    measured = ~np.isnan(values).all(axis=0)  # e.g. a bias that an evaluation could not measure
    if not measured.any():
        return False
    steps, values = steps[measured], values[:, measured]
    ax.plot(steps, np.nanmean(values, axis=0), color=color, label=label or algorithm)
    if len(values) > 1:
        low, high = np.nanmin(values, axis=0), np.nanmax(values, axis=0)
        ax.fill_between(steps, low, high, color=color, alpha=0.15)
    return True


def _figure(args: Args, algorithms, panels, path: Path, title: str) -> None:
    """One row of panels (metric, title), a line per algorithm."""
    import matplotlib.pyplot as plt

    # one colour per algorithm in every panel, whichever of them a panel can draw
    palette = plt.get_cmap("tab10" if len(args.algorithms) <= 10 else "tab20")
    colors = {a: palette(i % palette.N) for i, a in enumerate(args.algorithms)}
    fig, axes = plt.subplots(1, len(panels), figsize=(5.3 * len(panels), 4.5), squeeze=False)
    for ax, (metric, name) in zip(axes[0], panels, strict=True):
        for algorithm in algorithms:
            color = colors[algorithm]
            if metric == "exploration":
                for m in EXPLORATION_METRICS:
                    if _draw(ax, args, algorithm, m, color, f"{algorithm} ({m.split('/')[-1]})"):
                        break
            else:
                _draw(ax, args, algorithm, metric, color)
        ax.set(xlabel="env steps", title=f"{name}, mean of {len(args.seeds)} seeds")
        if metric == "eval/success_rate":
            ax.set_ylim(-0.02, 1.02)
        if metric == "eval/estimation_bias":
            ax.axhline(0, color="grey", lw=0.8)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot(args: Args, results: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    title = f"{args.env_id}: {args.total_env_steps} env steps"
    panels = [
        ("eval/success_rate", "evaluation success"),
        ("eval/return", "evaluation return"),
        ("eval/estimation_bias", "estimation bias (Q - return)"),
        ("exploration", "mode exploration"),
    ]
    _figure(args, args.algorithms, panels, args.out / "curves.png", title)
    baselines = [a for a in PAPER_BASELINES if a in args.algorithms]
    if baselines:
        _figure(args, baselines, panels[:2], args.out / "paper_baselines.png",
                f"{title}: HyTD3 and the hybrid baselines")  # fmt: skip
    variants = [a for a in BIAS_VARIANTS if a in args.algorithms]
    if variants:
        _figure(args, variants, [panels[2], panels[1]], args.out / "paper_bias.png",
                f"{title}: Hybrid TD3 and its bias-mitigation variants")  # fmt: skip

    fig, ax = plt.subplots(figsize=(max(6, 0.8 * len(args.algorithms)), 4.5))
    names = [a for a in args.algorithms if any(r["algorithm"] == a for r in results)]
    pooled = [[x for r in results if r["algorithm"] == a for x in r["returns"]] for a in names]
    ax.boxplot(pooled, showfliers=True)
    ax.set_xticks(range(1, len(names) + 1), names, rotation=30)
    ax.set(ylabel="final episode return",
           title=f"{args.env_id}: {args.final_episodes} episodes x {len(args.seeds)} seeds")  # fmt: skip
    fig.tight_layout()
    fig.savefig(args.out / "final_returns.png", dpi=100)
    plt.close(fig)


def _mean(values: list) -> float | None:
    values = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.mean(values)) if values else None


def table(args: Args, results: list[dict]) -> list[dict]:
    rows = []
    for algorithm in args.algorithms:
        runs = [r for r in results if r["algorithm"] == algorithm]
        if not runs:
            continue
        rates = [r["success_rate"] for r in runs if r["success_rate"] is not None]
        rows.append({
            "algorithm": algorithm,
            "seeds": len(runs),
            "success_mean": _mean(rates),
            "success_per_seed": " / ".join(f"{x:.2f}" for x in rates),
            "return_mean": _mean([r["mean_return"] for r in runs]),
            "estimation_bias_mean": _mean([r["estimation_bias"] for r in runs]),
            "env_steps_per_s": _mean([r.get("env_steps_per_s") for r in runs]),
        })  # fmt: skip
    return rows


def theory_bias(algo: AlgorithmConfig) -> dict[str, float]:
    """The model's exact bias coefficient (sigma = 1, mu = 0, binary mode at p_d = 1/2) of
    each variant, at this run's settings."""
    from hybrid_agents.analysis.theory import BiasParams, exact_bias

    params = BiasParams(
        darc_lambda=algo.darc_nu,
        n_critics=algo.num_quantile_critics,
        n_atoms=algo.num_quantiles,
        k=algo.num_quantiles - algo.dropped_atoms_per_critic,
        beta=round(algo.acc_beta),
    )
    exact = exact_bias(params)
    return {algorithm: exact[name] for algorithm, name in BIAS_VARIANTS.items()}


def bias_ordering(rows: list[dict], theory: dict[str, float]) -> dict:
    """Measured and predicted order of the variants (most negative first), and the pairs
    whose order differs."""
    measured = {
        r["algorithm"]: r["estimation_bias_mean"]
        for r in rows
        if r["algorithm"] in theory and r["estimation_bias_mean"] is not None
    }
    names = sorted(measured, key=measured.get)
    predicted = sorted(measured, key=theory.get)
    disagree = [
        (a, b)
        for i, a in enumerate(predicted)
        for b in predicted[i + 1 :]
        if measured[a] > measured[b]
    ]
    return {"measured": names, "predicted": predicted, "disagree": disagree,
            "measured_bias": measured, "theory_bias": {a: theory[a] for a in measured}}  # fmt: skip


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def report(args: Args, results: list[dict]) -> None:
    plot(args, results)
    rows = table(args, results)
    with open(args.out / "final.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(
        f"\n{args.env_id}, {args.total_env_steps} env steps, {args.final_episodes} final episodes"
    )
    print(
        "| algorithm | seeds | success (mean) | per seed | return (mean) | estimation bias | env steps/s |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['algorithm']} | {r['seeds']} | {_fmt(r['success_mean'], '.2f')} | "
              f"{r['success_per_seed']} | {_fmt(r['return_mean'], '.2f')} | "
              f"{_fmt(r['estimation_bias_mean'], '+.3f')} | {_fmt(r['env_steps_per_s'], '.0f')} |")  # fmt: skip
    summary = {"args": {k: str(v) for k, v in vars(args).items()}, "runs": results, "table": rows}
    ordering = bias_ordering(rows, theory_bias(args.algo))
    if len(ordering["measured"]) >= 2:
        print("\n| variant | measured bias | theory (sigma = 1) |\n|---|---|---|")
        for a in ordering["predicted"]:
            print(
                f"| {a} | {ordering['measured_bias'][a]:+.3f} | {ordering['theory_bias'][a]:+.4f} |"
            )
        print(f"measured order:  {' < '.join(ordering['measured'])}")
        print(f"predicted order: {' < '.join(ordering['predicted'])}")
        pairs = ", ".join(f"{a} < {b}" for a, b in ordering["disagree"]) or "none"
        print(f"predicted pairs the measurement reverses: {pairs}")
        summary["bias_ordering"] = ordering
    atomic_write_text(args.out / "summary.json", json.dumps(summary, indent=2) + "\n")


def main() -> None:
    args = benchmark_cli(Args)
    unknown = sorted(set(args.algorithms) - set(ALGORITHMS))
    if unknown:
        raise SystemExit(f"unknown algorithm(s) {unknown}; known: {', '.join(ALGORITHMS)}")
    jobs = [(a, s) for s in args.seeds for a in args.algorithms]
    for algorithm, seed in jobs:  # bad numbers fail here, before any process starts
        validate_train_config(train_config(args, algorithm, seed))
    if args.report_only:
        # run_one returns a run's result.json, or evaluates a finished run that lacks one.
        done = [(a, s) for a, s in jobs if is_finished(args, a, s)]
        results = [run_one(args, a, s) for a, s in done]
        left_out = [f"{a} seed {s}" for a, s in jobs if (a, s) not in done]
        if left_out:
            print(f"unfinished, left out: {', '.join(left_out)}")
        if not results:
            raise SystemExit(f"no finished run ({RESULT_NAME}) under {args.out}")
    else:
        args.out.mkdir(parents=True, exist_ok=True)
        with mp.get_context("spawn").Pool(args.jobs) as pool:
            results = pool.starmap(run_one, [(args, a, s) for a, s in jobs], chunksize=1)
    if args.export is not None:
        for result in results:
            export_run(args, result["algorithm"], result["seed"], args.export)
        print(f"exported {len(results)} finished run(s) to {args.export}")
    report(args, results)


if __name__ == "__main__":
    main()
