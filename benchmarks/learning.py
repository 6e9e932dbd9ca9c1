"""Learning benchmark: Hybrid TD3 against Stable-Baselines3 TD3 on the same robot task.

    python benchmarks/learning.py --env-id HybridReach-v1 --seeds 1 2 --total-env-steps 100000
    python benchmarks/learning.py --env-id HybridPick-v1 --seeds 1 --total-env-steps 100000 --no-sb3

Every (algorithm, seed) run trains for the same env-step budget and is evaluated every
``--eval-interval`` steps over ``--eval-episodes`` deterministic episodes (100: the paper's
protocol). Hybrid TD3 runs through ``hybrid_agents`` on the hybrid Dict action space; SB3's TD3
(stock ``MlpPolicy``, the same learning rate, network width, batch, buffer, warm-up, discount and
exploration noise) runs on the flat ``Box`` form of the same env (suction as one element,
``action_space_format="box"``), as any Box-only library must. Runs go in parallel processes
(``--jobs``, one torch thread each). Prints, per algorithm: success at equal env steps
(mean over seeds), the first step where the evaluation success reaches ``--target``, wall
time and env steps per second of wall time; writes ``learning.csv``, ``summary.json`` and
``learning_curve.png`` into ``--out``.
"""

from __future__ import annotations

import csv
import json
import math
import multiprocessing as mp
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import tyro

from hybrid_agents.algorithms import AlgorithmConfig
from hybrid_agents.training.config import MatmulPrecision, TrainConfig


@dataclass
class Args:
    env_id: str = "HybridReach-v1"
    robot: str = "uf850"
    seeds: tuple[int, ...] = (1, 2)
    total_env_steps: int = 100_000
    eval_interval: int = 10_000
    eval_episodes: int = 100
    learning_starts: int = 5_000
    learning_rate: float = AlgorithmConfig.critic_lr
    """Adam learning rate of actor and critics, the same for both libraries (ours: 1e-3, also
    SB3's TD3 default)."""
    normalize_observations: bool = True
    """Hybrid TD3 only: Welford observation normalisation (the paper's; SB3's TD3 has none)."""
    obs_std_floor: float = TrainConfig.obs_std_floor
    """Hybrid TD3 only: normalise by max(sigma, this) (the trainer's default; 0: the paper's formula)."""
    matmul_precision: MatmulPrecision = TrainConfig.matmul_precision
    """Hybrid TD3 only: float32 matmul precision (the trainer's default; "highest": full float32;
    SB3 runs with torch's default, "highest")."""
    critic_layer_norm: bool = False
    """Hybrid TD3 only: LayerNorm in the critics (--algo.critic-layer-norm)."""
    target: float = 0.9
    """Success rate whose first crossing is reported."""
    sb3: bool = True
    """Also run Stable-Baselines3 TD3 (dev dependency)."""
    ours: bool = True
    """Run Hybrid TD3."""
    jobs: int = 2
    """Runs in parallel (processes)."""
    out: Path = Path("runs/bench_learning")


# -- Hybrid TD3 ----------------------------------------------------------------------------------
def run_ours(args: Args, seed: int) -> dict:
    import torch

    from hybrid_agents.training.off_policy import train

    torch.set_num_threads(1)
    run_dir = args.out / f"hybrid_td3__seed{seed}"
    start = time.time()
    train(TrainConfig(
        env_id=args.env_id, robot=args.robot, object_split="train", total_env_steps=args.total_env_steps,
        seed=seed, run_dir=str(run_dir), learning_starts=args.learning_starts, eval_interval=args.eval_interval,
        eval_episodes=args.eval_episodes, checkpoint_interval=args.total_env_steps, progress_bar=False,
        torch_threads=1, normalize_observations=args.normalize_observations, obs_std_floor=args.obs_std_floor, matmul_precision=args.matmul_precision, algo=AlgorithmConfig(actor_lr=args.learning_rate, critic_lr=args.learning_rate, critic_layer_norm=args.critic_layer_norm),
    ))  # fmt: skip
    wall = time.time() - start
    curve, eval_s = {}, 0.0
    with open(run_dir / "metrics.csv") as f:
        for row in csv.DictReader(f):
            if row["name"] in ("eval/success_rate", "eval/return"):
                curve.setdefault(int(row["step"]), {})[row["name"].split("/")[1]] = float(
                    row["value"]
                )
            elif row["name"] == "time/eval_seconds":
                eval_s += float(row["value"])
    points = [
        (step, v.get("success_rate", math.nan), v.get("return", math.nan))
        for step, v in sorted(curve.items())
    ]
    return {
        "algorithm": "hybrid_td3",
        "seed": seed,
        "wall_s": wall,
        "eval_s": eval_s,
        "curve": points,
    }


# -- Stable-Baselines3 TD3 on the flat Box form ----------------------------------------------------
def _flat_env(env_id: str, robot: str):
    import gymnasium as gym
    from mani_skill.utils.wrappers.gymnasium import CPUGymWrapper

    import maniskill_hybrid  # noqa: F401

    return CPUGymWrapper(gym.make(
        env_id, robot_uids=robot, obs_mode="state", sim_backend="physx_cpu", render_backend="cpu",
        action_space_format="box",
    ))  # fmt: skip


def _evaluate_sb3(model, env, episodes: int, seed: int) -> tuple[float, float]:
    successes, returns = [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, done, info = 0.0, False, {}
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            done = bool(terminated or truncated)
        successes.append(bool(info.get("success", False)))
        returns.append(total)
    return float(np.mean(successes)), float(np.mean(returns))


def run_sb3(args: Args, seed: int) -> dict:
    import torch
    from stable_baselines3 import TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(1)
    env, eval_env = _flat_env(args.env_id, args.robot), _flat_env(args.env_id, args.robot)
    dim = env.action_space.shape[0]
    points: list[tuple[int, float, float]] = []
    eval_time = [0.0]

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % args.eval_interval == 0:
                started = time.time()
                success, ret = _evaluate_sb3(self.model, eval_env, args.eval_episodes, 10_000)
                points.append((self.num_timesteps, success, ret))
                eval_time[0] += time.time() - started
            return True

    model = TD3(
        "MlpPolicy", env, learning_rate=args.learning_rate, buffer_size=1_000_000, learning_starts=args.learning_starts,
        batch_size=256, gamma=0.99, train_freq=1, gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(dim), 0.1 * np.ones(dim)),
        policy_kwargs=dict(net_arch=[256, 256]), seed=seed, device="cpu", verbose=0,
    )  # fmt: skip
    start = time.time()
    model.learn(total_timesteps=args.total_env_steps, callback=Evaluate())
    wall = time.time() - start
    env.close()
    eval_env.close()
    return {
        "algorithm": "sb3_td3",
        "seed": seed,
        "wall_s": wall,
        "eval_s": eval_time[0],
        "curve": points,
    }


def _job(payload: tuple[str, Args, int]) -> dict:
    kind, args, seed = payload
    return run_ours(args, seed) if kind == "ours" else run_sb3(args, seed)


# -- report ----------------------------------------------------------------------------------------
def summarize(args: Args, results: list[dict]) -> dict:
    summary = {}
    for algo in sorted({r["algorithm"] for r in results}):
        runs = [r for r in results if r["algorithm"] == algo]
        steps = sorted({p[0] for r in runs for p in r["curve"]})
        mean_success = {
            s: float(np.nanmean([p[1] for r in runs for p in r["curve"] if p[0] == s]))
            for s in steps
        }
        first = {}
        for r in runs:
            hit = [p[0] for p in r["curve"] if p[1] >= args.target]
            first[r["seed"]] = hit[0] if hit else None
        summary[algo] = {
            "mean_success_at_step": mean_success,
            "first_step_reaching_target": first,
            "wall_s": {r["seed"]: r["wall_s"] for r in runs},
            "env_steps_per_wall_s": float(
                np.mean([args.total_env_steps / r["wall_s"] for r in runs])
            ),
            "training_env_steps_per_s": float(
                np.mean([args.total_env_steps / (r["wall_s"] - r["eval_s"]) for r in runs])
            ),
            "final_success": {r["seed"]: (r["curve"][-1][1] if r["curve"] else None) for r in runs},
        }
    return summary


def plot(args: Args, results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 1, figsize=(6.5, 4))
    for algo, color in (("hybrid_td3", "tab:blue"), ("sb3_td3", "tab:orange")):
        runs = [r for r in results if r["algorithm"] == algo]
        if not runs:
            continue
        steps = sorted({p[0] for r in runs for p in r["curve"]})
        table = np.array(
            [[next((p[1] for p in r["curve"] if p[0] == s), np.nan) for s in steps] for r in runs]
        )
        mean = np.nanmean(table, axis=0)
        ax.plot(steps, mean, color=color, label=f"{algo} (mean of {len(runs)} seeds)")
        if len(runs) > 1:
            ax.fill_between(steps, np.nanmin(table, 0), np.nanmax(table, 0), color=color, alpha=0.2)
    ax.axhline(args.target, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"success rate ({args.eval_episodes} trials)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{args.env_id} ({args.robot}), physx_cpu")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(args: Args) -> None:
    args.out.mkdir(parents=True, exist_ok=True)
    # Interleaved (ours s1, sb3 s1, ours s2, ...): with two jobs the two libraries run side by
    # side on the same busy machine, so their wall speeds are comparable.
    kinds = [kind for kind, wanted in (("ours", args.ours), ("sb3", args.sb3)) if wanted]
    jobs = [(kind, args, s) for s in args.seeds for kind in kinds]
    start = time.time()
    with mp.get_context("spawn").Pool(min(args.jobs, len(jobs))) as pool:
        results = pool.map(_job, jobs, chunksize=1)
    with open(args.out / "learning.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["algorithm", "seed", "env_steps", "success_rate", "return"])
        for r in results:
            for step, success, ret in r["curve"]:
                writer.writerow([r["algorithm"], r["seed"], step, success, ret])
    summary = summarize(args, results)
    (args.out / "summary.json").write_text(
        json.dumps(
            {
                "args": {k: str(v) for k, v in asdict(args).items()},
                "summary": summary,
                "total_wall_s": time.time() - start,
            },
            indent=2,
        )
    )
    plot(args, results, args.out / "learning_curve.png")
    print(
        f"{args.env_id} ({args.robot}), {args.total_env_steps} env steps, seeds {list(args.seeds)}, "
        f"{args.eval_episodes} eval trials every {args.eval_interval} steps"
    )
    algos = list(summary)
    steps = sorted({s for a in algos for s in summary[a]["mean_success_at_step"]})
    print(f"{'env steps':>10} " + " ".join(f"{a:>12}" for a in algos))
    for s in steps:
        print(
            f"{s:>10} "
            + " ".join(
                f"{summary[a]['mean_success_at_step'].get(s, float('nan')):>12.2f}" for a in algos
            )
        )
    for a in algos:
        print(
            f"{a}: first step with success >= {args.target}: {summary[a]['first_step_reaching_target']}; "
            f"wall s: { {k: round(v) for k, v in summary[a]['wall_s'].items()} }; "
            f"env steps per wall s: {summary[a]['env_steps_per_wall_s']:.1f} "
            f"(evaluation excluded: {summary[a]['training_env_steps_per_s']:.1f})"
        )
    print(f"written to {args.out}")


if __name__ == "__main__":
    main(tyro.cli(Args))
