"""SAPIEN vs PyBullet: the same tasks on both simulators, measured side by side.

    python benchmarks/parity.py --seeds 50                      # expert, replay, steps/s
    python benchmarks/parity.py --sections transfer --policies runs/reach_seed1 runs/reach_seed2

Sections (``--sections``, all by default except ``transfer``):

- ``expert``: the scripted expert's success on both, every task x arm, seeds 0..N-1, and the
  ratio PyBullet / SAPIEN per cell.
- ``replay``: the SAPIEN expert's Reach actions replayed open-loop in PyBullet from the same
  seed; joint-position RMS error and tip-position error per arm over the episode.
- ``slip``: the heaviest object mass (0.6 kg) lifted by the expert on the UF850, then swung
  at full speed; the largest displacement of the object in the tip frame, on both.
- ``throughput``: env steps/s of both under random actions, resets included, in one process.
- ``transfer``: each ``--policies`` run folder evaluated over ``--trials`` episodes on the env
  it was trained on and on its twin (``hybrid_agents.evaluate --env-id``); the success drop.

Writes ``parity.json`` and ``parity.md`` into ``--out`` (atomically, after each section, so a
cut run keeps the sections it finished) and prints the tables.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import tyro

import maniskill_hybrid  # noqa: F401  (registers the tasks and their twins)
from maniskill_hybrid import ROBOTS, TASK_IDS
from maniskill_hybrid.expert import ScriptedExpert, run_episode
from maniskill_hybrid.io import atomic_write_text

SECTIONS = ("expert", "replay", "slip", "throughput", "transfer")
SWINGS = ([0.8, 0, 0, 0, 0, 0], [-0.8, 0, 0, 0, 0.5, 1.0], [0.5, 0, 0, 1.0, -0.5, -1.0])
"""Fast base and wrist rotations, back and forth (4 steps each), with the object held."""


@dataclass
class Args:
    tasks: tuple[str, ...] = TASK_IDS
    robots: tuple[str, ...] = tuple(sorted(ROBOTS))
    seeds: int = 50
    """Expert episodes per task x arm on each simulator (seeds 0..N-1)."""
    replay_episodes: int = 10
    """Reach episodes replayed per arm."""
    throughput_steps: int = 2000
    sections: tuple[str, ...] = ("expert", "replay", "slip", "throughput")
    policies: tuple[str, ...] = ()
    """Run folders (or checkpoints) for the transfer section."""
    trials: int = 100
    out: str = "runs/parity"


def make(env_id: str, robot: str, bullet: bool) -> gym.Env:
    if bullet:
        return gym.make(f"pybullet/{env_id}", robot_uids=robot)
    return gym.make(env_id, robot_uids=robot, num_envs=1, sim_backend="physx_cpu")


def expert_section(args: Args) -> list[dict]:
    rows = []
    for task in args.tasks:
        for robot in args.robots:
            row = {"task": task, "robot": robot}
            for name, bullet in (("sapien", False), ("pybullet", True)):
                env = make(task, robot, bullet)
                expert = ScriptedExpert(env)
                results = [run_episode(env, expert, seed=s) for s in range(args.seeds)]
                env.close()
                row[name] = float(np.mean([r["success"] for r in results]))
            row["ratio"] = row["pybullet"] / row["sapien"] if row["sapien"] > 0 else float("nan")
            rows.append(row)
            print(
                f"expert {task:16s} {robot:7s} sapien {row['sapien']:.0%} "
                f"pybullet {row['pybullet']:.0%}",
                flush=True,
            )
    return rows


def _joints_and_tip(env) -> tuple[np.ndarray, np.ndarray]:
    base = env.unwrapped
    return base._qpos()[0].numpy().astype(np.float64), base._tip_pose()[0, :3].numpy()


def replay_section(args: Args) -> list[dict]:
    rows = []
    for robot in args.robots:
        sapien, bullet = make("HybridReach-v1", robot, False), make("HybridReach-v1", robot, True)
        joint_sq, tip_err, steps = [], [], 0
        for seed in range(args.replay_episodes):
            sapien.reset(seed=seed)
            bullet.reset(seed=seed)
            expert = ScriptedExpert(sapien)
            for _ in range(100):
                action = expert.act()
                _, _, done_s, trunc_s, _ = sapien.step(action)
                _, _, done_b, trunc_b, _ = bullet.step(action)
                (q_s, tip_s), (q_b, tip_b) = _joints_and_tip(sapien), _joints_and_tip(bullet)
                joint_sq.append(np.mean((q_s - q_b) ** 2))
                tip_err.append(float(np.linalg.norm(tip_s - tip_b)))
                steps += 1
                if bool(done_s) or bool(trunc_s) or done_b or trunc_b:
                    break
        sapien.close()
        bullet.close()
        row = {
            "robot": robot,
            "steps": steps,
            "joint_rms_rad": float(np.sqrt(np.mean(joint_sq))),
            "tip_error_mean_m": float(np.mean(tip_err)),
            "tip_error_max_m": float(np.max(tip_err)),
        }
        rows.append(row)
        print(
            f"replay {robot:7s} joint RMS {row['joint_rms_rad']:.4f} rad, tip error mean "
            f"{row['tip_error_mean_m'] * 1000:.1f} mm, max {row['tip_error_max_m'] * 1000:.1f} mm",
            flush=True,
        )
    return rows


def _object_in_tip_frame(base) -> np.ndarray:
    from maniskill_hybrid.geometry import quat_conj, quat_rotate

    tip = base._tip_pose()[0]
    obj = base.pool.raw_pose_of(base.pool.chosen[:, 0])[0]
    return quat_rotate(quat_conj(tip[None, 3:]), (obj[:3] - tip[:3])[None])[0].numpy()


def slip_section(args: Args) -> list[dict]:
    from maniskill_hybrid.objects.catalog import MAX_OBJECT_MASS

    rows = []
    for seed in range(3):
        row = {"seed": seed}
        for name, bullet in (("sapien", False), ("pybullet", True)):
            env = make("HybridPick-v1", "uf850", bullet)
            base = env.unwrapped
            env.reset(seed=seed)
            k = int(base.pool.chosen[0, 0])
            base.pool._apply_physics(0, k, float(base.pool.friction[0, k]), MAX_OBJECT_MASS)
            expert = ScriptedExpert(env)
            for _ in range(100):
                _, _, terminated, _, info = env.step(expert.act())
                if bool(np.any(np.asarray(info["is_grasped"]))) or bool(
                    np.any(np.asarray(terminated))
                ):
                    break
            start, slip = _object_in_tip_frame(base), 0.0
            actions = [expert.act for _ in range(10)]
            actions += [
                lambda a=a: {"joint_vel": np.asarray(a, np.float32), "suction": 1}
                for a in SWINGS
                for _ in range(4)
            ]
            for act in actions:
                env.step(act())
                if not bool((base.suction.held == base.pool.chosen[:, 0]).any()):
                    slip = float("inf")  # dropped
                    break
                slip = max(slip, float(np.linalg.norm(_object_in_tip_frame(base) - start)))
            env.close()
            row[name] = slip
        rows.append(row)
        print(
            f"slip seed {seed}: sapien {row['sapien'] * 1000:.2f} mm, "
            f"pybullet {row['pybullet'] * 1000:.2f} mm",
            flush=True,
        )
    return rows


def throughput_section(args: Args) -> list[dict]:
    rows = []
    for task in args.tasks:
        row = {"task": task}
        for name, bullet in (("sapien", False), ("pybullet", True)):
            env = make(task, "uf850", bullet)
            env.action_space.seed(0)
            env.reset(seed=0)
            start = time.perf_counter()
            for _ in range(args.throughput_steps):
                _, _, terminated, truncated, _ = env.step(env.action_space.sample())
                if bool(np.any(np.asarray(terminated))) or bool(np.any(np.asarray(truncated))):
                    env.reset()
            row[name] = args.throughput_steps / (time.perf_counter() - start)
            env.close()
        rows.append(row)
        print(
            f"steps/s {task:16s} sapien {row['sapien']:.0f} pybullet {row['pybullet']:.0f}",
            flush=True,
        )
    return rows


def transfer_section(args: Args) -> list[dict]:
    from hybrid_agents.evaluate import EvaluateConfig, run_evaluation
    from hybrid_agents.training.checkpoint import load_checkpoint
    from hybrid_agents.training.config import TrainConfig

    rows = []
    for policy in args.policies:
        trained = TrainConfig.from_dict(load_checkpoint(policy, "cpu")["config"]).env_id
        twin = trained.removeprefix("pybullet/") if "/" in trained else f"pybullet/{trained}"
        row = {"policy": policy, "trained_on": trained}
        for key, env_id in (("same", trained), ("twin", twin)):
            output = (
                Path(args.out)
                / "transfer"
                / f"{Path(policy).name}__{env_id.replace('/', '_')}.json"
            )
            report = run_evaluation(
                EvaluateConfig(
                    checkpoint=policy, num_trials=args.trials, env_id=env_id, output=str(output)
                )
            )
            row[key] = report["success_rate"]
            row[f"{key}_env"] = env_id
        row["drop_points"] = 100 * (row["same"] - row["twin"])
        rows.append(row)
        print(
            f"transfer {policy}: {row['same_env']} {row['same']:.0%} -> {row['twin_env']} "
            f"{row['twin']:.0%} (drop {row['drop_points']:.0f} points)",
            flush=True,
        )
    return rows


TABLES = {
    "expert": ("Scripted expert success", ("task", "arm", "SAPIEN", "PyBullet", "ratio"),
               lambda r: (r["task"], r["robot"], f"{r['sapien']:.0%}", f"{r['pybullet']:.0%}",
                          f"{r['ratio']:.2f}")),
    "replay": ("Open-loop replay of Reach",
               ("arm", "steps", "joint RMS (rad)", "tip error mean / max (mm)"),
               lambda r: (r["robot"], r["steps"], f"{r['joint_rms_rad']:.4f}",
                          f"{r['tip_error_mean_m'] * 1000:.1f} / {r['tip_error_max_m'] * 1000:.1f}")),
    "slip": ("Slip of a 0.6 kg object swung at full speed (UF850)",
             ("seed", "SAPIEN (mm)", "PyBullet (mm)"),
             lambda r: (r["seed"], f"{r['sapien'] * 1000:.2f}", f"{r['pybullet'] * 1000:.2f}")),
    "throughput": ("Env steps/s (UF850, random actions, resets included)",
                   ("task", "SAPIEN", "PyBullet"),
                   lambda r: (r["task"], f"{r['sapien']:.0f}", f"{r['pybullet']:.0f}")),
    "transfer": ("Cross-simulator evaluation",
                 ("policy", "trained on", "same", "twin", "drop (points)"),
                 lambda r: (r["policy"], r["trained_on"], f"{r['same']:.0%}", f"{r['twin']:.0%}",
                            f"{r['drop_points']:.0f}")),
}  # fmt: skip
"""Per section: its title, its columns, and one row's cells."""


def markdown(results: dict) -> str:
    lines = ["# SAPIEN vs PyBullet", ""]
    for section, (title, columns, cells) in TABLES.items():
        if section not in results:
            continue
        lines += [f"## {title}", "", "| " + " | ".join(columns) + " |"]
        lines.append("|" + "---|" * len(columns))
        lines += ["| " + " | ".join(str(c) for c in cells(r)) + " |" for r in results[section]]
        lines.append("")
    return "\n".join(lines)


def main(args: Args) -> dict:
    unknown = sorted(set(args.sections) - set(SECTIONS))
    if unknown:
        raise SystemExit(f"Unknown section(s) {unknown}; allowed: {list(SECTIONS)}")
    if "transfer" in args.sections and not args.policies:
        raise SystemExit("--sections transfer needs --policies RUN [RUN ...]")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runners = {
        "expert": expert_section,
        "replay": replay_section,
        "slip": slip_section,
        "throughput": throughput_section,
        "transfer": transfer_section,
    }
    results: dict = {"args": asdict(args)}
    for section in args.sections:
        results[section] = runners[section](args)
        atomic_write_text(out / "parity.json", json.dumps(results, indent=2) + "\n")
        atomic_write_text(out / "parity.md", markdown(results) + "\n")
    print(markdown(results))
    return results


if __name__ == "__main__":
    main(tyro.cli(Args))
