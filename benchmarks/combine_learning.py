"""Merge the ``learning.csv`` files of several ``benchmarks/learning.py`` runs into one table
and one plot, e.g. seeds run in separate invocations or a variant beside the default:

    python benchmarks/combine_learning.py \\
        --curves "Hybrid TD3=runs/a/learning.csv:hybrid_td3" "Hybrid TD3=runs/b/learning.csv:hybrid_td3" \\
                 "SB3 TD3=runs/a/learning.csv:sb3_td3" --out docs/learning_reach

Each ``LABEL=CSV:ALGORITHM`` adds that algorithm's seeds from that file to the label's curve;
a training run's own ``metrics.csv`` works too (its seed read from the ``config.json`` beside it).
Prints mean success per env step with its standard error over seeds (and the number of seeds
behind each mean) and the first step each seed reaches ``--target``; writes ``<out>.png``
(means, shaded +-1 standard error) and ``<out>.csv``.
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro


@dataclass
class Args:
    curves: tuple[str, ...]
    """LABEL=CSV:ALGORITHM entries; repeated labels pool their seeds."""
    out: Path = Path("runs/learning_combined")
    target: float = 0.9
    title: str = "HybridReach-v1 (uf850), physx_cpu"


def parse(entry: str) -> tuple[str, Path, str]:
    try:
        label, rest = entry.split("=", 1)
        path, algorithm = rest.rsplit(":", 1)
    except ValueError:
        raise SystemExit(f"bad --curves entry {entry!r}: expected LABEL=CSV:ALGORITHM") from None
    return label, Path(path), algorithm


def load(args: Args) -> dict[str, dict[int, dict[int, float]]]:
    """label -> seed -> env step -> success rate."""
    curves: dict[str, dict[int, dict[int, float]]] = defaultdict(dict)
    for entry in args.curves:
        label, path, algorithm = parse(entry)
        if not path.is_file():
            raise SystemExit(f"{path} does not exist (from --curves {entry!r})")
        if path.name == "metrics.csv":  # one hybrid_agents.train run
            seed = json.loads((path.parent / "config.json").read_text())["seed"]
            with open(path) as f:
                for row in csv.DictReader(f):
                    if row["name"] == "eval/success_rate":
                        curves[label].setdefault(seed, {})[int(row["step"])] = float(row["value"])
            continue
        with open(path) as f:
            for row in csv.DictReader(f):
                if row["algorithm"] == algorithm:
                    seed = int(row["seed"])
                    curves[label].setdefault(seed, {})[int(row["env_steps"])] = float(
                        row["success_rate"]
                    )
    return curves


def main(args: Args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = load(args)
    steps = sorted({s for seeds in curves.values() for c in seeds.values() for s in c})
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    with open(args.out.with_suffix(".csv"), "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["label", "env_steps", "mean_success", "sem", "seeds"])
        print(f"{'env steps':>10} " + " ".join(f"{label:>34}" for label in curves))
        table = {label: {} for label in curves}
        for label, seeds in curves.items():
            for s in steps:
                values = [c[s] for c in seeds.values() if s in c]
                if values:
                    sem = (
                        float(np.std(values, ddof=1) / np.sqrt(len(values)))
                        if len(values) > 1
                        else float("nan")
                    )
                    table[label][s] = (float(np.mean(values)), sem, len(values))
                    writer.writerow([label, s, table[label][s][0], sem, len(values)])
            xs = [s for s in steps if s in table[label]]
            mean = np.array([table[label][s][0] for s in xs])
            sem = np.nan_to_num(np.array([table[label][s][1] for s in xs]))
            line = ax.plot(xs, mean, marker="o", label=f"{label} ({len(seeds)} seeds)")[0]
            ax.fill_between(xs, mean - sem, mean + sem, color=line.get_color(), alpha=0.15)
        for s in steps:
            cells = [
                f"{table[lb][s][0]:.2f} +- {table[lb][s][1]:.2f} (n={table[lb][s][2]})"
                if s in table[lb]
                else ""
                for lb in curves
            ]
            print(f"{s:>10} " + " ".join(f"{c:>34}" for c in cells))
    for label, seeds in curves.items():
        first = {
            seed: next((s for s in sorted(c) if c[s] >= args.target), None)
            for seed, c in sorted(seeds.items())
        }
        print(f"{label}: first step with success >= {args.target}: {first}")
    ax.axhline(args.target, color="grey", lw=0.8, ls="--")
    ax.set(
        xlabel="env steps",
        ylabel="mean success rate (100 trials)",
        ylim=(-0.02, 1.02),
        title=args.title,
    )
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(args.out.with_suffix(".png"), dpi=120)
    print(f"written: {args.out.with_suffix('.png')}, {args.out.with_suffix('.csv')}")


if __name__ == "__main__":
    main(tyro.cli(Args))
