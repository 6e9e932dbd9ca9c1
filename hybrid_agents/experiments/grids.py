"""The paper's experiments as declared grids: what each trains, on what budget, and what it reports.

One `Experiment` is algorithms x tasks x arms x seeds, trained on the train split and evaluated
on every split in `splits`. Trials are named by what they train (algorithm, task, arm, seed,
budget), not by the experiment, so experiments that share a trial share its run folder:
`boxplots` and `trajectories` read the policies `table1` trained.

Budgets: `paper` is the paper's 45,000 episodes of up to 100 steps, counted here as 4.5M env
steps (the trainer's unit; episodes that end early make the paper's budget a little smaller);
`cpu` is what a 2-core machine trains in about an hour for the UF850 row of Table I; `smoke`
checks a grid end to end in minutes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

TASKS = ("HybridReach-v1", "HybridPick-v1", "HybridMove-v1", "HybridPut-v1")
ARMS = ("uf850", "kuka", "panda", "kinova", "ur5e")
SPLITS = ("train", "unseen")
SEEDS = (1, 2, 3, 4)
BIAS_VARIANTS = ("hybrid_td3", "hydatd3", "hydarc", "hytqc", "hyacc")
HYBRID_BASELINES = ("hybrid_td3", "hybrid_sac", "td3aq", "tsmpdqn", "pasac", "adsac")
BACKBONES = ("td3_greedy", "hysac", "hyppo", "ddpg")
"""The paper's first figure: HyTD3 (greedy target) against HySAC, HyPPO and HyDDPG."""


@dataclass(frozen=True)
class Budget:
    """How long each trial trains and how it is evaluated."""

    total_env_steps: int
    eval_interval: int
    eval_episodes: int
    final_trials: int
    """Deterministic episodes of the final evaluation on each split (the paper: 100)."""


PROFILES: dict[str, Budget] = {
    "paper": Budget(total_env_steps=4_500_000, eval_interval=50_000, eval_episodes=20,
                    final_trials=100),
    "cpu": Budget(total_env_steps=30_000, eval_interval=10_000, eval_episodes=10,
                  final_trials=100),
    "smoke": Budget(total_env_steps=2_000, eval_interval=1_000, eval_episodes=2, final_trials=5),
}  # fmt: skip


@dataclass(frozen=True)
class Experiment:
    """One of the paper's results: a grid and what its report draws."""

    name: str
    what: str
    """The paper's table or figure this reproduces."""
    algorithms: tuple[str, ...]
    tasks: tuple[str, ...] = TASKS
    arms: tuple[str | None, ...] = ("uf850",)
    """Robot short names; None for an env that takes no robot (a toy env)."""
    splits: tuple[str | None, ...] = ("train",)
    """Object splits evaluated after training (training always uses the train split); None
    evaluates once, for envs without object splits."""
    seeds: tuple[int, ...] = SEEDS
    figures: tuple[str, ...] = ()
    """What the report draws: "success_table", "curves", "bias", "boxplots", "trajectories"."""
    train_overrides: dict = field(default_factory=dict)
    """TrainConfig fields set for every trial (``algo`` as a dict of AlgorithmConfig fields)."""


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "table1", "Table I: success over 100 trials, 4 tasks x 5 arms x 2 object splits",
            algorithms=("hybrid_td3",), arms=ARMS, splits=SPLITS,
            figures=("success_table", "curves"),
        ),
        Experiment(
            "baselines", "Fig. 1: HyTD3 against HySAC, HyPPO and HyDDPG (return curves)",
            algorithms=BACKBONES, figures=("curves",),
        ),
        Experiment(
            "bias", "Fig. 3: estimation bias and return of Hybrid TD3 and the bias variants",
            algorithms=BIAS_VARIANTS, figures=("bias", "curves"),
        ),
        Experiment(
            "hybrid_baselines",
            "Figs. 4-5: Hybrid TD3 against the dedicated hybrid-action algorithms",
            algorithms=HYBRID_BASELINES, figures=("curves", "boxplots"),
        ),
        Experiment(
            "boxplots", "Figs. 6-7: return curves and final-return boxplots of the five arms",
            algorithms=("hybrid_td3",), arms=ARMS, figures=("curves", "boxplots"),
        ),
        Experiment(
            "trajectories", "Fig. 8: frame strips of each arm doing each task (trained policies)",
            algorithms=("hybrid_td3",), arms=ARMS, seeds=(1,), figures=("trajectories",),
        ),
    )
}  # fmt: skip

# Table I of the paper (success %, mean and std over 4 seeds, 100 trials each), Hybrid TD3.
PAPER_TABLE1: dict[tuple[str, str, str], tuple[float, float]] = {}
_ROWS = {
    "train": {
        "uf850": ((94.25, 1.92), (89.75, 4.66), (80.75, 2.58), (83.25, 3.56)),
        "kuka": ((96.67, 1.25), (90.00, 2.94), (83.00, 4.08), (90.67, 2.05)),
        "panda": ((94.67, 2.05), (74.67, 2.05), (69.00, 1.63), (83.33, 2.05)),
        "kinova": ((94.67, 2.05), (91.33, 2.87), (89.33, 1.70), (87.33, 1.70)),
        "ur5e": ((88.00, 2.50), (82.00, 3.00), (75.00, 4.50), (84.00, 2.00)),
    },
    "unseen": {
        "uf850": ((94.25, 1.92), (90.00, 5.15), (81.75, 4.66), (82.75, 2.58)),
        "kuka": ((94.00, 2.16), (89.67, 1.89), (82.33, 5.44), (86.00, 4.32)),
        "panda": ((89.33, 6.02), (72.00, 2.45), (62.67, 1.89), (81.67, 0.94)),
        "kinova": ((94.67, 2.05), (91.33, 2.87), (89.33, 1.70), (87.33, 1.70)),
        "ur5e": ((84.00, 3.20), (78.00, 3.00), (70.00, 5.20), (80.00, 2.00)),
    },
}
for _split, _arms in _ROWS.items():
    for _arm, _cells in _arms.items():
        for _task, _cell in zip(TASKS, _cells, strict=True):
            PAPER_TABLE1[(_split, _arm, _task)] = _cell
